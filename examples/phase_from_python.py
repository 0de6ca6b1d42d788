"""Van der Pol from Python: the phase field and β along a segment.

    python examples/phase_from_python.py [OUT_DIR]

Writes vdp_phase.png (the xarray plot of the Dataset) in OUT_DIR (default: outputs/examples).
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import fractaliso_cli as fi  # noqa: E402

out = Path(sys.argv[1] if len(sys.argv) > 1 else "outputs/examples")
config = Path(__file__).resolve().parents[1] / "configs" / "vdp.toml"

ds = fi.phase(config, profile="quick", out=out, progress=False,
              grid={"axes": {"x": {"num": 40}, "y": {"num": 30}}})
print(f"phase on a {ds.sizes['x']} x {ds.sizes['y']} grid, omega0 = {ds.attrs['omega0']:.10g}")
print(f"{int((ds.status == 0).sum())} of {ds.phase.size} points have a phase")

fig, ax = plt.subplots(figsize=(6, 4.5))
ds.phase.plot(ax=ax, cmap="hsv", vmin=0, vmax=6.283185307179586)
fig.savefig(out / "vdp_phase.png", dpi=100)

psc = fi.psc(config, profile="quick", out=out, progress=False)
print(f"beta = {psc.attrs['beta']:.4f} +- {psc.attrs['alpha_stderr']:.4f} (the paper: 0)")
