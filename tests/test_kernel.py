"""The compiled controller, back to back with CasADi and the independent SymPy reference."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import build_params
from verify import kernel, points
from verify import tolerances as tol

N = 10_000


@pytest.fixture(scope="module")
def pts(cfg):
    return points.sample(cfg, N, seed=7)


@pytest.fixture(scope="module", params=build_params(lambda b: b.real == "double"))
def evaluated(request, cfg, compiled, pts):
    """Each double build of the manifest (the product and the comparison), by its barrier."""
    b = request.param
    ffi, lib = compiled.ffi, compiled.lib
    return (
        b,
        kernel.evaluate_c(ffi, lib, b.prefix, cfg, pts),
        kernel.evaluate_casadi(cfg, pts, b.barrier),
        kernel.evaluate_reference(cfg, pts, b.barrier),
    )


def ok(lib, b) -> int:
    """The build's OK status, as compiled."""
    return getattr(lib, f"{b.macro}OK")


def test_points_are_inside_the_barriers(cfg, pts):
    assert len(pts) == N
    ref = kernel.evaluate_reference(cfg, pts)
    assert np.all(np.abs(ref["z"]) < tol.BARRIER_FILL * np.asarray(cfg.controller.kb) * (1 + 1e-9))
    # and they spread over the barrier set, not just its centre
    assert np.all(np.abs(ref["z"]).max(axis=0) > 0.9 * np.asarray(cfg.controller.kb))


def test_every_point_steps_ok(evaluated, compiled):
    b, c, _, _ = evaluated
    assert np.all(c["status"] == ok(compiled.lib, b))


@pytest.mark.parametrize("output", kernel.OUTPUTS)
def test_c_matches_casadi(evaluated, output):
    _, c, cas, _ = evaluated
    assert tol.normwise_error(c[output], cas[output]) <= tol.C_VS_CASADI


@pytest.mark.parametrize("output", kernel.OUTPUTS)
def test_c_matches_independent_reference(evaluated, output):
    _, c, _, ref = evaluated
    assert tol.normwise_error(c[output], ref[output]) <= tol.C_VS_REFERENCE


def test_float_build_error_is_bounded(cfg, compiled, pts):
    ffi, lib, m = compiled
    p32 = kernel.as_float32(pts)
    c64 = kernel.evaluate_c(ffi, lib, m.build("log").prefix, cfg, p32)
    c32 = kernel.evaluate_c(ffi, lib, m.build("f32").prefix, cfg, p32)
    assert np.all(c32["status"] == ok(lib, m.build("f32")))
    errors = {o: tol.normwise_error(c32[o], c64[o]) for o in kernel.OUTPUTS}
    assert max(errors.values()) <= tol.F32_VS_DOUBLE, errors
    # It really is a float computation: not bit-identical to double.
    assert errors["u"] > 0


def test_a_perturbed_law_is_caught(cfg, compiled, pts):
    """The comparison can fail: a 1e-9 change of one gain shows up against the reference."""
    ffi, lib, m = compiled
    import dataclasses

    ct = dataclasses.replace(
        cfg.controller,
        c=(cfg.controller.c[0], cfg.controller.c[1], cfg.controller.c[2] * (1 + 1e-9)),
    )
    perturbed = dataclasses.replace(cfg, controller=ct)
    c = kernel.evaluate_c(ffi, lib, m.build("log").prefix, perturbed, pts)
    ref = kernel.evaluate_reference(cfg, pts)
    assert tol.normwise_error(c["u"], ref["u"]) > tol.C_VS_REFERENCE
