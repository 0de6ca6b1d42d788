"""β(T), β∞ and the still-moving phases of a horizon study, from its stored levels.

    python -m fractaliso_cli.experiments.horizon_report CONFIG --out DIR [--per-period]
        [--profile quick] [--boot 200] [--json FILE] [--cache DIR]

reads the levels that `fractaliso study CONFIG --out DIR` stored (every horizon finished so
far), and prints per T: β ± bootstrap error, the fraction of phases that move by more than
1e-3 and 0.1 rad by the next horizon, and (``--per-period``: each level continued by one
period T0 = 2π/ω0, a small integration) over one more period; then β∞ ± error of
β(T) = β∞ − c T^(−p) (analysis.horizon, profile likelihood over p), and the same fit on joint
bootstrap replicas (the same resampled points at every T, so the correlation of the β(T)
is kept) as a check on its error.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import portable
from ..analysis.horizon import extrapolate_beta, moving_fraction
from ..analysis.sensitivity import mean_sensitivity, two_point_sensitivity
from ..config import load_config
from ..execution.checkpoint import LevelStore
from ..execution.phases import continuation_of, run_continued
from ..integrate.api import FourierContinuation
from .common import phase_problem, resolve_model
from .psc import estimate, split_phases
from .study import MOVING_TOLS, _store_identity

TWO_PI = 2.0 * np.pi


def _boot_betas(fs, eps, fits, n_boot, rng):
    """β at every level for the same resampled sample points (rows), n_boot times."""
    n = fs[0].shape[0]
    out = np.empty((n_boot, len(fs)))
    for b in range(n_boot):
        idx = rng.integers(0, n, n)
        for k, (f, (lo, hi)) in enumerate(zip(fs, fits)):
            out[b, k] = 1.0 - portable.log_slope(portable.log(eps[lo:hi + 1]),
                                                 mean_sensitivity(f[idx])[lo:hi + 1])
    return out


def report(config: Path, out: Path, *, profile: str | None = None, per_period: bool = False,
           n_boot: int = 200, workers: int = 1, cache: Path | None = None) -> dict:
    """The numbers of the module doc as a dict; ``cache``: a folder keeping the one-period
    continuations, so a report re-run after the study grew integrates only the new levels."""
    cfg, _ = load_config(config, profile)
    result_path = out / f"{cfg.name}.study.h5"
    store = LevelStore.open(result_path, _store_identity(cfg))
    model, params = resolve_model(cfg)
    problem, _ = phase_problem(cfg, model, params)
    eps = np.asarray(cfg.psc.epsilons, dtype=float)
    m = len(eps)
    period = TWO_PI / problem.omega0
    rows, fs, fits, phases = [], [], [], []
    for T in cfg.study.horizons:
        arrays = store.load(f"T{float(T)!r}")
        if arrays is None:
            continue
        n = arrays["phase"].shape[0] // (1 + 2 * m)
        center, minus, plus = split_phases(arrays["phase"], n, m)
        sens = estimate(cfg, center, minus, plus, eps)
        row = {"T": float(T), "beta": sens.beta, "stderr": sens.fit.stderr,
               "fit_range": list(sens.fit.eps_range), "n_valid": sens.n_valid}
        if per_period and model.kind == "ode":
            cached = cache / f"T{float(T)!r}+period.npz" if cache else None
            if cached is not None and cached.exists():
                with np.load(cached) as z:
                    later = z["phase"]
            else:
                pb = replace(problem, adaptive=False, horizon=float(T) + period)
                prev = continuation_of(arrays)
                start = FourierContinuation(prev.t, prev.state, prev.h,
                                            np.zeros_like(prev.acc), prev.status, prev.nfev)
                nxt, _ = run_continued(pb, start, pb.horizon, pb.window_start,
                                       workers=workers, chunk_size=cfg.execution.chunk_size,
                                       chunk_seconds=cfg.execution.chunk_seconds,
                                       progress=False, label=f"T = {T:g} + T0")
                later = nxt["phase"]
                if cached is not None:
                    cache.mkdir(parents=True, exist_ok=True)
                    np.savez(cached, phase=later)
            row["moving_per_period"] = [moving_fraction(arrays["phase"], later, tol)
                                        for tol in MOVING_TOLS]
        rows.append(row)
        f = two_point_sensitivity(center, minus, plus)
        f[~np.isfinite(center)] = np.nan
        fs.append(f)
        fits.append((sens.fit.lo, sens.fit.hi))
        phases.append(arrays["phase"])
    for k, row in enumerate(rows[:-1]):
        row["moving_to_next"] = [moving_fraction(phases[k], phases[k + 1], tol)
                                 for tol in MOVING_TOLS]
    out_d = {"config": str(config), "period": period, "moving_tol": list(MOVING_TOLS),
             "levels": rows}
    if len(rows) >= 3:
        T = [r["T"] for r in rows]
        ex = extrapolate_beta(T, [r["beta"] for r in rows], [r["stderr"] for r in rows])
        out_d["extrapolation"] = ex.as_dict()
        if n_boot:
            bb = _boot_betas(fs, eps, fits, n_boot, np.random.default_rng(cfg.seed))
            # each replica's curve fitted with the per-T errors of the data
            binf = []
            for rep in bb:
                if np.all(np.isfinite(rep)):
                    binf.append(extrapolate_beta(T, rep, [r["stderr"] for r in rows]).beta_inf)
            binf = np.array(binf)
            out_d["joint_bootstrap"] = {
                "n": int(len(binf)), "beta_inf_std": float(np.std(binf, ddof=1)),
                "beta_inf_percentiles_16_50_84": np.percentile(binf, [16, 50, 84]).tolist()}
    return out_d


def _print(d: dict) -> None:
    tol = d["moving_tol"]
    print(f"period T0 = {d['period']:.4f}; moving: |dTheta| > {tol[0]:g} / {tol[1]:g} rad")
    for r in d["levels"]:
        nxt = r.get("moving_to_next")
        per = r.get("moving_per_period")
        print(f"T = {r['T']:>8g}: beta = {r['beta']:.4f} +- {r['stderr']:.4f}  "
              f"fit eps [{r['fit_range'][0]:.1e}, {r['fit_range'][1]:.1e}]"
              + (f"  to next T: {nxt[0]:.4f} / {nxt[1]:.4f}" if nxt else "")
              + (f"  over one period: {per[0]:.5f} / {per[1]:.5f}" if per else ""))
    settled = [r for r in d["levels"] if r.get("moving_per_period", [1.0])[0] == 0.0]
    if settled:
        r = settled[0]
        print(f"settled: no phase moves by more than {tol[0]:g} rad over one period at "
              f"T = {r['T']:g}; beta there = {r['beta']:.4f} +- {r['stderr']:.4f} (beta(T) is "
              "then constant, and the power law below is an extrapolation past it)")
    ex = d.get("extrapolation")
    if ex:
        print(f"beta_inf = {ex['beta_inf']:.4f} +- {ex['stderr']:.4f} (profile over p in "
              f"[{ex['p_range'][0]:.2f}, {ex['p_range'][1]:.2f}], best p = {ex['p']:.2f}, "
              f"chi2 = {ex['chi2']:.2f} on {ex['dof']} dof; stat only {ex['stat_stderr']:.4f}; "
              f"p = 0.5: {ex['fixed_p']['0.5'][0]:.4f}, p = 1: {ex['fixed_p']['1.0'][0]:.4f})")
    jb = d.get("joint_bootstrap")
    if jb:
        lo, med, hi = jb["beta_inf_percentiles_16_50_84"]
        print(f"joint bootstrap ({jb['n']}): beta_inf median {med:.4f}, 16-84 % "
              f"[{lo:.4f}, {hi:.4f}], std {jb['beta_inf_std']:.4f}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--profile")
    ap.add_argument("--per-period", action="store_true")
    ap.add_argument("--boot", type=int, default=200)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--cache", type=Path, help="keep the one-period continuations here")
    a = ap.parse_args(argv)
    d = report(a.config, a.out, profile=a.profile, per_period=a.per_period, n_boot=a.boot,
               workers=a.workers, cache=a.cache)
    _print(d)
    if a.json:
        a.json.write_text(json.dumps(d, indent=1))


if __name__ == "__main__":
    main()
