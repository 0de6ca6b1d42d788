"""`fractaliso sweep`: cycle, phase or psc against one model parameter."""

from __future__ import annotations

import numpy as np

from .base import Command, _echo, figure


def requires(cfg):
    if cfg.sweep is None:
        return ("field 'sweep': the sweep command needs a [sweep] table (of = \"cycle\", "
                "\"phase\" or \"psc\", parameter, values or start/stop/num)")
    return None


def run(ctx, path):
    from ..experiments import sweep

    return sweep.run(ctx.cfg, result_path=path, **ctx.run_options())


def write(path, res, ctx):
    from ..io.sweep import write_sweep

    write_sweep(path, res, **ctx.provenance())


def read(path, ctx):
    from ..io.readback import read_sweep

    return read_sweep(path)


def draw(res, ctx):
    from ..plots.sweep import plot_sweep

    return figure(ctx, ".sweep.png", plot_sweep(res, title=ctx.cfg.plot.title))


def stability_changes(res) -> list[tuple[float, float, str]]:
    """(value before, value after, "loses"/"gains") wherever the leading Floquet multiplier
    of a cycle sweep crosses the unit circle between neighbouring values."""
    mu = res.data.get("floquet_modulus")
    if mu is None:
        return []
    out = []
    for i in range(len(mu) - 1):
        a, b = mu[i], mu[i + 1]
        if np.isfinite(a) and np.isfinite(b) and (a < 1.0) != (b < 1.0):
            out.append((float(res.values[i]), float(res.values[i + 1]),
                        "loses" if a < 1.0 else "gains"))
    return out


def show(res, ctx):
    p = res.parameter
    _echo(f"{res.model}: {res.of} at {len(res.values)} values of {p} "
          f"({int(np.count_nonzero(res.status == 0))} with a result, {res.wall_s:.1f} s)")
    modulus = res.data.get("floquet_modulus", np.full(len(res.values), np.nan))
    for i, value in enumerate(res.values):
        if res.status[i] != 0:
            _echo(f"  {p} = {value:.10g}: no result")
        elif res.of == "cycle":
            _echo(f"  {p} = {value:.10g}: T0 = {res.data['period'][i]:.12g}, "
                  f"omega0 = {res.data['omega0'][i]:.12g}"
                  + (f", |mu_1| = {modulus[i]:.6g}" if np.isfinite(modulus[i]) else ""))
        elif res.of == "psc":
            _echo(f"  {p} = {value:.10g}: beta = {res.data['beta'][i]:.4f} +- "
                  f"{res.data['beta_stderr'][i]:.4f}  [{res.how[i]}]")
        else:
            ok = np.isfinite(res.data["phase"][i])
            _echo(f"  {p} = {value:.10g}: {int(ok.sum())}/{ok.size} phases  [{res.how[i]}]")
    if res.of == "cycle":
        for a, b, what in stability_changes(res):
            _echo(f"  the cycle {what} stability between {p} = {a:.10g} and {b:.10g} "
                  "(the leading Floquet multiplier crosses the unit circle)")


COMMAND = Command(
    order=60,
    figures=(".sweep.png",), read=read,
    name="sweep", suffix=".sweep.h5", requires=requires, run=run, write=write, draw=draw,
    show=show,
    help="Run cycle, phase or psc at every value of one model parameter (the config's sweep "
         "table); write <name>.sweep.h5 with a parameter axis and <name>.sweep.png (T0 and "
         "omega0, beta, or the phase fields against the parameter).  Spread over cores or a "
         "Dask cluster and resumable like every run.")
