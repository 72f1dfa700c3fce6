"""The default scenario's 10 s sampled-data closed loop, simulated in C in one call."""

from __future__ import annotations

import numpy as np
import pytest

from verify import simulate
from verify import tolerances as tol


@pytest.fixture(scope="module")
def run(cfg, clib):
    ffi, lib = clib
    return simulate.closed_loop(ffi, lib, cfg)


def test_runs_the_whole_scenario_without_a_fault(cfg, compiled, run):
    assert len(run.t) == round(cfg.simulation.duration / cfg.controller.Ts)
    assert run.faults == np.sum(run.status < 0) == 0
    # the valve saturates only in the initial transient (the first two samples here, the
    # errors z(0) being large at 20 kHz), never after it
    names = simulate.status_names(compiled.lib, compiled.manifest.build("log").prefix)
    assert {names[s] for s in run.status[run.t <= 1e-3]} <= {"OK", "SATURATED"}
    assert {names[s] for s in run.status[run.t > 1e-3]} == {"OK"}
    assert np.all(np.isfinite(run.x)) and np.all(np.isfinite(run.u))


def test_states_stay_inside_their_bounds(cfg, run):
    rx, _ = run.ratios(cfg.kc, cfg.controller.kb)
    assert np.all(rx < 1.0), rx


def test_errors_stay_inside_their_barriers(cfg, run):
    _, rz = run.ratios(cfg.kc, cfg.controller.kb)
    assert np.all(rz < 1.0), rz


def test_tracks_the_reference(cfg, run):
    """After the first second, |z1| stays well inside kb1 (Theorem 1, property 2)."""
    late = run.t > 1.0
    assert np.abs(run.z[late, 0]).max() < 0.1 * cfg.controller.kb[0]


def test_weights_obey_the_leakage_bound(cfg, run):
    """From dW/dt = sigma^-1 (xi S - tau W): |W(t)| <= max(|W(0)|, sup |xi S| / tau), also for
    the Euler step as Ts tau / sigma < 1. xi and S are recomputed here from the logged states."""
    ct = cfg.controller
    kb = np.asarray(ct.kb)
    xi = run.z / (kb**2 - run.z**2)
    x2, x3 = run.x[:, 1], run.x[:, 2]
    S1 = np.exp(-((x2[:, None] - np.asarray(cfg.rbf1.centres)) ** 2) / cfg.rbf1.width**2)
    c2 = np.asarray(cfg.rbf2.centres)
    w2, w3 = cfg.rbf2.widths
    S2 = np.exp(-((x2[:, None] - c2[:, 0]) ** 2) / w2**2 - (x3[:, None] - c2[:, 1]) ** 2 / w3**2)
    for W, s, x, tau in ((run.W1, S1, xi[:, 1], ct.tau[0]), (run.W2, S2, xi[:, 2], ct.tau[1])):
        assert np.all(np.isfinite(W))
        bound = max(np.linalg.norm(W[0]), np.max(np.linalg.norm(x[:, None] * s, axis=1)) / tau)
        assert np.linalg.norm(W, axis=1).max() <= bound * (1 + 1e-12)


def test_two_half_runs_equal_one_full_run(cfg, clib):
    """Under the default implementation model (one sample of delay): the voltage still held
    at the end of the first half is carried into the second."""
    assert cfg.implementation.delay > 0
    ffi, lib = clib
    full = simulate.closed_loop(ffi, lib, cfg, duration=0.2)
    c = simulate.new_controller(ffi, lib, cfg)
    first = simulate.closed_loop(ffi, lib, cfg, duration=0.1, controller=c)
    n = len(first.t)
    second = simulate.closed_loop(
        ffi, lib, cfg, duration=0.1, controller=c, x0=first.x_end, start=n, u_held=first.u_held
    )
    np.testing.assert_array_equal(second.x, full.x[n:])
    np.testing.assert_array_equal(second.u, full.u[n:])
    np.testing.assert_array_equal(second.W1, full.W1[n:])
    np.testing.assert_array_equal(second.x_end, full.x_end)


def test_simulator_plant_matches_reference_plant(cfg, clib):
    """The generated C plant against the independent numpy plant at random states."""
    from codegen.plant import param_values
    from verify import reference

    ffi, lib = clib
    rng = np.random.default_rng(3)
    pp = ffi.new("double[]", param_values(cfg.plant))
    for _ in range(200):
        x = rng.uniform(-1, 1, 3) * np.array(cfg.kc) * 1.4
        u, t = rng.uniform(-5, 5), rng.uniform(0, 10)
        out = ffi.new("double[3]")
        lib.ehs_plant_rhs(ffi.new("double[3]", list(x)), u, t, pp, out)
        np.testing.assert_allclose(
            list(out), reference.plant_rhs(cfg, x, u, t), rtol=tol.PLANT_RTOL, atol=tol.PLANT_ATOL
        )


def test_simulator_reference_matches_reference_signal(cfg, clib):
    from verify import reference

    ffi, lib = clib
    for t in np.linspace(0, 10, 37):
        yd = ffi.new("double[4]")
        lib.ehs_reference(t, yd)
        np.testing.assert_allclose(
            list(yd),
            reference.reference_signal(cfg, t),
            rtol=tol.REFERENCE_RTOL,
            atol=tol.REFERENCE_ATOL,
        )


def test_the_float_build_keeps_the_default_scenario(cfg, clib, run):
    """The float build through the whole default scenario, with its delay: every bound held,
    and its u follows the double build's."""
    from verify import constraints

    ffi, lib = clib
    single = simulate.closed_loop(ffi, lib, cfg, barrier="f32")
    assert single.faults == 0 and constraints.constraints_held(cfg, single)[0]
    assert np.abs(single.u - run.u).max() < 0.1 * cfg.controller.u_max
    assert np.all(single.W1 == single.W1.astype(np.float32))  # it really ran in float
