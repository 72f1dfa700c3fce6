"""``make verify`` for a chain config (any plant described by a [chain] table).

The EHS's report (verify/__main__.py, verify/report.py) checks the paper's own claims as well;
a chain config gets the checks that hold for every design of the family:

1. **Kernel against its independent reference.** The compiled law (double, and the quadratic
   comparison build) against the SymPy derivation of ``verify.chain_reference`` at points
   spread over the barrier set (|z_i| <= 0.95 kb_i, each point's errors at a scale drawn
   log-uniformly over three decades) and inside the state bounds; the float build against the
   same reference.
2. **Closed loop under the implementation model** (the config's delay, encoder, noise): the
   double and the float build, every state bound over every integrator step, every barrier,
   no fault.
3. **Lyapunov identity** along the continuous closed loop (exact states, no delay): dV/dt
   minus the derivation's exact prediction (``codegen.lyapunov.chain_certificate``), relative
   to max|dV/dt|; where the control saturates the identity does not apply and those samples
   are left out (their count is reported).

What is proven and what is simulated: (1) and (3) are identities checked numerically at the
stated points; (2) is a simulation of one scenario with the stated sample time, delay and
noise, not a proof that the constraints hold for every initial state.
"""

from __future__ import annotations

import io
import math
import sys
from pathlib import Path

import casadi as ca
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from codegen import design, lyapunov
from codegen.chain_config import ChainConfig
from codegen.manifest import Manifest
from codegen.parameters import kernel_params
from codegen.trajectory import reference_function
from verify import chain_reference, float_margin, kernel, simulate, tolerances
from verify.report import Row, fmt

SATURATED = 1


def points(cfg: ChainConfig, count: int, seed: int = 1):
    """States, references and weights spread over the barrier set and inside the bounds."""
    d = design.of(cfg)
    rng = np.random.default_rng(seed)
    n, ct = d.n, cfg.controller
    ref = reference_function(cfg.reference, n + 1)
    t = rng.uniform(0, 2 * math.pi / max(max(t.omega for t in cfg.reference.terms), 1e-9), count)
    yd = np.array([np.array(ref(ti)).ravel() for ti in t])
    weights = [rng.normal(0, 1, (count, s)) for s in d.sizes]
    k = np.asarray(kernel_params(cfg))
    # |z_i| up to 0.95 kb_i, each point at its own scale (log-uniform over three decades):
    # near the barrier the virtual controls of a long chain put x outside its bounds, near
    # the reference they do not, and both ends are wanted
    scale = 10.0 ** rng.uniform(-3, 0, (count, 1))
    z = rng.uniform(-1, 1, (count, n)) * scale * tolerances.BARRIER_FILL * np.asarray(ct.kb)
    law = chain_reference.controller(d, cfg.controller.barrier)
    x = chain_reference.states(law, n, z, yd, weights, k)
    inside = np.all(np.abs(x) < np.asarray(cfg.kc), axis=1)
    return x[inside], yd[inside], [w[inside] for w in weights], k, int(count - inside.sum())


def kernel_rows(ffi, lib, cfg: ChainConfig, m: Manifest, count: int) -> list[Row]:
    d = design.of(cfg)
    x, yd, weights, k, outside = points(cfg, count)
    rows = []
    for role, real, tol in (
        ("log", "double", tolerances.C_VS_REFERENCE),
        ("quadratic", "double", tolerances.C_VS_REFERENCE),
        ("f32", "float", tolerances.F32_VS_DOUBLE),
    ):
        barrier = m.build(role).barrier
        ref = chain_reference.controller(d, barrier)(x, yd, weights, k)
        u, z, rates, status = kernel.law_points(
            ffi, lib, m.build(role).prefix, cfg, x, yd, weights, real
        )
        ok = status >= 0
        want = np.column_stack([ref["u"], ref["z"], *ref["dW"]])[ok]
        got = np.column_stack([u, z, rates])[ok]
        err = tolerances.normwise_error(got, want)
        rows.append(
            Row(
                "Kernel against the SymPy reference",
                f"{role} build ({real}, {barrier}) vs reference",
                err,
                tol,
                bool(ok.all() and err <= tol),
                f"{int(ok.sum())} points over |z_i| <= {tolerances.BARRIER_FILL} kb_i inside the"
                f" bounds ({outside} drawn outside kc left out); normwise over u, z, dW",
            )
        )
    return rows


def closed_loop_rows(ffi, lib, cfg: ChainConfig, m: Manifest) -> tuple[list[Row], dict]:
    im = cfg.implementation
    model = f"Ts = {cfg.controller.Ts * 1e3:g} ms, delay {im.delay:g} Ts, " + (
        f"encoder {im.encoder_counts} counts" if im.encoder_counts else "x1 exact"
    )
    rows, runs = [], {}
    for role in ("log", "f32"):
        tr = simulate.closed_loop(ffi, lib, cfg, barrier=role)
        runs[role] = tr
        xr, zr = tr.ratios(cfg.kc, cfg.controller.kb)
        section = "Closed loop (sampled, implementation model)"
        rows.append(
            Row(section, f"{role}: max |x_i|/kc_i", float(xr.max()), 1.0, bool(xr.max() < 1),
                f"per state {np.round(xr, 3).tolist()}; {model}; {cfg.simulation.duration:g} s")
        )  # fmt: skip
        rows.append(
            Row(section, f"{role}: max |z_i|/kb_i", float(zr.max()), 1.0, bool(zr.max() < 1),
                f"per state {np.round(zr, 3).tolist()}")
        )  # fmt: skip
        bad = np.nonzero(tr.status < 0)[0]
        names = simulate.status_names(lib, m.build(role).prefix)
        first = (
            f"; the first: {names[int(tr.status[bad[0]])]} at t = {tr.t[bad[0]]:.4g} s"
            if len(bad)
            else ""
        )
        rows.append(
            Row(section, f"{role}: faults", tr.faults, 0, tr.faults == 0, f"samples < 0{first}")
        )
        sat = int(np.sum(tr.status == SATURATED))
        rows.append(Row(section, f"{role}: saturated samples", sat, None, None, f"of {len(tr.t)}"))
    du = float(np.max(np.abs(runs["f32"].u - runs["log"].u)))
    rows.append(
        Row("Closed loop (sampled, implementation model)", "max |u_f32 - u| along the run", du,
            None, None, f"[{design.of(cfg).chain.input_unit}]")
    )  # fmt: skip
    return rows, runs


def _identity(cfg: ChainConfig, x, yd, weights, t, u) -> tuple[float, int]:
    """max|dV/dt - prediction| / max|dV/dt| at these points (ideal weights 0: the identity
    does not depend on them), and the number of points."""
    N = len(x)
    if N == 0:
        return math.nan, 0
    d = design.of(cfg)
    f = lyapunov.chain_certificate(cfg, cfg.controller.barrier)
    zeros = [np.zeros((N, s)) for s in d.sizes]
    k = np.tile(np.asarray(kernel_params(cfg)), (N, 1))
    args = [x, yd, *weights, *zeros, k, t, u]
    out = f.map(N)(*(ca.DM(np.asarray(a, float).reshape(N, -1).T) for a in args))
    vdot, identity = np.asarray(out[1]).ravel(), np.asarray(out[4]).ravel()
    return float(np.max(np.abs(identity)) / max(np.max(np.abs(vdot)), 1e-300)), N


def lyapunov_rows(ffi, lib, cfg: ChainConfig, count: int) -> tuple[list[Row], dict]:
    section = "Lyapunov identity: dV/dt against the derivation's exact prediction"
    tol = tolerances.LYAPUNOV_IDENTITY
    x, yd, weights, _, _ = points(cfg, count)
    law = chain_reference.controller(design.of(cfg), cfg.controller.barrier)
    u = law(x, yd, weights, np.asarray(kernel_params(cfg)))["u"]
    at_points, n_points = _identity(cfg, x, yd, weights, np.zeros(len(x)), u)
    tr = simulate.closed_loop(ffi, lib, cfg, continuous=True)
    ok = tr.status == 0  # a saturated or faulted sample applied another u than the law's
    along, n_loop = _identity(cfg, tr.x[ok], tr.yd[ok], [w[ok] for w in tr.W], tr.t[ok], tr.u[ok])
    rows = [
        Row(section, "at the kernel's points, relative to max|dV/dt|", at_points, tol,
            bool(at_points <= tol), f"{n_points} points, u the law's (unsaturated)"),
        Row(section, "along the continuous closed loop, relative", along, tol,
            bool(n_loop > 0 and along <= tol),
            f"{n_loop} of {len(tr.t)} samples (saturated and faulted ones left out); exact"
            " states, no delay" + ("" if n_loop else ": no sample applied the law's own u")),
    ]  # fmt: skip
    return rows, {"continuous": tr}


def figure(cfg: ChainConfig, tr: simulate.Trajectory) -> bytes:
    """x_i against +-kc_i and z_i against +-kb_i over the sampled run; u against +-u_max and
    the weight norms below."""
    ch = design.of(cfg).chain
    n = ch.n
    fig, axes = plt.subplots(n + 1, 2, figsize=(10, 1.2 + 1.9 * (n + 1)), sharex=True,
                             squeeze=False, layout="constrained")  # fmt: skip
    fig.suptitle(f"{cfg.name}: closed loop, {ch.plant}", fontsize=10)
    for i in range(n):
        ax, az = axes[i]
        ax.plot(tr.t, tr.x[:, i], lw=1, label=f"x{i + 1}")
        if i == 0:
            ax.plot(tr.t, tr.yd[:, 0], "k:", lw=1.1, label="y_d")
        for s in (1, -1):
            ax.axhline(s * cfg.kc[i], color="crimson", ls="--", lw=0.9)
            az.axhline(s * cfg.controller.kb[i], color="crimson", ls="--", lw=0.9)
        az.plot(tr.t, tr.z[:, i], lw=1, color="tab:green")
        ax.set_ylabel(f"x{i + 1} [{ch.state_units[i]}]", fontsize=8)
        az.set_ylabel(f"z{i + 1}", fontsize=8)
        for a in (ax, az):
            a.grid(alpha=0.3)
    au, aw = axes[n]
    au.plot(tr.t, tr.u, lw=0.8, color="tab:purple")
    if cfg.controller.u_max > 0:
        for sgn in (1, -1):
            au.axhline(sgn * cfg.controller.u_max, color="crimson", ls="--", lw=0.9)
    au.set_ylabel(f"u [{ch.input_unit}]", fontsize=8)
    for j, w in enumerate(tr.W):
        aw.plot(tr.t, np.linalg.norm(w, axis=1), lw=1, label=f"|W{j + 1}|")
    aw.set_ylabel("weight norms", fontsize=8)
    aw.legend(fontsize=8)
    for a in (au, aw):
        a.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    axes[0, 0].set_title("states and their bounds kc (dashed)", fontsize=9)
    axes[0, 1].set_title("errors z and the barriers kb (dashed)", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def markdown(cfg: ChainConfig, rows: list[Row]) -> str:
    ch = design.of(cfg).chain
    im = cfg.implementation
    lines = [
        f"# Verification of {cfg.name}: {ch.plant}",
        "",
        f"Written by `make verify CONFIG=configs/{cfg.name}.toml` (`verify/chain_verify.py`)"
        f" from `configs/{cfg.name}.toml`.",
        "",
        "Source of the plant's values: " + " ".join(cfg.source.split()),
        "",
        f"Premises: sample time Ts = {cfg.controller.Ts:g} s, delay {im.delay:g} Ts,"
        f" encoder {im.encoder_counts or 'none'}, noise std {list(im.noise_std)}, one scenario of"
        f" {cfg.simulation.duration:g} s from x(0) = {list(cfg.initial.x)}. The kernel and"
        " Lyapunov rows are identities checked at the stated points; the closed-loop rows are"
        " a simulation of that one scenario, not a proof. The runtime checks |x_i| < kc_i and"
        " |z_i| < kb_i both: kb_i <= kc_i alone does not make the barriers keep the bounds for"
        " i >= 2 (kc_i >= kb_i + sup|alpha_{i-1}| would; it is not checked here).",
        "",
        "| section | quantity | value | bound | result | note |",
        "|---|---|---:|---:|---|---|",
    ]
    for r in rows:
        result = "info" if r.ok is None else ("pass" if r.ok else "**FAIL**")
        cells = [r.section, r.quantity, fmt(r.value), fmt(r.bound), result, r.note]
        lines.append("| " + " | ".join(c.replace("|", "&#124;") for c in cells) + " |")
    lines += ["", f"![closed loop](figures/{cfg.name}_closed_loop.png)", ""]
    return "\n".join(lines)


def run(ffi, lib, cfg: ChainConfig, m: Manifest, out: Path, count: int, progress=print) -> int:
    """Every check, the report into ``out``; returns the number of failed checks."""
    progress("kernel against the SymPy reference ...")
    rows = kernel_rows(ffi, lib, cfg, m, count)
    progress("the conservative barrier check near the barriers ...")
    measured = float_margin.measure(ffi, lib, cfg, m)
    rows += [Row(*r) for r in float_margin.rows("Barrier check near the barriers", measured)]
    progress("closed loop, double and float ...")
    loop, runs = closed_loop_rows(ffi, lib, cfg, m)
    progress("Lyapunov identity along the continuous loop ...")
    lyap, _ = lyapunov_rows(ffi, lib, cfg, count)
    rows += loop + lyap
    width = max(len(r.quantity) for r in rows)
    for r in rows:
        result = "info" if r.ok is None else ("pass" if r.ok else "FAIL")
        print(f"  {r.quantity:<{width}}  {fmt(r.value):>11}  {fmt(r.bound):>9}  {result}")
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "figures" / f"{cfg.name}_closed_loop.png").write_bytes(figure(cfg, runs["log"]))
    (out / "verification.md").write_text(markdown(cfg, rows))
    print(f"wrote {out / 'verification.md'}", file=sys.stderr)
    failed = sum(r.ok is False for r in rows)
    print(f"{sum(r.ok is not None for r in rows) - failed} passed, {failed} failed")
    return failed
