"""The conservative barrier check (codegen/rounding.py): the first-order rounding bound, the
scales printed into the builds, and the claim measured near the barriers (verify/float_margin):
the float build never says OK where the exact |z_i| >= kb_i, while the plain check did."""

from __future__ import annotations

import dataclasses
import re
import shutil

import casadi as ca
import numpy as np
import pytest

from codegen import manifest, rounding, scenario
from conftest import GENERATED, PAPER
from verify import build, float_margin, kernel


def test_first_order_bound_of_a_small_function():
    """f = x y + w: two rounded operations, each result within rho of itself."""
    x, y, w = (ca.SX.sym(n) for n in "xyw")
    f = ca.Function("f", [x, y, w], [x * y + w])
    pts = [np.array([[3.0, -2.0]]), np.array([[5.0, 7.0]]), np.array([[-14.0, 1.0]])]
    rho = 1e-3
    got = rounding.first_order_bound(f, pts, 0, lambda op: rho, lambda i: 0.0)[:, 0]
    xy = pts[0][0] * pts[1][0]
    # rounding of x y propagates with d f / d(xy) = 1; rounding of the sum is the sum itself
    assert got == pytest.approx(rho * (np.abs(xy) + np.abs(xy + pts[2][0])), rel=1e-15)


def test_inputs_count_with_their_own_rounding():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [x - y])
    pts = [np.array([[2.0]]), np.array([[1.5]])]
    got = rounding.first_order_bound(f, pts, 0, lambda op: 0.0, lambda i: 0.1 if i else 0.0)
    assert got[0, 0] == pytest.approx(0.1 * 1.5)  # only y is rounded, by 10 %


def replayed_bound(f: ca.Function, pts: list[np.ndarray], rho, rho_input) -> np.ndarray:
    """The same bound another way: replay the instruction list in SX with a symbol d_k
    multiplying every rounded result, and let CasADi differentiate z by d at d = 0."""
    ins = f.sx_in()
    reg, outs, deltas, weights = {}, {}, [], []
    binary = {
        ca.OP_ADD: lambda x, y: x + y,
        ca.OP_SUB: lambda x, y: x - y,
        ca.OP_MUL: lambda x, y: x * y,
        ca.OP_DIV: lambda x, y: x / y,
        ca.OP_CONSTPOW: lambda x, y: x**y,
        ca.OP_POW: lambda x, y: x**y,
        ca.OP_FMIN: ca.fmin,
        ca.OP_FMAX: ca.fmax,
        ca.OP_LE: lambda x, y: x <= y,
        ca.OP_LT: lambda x, y: x < y,
        ca.OP_IF_ELSE_ZERO: lambda x, y: ca.if_else(x, y, 0),
    }
    unary = {ca.OP_NEG: lambda x: -x, ca.OP_SQ: lambda x: x * x, ca.OP_TWICE: lambda x: 2 * x,
             ca.OP_INV: lambda x: 1 / x, ca.OP_EXP: ca.exp, ca.OP_SQRT: ca.sqrt, ca.OP_SIN: ca.sin,
             ca.OP_COS: ca.cos, ca.OP_TANH: ca.tanh, ca.OP_LOG: ca.log, ca.OP_FABS: ca.fabs,
             ca.OP_ASSIGN: lambda x: x, ca.OP_NOT: ca.logic_not, ca.OP_SIGN: ca.sign}  # fmt: skip
    for k in range(f.n_instructions()):
        op, a, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs[(o[0], o[1])] = reg[a[0]]
            continue
        if op == ca.OP_INPUT:
            v, r = ins[a[0]][a[1]], rho_input(a[0])
        elif op == ca.OP_CONST:
            v, r = ca.SX(float(f.instruction_constant(k))), rho(op)
        elif op in binary:
            v, r = binary[op](reg[a[0]], reg[a[1]]), rho(op)
        else:
            v, r = unary[op](reg[a[0]]), rho(op)
        if r:
            d = ca.SX.sym(f"d{k}")
            deltas.append(d)
            weights.append(r)
            v = v * (1 + d)
        reg[o[0]] = v
    n = f.size1_out(1)
    z = ca.vertcat(*[outs[(1, e)] for e in range(n)])
    D = ca.vertcat(*deltas)
    J = ca.Function("J", [*ins, D], [ca.jacobian(z, D)])
    npts = pts[0].shape[1]
    Jm = np.asarray(J.map(npts)(*pts, np.zeros((len(deltas), npts)))).reshape(n, npts, -1)
    return np.einsum("ipk,k->pi", np.abs(Jm), np.array(weights))


def test_the_bound_of_the_paper_kernel_equals_casadis_own_differentiation(cfg):
    """first_order_bound's reverse sweep against CasADi's AD of a perturbed replay, at points
    of the sampled set (float's rounding model, the kernel constants within 8 u)."""
    from codegen.backstepping import derive
    from codegen.emit import kernel_function

    f, law = kernel_function(cfg, "log"), derive(cfg, "log")
    pts = [a[:, :400] for a in rounding.sample(cfg, law, count=2000)]
    u, k_input = rounding.UNIT_ROUNDOFF["float"], len(pts) - 1
    rho = lambda op: rounding.rounding_of(op, u)  # noqa: E731
    rho_input = lambda i: rounding.K_INPUT_ROUNDINGS * u if i == k_input else 0.0  # noqa: E731
    ours = rounding.first_order_bound(f, pts, 1, rho, rho_input)
    np.testing.assert_allclose(ours, replayed_bound(f, pts, rho, rho_input), rtol=1e-10)


def test_powers_minima_and_tanh_have_an_error_model():
    """Operations a chain's formulas may use (x ** 1.5 is CONSTPOW, fmin, tanh with glibc's
    2-ulp tanhf) are modelled, and the bound equals CasADi's differentiation of the replay."""
    x, y = ca.SX.sym("x", 2), ca.SX.sym("y", 1)
    out = ca.vertcat(ca.fmin(x[0] ** 1.5, y) + ca.tanh(x[1] * y), ca.fmax(x[0], x[1]) ** y)
    f = ca.Function("f", [x, y], [y, out])  # output 1 is the one the bound reads
    pts = [np.array([[0.3, 2.0, 4.0], [1.5, -0.7, 0.2]]), np.array([[0.9, 1.1, 3.0]])]
    u = 2.0**-24
    rho = lambda op: rounding.rounding_of(op, u)  # noqa: E731
    ours = rounding.first_order_bound(f, pts, 1, rho, lambda i: 0.0)
    np.testing.assert_allclose(ours, replayed_bound(f, pts, rho, lambda i: 0.0), rtol=1e-12)
    assert rounding.rounding_of(ca.OP_TANH, u) == 4 * u  # glibc's tanhf: 2 ulps


def test_too_few_points_of_the_checked_set_is_refused(cfg, monkeypatch):
    """A config whose bounds leave almost no sampled point gets an error naming the rule, not
    a margin from three points."""
    from codegen.backstepping import derive
    from codegen.emit import kernel_function

    monkeypatch.setattr(rounding, "MIN_POINTS", 10**9)
    with pytest.raises(ValueError, match="needs at least 1000000000 seeded points"):
        rounding.barrier_scales(cfg, kernel_function(cfg, "log"), derive(cfg, "log"), "float")


@pytest.mark.slow
def test_the_float_rounding_stays_within_the_first_order_bound(clib, cfg):
    """At points of the sampled set, rounded to float: the compiled float build's z against the
    double build's, within E (first-order, so no more than about 1e-6 relative slack)."""
    from codegen.backstepping import derive
    from codegen.emit import kernel_function

    ffi, lib = clib
    m = manifest.load(GENERATED)
    f, law = kernel_function(cfg, "log"), derive(cfg, "log")
    pts = [np.asarray(a, dtype=np.float32).astype(float) for a in rounding.sample(cfg, law, 3000)]
    E = rounding.relative_bound(cfg, f, pts, "float") * np.asarray(cfg.controller.kb)
    x, yd, w = pts[0].T, pts[1].T, [a.T for a in pts[2:-1]]
    z = {}
    for role in ("log", "f32"):
        b = m.build(role)
        p = kernel.law_points(ffi, lib, b.prefix, cfg, x, yd, w, b.real)
        z[role] = p[1]
    err = np.abs(z["f32"] - z["log"])
    assert err.max() > 0  # float does round
    assert np.all(err <= E * (1 + 1e-6)), float(np.max(err / E))


@pytest.mark.parametrize("role", ["log", "f32"])
def test_the_header_documents_the_scales_the_source_uses(role):
    b = manifest.load(GENERATED).build(role)
    source = (GENERATED / b.source).read_text()
    header = " ".join(line.lstrip(" *") for line in (GENERATED / b.header).read_text().splitlines())
    s, margins = np.asarray(b.barrier_scale), np.asarray(b.barrier_margin)
    m = re.search(rf"{b.prefix}barrier_margin\[{len(s)}\] =\s*\{{([^}}]*)\}};", source)
    assert m, "the source defines no barrier_margin array"
    got = [float(v.strip().rstrip("f")) for v in m.group(1).split(",")]
    assert np.allclose(got, margins, rtol=1e-6)
    kb = np.asarray(cfg_kb := scenario.load(PAPER).controller.kb)
    assert np.all(margins >= s * kb * (1 - 1e-6)) and np.all(margins <= 1.1 * s * kb), cfg_kb
    for name, values in (("s", s), ("m", margins)):
        m = re.search(rf"\b{name} = \(([^)]*)\)", header)
        assert m, f"the header states no {name}"
        assert np.allclose([float(v) for v in m.group(1).split(",")], values, rtol=0.06)
    u = rounding.UNIT_ROUNDOFF[b.real]
    assert np.all(s >= 4 * u) and np.all(s < 1e-3 if b.real == "float" else s < 1e-12)


@pytest.mark.slow
def test_near_the_barriers_only_the_margin_keeps_float_from_saying_ok(tmp_path):
    """The committed builds: no OK beyond a barrier and no rounding beyond the margin. The same
    points with the scales set to 0 (the plain |z_i| < kb_i of the check before the margin):
    the float build says OK beyond a barrier."""
    cfg = scenario.load(PAPER)
    m = manifest.load(GENERATED)
    s = m.build("f32").barrier_scale
    ffi, lib = build.build(GENERATED, tmp_path / "cffi")
    intact = float_margin.measure(ffi, lib, cfg, m, 50_000)
    assert intact.points > 1000 and intact.exact_outside > 100
    assert intact.unsafe == {"log": 0, "f32": 0}
    assert intact.beyond_margin == 0 and 0 < intact.largest_share < 1
    plain = tmp_path / "plain"
    shutil.copytree(GENERATED, plain)
    for b in m.builds:
        src = plain / b.source
        text = re.sub(r"(barrier_margin\[\d+\] =\s*\{)[^}]*(\};)",
                      lambda g: g.group(1) + ", ".join(["0"] * len(s)) + g.group(2),
                      src.read_text())  # fmt: skip
        src.write_text(text)
    ffi, lib = build.build(plain, tmp_path / "cffi-plain")
    r = float_margin.measure(ffi, lib, cfg, m, 50_000)  # m: the intact scales set the band
    assert r.unsafe["f32"] > 0
    # and a margin 30 times too small shows as rounding beyond it
    thin = tmp_path / "thin"
    shutil.copytree(GENERATED, thin)
    for b in m.builds:
        src = thin / b.source
        text = re.sub(r"(barrier_margin\[\d+\] =\s*\{)[^}]*(\};)",
                      lambda g, b=b: g.group(1) + ", ".join(repr(v / 30) for v in b.barrier_margin)
                      + g.group(2), src.read_text())  # fmt: skip
        src.write_text(text)
    thin_m = dataclasses.replace(m, builds=tuple(
        dataclasses.replace(b, barrier_margin=tuple(v / 30 for v in b.barrier_margin))
        for b in m.builds))  # fmt: skip
    ffi, lib = build.build(thin, tmp_path / "cffi-thin")
    r = float_margin.measure(ffi, lib, cfg, thin_m, 50_000)
    assert r.beyond_margin > 0 and r.largest_share > 1


def test_float_defaults_of_the_checked_bounds_never_lie_beyond_the_configs(clib, cfg):
    """kb and kc of the float build's params_default are the config's values rounded toward
    zero (the nearest float may lie above, and the check would then admit a value beyond)."""
    ffi, lib = clib
    b = manifest.load(GENERATED).build("f32")
    p = ffi.new(f"{b.prefix}params_t *")
    getattr(lib, f"{b.prefix}params_default")(p)
    rounded_up = 0
    for member, want in (("kb", cfg.controller.kb), ("kc", cfg.kc)):
        for i, v in enumerate(want):
            got = getattr(p, member)[i]
            assert got <= v, f"{member}[{i}] = {got!r} > {v!r}"
            assert got == float(np.float32(v)) or got == float(
                np.nextafter(np.float32(v), np.float32(0))
            )
            rounded_up += float(np.float32(v)) > v
    assert rounded_up > 0  # the paper's values include some whose nearest float lies above


def test_a_kb_lowered_at_run_time_keeps_the_absolute_margin(compiled):
    """The review's counterexample: kb3 set to 10 at run time (the config's is 1933). The
    rounding of z3 = x3 - alpha2 does not shrink with kb3, so a margin relative to the run-time
    kb3 (kb3 s3 = 3e-5 here) lets float say OK beyond it; the absolute m3 = s3 * 1933 does not.
    Measured near the lowered barrier with the committed C."""
    base = scenario.load(PAPER)
    kb = (*base.controller.kb[:2], 10.0)
    cfg = dataclasses.replace(base, controller=dataclasses.replace(base.controller, kb=kb))
    r = float_margin.measure(compiled.ffi, compiled.lib, cfg, compiled.manifest, 20_000)
    assert r.near[2] > 1000 and r.exact_outside > 300
    assert r.unsafe == {"log": 0, "f32": 0}
    assert r.beyond_margin == 0 and r.largest_share < 0.5
