"""Tableaus, compiled kernels and a small Python API around them."""
