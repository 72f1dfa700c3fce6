"""The verification report's checks, each shown to pass on the default scenario and to fail
when what it guards is broken."""

from __future__ import annotations

import numpy as np
import pytest

from verify import constraints, lyapunov, report, simulate
from verify import tolerances as tol

# closed loops of a second and the Lyapunov analysis: seconds each
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def continuous(cfg, clib):
    ffi, lib = clib
    return simulate.closed_loop(ffi, lib, cfg, duration=1.0, continuous=True)


def test_continuous_control_keeps_the_constraints(cfg, continuous):
    held, margin = constraints.constraints_held(cfg, continuous)
    assert held and margin > 0


def test_lyapunov_along_the_compiled_controller(cfg, clib, continuous):
    ffi, lib = clib
    A = lyapunov.analyse(ffi, lib, cfg, continuous)
    scale = np.abs(A.Vdot).max()
    assert np.all(A.unsaturated)
    assert np.abs(A.identity).max() <= tol.LYAPUNOV_IDENTITY * scale
    assert A.margin37.min() >= -tol.LYAPUNOV_MARGIN * scale
    assert A.margin42.min() >= -tol.LYAPUNOV_MARGIN * max(scale, A.b)
    assert A.a == pytest.approx(min(2 * min(cfg.controller.c), 2.3 * 1.5, 2.6 * 1.7))
    # a sanity bound on the fit: the residual of phi1 stays within the scale of the weights
    assert A.eps_bar[0] < np.abs(lyapunov.ideal_weights(cfg, continuous)[0]).max() * 10


def test_lyapunov_check_fails_for_a_wrong_law(cfg, clib):
    """The compiled controller run with c3 off by 1 % (a wrong u): the certificate, which
    judges the u the controller applied, no longer matches the derivation."""
    ffi, lib = clib
    c = simulate.new_controller(ffi, lib, cfg)
    c.k[getattr(lib, f"{simulate.prefix_of(lib).upper()}K_C3")] *= 1.01
    tr = simulate.closed_loop(ffi, lib, cfg, duration=0.2, continuous=True, controller=c)
    A = lyapunov.analyse(ffi, lib, cfg, tr)
    assert np.abs(A.identity).max() > 10 * tol.LYAPUNOV_IDENTITY * np.abs(A.Vdot).max()


def test_ultimate_bound_is_reported_vacuous_when_it_is(cfg, clib, continuous):
    ffi, lib = clib
    A = lyapunov.analyse(ffi, lib, cfg, continuous)
    assert A.vacuous == (A.z1_bound_final >= A.kb1 * (1 - 1e-12))
    assert A.z1_bound_final <= A.kb1
    assert np.all(np.abs(continuous.z[:, 0]) <= A.z1_bound_t * (1 + 1e-12))


def test_constraint_check_fails_when_the_loop_breaks(cfg, clib):
    ffi, lib = clib
    c = constraints.with_plant_step(constraints.with_controller(cfg, Ts=5e-4))
    held, margin = constraints.constraints_held(c, simulate.closed_loop(ffi, lib, c, duration=1.0))
    assert not held and margin < 0


def test_independent_integrator_agrees(cfg, clib):
    ffi, lib = clib
    err, t, x = report.cross_check(ffi, lib, cfg, 0.2)
    assert err <= tol.INTEGRATOR_CROSS_CHECK
    assert len(t) == round(0.2 / cfg.controller.Ts) and np.all(np.isfinite(x))
