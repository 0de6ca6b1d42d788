"""Any result file as an ``xarray.Dataset``: :func:`open_result`.

Root datasets become variables with their dimension scales as named coordinates; fields on a
cross-section end in (second axis, first axis) (a vector per point, such as ``gradient``:
(second axis, first axis, variable)), so ``ds.phase.plot()`` draws the first axis
across as the figures do; the variables held fixed are scalar coordinates (in files written
before they were scalar datasets: from the ``fixed`` attribute); every group (the cycle, the
convergence check, ...) becomes variables and coordinates ``<group>.<name>`` on dimensions
``<group>.<dim>``; the root attributes are the Dataset's attributes.  Variables carry
``long_name``/``units`` and ``status`` its ``flag_values``/``flag_meanings`` (see
:mod:`.variables`).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .hdf5 import read_fixed
from .variables import describe


def _attr(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _dims_of(ds: h5py.Dataset, fallback: str) -> tuple[str, ...]:
    dims = []
    for i, dim in enumerate(ds.dims):
        scales = list(dim.values()) if len(dim) else []
        name = scales[0].name.lstrip("/") if scales else (dim.label or f"{fallback}_dim{i}")
        dims.append(name)
    return tuple(dims)


def _described(ds: h5py.Dataset, name: str, attrs: dict) -> dict:
    """The dataset's own attributes (the dimension-scale bookkeeping left out) over what
    :func:`describe` says, for files written before they carried them."""
    own = {k: _attr(v) for k, v in ds.attrs.items()
           if k not in ("CLASS", "NAME", "REFERENCE_LIST", "DIMENSION_LIST", "DIMENSION_LABELS",
                         "_Netcdf4Dimid", "coordinates")}
    return {**describe(name, attrs), **own}


def _members(where: h5py.Group, prefix: str, attrs: dict, skip=()) -> tuple[dict, dict]:
    """(coords, variables) of the datasets of ``where``, named ``prefix + name``; a group's
    dimensions are prefixed too (a dimension without a scale: ``<name>_dim<i>``)."""
    coords, variables = {}, {}
    for name, obj in where.items():
        if not isinstance(obj, h5py.Dataset) or name in skip:
            continue
        dims = (prefix + name,) if obj.is_scale else \
            tuple(prefix + d.rsplit("/", 1)[-1] for d in _dims_of(obj, name))
        entry = (dims, obj[()], _described(obj, name, attrs))
        (coords if obj.is_scale else variables)[prefix + name] = entry
    return coords, variables


def open_result(path: str | Path):
    """Read a fractaliso result file (any command's) into an ``xarray.Dataset``."""
    import xarray as xr

    path = Path(path)
    with h5py.File(path, "r") as f:
        attrs = {k: _attr(v) for k, v in f.attrs.items()}
        fixed = read_fixed(f)
        coords, variables = _members(f, "", attrs, skip=fixed)
        for name, obj in f.items():
            if isinstance(obj, h5py.Group):
                c, v = _members(obj, f"{name}.", attrs)
                coords.update(c)
                variables.update(v)
                for key, value in obj.attrs.items():
                    attrs[f"{name}.{key}"] = _attr(value)
        fixed_attrs = {n: _described(f[n], n, attrs) if n in f else describe(n, attrs)
                       for n in fixed}
    ds = xr.Dataset({k: xr.Variable(d, v, a) for k, (d, v, a) in variables.items()},
                    coords={k: xr.Variable(d, v, a) for k, (d, v, a) in coords.items()},
                    attrs=attrs)
    for name, value in fixed.items():
        if name not in ds.coords:
            ds = ds.assign_coords({name: xr.Variable((), value, fixed_attrs[name])})
    # the varied axes of a cross-section are state variables of the model
    state = set(str(attrs.get("variables", "")).split(","))
    for v in list(ds.data_vars):
        dims = ds[v].dims
        if len(dims) >= 2 and dims[-2] in state and dims[-1] in state and "." not in v:
            ds[v] = ds[v].transpose(*dims[:-2], dims[-1], dims[-2])
        elif len(dims) >= 3 and dims[-1] == "variable" and dims[-3] in state \
                and dims[-2] in state and "." not in v:  # a vector per point (gradient)
            ds[v] = ds[v].transpose(*dims[:-3], dims[-2], dims[-3], "variable")
    return ds
