"""The verification report: every check on the compiled controller, as one table.

Sections: the kernel back to back with CasADi and the SymPy reference; the sampled-data closed
loop against its constraints; the Lyapunov certificate along the continuous closed loop; sampled
versus continuous control; the sample-time sweep; an independent adaptive integrator; the
paper's comparison controller. Each row is quantity, value, bound, margin and pass/fail
(``None`` for a figure that is reported, not judged).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from codegen.config import Config
from codegen.plant import param_values
from verify import kernel, lyapunov, points, simulate
from verify import tolerances as tol

SEED = 20260514
PLANT_STEP = 1e-5  # [s] RK4 step of the plant in every run, whatever Ts


@dataclass
class Row:
    section: str
    quantity: str
    value: float
    bound: float | None = None
    ok: bool | None = None  # None: a figure, not a check
    note: str = ""
    sense: str = "max"  # "max": value must stay <= bound; "min": value must stay >= bound

    @property
    def margin(self) -> float | None:
        if self.bound is None:
            return None
        return self.bound - self.value if self.sense == "max" else self.value - self.bound


@dataclass
class Report:
    rows: list[Row] = field(default_factory=list)
    runs: dict[str, simulate.Trajectory] = field(default_factory=dict)
    lyap: lyapunov.Analysis | None = None
    sweep: list[tuple[float, bool, float]] = field(default_factory=list)  # Ts, held, margin
    ts_max: float = math.nan
    timings: dict[str, float] = field(default_factory=dict)
    findings: list[str] = field(default_factory=list)

    def add(self, *args, **kw) -> None:
        self.rows.append(Row(*args, **kw))

    @property
    def failed(self) -> list[Row]:
        return [r for r in self.rows if r.ok is False]


def with_controller(cfg: Config, **changes) -> Config:
    return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, **changes))


def with_plant_step(cfg: Config) -> Config:
    """The config with substeps chosen so the plant's RK4 step is PLANT_STEP for its Ts."""
    sub = max(1, round(cfg.controller.Ts / PLANT_STEP))
    return dataclasses.replace(cfg, simulation=dataclasses.replace(cfg.simulation, substeps=sub))


def bound_ratios(cfg: Config, tr: simulate.Trajectory, until_fault: bool = False):
    """max|x_i|/kc_i (over every RK4 step) and max|z_i|/kb_i, each (3,); with ``until_fault``
    over the samples up to the first fault status only (if there is one)."""
    bad = np.nonzero(tr.status < 0)[0]
    with np.errstate(invalid="ignore"):
        if until_fault and len(bad):
            upto = bad[0] + 1
            return (
                np.abs(tr.x[:upto]).max(axis=0) / np.asarray(cfg.kc),
                np.abs(tr.z[:upto]).max(axis=0) / np.asarray(cfg.controller.kb),
            )
        return tr.ratios(cfg.kc, cfg.controller.kb)


def constraints_held(
    cfg: Config, tr: simulate.Trajectory, until_fault: bool = False
) -> tuple[bool, float]:
    """(every bound held and no fault, smallest margin 1 - ratio over x and z).

    The margin is that of the bounds themselves, also for a run with a fault status: over the
    whole run (after a fault the controller puts out 0 V, and those samples count too), or
    with ``until_fault`` over the samples up to the first fault only (what the law did before
    a real drive would stop). -inf if a state diverged.
    """
    rx, rz = bound_ratios(cfg, tr, until_fault)
    if np.isnan(rx).any():  # a NaN state: its z are 0 (undefined), so look at x
        return False, -math.inf
    margin = float(1 - max(rx.max(), rz.max()))
    return bool(tr.faults == 0 and margin > 0), margin


# Sample times swept by the sample-rate analysis, ascending [s].
TS_GRID = tuple(ts * 1e-4 for ts in (0.5, 1, 1.5, 2, 2.5, 3, 4, 5, 7.5, 10))


def largest_ts(ffi, lib, cfg: Config, grid, refine: int = 6):
    """Sweep Ts over ``grid`` (ascending), then bisect between the last that held every
    constraint and the first that did not. Returns (Ts_max, [(Ts, held, margin), ...])."""
    seen = []

    def run(ts: float) -> bool:
        c = with_plant_step(with_controller(cfg, Ts=ts))
        held, margin = constraints_held(c, simulate.closed_loop(ffi, lib, c))
        seen.append((ts, held, margin))
        return held

    good = None
    bad = None
    for ts in grid:
        if run(ts):
            good = ts
        else:
            bad = ts
            break
    if good is None:
        return math.nan, seen
    if bad is not None:
        for _ in range(refine):
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if run(mid) else (good, mid)
    return good, sorted(seen)


def cross_check(ffi, lib, cfg: Config, duration: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Continuous-time closed loop by scipy's DOP853 (rtol 1e-10) against the C simulator's
    continuous mode; returns (max over samples and states of |dx|/kc, t, x_scipy)."""
    from scipy.integrate import solve_ivp

    prefix = "ehs_ctrl_"
    c = simulate.new_controller(ffi, lib, cfg)
    tr = simulate.closed_loop(ffi, lib, cfg, duration=duration, continuous=True)
    pp = ffi.new("double[]", param_values(cfg.plant))
    inp, out = ffi.new(f"{prefix}input_t *"), ffi.new(f"{prefix}output_t *")
    r1, r2 = len(cfg.rbf1.centres), len(cfg.rbf2.centres)
    W1, W2 = ffi.new("double[]", r1), ffi.new("double[]", r2)
    dW1, dW2 = ffi.new("double[]", r1), ffi.new("double[]", r2)
    xdot, yd = ffi.new("double[3]"), ffi.new("double[4]")

    def rhs(t, s):
        lib.ehs_reference(t, yd)
        inp.x, inp.yd = list(s[:3]), list(yd)
        W1[0:r1], W2[0:r2] = list(s[3 : 3 + r1]), list(s[3 + r1 :])
        lib.ehs_ctrl_law(c, inp, W1, W2, out, dW1, dW2)
        lib.ehs_plant_rhs(ffi.new("double[3]", list(s[:3])), out.u, t, pp, xdot)
        return [*xdot, *dW1, *dW2]

    s0 = [*cfg.initial.x, *cfg.initial.W1, *cfg.initial.W2]
    sol = solve_ivp(rhs, (0.0, tr.t[-1]), s0, method="DOP853", t_eval=tr.t, rtol=1e-10, atol=1e-12)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    err = np.abs(sol.y[:3].T - tr.x) / np.asarray(cfg.kc)
    return float(err.max()), sol.t, sol.y[:3].T


def build(
    ffi,
    lib,
    cfg: Config,
    progress: Callable[[str], None] = print,
    n_points: int = 10_000,
    cross_check_s: float = 1.0,
) -> Report:
    """Run every check; ``progress`` receives a line per stage."""
    rep = Report()
    ct = cfg.controller

    def stage(name: str):
        progress(f"  {name} ...")
        rep.timings[name] = time.perf_counter()

    def done(name: str):
        rep.timings[name] = time.perf_counter() - rep.timings[name]

    # -- kernel back to back ------------------------------------------------------------------
    stage("kernel back to back")
    pts = points.sample(cfg, n_points, SEED)
    sec = f"Kernel at {n_points} seeded points inside the barriers"
    for barrier, prefix in (("log", "ehs_ctrl_"), ("quadratic", "ehs_ctrl_quad_")):
        c = kernel.evaluate_c(ffi, lib, prefix, cfg, pts)
        cas = kernel.evaluate_casadi(cfg, pts, barrier)
        ref = kernel.evaluate_reference(cfg, pts, barrier)
        bad = int(np.sum(c["status"] != 0))
        rep.add(sec, f"{prefix}law: points with a non-OK status", bad, 0, bad == 0)
        e = max(tol.normwise_error(c[o], cas[o]) for o in kernel.OUTPUTS)
        rep.add(
            sec, f"{prefix} vs CasADi, normwise error", e, tol.C_VS_CASADI, e <= tol.C_VS_CASADI
        )
        e = max(tol.normwise_error(c[o], ref[o]) for o in kernel.OUTPUTS)
        rep.add(
            sec,
            f"{prefix} vs SymPy reference, normwise error",
            e,
            tol.C_VS_REFERENCE,
            e <= tol.C_VS_REFERENCE,
        )
    p32 = kernel.as_float32(pts)
    c64 = kernel.evaluate_c(ffi, lib, "ehs_ctrl_", cfg, p32)
    c32 = kernel.evaluate_c(ffi, lib, "ehs_ctrl_f32_", cfg, p32)
    for o in kernel.OUTPUTS:
        e = tol.normwise_error(c32[o], c64[o])
        rep.add(sec, f"ehs_ctrl_f32_ vs double, {o}", e, tol.F32_VS_DOUBLE, e <= tol.F32_VS_DOUBLE)
    done("kernel back to back")

    # -- sampled-data closed loop --------------------------------------------------------------
    stage("closed loop")
    sec = (
        f"Closed loop, Ts = {ct.Ts * 1e3:g} ms with zero-order hold, {cfg.simulation.duration:g} s"
    )
    zoh = simulate.closed_loop(ffi, lib, cfg)
    rep.runs["zoh"] = zoh
    rep.add(sec, "samples with an error status", zoh.faults, 0, zoh.faults == 0)
    rep.add(
        sec,
        "samples with u saturated",
        int(np.sum(zoh.status == 1)),
        None,
        None,
        f"u_max = {ct.u_max:g} V",
    )
    rx, rz = zoh.ratios(cfg.kc, ct.kb)
    for i in range(3):
        at = zoh.t[np.abs(zoh.x[:, i]).argmax()]
        rep.add(
            sec, f"max |x{i + 1}| / kc{i + 1}", rx[i], 1.0, bool(rx[i] < 1), f"at t = {at:.4f} s"
        )
    for i in range(3):
        at = zoh.t[np.abs(zoh.z[:, i]).argmax()]
        rep.add(
            sec, f"max |z{i + 1}| / kb{i + 1}", rz[i], 1.0, bool(rz[i] < 1), f"at t = {at:.4f} s"
        )
    for i in range(3):
        gap = float(np.min(ct.kb[i] ** 2 - zoh.z[:, i] ** 2) / ct.kb[i] ** 2)
        rep.add(
            sec, f"min (kb{i + 1}^2 - z{i + 1}^2) / kb{i + 1}^2", gap, 0.0, gap > 0, sense="min"
        )
    pl = cfg.plant
    pressure = float(np.min(pl.Ps - np.abs(pl.J * zoh.x[:, 2] / pl.Dm)) / pl.Ps)
    rep.add(sec, "min (Ps - |PL|) / Ps", pressure, 0.0, pressure > 0, sense="min")
    done("closed loop")

    # -- Lyapunov along the continuous closed loop --------------------------------------------
    stage("Lyapunov certificate")
    cont = simulate.closed_loop(ffi, lib, cfg, continuous=True)
    rep.runs["continuous"] = cont
    A = lyapunov.analyse(ffi, lib, cfg, cont)
    rep.lyap = A
    sec = "Lyapunov certificate along the continuous closed loop (true plant, continuous laws)"
    scale = float(np.max(np.abs(A.Vdot)))
    m37 = float(np.min(A.margin37) / scale)
    rep.add(
        sec,
        "min (right side of (37) - dV/dt) / max|dV/dt|",
        m37,
        -tol.LYAPUNOV_MARGIN,
        m37 >= -tol.LYAPUNOV_MARGIN,
        sense="min",
    )
    ident = float(np.max(np.abs(A.identity[A.unsaturated])) / scale)
    rep.add(
        sec,
        "max |dV/dt - predicted| / max|dV/dt|",
        ident,
        tol.LYAPUNOV_IDENTITY,
        ident <= tol.LYAPUNOV_IDENTITY,
        f"over {int(A.unsaturated.sum())} unsaturated samples",
    )
    m42 = float(np.min(A.margin42) / max(scale, A.b))
    rep.add(
        sec,
        "min (-aV + b - dV/dt) / max(|dV/dt|, b), i.e. (42)",
        m42,
        -tol.LYAPUNOV_MARGIN,
        m42 >= -tol.LYAPUNOV_MARGIN,
        sense="min",
    )
    rep.add(
        sec,
        "eps_bar1, eps_bar2 (sup |phi_i - W_i*^T S_i|)",
        A.eps_bar[0],
        None,
        None,
        f"eps_bar2 = {A.eps_bar[1]:.4g}",
    )
    rep.add(sec, "d_bar1, d_bar2", A.d_bar[0], None, None, f"d_bar2 = {A.d_bar[1]:.4g}")
    rep.add(sec, "a = min(2c_i, tau_i/sigma_i)", A.a)
    rep.add(sec, "b", A.b)
    rep.add(sec, "b / a", A.b / A.a)
    rep.add(
        sec,
        "(45) ultimate bound on |z1| [rad]",
        A.z1_bound_final,
        A.kb1,
        None,
        "VACUOUS: no smaller than kb1" if A.vacuous else "below kb1",
    )
    ok45 = bool(np.all(np.abs(cont.z[:, 0]) <= A.z1_bound_t * (1 + 1e-12)))
    rep.add(
        sec,
        "samples where |z1| exceeds (45)",
        int(np.sum(np.abs(cont.z[:, 0]) > A.z1_bound_t)),
        0,
        ok45,
    )
    done("Lyapunov certificate")

    # -- sampled versus continuous -----------------------------------------------------------
    sec = "Sampled-data (Ts, ZOH) versus continuous control"
    diff = np.abs(zoh.x - cont.x).max(axis=0) / np.asarray(cfg.kc)
    for i in range(3):
        rep.add(sec, f"max |x{i + 1}(ZOH) - x{i + 1}(continuous)| / kc{i + 1}", float(diff[i]))
    held, margin = constraints_held(cfg, cont)
    rep.add(sec, "continuous control: smallest constraint margin", margin, 0.0, held, sense="min")

    # -- sample-time sweep -------------------------------------------------------------------
    stage("sample-time sweep")
    rep.ts_max, rep.sweep = largest_ts(ffi, lib, cfg, TS_GRID)
    sec = "Sample-time sweep (plant RK4 step 10 us; every constraint over the full run)"
    for ts, held, margin in rep.sweep:
        rep.add(
            sec,
            f"Ts = {ts * 1e3:.4g} ms: smallest constraint margin",
            margin,
            None,
            None,
            "held" if held else "BROKEN",
        )
    rep.add(
        sec,
        "largest Ts that keeps every constraint [ms]",
        rep.ts_max * 1e3,
        None,
        None,
        f"a controller rate of at least {1 / rep.ts_max / 1e3:.3g} kHz",
    )
    rep.add(
        sec,
        "configured Ts [ms] (must not exceed the largest)",
        ct.Ts * 1e3,
        rep.ts_max * 1e3,
        ct.Ts <= rep.ts_max,
    )
    done("sample-time sweep")

    # -- independent integrator ----------------------------------------------------------------
    stage("scipy cross-check")
    err, _, _ = cross_check(ffi, lib, cfg, cross_check_s)
    sec = f"Independent integrator: scipy DOP853 (rtol 1e-10), first {cross_check_s:g} s"
    rep.add(
        sec,
        "max |x(scipy) - x(C RK4)| / kc",
        err,
        tol.INTEGRATOR_CROSS_CHECK,
        err <= tol.INTEGRATOR_CROSS_CHECK,
    )
    done("scipy cross-check")

    # -- comparison controller -------------------------------------------------------------------
    stage("comparison controller")
    sec = "Comparison controller: quadratic Lyapunov functions (no state constraints), same gains"
    for label, u_max in (("with the valve limit", ct.u_max), ("without a valve limit", 0.0)):
        c = with_controller(cfg, u_max=u_max)
        tr = simulate.closed_loop(ffi, lib, c, barrier="quadratic")
        rep.runs[f"quad {label}"] = tr
        rxq, _ = tr.ratios(cfg.kc, ct.kb)
        for i in range(3):
            rep.add(
                sec,
                f"{label}: max |x{i + 1}| / kc{i + 1}",
                rxq[i],
                1.0,
                None,
                "exceeds its bound" if rxq[i] >= 1 else "",
            )
        rep.add(
            sec,
            f"{label}: max |u| [V]",
            float(np.abs(tr.u).max()),
            None,
            None,
            f"saturated at {int(np.sum(tr.status == 1))} samples",
        )
    done("comparison controller")
    return rep
