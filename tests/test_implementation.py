"""The implementation model of the C closed loop (delay, quantisation, noise), checked against
an RK4 of our own on the generated plant, and the checks that judge it."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses

import numpy as np
import pytest

from codegen import config
from codegen.config import IDEAL
from codegen.plant import param_values
from conftest import GENERATED, REPO
from verify import constraints, sampling, simulate


def _rk4(lib, ffi, x, u, t, dt, m, pp):
    """m RK4 steps of the generated plant with u held, written here from its definition."""
    h = dt / m
    x = np.array(x, float)

    def f(x, t):
        out = ffi.new("double[3]")
        lib.ehs_plant_rhs(ffi.new("double[3]", list(x)), u, t, pp, out)
        return np.array(list(out))

    for s in range(m):
        ts = t + s * h
        k1 = f(x, ts)
        k2 = f(x + 0.5 * h * k1, ts + 0.5 * h)
        k3 = f(x + 0.5 * h * k2, ts + 0.5 * h)
        k4 = f(x + h * k3, ts + h)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("delay", [0.0, 0.5, 1.0])
def test_the_plant_receives_u_after_the_delay(cfg, clib, delay):
    """x_{k+1} is x_k integrated with u_{k-1} over [t_k, t_k + d) and u_k over the rest."""
    ffi, lib = clib
    c = constraints.with_implementation(cfg, delay=delay)
    tr = simulate.closed_loop(ffi, lib, c, duration=40 * c.controller.Ts)
    Ts, sub = c.controller.Ts, c.simulation.substeps
    d = delay * Ts
    pp = ffi.new("double[]", param_values(c.plant))
    for k in (1, 7, 30):
        x = tr.x[k]
        if d > 0:
            x = _rk4(lib, ffi, x, tr.u[k - 1], tr.t[k], d, int(np.ceil(sub * delay - 1e-9)), pp)
        if d < Ts:
            m = int(np.ceil(sub * (1 - delay) - 1e-9))
            x = _rk4(lib, ffi, x, tr.u[k], tr.t[k] + d, Ts - d, m, pp)
        np.testing.assert_allclose(x, tr.x[k + 1], rtol=1e-13, atol=1e-15)


def test_a_delay_changes_the_run_and_ideal_is_the_plain_loop(cfg, compiled):
    ffi, lib, m = compiled
    ideal = simulate.closed_loop(ffi, lib, cfg, duration=0.05, implementation=IDEAL)
    delayed = simulate.closed_loop(ffi, lib, cfg, duration=0.05)
    assert np.abs(ideal.x - delayed.x).max() > 0
    # the plain loop of ehs_sim.h (no model) is the ideal one
    n = len(ideal.t)
    log, xmax = np.empty((n, m.log_width)), np.zeros(m.sizes["n"])
    x = np.array(cfg.initial.x)
    c = simulate.new_controller(ffi, lib, cfg)
    lib.ehs_sim_run(c, ffi.new("double[]", param_values(cfg.plant)), ffi.from_buffer("double[]", x),
                    0, n, cfg.simulation.substeps, ffi.from_buffer("double[]", log),
                    ffi.from_buffer("double[]", xmax))  # fmt: skip
    np.testing.assert_array_equal(log[:, m.column("x")], ideal.x)


def test_the_controller_sees_x1_through_the_encoder(cfg, clib):
    ffi, lib = clib
    tr = simulate.closed_loop(ffi, lib, cfg, duration=0.2)
    q = cfg.implementation.resolution[0]
    assert q > 0
    seen = tr.z[:, 0] + tr.yd[:, 0]  # z1 = (measured x1) - y_d
    np.testing.assert_allclose(seen / q, np.round(seen / q), atol=1e-6)
    assert np.abs(seen - tr.x[:, 0]).max() <= 0.5 * q * (1 + 1e-9)
    assert np.abs(seen - tr.x[:, 0]).max() > 0.1 * q  # the encoder does round


def test_noise_is_seeded_and_reaches_the_controller(cfg, clib):
    ffi, lib = clib
    noisy = constraints.with_implementation(
        cfg, encoder_counts=0, noise_std=(1e-4, 1e-3, 1.0), seed=7
    )
    a = simulate.closed_loop(ffi, lib, noisy, duration=0.05)
    b = simulate.closed_loop(ffi, lib, noisy, duration=0.05)
    np.testing.assert_array_equal(a.x, b.x)
    n = simulate.measurement_noise(noisy, len(a.t))
    np.testing.assert_allclose(a.z[:, 0], a.x[:, 0] + n[:, 0] - a.yd[:, 0], atol=1e-15)
    other = simulate.closed_loop(
        ffi, lib, constraints.with_implementation(noisy, seed=8), duration=0.05
    )
    assert np.abs(other.x - a.x).max() > 0


def test_a_delay_the_configured_ts_cannot_take_is_caught(cfg, clib):
    """Ts = 0.1 ms keeps every constraint without delay and breaks them with one sample."""
    ffi, lib = clib
    slow = constraints.with_plant_step(constraints.with_controller(cfg, Ts=1e-4))
    held, _ = constraints.constraints_held(
        slow, simulate.closed_loop(ffi, lib, constraints.with_implementation(slow, delay=0.0))
    )
    assert held
    held, margin = constraints.constraints_held(slow, simulate.closed_loop(ffi, lib, slow))
    assert not held and margin < 0


@pytest.mark.slow
def test_the_map_refuses_the_configured_ts_when_its_delay_breaks_it(cfg, clib, cffi_cache):
    """The map's requirement, on two grid points in this process (and the refinement between
    them): with one sample of delay 0.1 ms breaks, so a config asking 0.1 ms is refused."""
    slow = constraints.with_plant_step(constraints.with_controller(cfg, Ts=1e-4))
    with cf.ThreadPoolExecutor(1) as ex:
        m = sampling.run_map(slow, GENERATED, cffi_cache, ex, ("nominal",),
                             grid=(5e-5, 1e-4), delays=(0.0, 1.0))  # fmt: skip
    assert m.largest_ts(0.0) == 1e-4 and m.evaluated(0.0) == [5e-5, 1e-4]
    assert 5e-5 <= m.largest_ts(1.0) < 1e-4
    assert len(m.evaluated(1.0)) == 2 + sampling.REFINE  # refined below the broken point
    assert not slow.controller.Ts <= m.largest_ts(slow.implementation.delay)


def _point(ts, held, delay=1.0, plant="nominal", margin=None):
    margin = (0.1 if held else -0.1) if margin is None else margin
    return sampling.Point(plant, ts, delay, held, margin, 0, 0, 1)


def test_largest_ts_needs_every_point_below_it():
    """A point that holds above the first broken one does not count (the margin need not be
    monotone in Ts), and every plant must hold."""
    pts = [_point(1e-5, True), _point(2e-5, True), _point(3e-5, False), _point(4e-5, True)]
    pts += [_point(ts, ts < 2e-5, plant="other") for ts in (1e-5, 2e-5, 3e-5, 4e-5)]
    m = sampling.Map(tuple(pts), ("nominal", "other"), (1e-5, 2e-5, 3e-5, 4e-5), (1.0,), 0.0)
    assert m.largest_ts(1.0) == 1e-5
    assert m.first_broken(1.0) == 2e-5
    one = sampling.Map(tuple(pts[:4]), ("nominal",), (1e-5, 2e-5, 3e-5, 4e-5), (1.0,), 0.0)
    assert one.largest_ts(1.0) == 2e-5 and one.held_again_above(1.0) == [4e-5]
    # held, but with less margin than the requirement asks for: not counted
    thin = (pts[0], _point(2e-5, True, margin=0.5 * sampling.MIN_MARGIN), *pts[2:4])
    m = sampling.Map(thin, ("nominal",), (1e-5, 2e-5, 3e-5, 4e-5), (1.0,), 0.0)
    assert m.largest_ts(1.0) == 1e-5 and m.first_broken(1.0) == 3e-5


def test_ts_grid_holds_the_configured_ts(cfg):
    grid = sampling.ts_grid(cfg)
    assert len(grid) >= 41 and grid[0] == pytest.approx(1e-5) and grid[-1] == pytest.approx(5e-4)
    assert cfg.controller.Ts in grid and list(grid) == sorted(grid)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"delay": 1.5}, "implementation.delay = 1.5: must lie in [0, 1]"),
        ({"encoder_counts": -1}, "implementation.encoder_counts = -1: must be >= 0"),
        ({"noise_std": [0.0, -1.0, 0.0]}, "implementation.noise_std[1] = -1.0: must be >= 0"),
        ({"seed": 1.5}, "implementation.seed = 1.5: must be an integer"),
        ({"jitter": 0.1}, "implementation.jitter: unknown field"),
    ],
)
def test_bad_implementation_settings_are_named(changes, message):
    import tomllib

    raw = tomllib.loads((REPO / "configs" / "paper.toml").read_text())
    raw["implementation"] = {**raw["implementation"], **changes}
    with pytest.raises(config.ConfigError) as e:
        config.from_dict(raw)
    assert message in str(e.value)


def test_continuous_runs_refuse_an_implementation_model(cfg, clib):
    ffi, lib = clib
    with pytest.raises(ValueError, match="not continuous=True"):
        simulate.closed_loop(
            ffi, lib, cfg, duration=0.01, continuous=True, implementation=dataclasses.replace(IDEAL)
        )


def test_stop_on_fault_ends_the_run_at_its_first_fault(cfg, clib):
    ffi, lib = clib
    slow = constraints.with_plant_step(constraints.with_controller(cfg, Ts=1e-4))
    full = simulate.closed_loop(ffi, lib, slow, duration=1.0)
    cut = simulate.closed_loop(ffi, lib, slow, duration=1.0, stop_on_fault=True)
    first = int(np.argmax(full.status < 0))
    assert full.faults > 1 and len(cut.t) == first + 1 and cut.faults == 1
    np.testing.assert_array_equal(cut.x, full.x[: first + 1])
    assert cut.status[-1] < 0 and np.all(cut.status[:-1] >= 0)
    assert not constraints.constraints_held(slow, cut)[0]


def test_one_sample_of_delay_under_jitter_and_at_the_first_sample(cfg, clib):
    """With delay 1 the plant runs on u_{k-1} over the whole of sample k, whatever its length
    (u is written at the next sampling instant); before the first u it runs on 0 V."""
    ffi, lib = clib
    n = 40
    hold = cfg.controller.Ts * (1 + 0.3 * np.sin(np.arange(n)))
    tr = simulate.closed_loop(ffi, lib, cfg, duration=n * cfg.controller.Ts, hold=hold)
    pp = ffi.new("double[]", param_values(cfg.plant))
    sub = cfg.simulation.substeps
    for k in (0, 1, 9, 25):
        u_prev = tr.u[k - 1] if k else 0.0
        x = _rk4(lib, ffi, tr.x[k], u_prev, tr.t[k], hold[k], sub, pp)
        np.testing.assert_allclose(x, tr.x[k + 1], rtol=1e-13, atol=1e-15)
        assert tr.t[k + 1] == pytest.approx(tr.t[k] + hold[k], rel=1e-14)
