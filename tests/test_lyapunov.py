"""The Lyapunov argument, checked pointwise along the true closed loop (verify.lyapunov)."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.backstepping import DERIVED, PRINTED, Form
from verify import lyapunov, points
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
