"""The Lyapunov argument, checked pointwise along the true closed loop (verify.lyapunov)."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.backstepping import DERIVED, PRINTED, Form
from verify import constants, lyapunov, points, simulate
from verify import tolerances as tol

BARRIERS = ["log", "quadratic"]
MISPRINTS = {
    "xi_sign": Form(xi_sign=-1),
    "W_instead_of_dW": Form(weights_by_rate=False),
    "no_yd3_term": Form(top_reference=False),
}


@pytest.fixture(scope="module", params=BARRIERS)
def sampled(request, cfg):
    return request.param, points.sample(cfg, 2000, seed=5, barrier=request.param)


def test_inequality_37_holds_for_the_derived_law(cfg, sampled):
    barrier, pts = sampled
    vdot, margin, _ = lyapunov.margins(cfg, pts, barrier, DERIVED, t=0.3)
    assert np.all(margin >= 0), margin.min()
    assert np.any(vdot > 0) or np.any(vdot < 0)  # a real, non-trivial dV/dt


def test_dV_dt_equals_the_derivations_prediction(cfg, sampled):
    barrier, pts = sampled
    vdot, _, identity = lyapunov.margins(cfg, pts, barrier, DERIVED, t=0.3)
    assert np.abs(identity).max() <= tol.LYAPUNOV_IDENTITY * np.abs(vdot).max()


@pytest.mark.parametrize("misprint", sorted(MISPRINTS))
def test_each_misprint_of_34_breaks_the_identity(cfg, sampled, misprint):
    barrier, pts = sampled
    vdot, _, identity = lyapunov.margins(cfg, pts, barrier, MISPRINTS[misprint])
    assert np.abs(identity).max() > 100 * tol.LYAPUNOV_IDENTITY * np.abs(vdot).max()


def test_printed_law_violates_37_without_the_barrier(cfg):
    """With quadratic V the sign error of Xi makes dV/dt exceed the bound (37) outright."""
    pts = points.sample(cfg, 2000, seed=6, barrier="quadratic")
    _, margin, _ = lyapunov.margins(cfg, pts, "quadratic", PRINTED)
    assert np.mean(margin < 0) > 0.1


def test_37_holds_for_any_ideal_weights(cfg, sampled):
    """(37) follows from the identity by Young's inequality for ANY W*, so its margin is no
    evidence of its own (lyapunov.IMPLIED_BY_IDENTITY): wild W* leave it, and the identity,
    intact."""
    barrier, pts = sampled
    rng = np.random.default_rng(9)
    r1, r2 = len(cfg.rbf1.centres), len(cfg.rbf2.centres)
    for scale in (1.0, 1e3, 1e6):
        W_star = (scale * rng.standard_normal(r1), scale * rng.standard_normal(r2))
        vdot, margin, identity = lyapunov.margins(cfg, pts, barrier, DERIVED, 0.3, W_star)
        assert np.all(margin >= -tol.LYAPUNOV_MARGIN * np.abs(vdot).max())
        assert np.abs(identity).max() <= tol.LYAPUNOV_IDENTITY * np.abs(vdot).max()
    assert "Young" in lyapunov.IMPLIED_BY_IDENTITY


@pytest.fixture(scope="module")
def short_run(cfg, clib):
    ffi, lib = clib
    run = simulate.closed_loop(ffi, lib, cfg, duration=0.3, continuous=True)
    consts = constants.compute(cfg, lyapunov.ideal_weights(cfg, run), node_counts=())
    return run, consts


@pytest.mark.parametrize("weights", lyapunov.WEIGHTS)
def test_analyse_uses_the_constants_of_the_chosen_weights(cfg, clib, short_run, weights):
    ffi, lib = clib
    run, consts = short_run
    A = lyapunov.analyse(ffi, lib, cfg, run, weights=weights, consts=consts)
    c = consts.choices[weights]
    assert A.weights == weights and A.constants is consts
    np.testing.assert_array_equal(A.W1s, c.W1)
    assert (A.a, A.b, A.eps_bar, A.d_bar) == (c.a, c.b, c.eps_bar, c.d_bar)
    # the box contains every visited state, so its proven sup bounds the visited one
    assert A.eps_bar_visited[0] <= A.eps_bar[0] and A.eps_bar_visited[1] <= A.eps_bar[1]
    scale = np.abs(A.Vdot).max()
    assert np.abs(A.identity).max() <= tol.LYAPUNOV_IDENTITY * scale
    assert A.margin42.min() >= -tol.LYAPUNOV_MARGIN * max(scale, A.b)
    assert A.vacuous and A.z1_bound_final == pytest.approx(A.kb1, rel=1e-15)


def test_analyse_refuses_unknown_choices(cfg, clib, short_run):
    ffi, lib = clib
    run, consts = short_run
    with pytest.raises(ValueError, match="weights"):
        lyapunov.analyse(ffi, lib, cfg, run, weights="best", consts=consts)
    with pytest.raises(ValueError, match="barrier"):
        lyapunov.analyse(ffi, lib, cfg, run, barrier="cubic", consts=consts)
