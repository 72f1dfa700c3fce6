"""The paper's Figures 3-11 (and two of our own) as PNG, from the report's runs.

Degrees on the angle axes, as the paper plots them; SI everywhere else. PNGs are written
without a timestamp so that the same runs give the same bytes.
"""

from __future__ import annotations

import io

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from codegen.config import Config
from verify.report import Report

DEG = 180 / np.pi


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def _axes(title: str, ylabel: str):
    fig, ax = plt.subplots(figsize=(7.5, 3.2), layout="constrained")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return fig, ax


def _bounds(ax, bound: float, label: str) -> None:
    for s in (1, -1):
        ax.axhline(s * bound, color="crimson", lw=0.9, ls="--", label=label if s > 0 else None)


def _state_figure(cfg: Config, runs: dict, i: int, title: str) -> bytes:
    scale, unit = ((DEG, "deg"), (DEG, "deg/s"), (1.0, "rad/s$^2$"))[i]
    fig, ax = _axes(title, f"x{i + 1} [{unit}]")
    for label, tr in runs.items():
        ax.plot(tr.t, tr.x[:, i] * scale, lw=1, label=label)
    if i == 0:
        tr = next(iter(runs.values()))
        ax.plot(tr.t, tr.yd[:, 0] * DEG, "k:", lw=1, label="$y_d$")
    _bounds(ax, cfg.kc[i] * scale, f"$\\pm k_{{c{i + 1}}}$")
    ax.legend(fontsize=8, loc="upper right")
    return _png(fig)


def _u_figure(runs: dict, title: str, u_max: float) -> bytes:
    fig, ax = _axes(title, "u [V]")
    for label, tr in runs.items():
        ax.plot(tr.t, tr.u, lw=1, label=label)
    if u_max > 0:
        _bounds(ax, u_max, "$\\pm u_{max}$")
    ax.legend(fontsize=8, loc="upper right")
    return _png(fig)


def render(cfg: Config, rep: Report) -> dict[str, bytes]:
    """{file name: PNG bytes} for every figure of the report."""
    blf = {"BLF controller": rep.runs["zoh"]}
    # the unlimited run first, so the valve-limited one is drawn on top of its wider swings
    quad = {
        k.replace("quad ", "quadratic V, "): v
        for k, v in sorted(rep.runs.items(), key=lambda kv: "without" not in kv[0])
        if k.startswith("quad")
    }
    figs = {
        "fig03_x1.png": _state_figure(cfg, blf, 0, "Fig. 3: x1 and y_d"),
        "fig04_x2.png": _state_figure(cfg, blf, 1, "Fig. 4: x2"),
        "fig05_x3.png": _state_figure(cfg, blf, 2, "Fig. 5: x3"),
        "fig06_u.png": _u_figure(blf, "Fig. 6: u", cfg.controller.u_max),
    }
    fig, ax = _axes("Fig. 7: weight norms", "norm")
    tr = rep.runs["zoh"]
    ax.semilogy(tr.t, np.linalg.norm(tr.W1, axis=1) + 1e-300, lw=1, label="$\\|\\hat W_1\\|$")
    ax.semilogy(tr.t, np.linalg.norm(tr.W2, axis=1) + 1e-300, lw=1, label="$\\|\\hat W_2\\|$")
    ax.legend(fontsize=8)
    figs["fig07_weights.png"] = _png(fig)
    figs["fig08_quad_x1.png"] = _state_figure(cfg, quad, 0, "Fig. 8: x1, without state constraints")
    figs["fig09_quad_x2.png"] = _state_figure(cfg, quad, 1, "Fig. 9: x2, without state constraints")
    figs["fig10_quad_x3.png"] = _state_figure(
        cfg, quad, 2, "Fig. 10: x3, without state constraints"
    )
    figs["fig11_quad_u.png"] = _u_figure(
        quad, "Fig. 11: u, without state constraints", cfg.controller.u_max
    )

    A = rep.lyap
    fig, ax = _axes("Lyapunov: V and the margin of (37) along the continuous closed loop", "")
    ax.semilogy(A.t, A.V, lw=1, label="V")
    ax.semilogy(A.t, np.maximum(A.margin37, 1e-300), lw=1, label="right side of (37) - dV/dt")
    ax.legend(fontsize=8)
    figs["lyapunov.png"] = _png(fig)

    if rep.ts_map is not None:
        figs["ts_map.png"] = _ts_map_figure(cfg, rep.ts_map)
    if rep.ablation:
        figs["ablation.png"] = _ablation_figure(cfg, rep)
    return figs


def _ts_map_figure(cfg: Config, m) -> bytes:
    """Margin over Ts, a line per plant, solid without delay and dashed with it."""
    fig, ax = plt.subplots(figsize=(7.5, 3.8), layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, plant in enumerate(m.plants):
        for d in m.delays:
            ts, margin = m.margin(plant, d)
            ax.semilogx(ts * 1e3, np.maximum(margin, -1.0), "o-" if d == 0 else "s--", ms=2.5,
                        lw=1, color=colours[j % len(colours)],
                        label=f"{plant}, delay {d:g}")  # fmt: skip
    ax.axhline(0, color="crimson", lw=0.9, ls="--")
    ax.axvline(cfg.controller.Ts * 1e3, color="gray", lw=0.9, ls=":", label="configured Ts")
    ax.set_xlabel("Ts [ms]")
    ax.set_ylabel("smallest constraint margin (clipped at -1)")
    ax.set_title(
        "Sample-time map: 1 - max(|x_i|/kc_i, |z_i|/kb_i) over each run, up to its first fault",
        fontsize=10,
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower left")
    return _png(fig)


def _ablation_figure(cfg: Config, rep: Report) -> bytes:
    """Margin and RMS tracking error of each ablation variant."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.2), layout="constrained")
    names = [o.variant for o in rep.ablation]
    y = np.arange(len(names))
    a1.barh(y, [max(o.margin, -1.0) for o in rep.ablation],
            color=["tab:blue" if o.held else "crimson" for o in rep.ablation])  # fmt: skip
    a1.set_yticks(y, names, fontsize=8)
    a1.axvline(0, color="k", lw=0.8)
    a1.set_xlabel("smallest state-bound margin 1 - max|x_i|/kc_i")
    a1.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    a2.barh(y, [np.degrees(o.tracking_rms) for o in rep.ablation], color="tab:gray")
    a2.set_yticks(y, [""] * len(names))
    a2.set_xscale("log")
    a2.set_xlabel("RMS z1 after 1 s [deg]")
    fig.suptitle("Ablations at the configured Ts, delay and valve limit", fontsize=10)
    return _png(fig)
