"""Source of the method-specific kernel functions, written out from a :class:`.Tableau`.

Written like Hairer's Fortran/C codes, with literal coefficients and zero entries omitted, so
that numba compiles straight-line arithmetic instead of loops over the tableau; and written
out per lane, loading every lane's operands before storing any result, so that LLVM's SLP
vectorizer can pack the lanes into vector registers (it may not move a load past a store to an
array it cannot prove distinct).  With one lane the same text is the scalar kernel's.

Functions (the kernel template calls them; ``S`` is the per-lane solver state, ``G`` the
observable at each stage, Re g in ``G[i]``, Im g in ``G[STRIDE + i]``):

``_lane_attempt(Y, S, p, K, Yt, Yn, G, obs)``: one step of size S[HH, l] of the model in every
lane (K[0] = F(Y) on entry, K[s] = F(Yn) on exit: first-same-as-last); with more than one
lane, F of every lane by one call of the rewritten ``_rhs_lanes`` (:mod:`.lane_rhs`) where
the model's rhs allows it, else lane by lane.
``_lane_attempt_var(Y, S, p, K, Yt, Yn, G, JW)``: the same for the variational system.
``_lane_error(Y, Yn, K, S, rtol, atol, err, n)``: scipy's error norm over the first n
components: the RMS of h E·K / scale, or Hairer's blend of two estimates (DOP853).
``_lane_quad(G, S, omega, ACC, mask, ct, st, W)``: adds h Σ b_i g_i e^{-iω(t + c_i h)} to the
masked lanes' ACC, by one cos/sin of ωt and a Taylor series of e^{-iωc_i h} while
|ωh| <= SMALL_ANGLE, else by ``_quad_direct`` (one cos/sin per stage).
"""

from __future__ import annotations

from .tableaus import Tableau

SLP_GROUP = 4
"""Lanes written out together in the quadrature (one 256-bit vector)."""

_DECO = '@njit(cache=True, nogil=True, error_model="numpy")'
_DECO_STEP = '@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)'
"""The error norm and the quadrature: called at every step, allocating nothing and calling no
model function, without reference counting (see the kernel template)."""
_DECO_DIRECT = "@njit(cache=True, nogil=True, _nrt=False)"


def _lin(terms: list[tuple[float, str]]) -> str:
    """A literal linear combination 'c1 * x1 + c2 * x2', zero coefficients left out."""
    parts = [f"{c!r} * {x}" for c, x in terms if c != 0.0]
    return " + ".join(parts) if parts else "0.0"


def _per_lane(lanes: int, template: str, indent: str = "    ") -> list[str]:
    """``template`` written out once per lane, ``{l}`` replaced by the lane index."""
    return [indent + template.replace("{l}", str(lane)) for lane in range(lanes)]


def _attempt(tab: Tableau, lanes: int, name: str, call: str, last: str,
             observe: str, all_lanes: str = "") -> list[str]:
    """``name(Y, S, p, K, Yt, Yn, G, <last>)``: one RK attempt of every lane, the vector field
    evaluated lane by lane by ``call`` (``{y}``, ``{k}``: the lane's state and stage columns),
    or of all lanes at once by ``all_lanes`` (``{Y}``: the states, ``{i}``: the stage).
    ``observe`` "variable": G[i, l] is the state variable ``obs`` at stage i; "expression":
    ``_observe`` writes Re g to G[i, l] and Im g to G[STRIDE + i, l]; "": no observable."""
    s = tab.n_stages
    lines = [_DECO, f"def {name}(Y, S, p, K, Yt, Yn, G, {last}):",
             "    n = Y.shape[0]",
             *_per_lane(lanes, "h{l} = S[HH, {l}]")]
    stage_g = {"variable": "G[{i}, l] = {y}[obs, l]",
               "expression": "_observe({y}[:, l], p, obs, G[:, l], {i})"}.get(observe, "")
    if stage_g:
        lines += ["    for l in range(LANES):", "        " + stage_g.format(i=0, y="Y")]

    def combination(target: str, coeffs: list[float]) -> list[str]:
        out = ["    for k in range(n):"]
        for lane in range(lanes):
            combo = _lin([(c, f"K[{j}, k, {lane}]") for j, c in enumerate(coeffs)])
            out.append(f"        r{lane} = Y[k, {lane}] + h{lane} * ({combo})")
        return out + _per_lane(lanes, f"{target}[k, {{l}}] = r{{l}}", "        ")

    for i in range(1, s):
        lines += combination("Yt", [float(tab.A[i, j]) for j in range(i)])
        if stage_g:
            lines += ["    for l in range(LANES):", "        " + stage_g.format(i=i, y="Yt")]
        lines += _call(lanes, call, all_lanes, "Yt", i)
    lines += combination("Yn", [float(tab.B[j]) for j in range(s)])
    return lines + _call(lanes, call, all_lanes, "Yn", s) + ["", ""]


def _call(lanes: int, call: str, all_lanes: str, y: str, i: int) -> list[str]:
    """The vector field at state columns ``y`` into K[i]: ``all_lanes`` (a rewritten
    right-hand side over every lane) where given and lanes > 1, else lane by lane."""
    if all_lanes and lanes > 1:
        return ["    " + all_lanes.format(Y=y, i=i)]
    return ["    for l in range(LANES):",
            "        " + call.format(y=f"{y}[:, l]", k=f"K[{i}, :, l]")]


def _error(tab: Tableau, lanes: int) -> list[str]:
    e = [float(c) for c in tab.E]
    e3 = [float(c) for c in tab.E3]
    lines = [_DECO_STEP, "def _lane_error(Y, Yn, K, S, rtol, atol, err, n):",
             *_per_lane(lanes, "s5_{l} = 0.0"),
             *_per_lane(lanes, "s3_{l} = 0.0"),
             "    for k in range(n):"]
    for lane in range(lanes):
        lines.append(f"        sc{lane} = atol + rtol * max(abs(Y[k, {lane}]), "
                     f"abs(Yn[k, {lane}]))")
        combo = _lin([(c, f"K[{j}, k, {lane}]") for j, c in enumerate(e)])
        lines.append(f"        a{lane} = {combo}")
        if tab.blended_error:
            lines.append(f"        b{lane} = "
                         f"{_lin([(c, f'K[{j}, k, {lane}]') for j, c in enumerate(e3)])}")
    if tab.blended_error:  # Hairer's DOP853: |h| Σe5² / sqrt((Σe5² + 0.01 Σe3²) n)
        lines += _per_lane(lanes, "a{l} /= sc{l}", "        ")
        lines += _per_lane(lanes, "b{l} /= sc{l}", "        ")
        lines += _per_lane(lanes, "s5_{l} += a{l} * a{l}", "        ")
        lines += _per_lane(lanes, "s3_{l} += b{l} * b{l}", "        ")
        lines += _per_lane(lanes, "v{l} = abs(S[HH, {l}]) * s5_{l} / "
                                  "math.sqrt((s5_{l} + 0.01 * s3_{l}) * n)")
        lines += _per_lane(lanes, "err[{l}] = 0.0 if (s5_{l} == 0.0 and s3_{l} == 0.0) "
                                  "else v{l}")
    else:  # RMS of h E·K / scale
        lines += _per_lane(lanes, "a{l} = S[HH, {l}] * a{l} / sc{l}", "        ")
        lines += _per_lane(lanes, "s5_{l} += a{l} * a{l}", "        ")
        lines += _per_lane(lanes, "err[{l}] = math.sqrt(s5_{l} / n)")
    return lines + ["", ""]


def _term(b: float, i: int, cos: str, sin: str, complex_observable: bool) -> list[str]:
    """Lines adding b g_i e^{-iθ} to (re, im), e^{-iθ} = cos - i sin: for real g as
    b g cos and -b g sin; for complex g = u + iv as b(u cos + v sin) and b(v cos - u sin)."""
    if not complex_observable:
        return [f"    re += {b!r} * gst[{i}] * {cos}", f"    im -= {b!r} * gst[{i}] * {sin}"]
    return [f"    c_, s_ = {cos}, {sin}",
            f"    re += {b!r} * (gst[{i}] * c_ + gst[STRIDE + {i}] * s_)",
            f"    im += {b!r} * (gst[STRIDE + {i}] * c_ - gst[{i}] * s_)"]


def _sum_rows(j: int) -> tuple[int, int]:
    """The rows of the quadrature's work array W holding observable j's real and imaginary
    sums (W[2] holds ωh): 0 and 1 for the first, then 3, 4, 5, 6, ..."""
    return (0, 1) if j == 0 else (1 + 2 * j, 2 + 2 * j)


def _quad_direct(tab: Tableau, complex_observable: bool, n_obs: int = 1) -> list[str]:
    """``_quad_direct(gst, t, h, omega, acc)``: one lane's h Σ b_i g_i e^{-iω(t + c_i h)},
    one cos/sin per stage, for each of the ``n_obs`` observables (observable j: Re g at
    gst[2 j STRIDE + i], Im g at gst[(2 j + 1) STRIDE + i]; its sums in acc[2j], acc[2j + 1])."""
    if n_obs == 1:
        lines = [_DECO_DIRECT, "def _quad_direct(gst, t, h, omega, acc):",
                 "    re = 0.0", "    im = 0.0"]
        for i in range(tab.n_stages):
            b, c = float(tab.B[i]), float(tab.C[i])
            if b != 0.0:
                lines += [f"    ang = omega * (t + {c!r} * h)",
                          *_term(b, i, "math.cos(ang)", "math.sin(ang)", complex_observable)]
        return lines + ["    acc[0] += h * re", "    acc[1] += h * im", "", ""]
    lines = [_DECO_DIRECT, "def _quad_direct(gst, t, h, omega, acc):"]
    lines += [f"    re{j} = 0.0\n    im{j} = 0.0" for j in range(n_obs)]
    for i in range(tab.n_stages):
        b, c = float(tab.B[i]), float(tab.C[i])
        if b == 0.0:
            continue
        lines += [f"    ang = omega * (t + {c!r} * h)", "    c_, s_ = math.cos(ang), math.sin(ang)"]
        for j in range(n_obs):
            u, v = f"gst[{2 * j} * STRIDE + {i}]", f"gst[{2 * j + 1} * STRIDE + {i}]"
            if complex_observable:
                lines += [f"    re{j} += {b!r} * ({u} * c_ + {v} * s_)",
                          f"    im{j} += {b!r} * ({v} * c_ - {u} * s_)"]
            else:  # as _term's real g
                lines += [f"    re{j} += {b!r} * {u} * c_", f"    im{j} -= {b!r} * {u} * s_"]
    for j in range(n_obs):
        lines += [f"    acc[{2 * j}] += h * re{j}", f"    acc[{2 * j + 1}] += h * im{j}"]
    return lines + ["", ""]


def _quad(tab: Tableau, lanes: int, complex_observable: bool, n_obs: int = 1) -> list[str]:
    # The sums live in W[0] (real), W[1] (imaginary), ωh in W[2], further observables' sums
    # in W[3], W[4], ... (_sum_rows); each stage is written out in groups of SLP_GROUP lanes
    # so that its loads and stores stay close enough for the vectorizer.  cos and sin of
    # every lane's ωt come from one branch-free loop (LLVM fuses each pair into one sincos
    # call); lanes with nothing to add compute them unused.  Several observables share each
    # stage's e^{-iω(t + c_i h)}, each term as _term's.
    multi = n_obs > 1
    lines = [_DECO_STEP, "def _lane_quad(G, S, omega, ACC, mask, ct, st, W):",
             "    for l in range(LANES):",
             "        W[0, l] = omega * S[T, l]",
             "        W[2, l] = omega * S[HH, l]",
             "    for l in range(LANES):",
             "        a = W[0, l]",
             "        ct[l] = math.cos(a)",
             "        st[l] = math.sin(a)",
             "    for l in range(LANES):"]
    for j in range(n_obs):
        re_row, im_row = _sum_rows(j)
        lines += [f"        W[{re_row}, l] = 0.0", f"        W[{im_row}, l] = 0.0"]
    lines += ["    for l in range(LANES):",
              "        if mask[l] != 0.0 and abs(W[2, l]) > SMALL_ANGLE:",
              "            _quad_direct(G[:, l], S[T, l], S[HH, l], omega, ACC[:, l])",
              "            mask[l] = 0.0"]
    groups = [range(g, min(g + SLP_GROUP, lanes)) for g in range(0, lanes, SLP_GROUP)]
    for i in range(tab.n_stages):
        b, c = float(tab.B[i]), float(tab.C[i])
        if b == 0.0:
            continue
        for grp in groups:
            lines += [f"    cs{l}, sn{l} = _cis_small({c!r} * W[2, {l}])" for l in grp]
            if multi:
                lines += [f"    c{l} = ct[{l}] * cs{l} - st[{l}] * sn{l}" for l in grp]
                lines += [f"    s{l} = st[{l}] * cs{l} + ct[{l}] * sn{l}" for l in grp]
                for j in range(n_obs):
                    re_row, im_row = _sum_rows(j)
                    u, v = f"{2 * j} * STRIDE + {i}", f"{2 * j + 1} * STRIDE + {i}"
                    if complex_observable:
                        lines += [f"    re{l} = W[{re_row}, {l}] + {b!r} * (G[{u}, {l}] * c{l}"
                                  f" + G[{v}, {l}] * s{l})" for l in grp]
                        lines += [f"    im{l} = W[{im_row}, {l}] + {b!r} * (G[{v}, {l}] * c{l}"
                                  f" - G[{u}, {l}] * s{l})" for l in grp]
                    else:  # real values, as one real observable's terms below
                        lines += [f"    re{l} = W[{re_row}, {l}] + {b!r} * G[{u}, {l}] * c{l}"
                                  for l in grp]
                        lines += [f"    im{l} = W[{im_row}, {l}] - {b!r} * G[{u}, {l}] * s{l}"
                                  for l in grp]
                    lines += [f"    W[{re_row}, {l}] = re{l}" for l in grp]
                    lines += [f"    W[{im_row}, {l}] = im{l}" for l in grp]
                continue
            if complex_observable:  # as _term: b(u cos + v sin), b(v cos - u sin)
                lines += [f"    c{l} = ct[{l}] * cs{l} - st[{l}] * sn{l}" for l in grp]
                lines += [f"    s{l} = st[{l}] * cs{l} + ct[{l}] * sn{l}" for l in grp]
                lines += [f"    re{l} = W[0, {l}] + {b!r} * (G[{i}, {l}] * c{l} + "
                          f"G[STRIDE + {i}, {l}] * s{l})" for l in grp]
                lines += [f"    im{l} = W[1, {l}] + {b!r} * (G[STRIDE + {i}, {l}] * c{l} - "
                          f"G[{i}, {l}] * s{l})" for l in grp]
            else:
                lines += [f"    re{l} = W[0, {l}] + {b!r} * G[{i}, {l}] * "
                          f"(ct[{l}] * cs{l} - st[{l}] * sn{l})" for l in grp]
                lines += [f"    im{l} = W[1, {l}] - {b!r} * G[{i}, {l}] * "
                          f"(st[{l}] * cs{l} + ct[{l}] * sn{l})" for l in grp]
            lines += [f"    W[0, {l}] = re{l}" for l in grp]
            lines += [f"    W[1, {l}] = im{l}" for l in grp]
    for grp in groups:
        # the new sums of observable j in a0_l, a1_l (j = 0) or a<j>r_l, a<j>i_l
        names = [("a0_", "a1_") if j == 0 else (f"a{j}r_", f"a{j}i_") for j in range(n_obs)]
        for j, (a_re, a_im) in enumerate(names):
            re_row, im_row = _sum_rows(j)
            lines += [f"    {a_re}{l} = ACC[{2 * j}, {l}] + S[HH, {l}] * W[{re_row}, {l}]"
                      for l in grp]
            lines += [f"    {a_im}{l} = ACC[{2 * j + 1}, {l}] + S[HH, {l}] * W[{im_row}, {l}]"
                      for l in grp]
        lines += [f"    on{l} = mask[{l}] != 0.0" for l in grp]
        for j, (a_re, a_im) in enumerate(names):
            lines += [f"    ACC[{2 * j}, {l}] = {a_re}{l} if on{l} else ACC[{2 * j}, {l}]"
                      for l in grp]
            lines += [f"    ACC[{2 * j + 1}, {l}] = {a_im}{l} if on{l} else "
                      f"ACC[{2 * j + 1}, {l}]" for l in grp]
    return lines + [""]


def method_source(tab: Tableau, lanes: int, observe: str = "variable",
                  complex_observable: bool = False, n_obs: int = 1,
                  rhs_lanes: bool = False) -> str:
    """The constants and functions of method ``tab`` with ``lanes`` lanes (see the module
    docstring); ``observe`` as in :func:`_attempt`, ``complex_observable`` for a g with an
    imaginary part, ``n_obs`` observables accumulated together (an expression observable
    writing that many complex values; the Fourier kernel's sums of each)."""
    constants = [f"METHOD = {tab.name!r}",
                 f"N_STAGES = {tab.n_stages}",
                 f"STRIDE = {tab.n_stages}  # G[STRIDE + i]: Im g at stage i",
                 f"ERROR_EXPONENT = {tab.error_exponent!r}  # step factor err**this",
                 f"START_EXPONENT = {tab.start_exponent!r}  # Hairer's first-step rule",
                 "", ""]
    lines = constants
    lines += _attempt(tab, lanes, "_lane_attempt", "rhs({y}, p, {k})", "obs", observe,
                      "_rhs_lanes({Y}, p, K[{i}])" if rhs_lanes else "")
    lines += _attempt(tab, lanes, "_lane_attempt_var", "_variational({y}, p, {k}, JW[l])",
                      "JW", "")
    lines += _error(tab, lanes)
    lines += _quad_direct(tab, complex_observable, n_obs)
    lines += _quad(tab, lanes, complex_observable, n_obs)
    return "\n".join(lines) + "\n"
