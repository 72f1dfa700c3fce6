"""The compiled controller, back to back with CasADi and the independent SymPy reference."""

from __future__ import annotations

import numpy as np
import pytest

from verify import kernel, points
from verify import tolerances as tol

N = 10_000
PREFIXES = {"log": "ehs_ctrl_", "quadratic": "ehs_ctrl_quad_"}


@pytest.fixture(scope="module")
def pts(cfg):
    return points.sample(cfg, N, seed=7)


@pytest.fixture(scope="module", params=sorted(PREFIXES))
def evaluated(request, cfg, clib, pts):
    barrier = request.param
    ffi, lib = clib
    return (
        barrier,
        kernel.evaluate_c(ffi, lib, PREFIXES[barrier], cfg, pts),
        kernel.evaluate_casadi(cfg, pts, barrier),
        kernel.evaluate_reference(cfg, pts, barrier),
    )


def test_points_are_inside_the_barriers(cfg, pts):
    assert len(pts) == N
    ref = kernel.evaluate_reference(cfg, pts)
    assert np.all(np.abs(ref["z"]) < tol.BARRIER_FILL * np.asarray(cfg.controller.kb) * (1 + 1e-9))
    # and they spread over the barrier set, not just its centre
    assert np.all(np.abs(ref["z"]).max(axis=0) > 0.9 * np.asarray(cfg.controller.kb))


def test_every_point_steps_ok(evaluated):
    _, c, _, _ = evaluated
    assert np.all(c["status"] == 0)


@pytest.mark.parametrize("output", kernel.OUTPUTS)
def test_c_matches_casadi(evaluated, output):
    _, c, cas, _ = evaluated
    assert tol.normwise_error(c[output], cas[output]) <= tol.C_VS_CASADI


@pytest.mark.parametrize("output", kernel.OUTPUTS)
def test_c_matches_independent_reference(evaluated, output):
    _, c, _, ref = evaluated
    assert tol.normwise_error(c[output], ref[output]) <= tol.C_VS_REFERENCE


def test_float_build_error_is_bounded(cfg, clib, pts):
    ffi, lib = clib
    p32 = kernel.as_float32(pts)
    c64 = kernel.evaluate_c(ffi, lib, "ehs_ctrl_", cfg, p32)
    c32 = kernel.evaluate_c(ffi, lib, "ehs_ctrl_f32_", cfg, p32)
    assert np.all(c32["status"] == 0)
    errors = {o: tol.normwise_error(c32[o], c64[o]) for o in kernel.OUTPUTS}
    assert max(errors.values()) <= tol.F32_VS_DOUBLE, errors
    # It really is a float computation: not bit-identical to double.
    assert errors["u"] > 0


def test_a_perturbed_law_is_caught(cfg, clib, pts):
    """The comparison can fail: a 1e-9 change of one gain shows up against the reference."""
    ffi, lib = clib
    import dataclasses

    ct = dataclasses.replace(
        cfg.controller,
        c=(cfg.controller.c[0], cfg.controller.c[1], cfg.controller.c[2] * (1 + 1e-9)),
    )
    perturbed = dataclasses.replace(cfg, controller=ct)
    c = kernel.evaluate_c(ffi, lib, "ehs_ctrl_", perturbed, pts)
    ref = kernel.evaluate_reference(cfg, pts)
    assert tol.normwise_error(c["u"], ref["u"]) > tol.C_VS_REFERENCE
