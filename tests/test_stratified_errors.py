"""The stated standard error of a stratified ⟨f⟩(ε) (``mean_f_stderr``, what a psc result
records per ε) against the spread of ⟨f⟩ over seeds, on the Cantor phase: a phaseless set of
measure zero that carries ⟨f⟩ at small ε, the case stratification is for."""

import numpy as np

from fractaliso_cli.analysis.stratified import stratified_sensitivity

from .test_sensitivity import cantor_parity_phase
from .test_stratified import EPS, _pairs


def test_stated_errors_of_mean_f_match_the_spread_over_seeds():
    runs = [stratified_sensitivity(_pairs(cantor_parity_phase), (0.0, 1.0), EPS, 1500 * 27,
                                   seed=s, center_phase=cantor_parity_phase, n_boot=0)
            for s in range(24)]
    spread = np.std([r.mean_f for r in runs], axis=0, ddof=1)
    stated = np.mean([r.mean_f_stderr for r in runs], axis=0)
    ratio = stated / spread
    # 24 seeds give a standard deviation to about ±15% (one sigma): each ε within a factor 2
    # (measured 0.88–1.56), and no systematic over- or under-statement across ε (median 1.08)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
    assert 0.8 < np.median(ratio) < 1.25, ratio
