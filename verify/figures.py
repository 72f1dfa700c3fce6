"""The paper's Figures 3-11 (and two of our own) as PNG, from the report's runs.

Degrees on the angle axes, as the paper plots them; SI everywhere else. PNGs are written
without a timestamp so that the same runs give the same bytes.
"""

from __future__ import annotations

import io

import matplotlib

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

    fig, ax = _axes("Sample-time sweep", "smallest constraint margin")
    ts = np.array([s[0] for s in rep.sweep]) * 1e3
    margin = np.array([max(s[2], -1.0) for s in rep.sweep])
    ax.plot(ts, margin, "o-", ms=3)
    ax.axhline(0, color="crimson", lw=0.9, ls="--")
    ax.axvline(cfg.controller.Ts * 1e3, color="gray", lw=0.9, ls=":", label="configured Ts")
    ax.set_xlabel("Ts [ms]")
    ax.legend(fontsize=8)
    figs["ts_sweep.png"] = _png(fig)
    return figs
