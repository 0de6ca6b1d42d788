"""The Stuart–Landau oscillator ż = (μ + iω) z − (1 + ib)|z|² z as config text: its phase,
infinitesimal PRC, Floquet exponent and isostable coordinate are known in closed form
(Θ = arg z − b ln(r/√μ), ω0 = ω − bμ, λ = −2μ, ψ ∝ 1 − μ/r²).  Also: a number read from a
command's summary."""

import math
import re

MU, OMEGA, B = 1.0, 2 * math.pi, 0.5

EQUATIONS = """x = "mu*x - w*y - (x - b*y)*(x**2 + y**2)"
y = "w*x + mu*y - (b*x + y)*(x**2 + y**2)"
"""

PHASE = """[phase]
omega0 = "computed"
window = "last_period"
horizon = 20.0
rtol = 1e-12
"""


def stuart_landau(name: str, *, variables=("x", "y"), parameters: str = "",
                  equations: str = "") -> str:
    """The config text of a run named ``name`` on the Stuart–Landau model (``variables`` and
    ``equations`` beyond x and y, ``parameters`` beyond mu, w, b) with :data:`PHASE`; tables
    follow."""
    start = [1.0] + [0.0] * (len(variables) - 1)
    extra = f", {parameters}" if parameters else ""
    return (f'name = "{name}"\n[model]\nname = "stuart_landau"\nkind = "ode"\n'
            f"variables = {list(variables)!r}\n".replace("'", '"')
            + f"parameters = {{ mu = {MU!r}, w = {OMEGA!r}, b = {B!r}{extra} }}\n"
            f"start = {start!r}\n[model.equations]\n{EQUATIONS}{equations}{PHASE}")


def number_after(text: str, before: str) -> float:
    """The number printed right after ``before`` in ``text``."""
    return float(re.search(re.escape(before) + r"\s*([-+0-9.e]+)", text).group(1))
