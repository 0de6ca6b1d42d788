"""Embedded Runge–Kutta methods as data: a method is its tableau.

Every method is first-same-as-last: ``K`` has ``n_stages + 1`` rows, the last one being
F(y_new), which the error estimate uses and the next step reuses.  The kernels are generated
from these arrays (:mod:`.unrolled`): the stage count, the observable's stage buffer and the
step-control exponents all follow from the tableau, and a kernel module is compiled for the
one method a run uses.  Adding a method is one entry in ``TABLEAUS``.

Dormand–Prince's coefficients are scipy's, written out by machine (the repr of each double,
so that importing this module does not import scipy; ``tests/test_methods.py`` checks them bit
for bit against scipy's); Tsitouras's are those of his paper as printed to double precision
(the values DifferentialEquations.jl uses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tableau:
    """``order`` of the solution, ``error_order`` of the embedded estimate (the step control's
    exponent is −1/(error_order + 1), as in scipy)."""

    name: str
    order: int
    error_order: int
    A: np.ndarray  # (n_stages, n_stages)
    B: np.ndarray  # (n_stages,)
    C: np.ndarray  # (n_stages,)
    E: np.ndarray  # (n_stages + 1,) the error estimate (DOP853: its 5th-order one)
    E3: np.ndarray  # (n_stages + 1,) DOP853's 3rd-order estimate; zeros for the others

    @property
    def n_stages(self) -> int:
        return len(self.B)

    @property
    def blended_error(self) -> bool:
        """Whether the error norm is Hairer's blend of two estimates (DOP853)."""
        return bool(np.any(self.E3 != 0.0))

    @property
    def error_exponent(self) -> float:
        """The step factor is SAFETY * err**error_exponent (scipy's rule)."""
        return -1.0 / (self.error_order + 1)

    @property
    def start_exponent(self) -> float:
        """Hairer's first step (0.01 / max(d1, d2))**start_exponent (scipy's rule)."""
        return 1.0 / (self.error_order + 1)


def _square(rows: list[list[float]]) -> np.ndarray:
    """The (s, s) Runge–Kutta matrix from its rows below the diagonal (trailing zeros left out)."""
    a = np.zeros((len(rows), len(rows)))
    for i, row in enumerate(rows):
        a[i, :len(row)] = row
    return a


def _vector(values) -> np.ndarray:
    return np.array(values, dtype=np.float64)


# scipy.integrate._ivp.rk.RK45 and scipy.integrate._ivp.dop853_coefficients (A, B, C, E; E5, E3)
_DOP853_A = [
    [],
    [0.05260015195876773],
    [0.0197250569845379, 0.0591751709536137],
    [0.02958758547680685, 0.0, 0.08876275643042054],
    [0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792],
    [0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242],
    [0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125],
    [0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328,
     -0.015319437748624402, 0.008273789163814023],
    [0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671,
     20.154067550477894, -43.48988418106996],
    [0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193,
     15.279233632882423, -33.28821096898486, -0.020331201708508627],
    [-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927,
     -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196],
    [2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188,
     27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303,
     0.6433927460157636],
]
_DOP853_B = (
    [0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003,
     -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034,
     0.04471061572777259])
_DOP853_C = (
    [0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726,
     0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571,
     1.0])
_DOP853_E5 = (
    [0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502,
     1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571,
     -0.022355307863886294, 0.0])
_DOP853_E3 = (
    [-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003,
     -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034,
     0.02265179219836082, 0.0])
_RK45_A = [
    [],
    [0.2],
    [0.075, 0.225],
    [0.9777777777777777, -3.7333333333333334, 3.5555555555555554],
    [2.9525986892242035, -11.595793324188385, 9.822892851699436, -0.2908093278463649],
    [2.8462752525252526, -10.757575757575758, 8.906422717743473, 0.2784090909090909,
     -0.2735313036020583],
]
_RK45_B = (
    [0.09114583333333333, 0.0, 0.44923629829290207, 0.6510416666666666, -0.322376179245283,
     0.13095238095238096])
_RK45_C = (
    [0.0, 0.2, 0.3, 0.8, 0.8888888888888888, 1.0])
_RK45_E = (
    [-0.0012326388888888888, 0.0, 0.0042527702905061394, -0.03697916666666667,
     0.05086379716981132, -0.0419047619047619, 0.025])


# Dormand–Prince 5(4), MATLAB's ode45, which the paper used (Appendix C).
RK45 = Tableau("RK45", 5, 4, _square(_RK45_A), _vector(_RK45_B), _vector(_RK45_C),
               _vector(_RK45_E), np.zeros(len(_RK45_E)))

# Dormand–Prince 8(5,3) (Hairer's DOP853), for tight tolerances such as Lorenz's rtol 1e-9.
DOP853 = Tableau("DOP853", 8, 7, _square(_DOP853_A), _vector(_DOP853_B), _vector(_DOP853_C),
                 _vector(_DOP853_E5), _vector(_DOP853_E3))


def _tsitouras() -> Tableau:
    """Tsitouras 5(4) (Comput. Math. Appl. 62, 770 (2011), Table 1): 6 stages + FSAL, the
    default method of DifferentialEquations.jl."""
    c = [0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0]
    rows = [[],
            [0.161],
            [-0.008480655492356989, 0.335480655492357],
            [2.8971530571054935, -6.359448489975075, 4.3622954328695815],
            [5.325864828439257, -11.748883564062828, 7.4955393428898365,
             -0.09249506636175525],
            [5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401,
             -0.028269050394068383]]
    b = [0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742,
         -3.290069515436081, 2.324710524099774]
    # b - b̂ over the six stages and F(y_new) (the paper's error estimate)
    e = [-0.00178001105222577714, -0.0008164344596567469, 0.007880878010261995,
         -0.1447110071732629, 0.5823571654525552, -0.45808210592918697, 1.0 / 66.0]
    return Tableau("Tsit5", 5, 4, _square(rows), _vector(b), _vector(c), _vector(e),
                   np.zeros(7))


TSIT5 = _tsitouras()

TABLEAUS = {"RK45": RK45, "DOP853": DOP853, "Tsit5": TSIT5}
"""Method name (as in configs) -> its tableau."""

METHODS = tuple(TABLEAUS)
