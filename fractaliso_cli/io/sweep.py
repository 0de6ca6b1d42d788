"""The result file of `fractaliso sweep` (the HDF5 contract of :mod:`.hdf5`): one coordinate
named after the swept parameter, every quantity along it."""

from __future__ import annotations

import json
from pathlib import Path

from .hdf5 import write_result
from .results import base_attrs


def write_sweep(path: Path, res, *, config_text: str, config_json: str,
                profile: str | None) -> Path:
    attrs = base_attrs("sweep", config_text, config_json, profile, res.model)
    attrs.update({"of": res.of, "parameter": res.parameter, "wall_s": res.wall_s,
                  "how": json.dumps(res.how), "variables": ",".join(res.variables)})
    p = res.parameter
    coords = {p: res.values, **res.coords}
    data = {name: ((p, *res.coords)[:values.ndim], values) for name, values in res.data.items()}
    data["status"] = ((p,), res.status)
    return write_result(path, attrs=attrs, coords=coords, data=data)
