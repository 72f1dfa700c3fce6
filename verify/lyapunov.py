"""The Lyapunov argument of Theorem 1 checked on trajectories and at sampled points.

The certificate itself (V, dV/dt, the right side of (37), the exact prediction of dV/dt) is
built in ``codegen.lyapunov`` and generated to C (generated/ehs_lyapunov.c); here it is
evaluated, and the constants of (42) and (45) are computed from the trajectory:

- W_i* is the least-squares fit of phi_i by W^T S_i over the samples the trajectory visits
  (the ideal weights are whatever approximates best where the system actually goes);
- eps_i(t) = phi_i - W_i*^T S_i and d_i(t) along the run; their sup over the run are the
  bounds eps_bar_i, d_bar_i;
- a = min{2c_1, 2c_2, 2c_3, tau_1/sigma_1, tau_2/sigma_2} and
  b = eps_bar1^2 + d_bar1^2 + eps_bar2^2/2 + d_bar2^2/2 + |W1*|^2/2 + sum_i tau_i |W_i*|^2/2,
  as the paper defines them below (41); (42) is dV/dt <= -a V + b;
- (45): |z1| <= kb1 sqrt(1 - exp(-2 (V(0) e^{-at} + b/a))), and as t -> inf kb1 sqrt(1 - e^{-2b/a}).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from codegen import lyapunov as symbolic
from codegen.backstepping import DERIVED, Form, derive, kernel_params
from codegen.config import Config
from codegen.plant import Model, param_values
from codegen.rbf import basis1, basis2
from verify.points import Points
from verify.simulate import Trajectory


def margins(cfg: Config, pts: Points, barrier: str = "log", form: Form = DERIVED, t: float = 0.0):
    """(dV/dt, margin of (37), identity residual) at each point with W* = 0, each (N,), when
    the law of ``form`` (the derived one, or the paper's printed (34)) drives the plant.

    Evaluated by CasADi, so that any form, also those not generated to C, can be judged.
    """
    k = np.asarray(kernel_params(cfg))
    law = derive(cfg, barrier, form).function().map(len(pts))
    u = np.asarray(law(pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, k)[0]).ravel()
    f = symbolic.certificate(cfg, barrier).map(len(pts))
    zeros = (np.zeros(len(cfg.rbf1.centres)), np.zeros(len(cfg.rbf2.centres)))
    out = f(pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, *zeros, k, t, u)
    named = dict(zip(symbolic.OUTPUTS, (np.asarray(v).ravel() for v in out), strict=True))
    return named["Vdot"], named["margin37"], named["identity"]


def ideal_weights(cfg: Config, tr: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """W1*, W2*: least-squares fits of phi1(x2), phi2(x2, x3) over the trajectory's samples."""
    model = Model()
    x2, x3 = ca.SX.sym("x2"), ca.SX.sym("x3")
    S = ca.Function("S", [x2, x3], [basis1(x2, cfg.rbf1), basis2(x2, x3, cfg.rbf2)])
    n = len(tr.t)
    S1, S2 = (np.asarray(m).T for m in S.map(n)(tr.x[:, 1], tr.x[:, 2]))
    phi = model.uncertainties().map(n)(tr.x.T, tr.t, np.asarray(param_values(cfg.plant)))
    phi1, phi2 = np.asarray(phi[0]).ravel(), np.asarray(phi[1]).ravel()
    W1s = np.linalg.lstsq(S1, phi1, rcond=None)[0]
    W2s = np.linalg.lstsq(S2, phi2, rcond=None)[0]
    return W1s, W2s


@dataclass(frozen=True)
class Analysis:
    """The Lyapunov quantities of one run (see the module docstring)."""

    W1s: np.ndarray
    W2s: np.ndarray
    t: np.ndarray
    V: np.ndarray
    Vdot: np.ndarray
    margin37: np.ndarray  # right side of (37) minus dV/dt, per sample
    identity: np.ndarray  # dV/dt minus the derivation's exact prediction, per sample
    margin42: np.ndarray  # -aV + b - dV/dt, per sample
    unsaturated: np.ndarray  # samples where the applied u is the law's own (status OK)
    eps_bar: tuple[float, float]
    d_bar: tuple[float, float]
    a: float
    b: float
    z1_bound_final: float  # (45) as t -> inf
    z1_bound_t: np.ndarray  # (45) at each sample
    kb1: float

    @property
    def vacuous(self) -> bool:
        """(45) says nothing when its bound is no smaller than kb1 (to double precision)."""
        return not self.z1_bound_final < self.kb1 * (1 - 1e-12)


def analyse(ffi, lib, cfg: Config, tr: Trajectory, barrier: str = "log") -> Analysis:
    """The certificate (in C) along a logged run, W* fitted to it, and (42), (45)."""
    W1s, W2s = ideal_weights(cfg, tr)
    n = len(tr.t)
    log = np.column_stack([tr.t, tr.x, tr.yd, tr.u, tr.z, tr.status, tr.W1, tr.W2])
    out = np.empty((n, len(symbolic.OUTPUTS)))
    k = np.asarray(kernel_params(cfg))
    lib.ehs_lyapunov_along(
        int(barrier != "log"),
        n,
        ffi.from_buffer("double[]", np.ascontiguousarray(log)),
        ffi.from_buffer("double[]", W1s),
        ffi.from_buffer("double[]", W2s),
        ffi.from_buffer("double[]", k),
        ffi.from_buffer("double[]", out),
    )
    o = dict(zip(symbolic.OUTPUTS, out.T, strict=True))
    ct = cfg.controller
    eps_bar = (float(np.max(np.abs(o["eps1"]))), float(np.max(np.abs(o["eps2"]))))
    d_bar = (float(np.max(np.abs(o["d1"]))), float(np.max(np.abs(o["d2"]))))
    a = min(2 * ct.c[0], 2 * ct.c[1], 2 * ct.c[2], ct.tau[0] / ct.sigma[0], ct.tau[1] / ct.sigma[1])
    b = (
        eps_bar[0] ** 2
        + d_bar[0] ** 2
        + eps_bar[1] ** 2 / 2
        + d_bar[1] ** 2 / 2
        + W1s @ W1s / 2
        + (ct.tau[0] * W1s @ W1s + ct.tau[1] * W2s @ W2s) / 2
    )
    kb1 = ct.kb[0]
    V0 = o["V"][0]
    with np.errstate(over="ignore"):
        z1_t = kb1 * np.sqrt(-np.expm1(-2 * (V0 * np.exp(-a * (tr.t - tr.t[0])) + b / a)))
    return Analysis(
        W1s=W1s,
        W2s=W2s,
        t=tr.t,
        V=o["V"],
        Vdot=o["Vdot"],
        margin37=o["margin37"],
        identity=o["identity"],
        margin42=-a * o["V"] + b - o["Vdot"],
        unsaturated=tr.status == 0,
        eps_bar=eps_bar,
        d_bar=d_bar,
        a=float(a),
        b=float(b),
        z1_bound_final=float(kb1 * math.sqrt(-math.expm1(-2 * b / a))),
        z1_bound_t=z1_t,
        kb1=kb1,
    )
