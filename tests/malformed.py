"""Malformed configs for the validation and fuzz tests: a valid base config touching most
tables, and generators of configs each of which must be refused at load time."""

from __future__ import annotations

import copy
import random
from pathlib import Path

import yaml

BASE = {
    "name": "fz", "seed": 1,
    "model": {"name": "vdp", "parameters": {"mu": 1.0}},
    "phase": {"horizon": 40.0, "rtol": 1e-6, "atol": 1e-9, "omega0": 0.942958,
              "max_steps": 100000},
    "grid": {"axes": {"x": {"start": -2.0, "stop": 2.0, "num": 4},
                      "y": {"start": -2.0, "stop": 2.0, "num": 4}}},
    "psc": {"direction": [1.0, 0.0], "epsilon": {"start": 1e-6, "stop": 1e-2, "num": 5},
            "bootstrap": 10, "fit_range": [1e-5, 1e-3],
            "segment": {"variable": "x", "start": -0.5, "stop": 0.5, "num": 10,
                        "fixed": {"y": 0.0}}},
    "ftle": {"horizon": 10.0},
    "trajectories": {"initial": [[0.1, 0.2]], "t_end": 10.0},
    "network": {"neurons": 10, "noise": 1e-6},
    "plot": {"cmap": "twilight", "dpi": 100},
}

# Float fields where NaN and infinity are meaningless.
FLOATS = [
    ("phase", "horizon"), ("phase", "rtol"), ("phase", "atol"), ("phase", "omega0"),
    ("grid", "axes", "x", "start"), ("grid", "axes", "y", "stop"),
    ("psc", "segment", "start"), ("psc", "segment", "fixed", "y"),
    ("psc", "epsilon", "start"), ("psc", "direction", 0), ("psc", "fit_range", 1),
    ("model", "parameters", "mu"), ("trajectories", "t_end"),
    ("trajectories", "initial", 0, 0), ("network", "noise"), ("ftle", "horizon"),
    ("cycle", "rtol"), ("check", "threshold"), ("phase", "settle_tol"),
]
# Numeric fields, for strings and booleans in place of numbers.
NUMBERS = FLOATS[:8] + [("grid", "axes", "x", "num"), ("psc", "segment", "num"),
                        ("psc", "bootstrap"), ("phase", "max_steps"), ("seed",),
                        ("plot", "dpi"), ("network", "neurons")]
# Size fields, with a value far beyond any machine.
SIZES = [("grid", "axes", "x", "num"), ("psc", "segment", "num"), ("psc", "epsilon", "num"),
         ("psc", "bootstrap"), ("phase", "max_steps"), ("network", "neurons"),
         ("trajectories", "samples"), ("check", "sample"), ("plot", "dpi")]


def setin(d: dict, path: tuple, value) -> dict:
    d = copy.deepcopy(d)
    node = d
    for key in path[:-1]:
        if isinstance(node, dict):
            node = node.setdefault(key, {})
        else:
            node = node[key]
    node[path[-1]] = value
    return d


def dump(d: dict) -> str:
    return yaml.safe_dump(d, sort_keys=False)


# Cross-field and other semantic problems: (mutated config, the field the error must name).
SEMANTIC = [
    (setin(BASE, ("psc", "segment", "fixed", "x"), 0.0), "psc.segment.fixed.x"),
    (setin(BASE, ("psc", "fit_range"), [1e-8, 1e-3]), "psc.fit_range"),
    (setin(BASE, ("grid", "axes", "x", "num"), 1), "grid.axes.x.num"),
    (setin(BASE, ("seed",), -1), "seed"),
    (setin(BASE, ("plot", "dpi"), 100000), "plot.dpi"),
    (setin(BASE, ("plot", "cmap"), "not_a_colormap"), "plot.cmap"),
    (setin(BASE, ("ftle", "compare_phase"), "result.txt"), "ftle.compare_phase"),
    (setin(BASE, ("name",), "n" * 300), "name"),
    ({"name": "fz", "model": {"name": "mezic_map"}, "phase": {"window": "last_period"}},
     "phase.window"),
    (setin(BASE, ("phase", "horizon"), float("inf")), "phase.horizon"),
    (setin(BASE, ("grid", "axes", "x", "num"), 10**12), "grid.axes"),
    (setin(BASE, ("psc", "segment", "num"), 10**10), "psc.segment.num"),
    (setin(BASE, ("psc", "epsilon", "num"), 10**9), "psc.epsilon.num"),
    (setin(BASE, ("psc", "bootstrap"), 10**12), "psc.bootstrap"),
    (setin(BASE, ("phase", "max_steps"), 10**30), "phase.max_steps"),
    (setin(BASE, ("psc", "direction"), [float("nan"), 0.0]), "psc.direction.0"),
    (setin(BASE, ("phase", "omega0"), "20"), "phase.omega0"),
    (setin(BASE, ("phase", "horizon"), True), "phase.horizon"),
]


def _deep(depth: int, kind: str) -> str:
    if kind == "toml":
        return 'name = "fz"\nx = ' + "[" * depth + "]" * depth + "\n"
    return "name: fz\nx: " + "[" * depth + "]" * depth + "\n"


def _alias_bomb(levels: int = 9) -> str:
    lines = ["name: fz", 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, levels):
        refs = ", ".join([f"*a{k - 1}"] * 9)
        lines.append(f"a{k}: &a{k} [{refs}]")
    return "\n".join(lines) + "\n"


def generate(n: int, seed: int = 2018) -> list[tuple[str, str, bytes]]:
    """``n`` malformed configs: (category, file suffix, file content)."""
    rng = random.Random(seed)
    toml_base = Path(__file__).resolve().parents[1] / "configs" / "vdp.toml"
    vdp = toml_base.read_text()
    out = []
    makers = []

    def nonfinite():
        v = rng.choice([float("nan"), float("inf"), float("-inf")])
        return "nonfinite", ".yaml", dump(setin(BASE, rng.choice(FLOATS), v)).encode()

    def strtype():
        v = rng.choice(["20", "1e-6", True, False, "nan", [], {}])
        return "strict-type", ".yaml", dump(setin(BASE, rng.choice(NUMBERS), v)).encode()

    def huge():
        v = rng.choice([10**13, 10**30, 2**64, -5])
        return "size", ".yaml", dump(setin(BASE, rng.choice(SIZES), v)).encode()

    def unknown_key():
        table = rng.choice(["phase", "grid", "psc", "plot", "execution", "model", None])
        key = "".join(rng.choice("abcdefgh") for _ in range(6))
        path = (table, key) if table else (key,)
        return "unknown-key", ".yaml", dump(setin(BASE, path, 1.0)).encode()

    def semantic():
        d, _ = rng.choice(SEMANTIC)
        return "semantic", ".yaml", dump(d).encode()

    def deep():
        kind = rng.choice(["toml", "yaml"])
        return "deep", f".{kind}", _deep(rng.choice([30, 500, 10_000]), kind).encode()

    def encoding():
        how = rng.choice(["utf16", "latin1", "garbage", "nul"])
        if how == "utf16":
            data = vdp.encode("utf-16")
        elif how == "latin1":
            data = vdp.replace("Van der Pol", "Van der Pöl").encode("latin-1")
        elif how == "garbage":
            data = bytes(rng.randrange(128, 256) for _ in range(200)) + vdp.encode()
        else:
            data = vdp.encode().replace(b"\n", b"\x00\n", 3)
        return "encoding", ".toml", data

    def yaml_dup():
        text = dump(BASE) + "seed: 2\n"
        return "yaml-duplicate", ".yaml", text.encode()

    def bomb():
        return "yaml-alias-bomb", ".yaml", _alias_bomb(rng.choice([4, 9, 12])).encode()

    def bad_profile():
        d = setin(BASE, ("profiles", "quick", "phase", "rtol"), rng.choice([-1.0, "x", 0.0]))
        return "profile", ".yaml", dump(d).encode()

    def syntax():
        cut = vdp[: rng.randrange(10, len(vdp))] + rng.choice(["\n[[", "\n= =", '\n"',
                                                              "\n[a.b"])
        return "syntax", ".toml", cut.encode()

    makers = [nonfinite, strtype, huge, unknown_key, semantic, deep, encoding, yaml_dup, bomb,
              bad_profile, syntax]
    for k in range(n):
        out.append(makers[k % len(makers)]())
    return out
