"""The HDF5 result contract: one file per run, written atomically.

Root attributes: ``config`` (the config text as run), ``config_resolved`` (validated, defaults
filled, JSON), ``profile``, ``fractaliso_version``, ``git_revision``, ``command``, ``created``,
``model``, ``omega0`` and whatever the command adds.  Coordinates are HDF5 dimension scales, so
xarray (engine="h5netcdf") sees named coordinates; every dataset carries ``long_name`` and
``units`` (:mod:`.variables`); the values of the variables held fixed are scalar datasets
named by ``fixed_coordinates`` and by each dataset's ``coordinates`` (CF scalar coordinates).
:func:`.dataset.open_result` reads any result as a Dataset.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from .variables import describe


def write_result(path: str | Path, *, attrs: dict, coords: dict[str, np.ndarray],
                 data: dict[str, tuple[tuple[str, ...], np.ndarray]],
                 groups: dict[str, dict] | None = None,
                 group_attrs: dict[str, dict] | None = None,
                 group_coords: dict[str, dict[str, np.ndarray]] | None = None,
                 fixed: dict[str, float] | None = None,
                 meanings: dict[str, tuple[str, str]] | None = None) -> Path:
    """Write a result file via a temporary file and an atomic rename.

    ``coords``: name → 1-D array, stored as dimension scales.  ``data``: name → (dims, array),
    each dim a key of ``coords``.  ``groups``: group name → {dataset name → (dims, array)},
    each dim a key of that group's ``group_coords`` (a bare array: a dataset without dims).
    ``fixed``: the values of the variables held fixed, stored as scalar datasets named in the
    ``coordinates`` attribute of every root dataset (CF scalar coordinates) and listed in the
    root attribute ``fixed_coordinates``.  ``meanings``: name → (long_name, units) of root
    datasets whose meaning in this file is not the one :func:`.variables.describe` gives.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fixed = dict(fixed or {})
    try:
        with h5py.File(tmp, "w") as f:
            for key, value in attrs.items():
                f.attrs[key] = value
            if fixed:
                f.attrs["fixed_coordinates"] = ",".join(fixed)
            for name, value in fixed.items():
                f.create_dataset(name, data=float(value)).attrs.update(describe(name, attrs))
            _write_members(f, coords, data, attrs, " ".join(fixed), meanings or {})
            for gname, members in (groups or {}).items():
                g = f.require_group(gname)
                _write_members(g, (group_coords or {}).get(gname, {}), {
                    k: v if isinstance(v, tuple) else (None, v) for k, v in members.items()},
                    attrs, "", {})
                for key, value in (group_attrs or {}).get(gname, {}).items():
                    g.attrs[key] = value
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _write_members(where: h5py.Group, coords: dict, data: dict, attrs: dict,
                   scalar_coords: str, meanings: dict) -> None:
    """Dimension scales ``coords`` and datasets ``data`` (name → (dims or None, array)) in
    ``where``, each described by :func:`describe` (``meanings`` first)."""
    scales = {}
    for name, values in coords.items():
        ds = where.create_dataset(name, data=np.asarray(values))
        ds.make_scale(name)
        ds.attrs.update(describe(name, attrs))
        scales[name] = ds
    for name, (dims, values) in data.items():
        values = np.asarray(values)
        if dims is not None and values.ndim != len(dims):
            raise ValueError(f"dataset {name}: {values.ndim} dims, labels {dims}")
        ds = where.create_dataset(name, data=values, compression="gzip", compression_opts=4,
                                  shuffle=True) if values.size > 1024 else \
            where.create_dataset(name, data=values)
        for i, dim in enumerate(dims or ()):
            ds.dims[i].attach_scale(scales[dim])
            ds.dims[i].label = dim
        ds.attrs.update(describe(name, attrs))
        if name in meanings:
            ds.attrs.update(dict(zip(("long_name", "units"), meanings[name])))
        if scalar_coords:
            ds.attrs["coordinates"] = scalar_coords


def read_attrs(path: str | Path) -> dict:
    with h5py.File(path, "r") as f:
        return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


def update_attrs(path: str | Path, attrs: dict) -> None:
    """Set root attributes of an existing result file in place (its numbers untouched)."""
    with h5py.File(path, "a") as f:
        for key, value in attrs.items():
            f.attrs[key] = value


def read_datasets(path: str | Path, *names: str) -> dict[str, np.ndarray]:
    """The named root datasets of a result file, as arrays."""
    with h5py.File(path, "r") as f:
        return {name: f[name][()] for name in names}


def dataset_names(path: str | Path) -> set[str]:
    """The names of a result file's root datasets."""
    with h5py.File(path, "r") as f:
        return {k for k, v in f.items() if isinstance(v, h5py.Dataset)}


def read_fixed(f: h5py.File) -> dict[str, float]:
    """The fixed variables of an open result file: its scalar coordinates, or in files written
    before they were stored so, its ``fixed`` attribute."""
    names = f.attrs.get("fixed_coordinates")
    if names is not None:
        names = names.decode() if isinstance(names, bytes) else str(names)
        return {n: float(f[n][()]) for n in filter(None, names.split(","))}
    return parse_fixed(str(f.attrs.get("fixed", "")))


def dims_of(path: str | Path, name: str) -> tuple[str, ...]:
    """The dimension names of the root dataset ``name`` of a result file."""
    with h5py.File(path, "r") as f:
        return tuple(d.label for d in f[name].dims)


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
