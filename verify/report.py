"""The verification report: every check on the compiled controller, as one table.

Sections: the kernel back to back with CasADi and the SymPy reference; the sampled-data closed
loop under the config's implementation model (computation delay, encoder quantisation, noise)
against its constraints; the Lyapunov certificate along the continuous closed loop; sampled
versus continuous control; the sample-time map (Ts x delay x plants); an independent adaptive
integrator; the ablations and the scenario search. Each row is quantity, value, bound, margin
and pass/fail (``None`` for a figure that is reported, not judged).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from codegen.config import IDEAL, Config
from codegen.plant import param_values
from verify import (
    ablation,
    bounds,
    float_margin,
    kernel,
    lyapunov,
    paper_check,
    points,
    sampling,
    simulate,
)
from verify import tolerances as tol
from verify.build import manifest_of
from verify.constraints import (
    constraints_held,
    with_controller,
    with_implementation,
    with_plant_step,
)

SEED = 20260514


def fmt(v) -> str:
    """A table cell: integers as they are, other numbers to 4 significant digits."""
    if v is None:
        return ""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{v:.4g}"


@dataclass
class Row:
    section: str
    quantity: str
    value: float | None  # None: a finding told in its note alone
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
    ts_map: sampling.Map | None = None
    ablation: list[ablation.Outcome] = field(default_factory=list)
    proof: bounds.Proof | None = None
    search: ablation.Search | None = None
    timings: dict[str, float] = field(default_factory=dict)
    findings: list[str] = field(default_factory=list)

    def add(self, *args, **kw) -> None:
        self.rows.append(Row(*args, **kw))

    @property
    def failed(self) -> list[Row]:
        return [r for r in self.rows if r.ok is False]


def cross_check(ffi, lib, cfg: Config, duration: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Continuous-time closed loop by scipy's DOP853 (rtol 1e-10) against the C simulator's
    continuous mode; returns (max over samples and states of |dx|/kc, t, x_scipy)."""
    from scipy.integrate import solve_ivp

    prefix = simulate.prefix_of(lib)
    m = manifest_of(lib)
    n = m.sizes["n"]
    sizes = [m.sizes[f"N{j}"] for j in range(1, m.networks + 1)]
    c = simulate.new_controller(ffi, lib, cfg)
    tr = simulate.closed_loop(ffi, lib, cfg, duration=duration, continuous=True)
    pp = ffi.new("double[]", param_values(cfg.plant))
    inp, out = ffi.new(f"{prefix}input_t *"), ffi.new(f"{prefix}output_t *")
    Ws = [ffi.new("double[]", r) for r in sizes]
    dWs = [ffi.new("double[]", r) for r in sizes]
    xdot, yd = ffi.new("double[]", n), ffi.new("double[]", m.sizes["nyd"])
    law = getattr(lib, f"{prefix}law")
    starts = np.cumsum([n, *sizes])[:-1]  # of W1, W2, ... in s = (x, W1, W2, ...)

    def rhs(t, s):
        lib.ehs_reference(t, yd)
        x, *weights = np.split(s, starts)
        inp.x, inp.yd = list(x), list(yd)
        for W, w in zip(Ws, weights, strict=True):
            W[0 : len(w)] = list(w)
        law(c, inp, *Ws, out, *dWs)
        lib.ehs_plant_rhs(ffi.new("double[]", list(x)), out.u, t, pp, xdot)
        return [*xdot, *(v for dW in dWs for v in dW)]

    # the instance's weights after init are the config's initial ones
    s0 = [*cfg.initial.x, *(v for j in range(1, m.networks + 1) for v in getattr(c, f"W{j}"))]
    sol = solve_ivp(rhs, (0.0, tr.t[-1]), s0, method="DOP853", t_eval=tr.t, rtol=1e-10, atol=1e-12)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    err = np.abs(sol.y[:n].T - tr.x) / np.asarray(cfg.kc)
    return float(err.max()), sol.t, sol.y[:n].T


def _case(found: ablation.Search, sc: ablation.Scenario, variants: tuple[str, ...]) -> str:
    """A scenario of the search and how each of ``variants`` fared in it."""
    parts = []
    for v in variants:
        o = found.outcome(v, sc)
        parts.append(
            f"{v}: {'held' if o.held else 'broke a bound'}, max|x|/kc ="
            f" {', '.join(f'{r:.3f}' for r in o.ratios_x)}, RMS z1"
            f" {math.degrees(o.tracking_rms):.3g} deg"
        )
    return f"{sc.describe()} ({'; '.join(parts)})"


def readable(expression: str) -> str:
    """A divisor or sqrt argument of the kernel graph in the paper's notation."""
    if "Ps" in expression and "J_by_Dm" in expression:
        return "Ps - sign(v) J x3 / Dm"
    out = re.sub(r"kb(\d)_sq", r"kb\1^2", expression)
    out = re.sub(r"sq\((\w+)\)", r"\1^2", out)
    return out.replace("-", " - ").strip("()")


def _constant(z: bounds.Nonzero) -> bool:
    """A divisor that is a literal (CasADi's 2.0 of a halving): nothing to prove."""
    try:
        float(z.expression)
    except ValueError:
        return False
    return True


FAST_TS = 5e-6  # [s] where the paper's quadratic controller runs as intended


def implementation_text(cfg: Config) -> str:
    """The implementation model in words, for section titles and findings."""
    im, ct = cfg.implementation, cfg.controller
    parts = [f"Ts = {ct.Ts * 1e3:g} ms", f"delay {im.delay:g} sample"]
    parts.append(f"encoder {im.encoder_counts} counts/rev" if im.encoder_counts else "exact x1")
    if any(im.noise_std):
        parts.append("noise sd " + ", ".join(f"{v:.3g}" for v in im.noise_std))
    parts.append(f"u_max {ct.u_max:g} V" if ct.u_max > 0 else "no valve limit")
    return ", ".join(parts)


def _closed_loop_rows(
    rep: Report, cfg: Config, tr: simulate.Trajectory, sec: str, names: dict[int, str]
) -> None:
    ct = cfg.controller
    bad = np.nonzero(tr.status < 0)[0]
    first = (
        f"first: {names.get(int(tr.status[bad[0]]), '?')} at t = {tr.t[bad[0]] * 1e3:.4g} ms"
        if len(bad)
        else ""
    )
    rep.add(sec, "samples with an error status", tr.faults, 0, tr.faults == 0, first)
    rep.add(sec, "samples with u saturated", int(np.sum(tr.status == 1)), None, None,
            f"u_max = {ct.u_max:g} V")  # fmt: skip
    with np.errstate(invalid="ignore"):
        rx, rz = tr.ratios(cfg.kc, ct.kb)
    for i in range(3):
        at = tr.t[np.nanargmax(np.abs(tr.x[:, i]))]
        rep.add(
            sec, f"max |x{i + 1}| / kc{i + 1}", rx[i], 1.0, bool(rx[i] < 1), f"at t = {at:.4f} s"
        )
    for i in range(3):
        at = tr.t[np.nanargmax(np.abs(tr.z[:, i]))]
        rep.add(
            sec, f"max |z{i + 1}| / kb{i + 1}", rz[i], 1.0, bool(rz[i] < 1), f"at t = {at:.4f} s"
        )
    for i in range(3):
        gap = float(np.min(ct.kb[i] ** 2 - tr.z[:, i] ** 2) / ct.kb[i] ** 2)
        rep.add(
            sec, f"min (kb{i + 1}^2 - z{i + 1}^2) / kb{i + 1}^2", gap, 0.0, gap > 0, sense="min"
        )
    pl = cfg.plant
    pressure = float(np.min(pl.Ps - np.abs(pl.J * tr.x[:, 2] / pl.Dm)) / pl.Ps)
    rep.add(sec, "min (Ps - |PL|) / Ps", pressure, 0.0, pressure > 0, sense="min")


def build(
    ffi,
    lib,
    cfg: Config,
    progress: Callable[[str], None] = print,
    n_points: int = 10_000,
    cross_check_s: float = 1.0,
    executor: cf.Executor | None = None,
    generated: Path | None = None,
    cache: Path | None = None,
    map_plants: tuple[str, ...] = sampling.REPORT_PLANTS,
    map_points: int = sampling.TS_POINTS,
    search_scenarios: int = 40,
    rho: float = 0.95,
    bounds_seconds: float = 30.0,
    workers: int | None = None,
    misprints: bool = True,
) -> Report:
    """Run every check; ``progress`` receives a line per stage.

    The sample-time map and the ablations run many closed loops through ``executor`` (their
    workers load the extension of ``generated`` from ``cache``); without an executor those
    sections are left out.
    """
    rep = Report()
    ct = cfg.controller

    started = time.perf_counter()

    def stage(name: str):
        progress(f"  [{time.perf_counter() - started:6.1f} s] {name} ...")
        rep.timings[name] = time.perf_counter()

    def done(name: str):
        rep.timings[name] = time.perf_counter() - rep.timings[name]

    def counter(what: str):
        def report_progress(k: int, n: int) -> None:
            if k == n or k % max(1, n // 5) == 0:
                progress(f"    {what}: {k}/{n} runs")

        return report_progress

    # -- kernel back to back ------------------------------------------------------------------
    stage("kernel back to back")
    pts = points.sample(cfg, n_points, SEED)
    sec = f"Kernel at {n_points} seeded points inside the barriers"
    for barrier in ("log", "quadratic"):
        prefix = simulate.prefix_of(lib, barrier)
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
    f32 = simulate.prefix_of(lib, "f32")
    c64 = kernel.evaluate_c(ffi, lib, simulate.prefix_of(lib), cfg, p32)
    c32 = kernel.evaluate_c(ffi, lib, f32, cfg, p32)
    for o in kernel.OUTPUTS:
        e = tol.normwise_error(c32[o], c64[o])
        rep.add(sec, f"{f32} vs double, {o}", e, tol.F32_VS_DOUBLE, e <= tol.F32_VS_DOUBLE)
    done("kernel back to back")
    stage("barrier margin")
    measured = float_margin.measure(ffi, lib, cfg, manifest_of(lib))
    for row in float_margin.rows("Barrier check near the barriers (float and double)", measured):
        rep.add(*row)
    done("barrier margin")

    # -- sampled-data closed loop under the implementation model -------------------------------
    stage("closed loop")
    sec = f"Closed loop, {implementation_text(cfg)}, {cfg.simulation.duration:g} s"
    zoh = simulate.closed_loop(ffi, lib, cfg)
    rep.runs["zoh"] = zoh
    _closed_loop_rows(rep, cfg, zoh, sec, simulate.status_names(lib))
    single = simulate.closed_loop(ffi, lib, cfg, barrier="f32")
    held, margin = constraints_held(cfg, single)
    with np.errstate(invalid="ignore"):
        du = float(np.max(np.abs(single.u - zoh.u)))
    rep.add(
        sec,
        "the float build, the same run: smallest constraint margin",
        margin,
        0.0,
        held,
        f"{single.faults} faults; max |u_f32 - u_double| = {du:.3g} V along the run",
        sense="min",
    )
    ideal = simulate.closed_loop(ffi, lib, cfg, implementation=IDEAL)
    rep.runs["ideal"] = ideal
    held, margin = constraints_held(cfg, ideal)
    rep.add(
        sec,
        "without delay, quantisation and noise: smallest constraint margin",
        margin,
        0.0,
        held,
        "the same Ts, u applied at the sampling instant",
        sense="min",
    )
    done("closed loop")

    # -- Lyapunov along the continuous closed loop --------------------------------------------
    stage("Lyapunov certificate")
    cont = simulate.closed_loop(ffi, lib, cfg, continuous=True)
    rep.runs["continuous"] = cont
    A = lyapunov.analyse(ffi, lib, cfg, cont)
    rep.lyap = A
    sec = (
        "Lyapunov certificate along the continuous closed loop (true plant, continuous laws,"
        " W* the minimiser of b)"
    )
    scale = float(np.max(np.abs(A.Vdot)))
    ident = float(np.max(np.abs(A.identity[A.unsaturated])) / scale)
    rep.add(
        sec,
        "max |dV/dt - predicted| / max|dV/dt| (the identity: the regression check)",
        ident,
        tol.LYAPUNOV_IDENTITY,
        ident <= tol.LYAPUNOV_IDENTITY,
        f"over {int(A.unsaturated.sum())} unsaturated samples; catches every misprint of (34)",
    )
    implied = "implied by the identity and Young's inequality for any W*: not a second check"
    m37 = float(np.min(A.margin37) / scale)
    rep.add(sec, "min (right side of (37) - dV/dt) / max|dV/dt|", m37, -tol.LYAPUNOV_MARGIN,
            None, implied, sense="min")  # fmt: skip
    m42 = float(np.min(A.margin42) / max(scale, A.b))
    rep.add(sec, "min (-aV + b - dV/dt) / max(|dV/dt|, b), i.e. (42)", m42,
            -tol.LYAPUNOV_MARGIN, None, implied, sense="min")  # fmt: skip
    ok45 = bool(np.all(np.abs(cont.z[:, 0]) <= A.z1_bound_t * (1 + 1e-12)))
    over = int(np.sum(np.abs(cont.z[:, 0]) > A.z1_bound_t))
    rep.add(sec, "samples where |z1| exceeds (45)", over, 0, None if A.vacuous else ok45,
            "vacuous bound: cannot fail here" if A.vacuous else "")  # fmt: skip
    done("Lyapunov certificate")

    K = A.constants
    g1, g2 = K.grids
    sec = (
        "Constants of (42) and (45): eps_bar_i proven over the admissible box"
        f" |x2| <= kc2, |x3| <= kc3 ({g1.describe()}; {g2.describe()})"
    )
    best, zero = K.choices["minimiser"], K.choices["zero"]
    for term in best.terms:
        rep.add(sec, f"b term {term}: W* minimising b", best.terms[term], None, None,
                f"W* = 0: {zero.terms[term]:.4g}")  # fmt: skip
    for ch in K.choices.values():
        rep.add(
            sec,
            f"b with W* = {ch.name.replace('_', ' ')}",
            ch.b,
            None,
            None,
            f"eps_bar = {ch.eps_bar[0]:.4g}, {ch.eps_bar[1]:.4g}; |W1*| ="
            f" {np.linalg.norm(ch.W1):.4g}, |W2*| = {np.linalg.norm(ch.W2):.4g}; b/a ="
            f" {ch.b_over_a:.4g}; (45) {'VACUOUS' if ch.vacuous else f'{ch.z1_bound:.4g} rad'}",
        )
    rep.add(sec, "a = min(2 c_i, tau_i / sigma_i) [1/s]", K.a)
    req = K.requirement
    rep.add(
        sec,
        f"largest b/a for which (45) bounds |z1| by {req.fraction:g} kb1",
        req.b_over_a_max,
        None,
        None,
        f"the minimiser gives {best.b_over_a:.4g}; since a <= 2 min c_i and b >="
        f" {req.b1_floor:.4g} for any W1*, tau, sigma, min c_i would need to be >="
        f" {req.c_min_needed:.4g} 1/s (the config's: {req.c_min:g}): necessary, not sufficient",
    )
    for r in K.node_study:
        rep.add(
            sec,
            f"node study: {r.nodes} nodes per input, network 2 {r.layout} ({r.r2} nodes): b/a",
            r.b_over_a,
            None,
            None,
            f"eps_bar = {r.eps_bar[0]:.4g}, {r.eps_bar[1]:.4g};"
            f" {'vacuous' if r.vacuous else f'(45) {r.z1_bound:.4g} rad'}",
        )

    # -- bounds proven over the admissible set -------------------------------------------------
    stage("proven bounds")
    proof = bounds.prove(cfg, rho=rho, seconds=bounds_seconds)
    rep.proof = proof
    for b in proof.bounds:  # times go to the run times (HTML, JSON), not the Markdown
        rep.timings[f"proof of {b.quantity} on {b.set_name}"] = b.seconds
    for reg in proof.regions:
        sec = f"Bounds proven by interval arithmetic over {reg.name}: {reg.description}"
        for b in (b for b in proof.bounds if b.set_name == reg.name):
            rep.add(
                sec,
                f"{b.quantity}{f' ({b.symbol})' if b.symbol else ''} [{b.unit}]: proven upper",
                b.upper_proven,
                None,
                None,
                f"found {b.lower_found:.6g} at a point of the set; {b.boxes} boxes"
                f"{'' if b.converged else ', not converged'}. {b.note}",
            )
        for z in (z for z in proof.nonzero if z.set_name == reg.name and not _constant(z)):
            # where the C runs (state bounds imposed) these must hold; on the theorem's own set
            # (x unconstrained) they are findings
            judged = reg.state_bounds
            rep.add(
                sec,
                f"{z.kind} {readable(z.expression)}: proven lower bound"
                + ("" if z.sign > 0 else " (of its negation)"),
                z.lower_proven,
                0.0,
                bool(z.holds) if judged else None,
                f"{'holds' if z.holds else 'does not hold'}; {z.boxes} boxes. {z.note}",
                sense="min",
            )
    sec = f"Bounds proven by interval arithmetic over {proof.regions[0].name}: premises"
    rep.add(sec, "what the proofs rest on, and what they do not cover", None, None, None,
            proof.premises)  # fmt: skip
    sec = f"Theorem 1's requirement kc_i >= kb_i + B_(i-1), with the bounds proven on S({rho:g})"
    for t in proof.theorem:
        rep.add(
            sec,
            f"x{t.state}: kb{t.state} + {t.symbol} (proven upper)",
            t.needed,
            t.kc,
            None,
            ("holds" if t.holds else "does not hold" if t.holds is False else "undecided")
            + f": kc{t.state} = {t.kc:.6g}. {t.note}",
        )
    done("proven bounds")

    # -- the paper's units, premises and misprints ---------------------------------------------
    stage("paper check")
    units = paper_check.check_units()
    sec = "Paper check: units of Tables 1-2 and of every equation (rad = 1)"
    bad = units.failed
    rep.add(sec, "equations checked", len(units.equations), None, None,
            f"{len(units.quantities)} quantities")  # fmt: skip
    rep.add(sec, "equations whose terms disagree in units", len(bad), None, None,
            ", ".join(e.id for e in bad))  # fmt: skip
    for m in units.misprints:
        rep.add(sec, f"printed unit of {m.symbol}: {m.printed}", len(m.breaks), None, None,
                f"read as {m.read_as}; breaks {', '.join(m.breaks)}")  # fmt: skip
    sec = "Paper check: every signal the derived law reads against the paper's assumptions"
    for r in paper_check.check_signals(cfg):
        if r.status != "covered":
            rep.add(sec, f"{r.signal} ({r.what})", None, None, None,
                    f"{r.status.upper()}: read by {r.read_by}. {r.evidence}")  # fmt: skip
    if executor is not None and misprints:
        sec = (
            "Paper check: each misprint of (34) built as C and run against the derived law"
            f" ({implementation_text(cfg)})"
        )
        for r in paper_check.simulate_printed(cfg, cache, workers=workers):
            rep.add(
                sec,
                f"{r.quantity}: max |u - u_derived| [V], up to the first fault",
                r.delta_u,
                None,
                None,
                f"max |z1 - z1_derived| = {math.degrees(r.delta_z1):.3g} deg; "
                + (f"first fault at {r.t_fault * 1e3:.3g} ms" if r.t_fault is not None
                   else "no fault"),
            )  # fmt: skip
    done("paper check")

    # -- sampled versus continuous -----------------------------------------------------------
    sec = "Sampled-data (Ts, ZOH, implementation model) versus continuous control"
    diff = np.abs(zoh.x - cont.x).max(axis=0) / np.asarray(cfg.kc)
    for i in range(3):
        rep.add(sec, f"max |x{i + 1}(sampled) - x{i + 1}(continuous)| / kc{i + 1}", float(diff[i]))
    held, margin = constraints_held(cfg, cont)
    rep.add(sec, "continuous control: smallest constraint margin", margin, 0.0, held, sense="min")

    # -- sample-time map ---------------------------------------------------------------------
    if executor is not None:
        stage("sample-time map")
        grid = sampling.ts_grid(cfg, map_points)
        m = sampling.run_map(cfg, generated, cache, executor, map_plants, grid,
                             progress=counter("sample-time map"))  # fmt: skip
        rep.ts_map = m
        sec = (
            f"Sample-time map: {len(grid)} Ts from {grid[0] * 1e3:.3g} to {grid[-1] * 1e3:.3g} ms"
            f" x delay {{{', '.join(f'{d:g}' for d in m.delays)}}} sample x {len(m.plants)} plants"
            f" (every constraint over the full run, with margin >= {sampling.MIN_MARGIN:g} for the"
            " requirement; refined below the first low-margin grid point; plant RK4 step"
            " <= 10 us)"
        )
        for d in m.delays:
            ts_max = m.largest_ts(d)
            again = m.held_again_above(d)
            rep.add(
                sec,
                f"delay {d:g} sample: largest Ts below which every point holds [ms]"
                f" (margin >= {sampling.MIN_MARGIN:g})",
                ts_max * 1e3,
                None,
                None,
                f"a controller rate of at least {1 / ts_max / 1e3:.3g} kHz; first broken at"
                f" {m.first_broken(d) * 1e3:.4g} ms"
                + (
                    f"; NOT monotone: every plant held again at {len(again)} larger grid Ts"
                    f" (up to {max(again) * 1e3:.4g} ms)"
                    if again
                    else "; no larger grid Ts holds for every plant"
                ),
            )
        need = m.largest_ts(cfg.implementation.delay)
        rep.add(
            sec,
            f"configured Ts [ms] with the configured delay ({cfg.implementation.delay:g} sample)",
            ct.Ts * 1e3,
            need * 1e3,
            bool(ct.Ts <= need),
            "must not exceed the largest Ts of its delay",
        )
        done("sample-time map")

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

    # -- ablations ---------------------------------------------------------------------------
    stage("comparison controller")
    # The paper's comparison without a valve limit (Figs. 8-11 show it with and without).
    for label, u_max in (("with the valve limit", ct.u_max), ("without a valve limit", 0.0)):
        rep.runs[f"quad {label}"] = simulate.closed_loop(
            ffi, lib, with_controller(cfg, u_max=u_max), barrier="quadratic"
        )
    done("comparison controller")
    if executor is not None:
        stage("ablations")
        rep.ablation = ablation.table(cfg, generated, cache, executor)
        sec = (
            f"Ablations at {implementation_text(cfg)}, the default scenario (judged by the"
            " state bounds kc and faults: only the log BLF has barriers kb on its z)"
        )
        for o in rep.ablation:
            rep.add(
                sec,
                f"{o.variant}: smallest state-bound margin",
                o.margin,
                None,
                None,
                ("held" if o.held else "broke a bound" + (f", first fault {o.first_status} at t ="
                 f" {o.first_fault:.4g} s"
                 if o.first_fault is not None else ""))
                + f"; max|x|/kc = {', '.join(f'{r:.3f}' for r in o.ratios_x)};"
                f" {o.saturated} samples saturated; RMS z1 after {ablation.SETTLE:g} s ="
                f" {math.degrees(o.tracking_rms):.3g} deg",
            )  # fmt: skip
        # The paper's quadratic is a sampling casualty, not a barrier one: its robust term has
        # a gain near 3e5 1/s, so it needs Ts of a few microseconds.
        for d in (0.0, 1.0):
            fast = with_implementation(with_plant_step(with_controller(cfg, Ts=FAST_TS)), delay=d)
            tr = simulate.closed_loop(ffi, lib, fast, barrier="quadratic")
            with np.errstate(invalid="ignore"):
                rxq, _ = tr.ratios(cfg.kc, ct.kb)
            rep.add(
                sec,
                f"paper's quadratic at Ts = {FAST_TS * 1e6:g} us, delay {d:g} sample:"
                " smallest state-bound margin",
                float(1 - np.nanmax(rxq)),
                None,
                None,
                f"max|x|/kc = {', '.join(f'{r:.3f}' for r in rxq)};"
                f" {int(np.sum(tr.status == 1))} of {len(tr.t)} samples saturated",
            )
        done("ablations")
        stage("scenario search")
        found = ablation.search(cfg, generated, cache, executor, search_scenarios,
                                progress=counter("scenario search"))  # fmt: skip
        rep.search = found
        sec = (
            f"Scenario search: {found.scenarios} admissible scenarios (seed {found.seed}),"
            " derived vs normalised quadratic vs adaptation off"
        )
        for key, count in found.tally().items():
            rep.add(sec, f"derived vs normalised quadratic: {key}", count)
        for key, count in found.derived_faults().items():
            rep.add(sec, f"derived controller broken, {key}", count, None, None,
                    "ERR_STATE: a state reached its bound kc; ERR_BARRIER: an error z_i reached"
                    " its barrier kb_i: the sampled, delayed loop did not keep the barrier set"
                    " from that initial error")  # fmt: skip
        rep.add(
            sec,
            "scenarios where the barrier holds and the normalised quadratic breaks a bound",
            len(found.barrier_cases),
            None,
            None,
            _case(found, found.barrier_cases[0], ("derived", "normalised quadratic"))
            if found.barrier_cases
            else "none within this range",
        )
        rep.add(
            sec,
            f"scenarios where adaptation lowers RMS z1 by >= {ablation.MEASURABLE:.0%}",
            len(found.adaptation_cases),
            None,
            None,
            (_case(found, found.adaptation_cases[0], ("derived", "adaptation off"))
             if found.adaptation_cases else "none within this range")
            + (f"; the largest reduction seen: {found.best_adaptation_gain:+.1%}"
               if np.isfinite(found.best_adaptation_gain) else "; both never held together"),
        )  # fmt: skip
        done("scenario search")
    return rep
