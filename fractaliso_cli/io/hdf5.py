"""The HDF5 result contract: one file per run, written atomically.

Root attributes: ``config`` (the config text as run), ``config_resolved`` (validated, defaults
filled, JSON), ``profile``, ``fractaliso_version``, ``git_revision``, ``command``, ``created``,
``model``, ``omega0`` and whatever the command adds.  Coordinates are HDF5 dimension scales, so
xarray (engine="h5netcdf") sees named coordinates; every dataset carries ``long_name`` and
``units`` (:mod:`.variables`).  :func:`.dataset.open_result` reads any result as a Dataset.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from .variables import describe


def write_result(path: str | Path, *, attrs: dict, coords: dict[str, np.ndarray],
                 data: dict[str, tuple[tuple[str, ...], np.ndarray]],
                 groups: dict[str, dict[str, np.ndarray]] | None = None,
                 group_attrs: dict[str, dict] | None = None) -> Path:
    """Write a result file via a temporary file and an atomic rename.

    ``coords``: name → 1-D array, stored as dimension scales.  ``data``: name → (dims, array),
    each dim a key of ``coords``.  ``groups``: group name → {dataset name → array} (no dims).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with h5py.File(tmp, "w") as f:
            for key, value in attrs.items():
                f.attrs[key] = value
            scales = {}
            for name, values in coords.items():
                ds = f.create_dataset(name, data=np.asarray(values))
                ds.make_scale(name)
                ds.attrs.update(describe(name, attrs))
                scales[name] = ds
            for name, (dims, values) in data.items():
                values = np.asarray(values)
                if values.ndim != len(dims):
                    raise ValueError(f"dataset {name}: {values.ndim} dims, labels {dims}")
                ds = f.create_dataset(name, data=values, compression="gzip", compression_opts=4,
                                      shuffle=True) if values.size > 1024 else \
                    f.create_dataset(name, data=values)
                for i, dim in enumerate(dims):
                    ds.dims[i].attach_scale(scales[dim])
                    ds.dims[i].label = dim
                ds.attrs.update(describe(name, attrs))
            for gname, members in (groups or {}).items():
                g = f.require_group(gname)
                for name, values in members.items():
                    g.create_dataset(name, data=np.asarray(values))
                for key, value in (group_attrs or {}).get(gname, {}).items():
                    g.attrs[key] = value
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_attrs(path: str | Path) -> dict:
    with h5py.File(path, "r") as f:
        return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


def read_datasets(path: str | Path, *names: str) -> dict[str, np.ndarray]:
    """The named root datasets of a result file, as arrays."""
    with h5py.File(path, "r") as f:
        return {name: f[name][()] for name in names}


def dataset_names(path: str | Path) -> set[str]:
    """The names of a result file's root datasets."""
    with h5py.File(path, "r") as f:
        return {k for k, v in f.items() if isinstance(v, h5py.Dataset)}


def parse_fixed(text: str) -> dict[str, float]:
    """The ``fixed`` attribute of a result ("z=319.0,y=0.0") as {variable: value}."""
    out = {}
    for part in filter(None, (text or "").split(",")):
        name, _, value = part.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            continue
    return out
