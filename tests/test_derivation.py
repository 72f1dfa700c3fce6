"""Properties of the CasADi derivation that do not rely on comparing it with itself."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen import backstepping
from codegen.parameters import kernel_params
from verify import points, reference


@pytest.fixture(scope="module")
def law(cfg):
    return backstepping.derive(cfg)


def _term(law, name, cfg, pt):
    f = law.term_function(name)
    return float(f(pt["x"], pt["yd"], pt["W1"], pt["W2"], kernel_params(cfg)))


def test_known_rate_of_alpha2_is_its_derivative_along_the_nominal_flow(cfg, law):
    """[d alpha2/dt]_known is complete: a central difference of alpha2 along x1' = x2,
    x2' = x3, W1' = its law, y_d^(k)' = y_d^(k+1) gives the same number. The test has the power
    to see the terms the paper drops: (d alpha2/d y_d'') y_d''' and (d alpha2/d W1) dW1/dt are
    each far above the tolerance at these points."""
    h, rtol = 1e-8, 1e-8  # the central difference itself is good to ~1e-10 here
    share_yd3, share_W1 = [], []
    for seed in range(100, 105):
        p = points.sample(cfg, 1, seed=seed)
        pt = {"x": p.x[0], "yd": p.yd[0], "W1": p.W1[0], "W2": p.W2[0]}
        dW1 = reference.controller(cfg, p.x, p.yd, p.W1, p.W2)["dW1"][0]
        flow = {
            "x": np.array([pt["x"][1], pt["x"][2], 0.0]),
            "yd": np.append(pt["yd"][1:], 0.0),  # alpha2 must not read yd''' (its rate is unknown)
            "W1": dW1,
            "W2": np.zeros_like(pt["W2"]),
        }
        ahead = {k: v + h * flow[k] for k, v in pt.items()}
        behind = {k: v - h * flow[k] for k, v in pt.items()}
        rate = (_term(law, "alpha2", cfg, ahead) - _term(law, "alpha2", cfg, behind)) / (2 * h)
        known = _term(law, "dalpha2_known", cfg, pt)
        assert known == pytest.approx(rate, rel=rtol), seed
        share_yd3.append(abs(_term(law, "dalpha2_dyd2", cfg, pt) * pt["yd"][3] / known))
        dW = law.term_function("dalpha2_dW1")(
            pt["x"], pt["yd"], pt["W1"], pt["W2"], kernel_params(cfg)
        )
        share_W1.append(abs(float((np.asarray(dW) @ dW1).item()) / known))
    assert min(share_yd3) > 100 * rtol and max(share_W1) > 100 * rtol, (share_yd3, share_W1)


def test_partials_of_alpha2_come_from_the_graph(cfg, law):
    """alpha2 reads x1, x2, W1, y_d, y_d', y_d'' (each has its partial in Xi) but neither x3
    nor y_d''' (whose rates are unknown)."""
    alpha2 = law.terms["alpha2"]
    assert not ca.depends_on(alpha2, law.x[2])
    assert not ca.depends_on(alpha2, law.yd[3])
    # y_d'' is read through d alpha1/dt: the paper's Xi drops the term it brings.
    for symbol in (law.x[0], law.x[1], law.weights[0], law.yd[0], law.yd[1], law.yd[2]):
        assert ca.depends_on(alpha2, symbol)


def test_u_solves_its_implicit_equation(cfg, law):
    """u = v / g(x3, u): g is evaluated at sign(u) and g(x3, sign(u)) * u == v."""
    p = points.sample(cfg, 2000, seed=11)
    r = reference.controller(cfg, p.x, p.yd, p.W1, p.W2)
    f = law.function().map(len(p))
    u = np.asarray(f(p.x.T, p.yd.T, p.W1.T, p.W2.T, np.asarray(kernel_params(cfg)))[0]).ravel()
    pl = cfg.plant
    s = np.where(u >= 0, 1.0, -1.0)
    g = (
        4
        * pl.Dm
        * pl.beta_e
        * pl.kt
        / (pl.J * pl.Vt)
        * np.sqrt(pl.Ps - s * pl.J * p.x[:, 2] / pl.Dm)
    )
    np.testing.assert_allclose(g * u, r["v"], rtol=1e-12, atol=1e-12 * np.abs(r["v"]).max())
    assert (u > 0).any() and (u < 0).any()  # both branches of sign(u) were exercised


def test_barrier_choice_changes_the_law_but_not_z1(cfg):
    """Log and quadratic come from the same loop with another barrier slot: z1 = x1 - y_d is
    the same, u is not."""
    pts = points.sample(cfg, 50, seed=12)
    k = np.asarray(kernel_params(cfg))
    out = {}
    for barrier in ("log", "quadratic"):
        f = backstepping.derive(cfg, barrier).function().map(len(pts))
        u, z, _, _ = f(pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, k)
        out[barrier] = (np.asarray(u).ravel(), np.asarray(z))
    np.testing.assert_array_equal(out["log"][1][0], out["quadratic"][1][0])
    assert np.all(out["log"][0] != out["quadratic"][0])
    with pytest.raises(ValueError, match="barrier"):
        backstepping.derive(cfg, "cubic")


PARTIALS = [
    "dalpha2_dx1",
    "dalpha2_dx2",
    "dalpha2_dyd0",
    "dalpha2_dyd1",
    "dalpha2_dyd2",
    "dalpha2_known",
    "alpha2",
    "Xi",
]


@pytest.mark.parametrize("name", PARTIALS)
def test_each_partial_of_alpha2_matches_the_independent_derivation(cfg, law, name):
    """CasADi AD against sympy.diff (verify/reference.py) for every d alpha2 / d . term."""
    from verify import tolerances as tol

    p = points.sample(cfg, 500, seed=31)
    ref = reference.controller(cfg, p.x, p.yd, p.W1, p.W2)[name]
    f = law.term_function(name).map(len(p))
    got = np.asarray(f(p.x.T, p.yd.T, p.W1.T, p.W2.T, np.asarray(kernel_params(cfg)))).ravel()
    assert tol.normwise_error(got, np.broadcast_to(ref, got.shape)) <= tol.C_VS_REFERENCE
