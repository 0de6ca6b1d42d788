"""User-defined models from the config (issue 4): equal to the built-ins, Jacobians, errors.

Compiling a new model's kernels takes seconds, so the three shipped user models are built once
per module and every numerical test shares them.
"""

import json
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from fractaliso_cli.analysis.cycle import map_circle, ode_cycle
from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.cli import app
from fractaliso_cli.config import load_config, read_config_text, validate_config
from fractaliso_cli.experiments.common import find_cycle, resolve_model
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model
from fractaliso_cli.models import user as user_mod
from fractaliso_cli.models.user import UserModel, UserModelError, parse_expression

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "configs").glob("user_*.toml"))
BUILTIN_OF = {"user_vdp.toml": "vdp", "user_lorenz.toml": "lorenz", "user_map.toml": "mezic_map"}
runner = CliRunner()


@pytest.fixture(scope="module")
def shipped():
    """config file name -> (config, user model, parameters) for every shipped user model."""
    out = {}
    for path in CONFIGS:
        cfg, _ = load_config(path)
        model, params = resolve_model(cfg)
        out[path.name] = (cfg, model, params)
    return out


def test_every_paper_example_is_shipped():
    assert set(BUILTIN_OF) <= {p.name for p in CONFIGS}
    for path in CONFIGS:
        text = path.read_text()
        assert "[profiles.quick" in text and 'kind = "' in text


def _problem(model, params, omega0, horizon, rtol, atol=1e-300):
    return PhaseProblem(model, tuple(float(v) for v in params), omega0,
                        model.index(model.observable), horizon, "full",
                        Integrator("DOP853", rtol, atol), model.domain_radius)


# (config, horizon, rtol, atol, points): the shipped settings except a shorter Lorenz horizon
CASES = {
    "user_vdp.toml": (100.0, 1e-6, 1e-50, lambda rng: rng.uniform(-3, 3, (16, 2))),
    "user_lorenz.toml": (20.0, 1e-9, 1e-300, lambda rng: np.array([0.0, 38.11, 270.8])
                         + rng.normal(0, 1.0, (4, 3))),
    "user_map.toml": (5000, 1e-6, 1e-300, lambda rng: rng.uniform(0, 1, (16, 2))),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_phases_equal_the_builtin_models(name, shipped, rng):
    """Same phases as the built-in model to 1e-12 rad at equal settings (the right-hand side
    is generated operation for operation as written, so in fact to round-off or exactly)."""
    _, user, params = shipped[name]
    builtin = get_model(BUILTIN_OF[name])
    assert user.variables == builtin.variables
    np.testing.assert_array_equal(params, builtin.parameter_vector())
    horizon, rtol, atol, points = CASES[name]
    x0 = points(rng)
    omega0 = builtin.omega0_paper
    ours = compute_phases(_problem(user, params, omega0, horizon, rtol, atol), x0)
    ref = compute_phases(_problem(builtin, params, omega0, horizon, rtol, atol), x0)
    assert np.all(np.isfinite(ref.phase))
    np.testing.assert_array_equal(ours.status, ref.status)
    assert np.max(geodesic_distance(ours.phase, ref.phase)) < 1e-12
    if builtin.kind == "ode":
        np.testing.assert_array_equal(ours.nfev, ref.nfev)


@pytest.mark.parametrize("name", ["user_vdp.toml", "user_lorenz.toml"])
def test_omega0_equals_the_builtin_models(name, shipped):
    _, user, params = shipped[name]
    builtin = get_model(BUILTIN_OF[name])
    kw = dict(period_guess=2 * np.pi / builtin.omega0_paper, observable=0,
              integrator=Integrator("DOP853", 1e-11, 1e-12), transient_periods=10.0, returns=3,
              n_points=8, range_samples=2000)
    start = np.array(builtin.reference.point)
    ours = ode_cycle(user, params, start, **kw)
    ref = ode_cycle(builtin, params, start, **kw)
    assert abs(ours.omega0 - ref.omega0) <= 1e-12 * ref.omega0
    assert abs(ours.omega0 - builtin.reference.omega0) < 1e-8 * ref.omega0


def test_rotation_number_equals_the_builtin_map(shipped):
    _, user, params = shipped["user_map.toml"]
    builtin = get_model("mezic_map")
    kw = dict(observable=1, angle_variable=1, n_transient=10_000, n_average=100_000,
              n_points=8)
    start = np.array(builtin.reference.point)
    ours = map_circle(user, params, start, **kw)
    ref = map_circle(builtin, params, start, **kw)
    assert abs(ours.omega0 - ref.omega0) <= 1e-12 * ref.omega0


def test_omega0_computed_without_a_given_frequency(shipped):
    """user_lorenz.toml has no omega0: the cycle search starts from a period estimated from
    the trajectory and finds the accurate frequency."""
    cfg, user, params = shipped["user_lorenz.toml"]
    assert not np.isfinite(user.omega0_paper) and cfg.phase.omega0 == "computed"
    _, raw = read_config_text(ROOT / "configs" / "user_lorenz.toml")
    raw["cycle"] = {"transient_periods": 10.0, "returns": 3, "n_points": 8}
    cyc = find_cycle(validate_config(raw), user, params)
    assert abs(cyc.omega0 - 15.45463607) < 1e-7 * 15.45463607


@pytest.mark.parametrize("name", [p.name for p in CONFIGS])
def test_jacobian_matches_central_differences(name, shipped, rng):
    _, model, params = shipped[name]
    rhs, jac = model.compiled()
    base = np.array(model.start)
    scale = np.maximum(np.abs(base), 0.1)
    n = model.dim
    for x in base + 0.3 * scale * rng.standard_normal((6, n)):
        J = np.empty((n, n))
        jac(x, params, J)
        fd = np.empty((n, n))
        for j in range(n):
            h = 1e-6 * max(1.0, abs(x[j]))
            up, down = np.empty(n), np.empty(n)
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            rhs(xp, params, up)
            rhs(xm, params, down)
            fd[:, j] = (up - down) / (2 * h)
        np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(J).max())
        if name in BUILTIN_OF:  # and the hand-written Jacobian of the built-in model
            J_ref = np.empty((n, n))
            get_model(BUILTIN_OF[name]).compiled()[1](x, params, J_ref)
            np.testing.assert_allclose(J, J_ref, rtol=1e-13, atol=1e-13)


def test_piecewise_derivatives_and_all_functions():
    """where/abs/minimum/maximum are differentiated piecewise; every allowed function compiles
    and its derivative matches finite differences (away from the kinks)."""
    spec = dict(
        name="t_everything", kind="ode", variables=["u", "v"], parameters={"c": 0.7},
        auxiliary={"s": "tanh(u / c)", "q": "where(u > 0, s**2, abs(v)) + minimum(u, v) "
                   "+ maximum(s, v) + (u < v < 3)"},
        equations={"u": "q*s - v + log1p(u**2) + expm1(v) + arctan2(u, v + 2) + sqrt(c + u**2)"
                        " + cos(v)*sin(u)/cosh(s) + e**u - pi",
                   "v": "-u**-1 + exp(-v)*tan(u) + arcsin(v) + arccos(v/2) + arctan(u) "
                        "+ sinh(v) + log(c) + (not (u > 0 and v < 0)) + 2**3**2"},
        start=[0.5, 0.2])
    model = user_mod.user_model(spec)
    rhs, jac = model.compiled()
    p = model.parameter_vector()
    for x in ([0.5, 0.2], [-0.3, 0.7], [0.3, -0.1], [1.2, 0.4]):
        x = np.array(x)
        f = np.empty(2)
        rhs(x, p, f)
        np.testing.assert_allclose(f, user_mod.evaluate_rhs(model, x)[0], rtol=1e-14)
        J, fd = np.empty((2, 2)), np.empty((2, 2))
        jac(x, p, J)
        for j in range(2):
            up, down = np.empty(2), np.empty(2)
            dx = np.eye(2)[j] * 1e-6
            rhs(x + dx, p, up)
            rhs(x - dx, p, down)
            fd[:, j] = (up - down) / 2e-6
        np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6)


def test_generated_code_is_cached_by_content(shipped, tmp_path):
    """The generated module is written once; a new process (here: unpickling a phase problem,
    as a Dask worker does) neither rewrites it nor recompiles anything."""
    cfg, model, params = shipped["user_vdp.toml"]
    path = Path(model.source_path)
    assert path.exists() and path.name == f"{model.module}.py"
    assert model.cache_key in path.name
    mtime = path.stat().st_mtime_ns
    user_mod._MODELS.clear()
    user_mod._STRUCTURES.clear()
    again, _ = resolve_model(cfg)
    assert again.module == model.module and path.stat().st_mtime_ns == mtime
    # The same content under another name and other parameter values: the same module.
    _, raw = read_config_text(ROOT / "configs" / "user_vdp.toml")
    raw["model"]["name"], raw["model"]["parameters"] = "renamed", {"mu": 2.0}
    assert resolve_model(validate_config(raw))[0].module == model.module

    problem = _problem(model, params, 0.942958, 30.0, 1e-8)
    x0 = np.array([[1.0, 0.5], [-2.0, 1.5]])
    expected = compute_phases(problem, x0).phase  # compiled (or loaded) in this process
    (tmp_path / "pb.pkl").write_bytes(pickle.dumps((problem, x0)))
    script = textwrap.dedent(f"""
        import json, pickle, sys
        from fractaliso_cli.analysis.phase import compute_phases
        from fractaliso_cli.integrate.api import kernels
        from fractaliso_cli.integrate.lanes import resolve_lanes
        problem, x0 = pickle.loads(open({str(tmp_path / "pb.pkl")!r}, "rb").read())
        phase = compute_phases(problem, x0).phase
        lanes = resolve_lanes(problem.lanes, len(x0))  # the kernel compute_phases used
        k = kernels(problem.model, problem.integrator.method, lanes).fourier_batch
        print(json.dumps(dict(phase=phase.tolist(), misses=sum(k.stats.cache_misses.values()),
                              hits=sum(k.stats.cache_hits.values()),
                              sympy="sympy" in sys.modules)))
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env={**os.environ}, timeout=120)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["misses"] == 0 and out["hits"] >= 1
    assert not out["sympy"]  # rebuilding a pickled model needs no symbolic work
    np.testing.assert_array_equal(out["phase"], expected)
    assert path.stat().st_mtime_ns == mtime


def test_yaml_twin_gives_the_same_model(shipped, tmp_path):
    _, raw = read_config_text(ROOT / "configs" / "user_map.toml")
    p = tmp_path / "user_map.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    cfg, _ = load_config(p)
    model, _ = resolve_model(cfg)
    assert model.module == shipped["user_map.toml"][1].module
    assert model.moduli == {"y": 1.0}


def test_models_command_shows_the_parsed_model():
    r = runner.invoke(app, ["models", "--config", str(ROOT / "configs" / "user_vdp.toml")])
    assert r.exit_code == 0, r.output
    for text in ("user_vdp  (ode, user-defined)", "dy/dt = -x + mu*y*(1 - x**2)",
                 "J[x, y] = 1", "J[y, x] = -1 - 2*mu*x*y", "J[y, y] = mu*(1 - x**2)",
                 "parameters: mu=1.0", "omega0 = 0.942958"):
        assert text in r.output, r.output
    r = runner.invoke(app, ["models", "--config", str(ROOT / "configs" / "user_map.toml")])
    assert r.exit_code == 0 and "s = sin(2*pi*y)" in r.output and "d(s)/dy" in r.output
    r = runner.invoke(app, ["models", "--config", str(ROOT / "configs" / "vdp.toml")])
    assert r.exit_code == 0 and r.output.startswith("vdp  (ode) Van der Pol")


def test_pickled_model_round_trips(shipped):
    model = shipped["user_map.toml"][1]
    again = pickle.loads(pickle.dumps(model))
    assert isinstance(again, UserModel) and again == model


# ---------------------------------------------------------------------------------------------
# Bad models: exit 2, one paragraph naming the field, the expression and the token


def _config(equations='x = "y"\ny = "mu * (1 - x**2) * y - x"', model="", name="t_user_vdp",
            kind='kind = "ode"', parameters="parameters = { mu = 1.0 }",
            omega0="omega0 = 0.942958", start="start = [0.0, 2.17]"):
    return "\n".join([
        'name = "t_user"', "[model]", f"name = {name!r}", kind, 'variables = ["x", "y"]',
        parameters, omega0, start, model, "[model.equations]", equations,
        "[phase]", "horizon = 10.0", "[grid.axes.x]", "start = -2.0", "stop = 2.0", "num = 3",
        "[grid.axes.y]", "start = -2.0", "stop = 2.0", "num = 3", ""])


def _eq_y(expr):
    return 'x = "y"\ny = ' + json.dumps(expr)


BAD = {
    "unknown name": (dict(equations=_eq_y("mu * (1 - x**2) * y - q")),
                     "model.equations.y", "unknown name: 'q' in the expression"),
    "function not allowed": (dict(equations=_eq_y("floor(x) - y")), "model.equations.y",
                             "function not allowed: 'floor'"),
    "syntax error": (dict(equations=_eq_y("mu * (1 - x**2 * y")), "model.equations.y",
                     "syntax error in the expression 'mu * (1 - x**2 * y'"),
    "caret": (dict(equations=_eq_y("x^2")), "model.equations.y", "use ** for powers"),
    "missing equation": (dict(equations='x = "y"'), "model.equations.y",
                         "variable 'y' has no equation"),
    "unknown variable": (dict(equations='x = "y"\ny = "-x"\nz = "1"'), "model.equations.z",
                         "equation for 'z', which is not a variable"),
    "parameter shadows a function": (dict(parameters="parameters = { exp = 1.0 }"),
                                     "model.parameters.exp", "shadows the function exp()"),
    "parameter shadows a variable": (dict(parameters="parameters = { x = 1.0 }"),
                                     "model.parameters.x", "already the name of a variable"),
    "not finite at start": (dict(equations=_eq_y("log(x) - y"), start="start = [-1.0, 2.0]"),
                            "model.start", "dy/dt = 'log(x) - y' gives nan"),
    "not finite on the grid": (dict(equations=_eq_y("log(x - 10) - y"),
                                    start="start = [11.0, 0.0]"),
                               "grid", "not finite at every sampled grid point"),
    "paper omega0 missing": (dict(omega0=""), "phase.omega0", "no model frequency"),
    "no start": (dict(start=""), "model.start", "needs a start point"),
    "built-in name": (dict(name="vdp"), "model.name", "'vdp' is a built-in model"),
    "user field without kind": (dict(name="vdp", kind=""), "model.variables",
                                "only a user-defined model has this field"),
    "aux before definition": (dict(model='auxiliary = { a = "b + 1", b = "x" }'),
                              "model.auxiliary.a", "auxiliary used before its definition"),
    "moduli on an ode": (dict(model="moduli = { x = 1.0 }"), "model.moduli", "only a map"),
    "bad observable": (dict(model='observable = "w"'), "model.observable", "'w'"),
    "condition not a comparison": (dict(equations=_eq_y("where(x, 1, 2)")),
                                   "model.equations.y", "a condition must be a comparison"),
    "wrong arity": (dict(equations=_eq_y("arctan2(x)")), "model.equations.y",
                    "arctan2() takes 2 arguments, got 1"),
    "modulo in an equation": (dict(equations=_eq_y("x + y % 1")), "model.equations.y",
                              "drop the '% 1' and set model.moduli = { y = 1 }"),
    "Jacobian divides by zero": (dict(equations=_eq_y("mu * y - x / (y - y)")),
                                 "model.equations.y", "divides by zero"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_user_models_exit_2_naming_the_field(case, tmp_path):
    kw, field, words = BAD[case]
    cfg = tmp_path / "c.toml"
    cfg.write_text(_config(**kw))
    out = tmp_path / "out"
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert f"field '{field}" in r.output, r.output
    assert words in r.output, r.output
    assert "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1  # one paragraph
    assert not out.exists()


HOSTILE = [
    "__import__('os').system('touch PWNED')",
    "().__class__.__bases__[0].__subclasses__()",
    "x.real",
    "(lambda: 1)()",
    "[i for i in (1, 2)]",
    "sum(i for i in (1, 2))",
    "{i: 1 for i in (1, 2)}",
    "x[0]",
    "eval('1')",
    "exec('import os')",
    "open('PWNED', 'w')",
    "globals()",
    "__builtins__",
    "getattr(x, 'real')",
    "'a string'",
    "x if y else 1",
    "(y := 2)",
    "f'{x}'",
    "sin.__call__(x)",
    "1e400",
]


@pytest.mark.parametrize("expr", HOSTILE)
def test_hostile_expressions_are_rejected_and_never_run(expr, tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(os, "system", lambda *a: calls.append(a))
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "c.toml"
    cfg.write_text(_config(equations=_eq_y(expr)))
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2, r.output
    assert "field 'model.equations.y'" in r.output and "Traceback" not in r.output
    assert not calls and not (tmp_path / "PWNED").exists()
    with pytest.raises(UserModelError):
        parse_expression("f", expr, {"x": "variable", "y": "variable"})


def test_pathological_but_harmless_expressions_are_fast():
    """Huge numeric powers are evaluated in floating point, not exactly."""
    e = parse_expression("f", "x + 9**9**9", {"x": "variable"})
    import sympy as sp

    val = user_mod._to_sympy(e.tree, {"x": sp.Symbol("x", real=True)})
    assert val.has(sp.nan) or val.is_Add
    with pytest.raises(UserModelError, match="nested more than"):
        parse_expression("f", "-" * 300 + "x", {"x": "variable"})
    with pytest.raises(UserModelError, match="too many nested parentheses"):
        parse_expression("f", "(" * 300 + "x" + ")" * 300, {"x": "variable"})
    long_sum = " + ".join(f"{k}*x" for k in range(150))  # deep, but within the limit
    m = user_mod.user_model(dict(name="t_long", kind="ode", variables=["x"], parameters={},
                                 equations={"x": long_sum}, start=[1.0]))
    assert "_dx[0] = 0.0 * x + 1.0 * x + 2.0 * x" in m.source


def test_modulo_message_quotes_the_expression_once_and_names_moduli():
    with pytest.raises(UserModelError) as exc:
        parse_expression("model.equations.y", "x + y % 1", {"x": "variable", "y": "variable"})
    assert exc.value.field == "model.equations.y"
    assert str(exc.value).count("'x + y % 1'") == 1 and "model.moduli" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_jacobian_division_by_zero_names_the_equation():
    """x / (y - y) is x/0 to sympy: its derivative is complex infinity.  The error names the
    field of the equation that divides, not the model."""
    spec = dict(name="t_div0", kind="ode", variables=["x", "y"], parameters={},
                auxiliary={"s": "x + 1"}, equations={"x": "s", "y": "x / (y - y)"},
                start=[1.0, 0.0])
    with pytest.raises(UserModelError) as exc:
        user_mod.user_model(spec)
    assert exc.value.field == "model.equations.y"
    assert "'x / (y - y)' divides by zero" in str(exc.value)
    spec["auxiliary"], spec["equations"] = {"s": "y + x / (x - x)"}, {"x": "s", "y": "x"}
    with pytest.raises(UserModelError) as exc:
        user_mod.user_model(spec)
    assert exc.value.field == "model.auxiliary.s"


def test_a_neuron_typed_as_in_the_builtin_source_gives_its_bits(rng):
    """ML (E) typed as models/neurons.py writes it: the same right-hand side bit for bit, so the
    lowering's tanh and cosh are the built-in models' (integrate/vmath.py, not libm)."""
    builtin = get_model("ml_elliptic")
    params = dict(zip(builtin.parameters, builtin.parameter_vector()))
    params["I_app"] = params.pop("I")
    spec = dict(
        name="t_ml_elliptic", kind="ode", variables=["V", "n", "h"], parameters=params,
        auxiliary={"minf": "0.5 * (1.0 + tanh((V - V1) / V2))",
                   "winf": "0.5 * (1.0 + tanh((V - V3) / V4))",
                   "z": "h / (Ca0 + h)", "ICa": "gCa * minf * (V - VCa)"},
        equations={"V": "(-ICa - gK * n * (V - VK) - gL * (V - VL) - gKCa * z * (V - VK)"
                        " + I_app) / C",
                   "n": "phi * (winf - n) * cosh((V - V3) / (2.0 * V4))",
                   "h": "eps1 * (-mu * ICa - h)"},
        start=list(builtin.reference.point))
    model = user_mod.user_model(spec)
    rhs, _ = model.compiled()
    builtin_rhs, _ = builtin.compiled()
    p_user = model.parameter_vector()
    p_builtin = builtin.parameter_vector()
    ours, ref = np.empty(3), np.empty(3)
    for x in rng.normal(0.0, 1.0, (2000, 3)) * np.array([40.0, 0.3, 1.0]):
        rhs(x, p_user, ours)
        builtin_rhs(x, p_builtin, ref)
        np.testing.assert_array_equal(ours, ref)
