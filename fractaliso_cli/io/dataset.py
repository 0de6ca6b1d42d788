"""Any result file as an ``xarray.Dataset``: :func:`open_result`.

Root datasets become variables with their dimension scales as named coordinates; fields on a
cross-section end in (second axis, first axis), so ``ds.phase.plot()`` draws the first axis
across as the figures do; the values of the ``fixed`` coordinates become scalar coordinates;
every group (the cycle, the convergence check, ...) becomes variables ``<group>.<name>``; the root
attributes are the Dataset's attributes.  Variables carry ``long_name``/``units`` and
``status`` its ``flag_values``/``flag_meanings`` (see :mod:`.variables`).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .hdf5 import parse_fixed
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
                         "_Netcdf4Dimid")}
    return {**describe(name, attrs), **own}


def open_result(path: str | Path):
    """Read a fractaliso result file (any command's) into an ``xarray.Dataset``."""
    import xarray as xr

    path = Path(path)
    coords, variables, attrs = {}, {}, {}
    with h5py.File(path, "r") as f:
        attrs = {k: _attr(v) for k, v in f.attrs.items()}
        scale_names = {name for name, obj in f.items()
                       if isinstance(obj, h5py.Dataset) and obj.is_scale}
        for name in scale_names:
            coords[name] = (name, f[name][()], _described(f[name], name, attrs))
        for name, obj in f.items():
            if isinstance(obj, h5py.Dataset) and name not in scale_names:
                variables[name] = (_dims_of(obj, name), obj[()], _described(obj, name, attrs))
            elif isinstance(obj, h5py.Group):
                for key, item in obj.items():
                    if isinstance(item, h5py.Dataset):
                        full = f"{name}.{key}"
                        dims = tuple(f"{full}_dim{i}" for i in range(item.ndim))
                        variables[full] = (dims, item[()], {
                            **describe(key, attrs), **{k: _attr(v) for k, v in
                                                       item.attrs.items()}})
                for key, value in obj.attrs.items():
                    attrs[f"{name}.{key}"] = _attr(value)
    ds = xr.Dataset({k: xr.Variable(d, v, a) for k, (d, v, a) in variables.items()},
                    coords={k: xr.Variable(d, v, a) for k, (d, v, a) in coords.items()},
                    attrs=attrs)
    for name, value in parse_fixed(str(attrs.get("fixed", ""))).items():
        if name not in ds.coords:
            ds = ds.assign_coords({name: xr.Variable((), value, describe(name, attrs))})
    # the varied axes of a cross-section are state variables of the model
    state = set(str(attrs.get("variables", "")).split(","))
    for v in list(ds.data_vars):
        dims = ds[v].dims
        if len(dims) >= 2 and dims[-2] in state and dims[-1] in state:
            ds[v] = ds[v].transpose(*dims[:-2], dims[-1], dims[-2])
    return ds
