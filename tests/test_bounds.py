"""Bounds proven over the admissible set (verify.bounds): the interval engine, the change to
error coordinates, the proven sups against seeded samples, and checks that must fail."""

from __future__ import annotations

import dataclasses
from fractions import Fraction

import casadi as ca
import mpmath
import numpy as np
import pytest

from codegen.backstepping import derive
from codegen.emit import kernel_function
from codegen.parameters import KERNEL_PARAM_NAMES, kernel_params
from conftest import REPO
from verify import bounds

SEED = 20260515
RHO = 0.95
# The law is evaluated in double by CasADi; its value at a point differs from the exact one the
# intervals enclose by rounding, amplified by cancellation in z3 = x3 - alpha2 and the barrier
# terms (verify.tolerances.C_VS_CASADI is 1e-14 for the same graph in C). Relative slack for
# comparing sampled double values with proven bounds:
SAMPLE_SLACK = 1e-9


@pytest.fixture(scope="module")
def comp(cfg):
    return bounds.compose(cfg)


@pytest.fixture(scope="module")
def proof(cfg):
    # a short budget: the brackets need not have closed to be valid
    return bounds.prove(cfg, RHO, seconds=6.0)


# ---------------------------------------------------------------------------------------------
# The interval engine, op by op: exact rationals (or mpmath) at points inside random boxes.


def _boxes(rng, n):
    """Random intervals of mixed sign and width, a few degenerate ones among them."""
    c = rng.normal(0, 1, n) * 10.0 ** rng.integers(-3, 3, n)
    w = np.abs(rng.normal(0, 1, n)) * 10.0 ** rng.integers(-6, 2, n)
    w[rng.random(n) < 0.1] = 0.0
    return c - w, c + w


def _within(lo: float, q: Fraction, hi: float) -> bool:
    """lo <= q <= hi exactly; an infinite end bounds nothing."""
    return (lo == -np.inf or Fraction(lo) <= q) and (hi == np.inf or q <= Fraction(hi))


def _inside(rng, lo, hi):
    return lo + (hi - lo) * rng.random(lo.shape)


def _exact(op, a, b):
    """The exact value of op at doubles a, b as a Fraction, or None where it is undefined."""
    A, B = Fraction(a), Fraction(b)
    if op == ca.OP_ADD:
        return A + B
    if op == ca.OP_SUB:
        return A - B
    if op == ca.OP_MUL:
        return A * B
    if op == ca.OP_DIV:
        return None if B == 0 else A / B
    if op == ca.OP_INV:
        return None if A == 0 else 1 / A
    if op == ca.OP_NEG:
        return -A
    if op == ca.OP_SQ:
        return A * A
    if op == ca.OP_TWICE:
        return 2 * A
    if op == ca.OP_LE:
        return Fraction(int(A <= B))
    if op == ca.OP_LT:
        return Fraction(int(A < B))
    if op == ca.OP_NOT:
        return Fraction(int(A == 0))
    if op == ca.OP_IF_ELSE_ZERO:
        return B if A != 0 else Fraction(0)
    if op == ca.OP_FMIN:
        return min(A, B)
    if op == ca.OP_FMAX:
        return max(A, B)
    if op == ca.OP_FABS:
        return abs(A)
    if op == ca.OP_SIGN:
        return Fraction((A > 0) - (A < 0))
    raise KeyError(op)


RULES = {**bounds._UNARY, **bounds._BINARY}


def test_every_op_of_the_law_has_a_rule(cfg, comp):
    used = {getattr(ca, n) for n in comp.census if n not in ("OP_INPUT", "OP_OUTPUT", "OP_CONST")}
    assert used <= set(RULES), sorted(bounds.op_name(op) for op in used - set(RULES))
    # and the composed graphs and their Jacobians hold nothing else
    for target in ("alpha2", "u"):
        pr = comp.programs(target)
        assert pr.value.code and pr.jacobian.code  # built without raising


@pytest.mark.parametrize("op", sorted(set(RULES) - {ca.OP_EXP, ca.OP_SQRT}), ids=bounds.op_name)
def test_interval_op_encloses_the_exact_value(op):
    rng = np.random.default_rng([SEED, op])
    n = 400
    a = _boxes(rng, n)
    b = _boxes(rng, n)
    if op in (ca.OP_LE, ca.OP_LT, ca.OP_NOT, ca.OP_IF_ELSE_ZERO):
        a = (np.round(a[0]), np.round(a[1]))  # hit the ties and exact zeros too
    unary = op in bounds._UNARY
    lo, hi = RULES[op](a) if unary else RULES[op](a, b)
    for _ in range(5):
        pa, pb = _inside(rng, *a), _inside(rng, *b)
        for i in range(n):
            q = _exact(op, pa[i], pb[i])
            if q is None:
                continue
            assert _within(lo[i], q, hi[i]), (bounds.op_name(op), i)


def test_product_with_a_point_encloses_the_exact_value():
    """The two-product rule the programs use when one factor is a constant or a parameter."""
    rng = np.random.default_rng(SEED)
    a = _boxes(rng, 2000)
    c = rng.normal(0, 1, 2000) * 10.0 ** rng.integers(-3, 3, 2000)
    c[::7] = 0.0
    lo, hi = bounds.iv_mul_point(a, (c, c))
    p = _inside(rng, *a)
    for i in range(len(p)):
        assert _within(lo[i], Fraction(p[i]) * Fraction(c[i]), hi[i])


def test_sqrt_encloses_the_exact_root():
    rng = np.random.default_rng(SEED)
    lo0, hi0 = _boxes(rng, 2000)
    lo0, hi0 = np.abs(lo0), np.abs(lo0) + (hi0 - lo0)
    lo, hi = bounds.iv_sqrt((lo0, hi0))
    p = _inside(rng, lo0, hi0)
    for i in range(len(p)):
        x = Fraction(p[i])
        assert Fraction(lo[i]) ** 2 <= x <= Fraction(hi[i]) ** 2
    # a possibly negative argument gives the whole line: the law is undefined there
    lo, hi = bounds.iv_sqrt((np.array([-1e-300]), np.array([4.0])))
    assert lo[0] == -np.inf and hi[0] == np.inf


def test_ln2_lies_in_its_enclosure():
    with mpmath.workdps(50):
        c2 = mpmath.log(2) - mpmath.mpf(bounds.LN2_C1)
        assert mpmath.mpf(bounds.LN2_C2_LO) < c2 < mpmath.mpf(bounds.LN2_C2_HI)
    assert Fraction(bounds.LN2_C1) * 2**32 == 2977044471  # 32 bits: k * C1 exact


def test_exp_enclosure_contains_exp_and_is_tight():
    rng = np.random.default_rng(SEED)
    x = np.concatenate(
        [
            rng.uniform(-745, 709, 1500),
            rng.normal(0, 1, 500) * 10.0 ** rng.integers(-300, 1, 500),
            [0.0, -0.0, 1e-320, -1e-320, 709.7, -745.1, -800.0, 800.0, np.log(2) / 2],
        ]
    )
    lo, hi = bounds.exp_enclosure(x)
    with mpmath.workdps(60):
        for i in range(len(x)):
            e = mpmath.exp(mpmath.mpf(x[i]))  # mpf of a double is exact
            assert mpmath.mpf(lo[i]) <= e <= mpmath.mpf(hi[i]), x[i]
            if -700 < x[i] < 700:
                assert (hi[i] - lo[i]) / float(e) < 1e-13
    # as an interval op: monotone ends
    a = (np.array([-1.0, 0.5]), np.array([2.0, 0.5]))
    elo, ehi = bounds.iv_exp(a)
    assert elo[0] <= np.exp(-1.0) <= ehi[0] and elo[1] <= np.exp(0.5) <= ehi[1]
    assert ehi[0] >= np.exp(2.0)


def test_float_environment_holds():
    bounds.check_float_environment()


def test_an_op_without_a_rule_is_refused():
    x = ca.SX.sym("x")
    with pytest.raises(ValueError, match="OP_SIN"):
        bounds.Program(ca.Function("f", [x], [ca.sin(x)]))


def test_program_encloses_casadi_at_points_inside_boxes(cfg, comp):
    """The whole composed law over small random boxes contains CasADi's value at points."""
    rng = np.random.default_rng(SEED)
    reg = bounds.region(cfg, RHO)
    lo0, hi0 = np.array(reg.lo), np.array(reg.hi)
    n = 60
    c = lo0 + (hi0 - lo0) * rng.random((n, len(lo0)))
    w = (hi0 - lo0) * 10.0 ** rng.uniform(-6, -2, (n, len(lo0)))
    lo, hi = np.maximum(c - w, lo0), np.minimum(c + w, hi0)
    names = ("alpha1", "alpha2", "v", "u", "x3")
    f = comp.function(names)
    prog = bounds.Program(f)
    k = comp.k[None, :]
    ((elo, ehi),) = prog.run([(lo, hi), (k, k)])
    for _ in range(20):
        p = _inside(rng, lo, hi)
        val = np.asarray(f.map(n)(p.T, comp.k)).T
        ok = np.isfinite(val)
        scale = np.abs(val) * SAMPLE_SLACK + 1e-12
        assert np.all(~ok | ((elo - scale <= val) & (val <= ehi + scale)))


# ---------------------------------------------------------------------------------------------
# The change to error coordinates is an identity on the set.


def _sample(cfg, reg, n, seed, k=None):
    """Points of the region (corner-biased), states built with the derivation's own alpha1 and
    alpha2 (not the composed graph): returns vars (n, 17) and x (n, 3)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(reg.lo), np.array(reg.hi)
    v = lo + (hi - lo) * rng.beta(0.3, 0.3, (n, len(lo)))
    law = derive(cfg)
    k = np.asarray(kernel_params(cfg)) if k is None else k
    yd, W1, W2 = v[:, 3:7].T, v[:, 7:12].T, v[:, 12:17].T
    x = np.zeros((n, 3))
    x[:, 0] = v[:, 3] + v[:, 0]
    a1 = np.asarray(law.term_function("alpha1").map(n)(x.T, yd, W1, W2, k)).ravel()
    x[:, 1] = a1 + v[:, 1]
    a2 = np.asarray(law.term_function("alpha2").map(n)(x.T, yd, W1, W2, k)).ravel()
    x[:, 2] = a2 + v[:, 2]
    if reg.state_bounds:
        keep = np.all(np.abs(x) <= np.asarray(cfg.kc), axis=1)
        v, x = v[keep], x[keep]
    return v, x


def _kernel(cfg, v, x, k=None):
    """The kernel Function the C is printed from, at the points: u and z."""
    k = np.asarray(kernel_params(cfg)) if k is None else k
    n = len(v)
    u, z, _, _ = kernel_function(cfg).map(n)(x.T, v[:, 3:7].T, v[:, 7:12].T, v[:, 12:17].T, k)
    return np.asarray(u).ravel(), np.asarray(z).T


def test_composed_law_equals_the_kernel(cfg, comp):
    reg = bounds.region(cfg, RHO)
    v, x = _sample(cfg, reg, 3000, SEED)
    u, z = _kernel(cfg, v, x)
    for i in range(3):
        np.testing.assert_allclose(z[:, i], v[:, i], rtol=1e-9, atol=1e-12 * cfg.kc[i])
    f = comp.function(("u", "x1", "x2", "x3"))
    out = np.asarray(f.map(len(v))(v.T, comp.k)).T
    np.testing.assert_allclose(out[:, 1:], x, rtol=1e-12, atol=1e-12)
    ok = np.isfinite(u)
    assert ok.mean() > 0.5  # most of S is defined; the rest has x3 beyond the supply
    assert np.array_equal(ok, np.isfinite(out[:, 0]))
    np.testing.assert_allclose(out[ok, 0], u[ok], rtol=1e-9, atol=1e-9 * np.abs(u[ok]).max())
    # y_d itself drops out once z1 is a coordinate: the override caught every z node
    assert 3 not in comp.depends["u"] and 3 not in comp.depends["alpha2"]


def test_checked_values_are_found_in_the_graph(comp):
    kinds = [c.kind for c in comp.checked]
    assert kinds.count("sqrt argument") == 1
    exprs = {c.expression for c in comp.checked}
    for i in (1, 2, 3):
        assert f"(kb{i}_sq-sq(z{i}))" in exprs
    assert "g" in exprs
    # every OP_DIV divisor / OP_INV / OP_SQRT argument of the kernel graph is covered
    n_ops = sum(comp.census.get(n, 0) for n in ("OP_DIV", "OP_INV", "OP_SQRT"))
    assert sum(c.uses for c in comp.checked) == n_ops


# ---------------------------------------------------------------------------------------------
# The proven bounds against thousands of seeded points of the same sets.


def test_weight_box_is_the_forward_invariant_one(cfg):
    w1, w2 = bounds.weight_box(cfg, RHO)
    kb, tau = cfg.controller.kb, cfg.controller.tau
    for w, w0, i in ((w1, cfg.initial.W1, 0), (w2, cfg.initial.W2, 1)):
        cap = RHO / ((1 - RHO**2) * kb[i + 1]) / tau[i]  # sup|xi_{i+2}| / tau_i
        np.testing.assert_allclose(w, np.maximum(np.abs(w0), cap), rtol=1e-15)
    assert all(np.isinf(bounds.weight_box(cfg, 1.0)[0]))


@pytest.mark.slow
def test_proof_brackets_are_ordered_and_name_their_sets(proof):
    assert {b.set_name for b in proof.bounds} == {"S(0.95)", "S(0.95) & K"}
    for b in proof.bounds:
        assert b.set_description and b.seconds >= 0
        if not np.isnan(b.lower_found):
            assert 0 <= b.lower_found <= b.upper_proven
            assert b.boxes > 0
    assert proof.bound("sup|alpha1|", "S(0.95)").symbol == "B1"
    assert proof.bound("sup|alpha2|", "S(0.95)").symbol == "B2"
    assert "OP_EXP" in dict(proof.kernel_ops)


@pytest.mark.slow
def test_alpha1_matches_its_closed_form(cfg, proof):
    b = proof.bound("sup|alpha1|", "S(0.95)")
    closed = cfg.reference.bounds[1] + cfg.controller.c[0] * RHO * cfg.controller.kb[0]
    assert b.lower_found <= closed * (1 + 1e-15) and b.upper_proven >= closed * (1 - 1e-15)
    assert b.upper_proven - b.lower_found <= 1e-12 * closed


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, set_name",
    [("alpha1", "S(0.95)"), ("alpha2", "S(0.95)"), ("alpha2", "S(0.95) & K"), ("u", "S(0.95) & K")],
)
def test_proven_sup_encloses_sampled_values(cfg, proof, name, set_name):
    b = proof.bound(f"sup|{name}|", set_name)
    reg = next(r for r in proof.regions if r.name == set_name)
    v, x = _sample(cfg, reg, 40_000, SEED + 1)
    assert len(v) > 1000
    if name == "u":
        val = _kernel(cfg, v, x)[0]
    else:
        law = derive(cfg)
        f = law.term_function(name).map(len(v))
        val = np.asarray(
            f(x.T, v[:, 3:7].T, v[:, 7:12].T, v[:, 12:17].T, np.asarray(kernel_params(cfg)))
        ).ravel()
    assert np.all(np.isfinite(val))
    top = np.abs(val).max()
    assert top <= b.upper_proven * (1 + SAMPLE_SLACK)
    assert b.lower_found <= b.upper_proven
    # the samples come within reach of the bound (it is not vacuous)
    assert top >= 0.5 * b.upper_proven


@pytest.mark.slow
def test_a_planted_wrong_gain_breaks_the_proven_bounds(cfg, proof):
    """c1 scaled by 3 in the parameters the points are evaluated with (not those proven)."""
    k = np.asarray(kernel_params(cfg), dtype=float)
    wrong = k.copy()
    wrong[KERNEL_PARAM_NAMES.index("c1")] *= 3
    law = derive(cfg)
    reg = bounds.region(cfg, RHO)
    v, x = _sample(cfg, reg, 5000, SEED + 2)
    f = law.term_function("alpha1").map(len(v))
    args = (x.T, v[:, 3:7].T, v[:, 7:12].T, v[:, 12:17].T)
    true = np.abs(np.asarray(f(*args, k))).max()
    bad = np.abs(np.asarray(f(*args, wrong))).max()
    b1 = proof.bound("sup|alpha1|", "S(0.95)").upper_proven
    assert true <= b1 * (1 + SAMPLE_SLACK) < bad
    # and on S & K, the kernel's u with the wrong gain leaves the bound proven for the right one
    reg_k = bounds.region(cfg, RHO, state_bounds=True)
    v, x = _sample(cfg, reg_k, 40_000, SEED + 3)
    u_true, u_bad = _kernel(cfg, v, x)[0], _kernel(cfg, v, x, wrong)[0]
    bu = proof.bound("sup|u|", "S(0.95) & K").upper_proven
    assert np.abs(u_true).max() <= bu * (1 + SAMPLE_SLACK) < np.nanmax(np.abs(u_bad))


# ---------------------------------------------------------------------------------------------
# Away from zero: holds inside, fails where it must.


def _by_expr(rows, expr):
    return next(r for r in rows if r.expression == expr)


def test_denominators_hold_on_the_barrier_set_and_fail_at_its_edge(cfg, comp):
    inside = bounds.check_nonzero(cfg, RHO, seconds=2.0, comp=comp)
    edge = bounds.check_nonzero(cfg, 1.0, seconds=2.0, comp=comp)
    for i in (1, 2, 3):
        expr = f"(kb{i}_sq-sq(z{i}))"
        assert _by_expr(inside, expr).holds is True
        assert _by_expr(inside, expr).lower_proven > 0
        row = _by_expr(edge, expr)
        assert row.holds is False  # z_i = kb_i is in S(1): the denominator reaches zero
        assert abs(row.witness[i - 1]) == cfg.controller.kb[i - 1]


@pytest.mark.slow
def test_sqrt_argument_holds_with_k_and_fails_past_the_supply(cfg, comp, proof):
    sk = [r for r in proof.nonzero if r.set_name == "S(0.95) & K"]
    assert all(r.holds is True for r in sk)
    # without the state bounds x3 = alpha2 + z3 passes the supply: g is undefined there
    s = [r for r in proof.nonzero if r.set_name == "S(0.95)" and r.kind == "sqrt argument"]
    assert s[0].holds is False and s[0].lowest_found < 0
    assert np.isnan(proof.bound("sup|u|", "S(0.95)").lower_found)
    # State bounds past the supply (x3) and wide enough in x2 to admit the large alpha2 let the
    # argument reach zero inside K as well. (kc3 alone past the supply does not: with
    # |x2| <= kc2, |alpha2| < 480 keeps x3 = alpha2 + z3 below the supply; the proof says so.)
    beyond = dataclasses.replace(cfg, kc=(cfg.kc[0], 10.0, 1.5 * cfg.plant.x3_of_supply))
    rows = bounds.check_nonzero(beyond, RHO, state_bounds=True, seconds=2.0)
    assert next(r for r in rows if r.kind == "sqrt argument").holds is False
    only_x3 = dataclasses.replace(cfg, kc=(*cfg.kc[:2], 1.5 * cfg.plant.x3_of_supply))
    rows = bounds.check_nonzero(only_x3, RHO, state_bounds=True, seconds=2.0)
    assert next(r for r in rows if r.kind == "sqrt argument").holds is True


@pytest.mark.slow
def test_theorem_requirement_is_judged_with_the_proven_bounds(cfg, proof):
    t = {row.state: row for row in proof.theorem}
    assert t[1].holds is True  # kc1 = kb1 + A0 by construction
    # kc2 = kb2 = 40 deg/s leaves no room for B1 = A1 + c1 rho kb1 > 0; likewise x3
    assert t[2].holds is False and t[3].holds is False
    assert t[2].bound_lower == proof.bound("sup|alpha1|", "S(0.95)").lower_found


# ---------------------------------------------------------------------------------------------
# Bad input.


def test_bad_parameters_are_refused(cfg, comp):
    with pytest.raises(ValueError, match="rho"):
        bounds.region(cfg, 0.0)
    with pytest.raises(ValueError, match="rho"):
        bounds.prove(cfg, rho=1.5)
    with pytest.raises(ValueError, match="seconds"):
        bounds.prove(cfg, seconds=-1.0)
    reg = bounds.region(cfg, RHO)
    with pytest.raises(ValueError, match="sense"):
        bounds.search(comp, reg, "u", 0)
    with pytest.raises(ValueError, match="target"):
        bounds.search(comp, reg, "w", 1)


@pytest.mark.slow
def test_command_line_prints_the_table(capsys):
    paper = str(REPO / "configs" / "paper.toml")
    assert bounds.main(["--config", paper, "--seconds", "3"]) == 0
    assert "sup|u|" in capsys.readouterr().out
    assert bounds.main(["--config", paper, "--rho", "2"]) == 2


@pytest.mark.parametrize("barrier", ["quadratic", "normalised"])
def test_weight_box_follows_the_barrier(cfg, barrier):
    """sup|xi| on |z| <= rho kb is rho kb for xi = z and rho/kb for xi = z/kb^2; with initial
    weights 0 the box is exactly that over tau."""
    zero = dataclasses.replace(
        cfg,
        controller=dataclasses.replace(cfg.controller, barrier=barrier),
        initial=dataclasses.replace(cfg.initial, W1=(0.0,) * 5, W2=(0.0,) * 5),
    )
    w1, w2 = bounds.weight_box(zero, RHO)
    kb, tau = cfg.controller.kb, cfg.controller.tau
    for w, i in ((w1, 0), (w2, 1)):
        x = RHO * kb[i + 1] if barrier == "quadratic" else RHO / kb[i + 1]
        np.testing.assert_allclose(w, x / tau[i], rtol=1e-15)
