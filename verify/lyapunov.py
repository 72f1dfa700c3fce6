"""The Lyapunov inequality (37), checked pointwise along the true closed loop.

V = sum_i V_i (40) with the barrier part of the chosen Lyapunov function and
sigma_i/2 |W_i - W_i*|^2. Its time derivative is taken by CasADi AD along the *true* dynamics:
the plant's own friction, leakage and disturbances, the control law's u, the adaptive laws and
y_d^(k)' = y_d^(k+1). With the ideal weights W* = 0, the approximation errors are the
uncertainties themselves (eps_i = phi_i), and (37) reads

    dV/dt <= -sum_i c_i z_i xi_i - sum_i tau_i |W_i|^2 + eps1^2 + d1^2 + eps2^2/2 + d2^2/2.

``margin`` = right side - left side must be >= 0 wherever the derivation is right. (The
least-squares W* of the report belongs to the verification-report issue.)

The derivation also predicts dV/dt *exactly*: the nominal part plus the residual its Young
inequalities bound,

    R = xi2 (phi1 + d1) - xi2^2 + xi3 (phi2 + d2) - xi3^2
        - xi3 a (phi1 + d1) - xi3^2 a^2 (1 + |S1|^2/2),        a = d alpha2 / d x2,

so ``identity`` = dV/dt - (nominal + R) is zero to rounding for the derived law and not for a
law with a wrong term: a test with far more power than the inequality, whose right side
(phi^2 with phi ~ 1e5) leaves a wide slack.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from codegen.backstepping import DERIVED, Form, derive, kernel_params
from codegen.config import Config
from codegen.plant import Model, param_values
from codegen.rbf import basis1
from verify.points import Points


def certificate(cfg: Config, barrier: str = "log", form: Form = DERIVED) -> ca.Function:
    """(x, yd, W1, W2, k, t) -> (Vdot, right side of (37), margin), for the config's plant."""
    law = derive(cfg, barrier, form)
    T = law.terms
    model = Model()
    plant = ca.DM(param_values(cfg.plant))
    t = ca.SX.sym("t")
    x, yd, (W1, W2), k = law.x, law.yd, law.weights, law.k
    at = (ca.vertcat(model.x, model.u, model.t, model.p), ca.vertcat(x, law.u, t, plant))
    xdot, phi1, phi2, d1, d2 = (
        ca.substitute(e, *at) for e in (model.xdot, model.phi1, model.phi2, model.d1, model.d2)
    )
    dW1, dW2 = law.dW
    yd_dot = ca.vertcat(yd[1:], 0)  # the last entry is never read by z (checked in derive)

    def rate(e: ca.SX) -> ca.SX:
        return (
            ca.jtimes(e, x, xdot)
            + ca.jtimes(e, yd, yd_dot)
            + ca.jtimes(e, W1, dW1)
            + ca.jtimes(e, W2, dW2)
        )

    K = dict(
        zip(
            ("c1", "c2", "c3", "kb1_sq", "kb2_sq", "kb3_sq", "s1i", "s2i", "tau1", "tau2"),
            ca.vertsplit(k)[:10],
            strict=True,
        )
    )
    z = [T[f"z{i}"] for i in (1, 2, 3)]
    xi = [T[f"xi{i}"] for i in (1, 2, 3)]
    vdot = sum(xi[i] * rate(z[i]) for i in range(3))
    vdot += ca.dot(W1, dW1) / K["s1i"] + ca.dot(W2, dW2) / K["s2i"]
    gains = (K["c1"], K["c2"], K["c3"])
    nominal = -sum(gains[i] * z[i] * xi[i] for i in range(3))
    nominal -= K["tau1"] * ca.dot(W1, W1) + K["tau2"] * ca.dot(W2, W2)
    right = nominal + phi1**2 + d1**2 + phi2**2 / 2 + d2**2 / 2
    a = T["dalpha2_dx2"]
    S1 = basis1(x[1], cfg.rbf1)
    residual = (
        xi[1] * (phi1 + d1)
        - xi[1] ** 2
        + xi[2] * (phi2 + d2)
        - xi[2] ** 2
        - xi[2] * a * (phi1 + d1)
        - xi[2] ** 2 * a**2 * (1 + ca.dot(S1, S1) / 2)
    )
    return ca.Function(
        "certificate",
        [x, yd, W1, W2, k, t],
        [vdot, right, right - vdot, vdot - (nominal + residual)],
        ["x", "yd", "W1", "W2", "k", "t"],
        ["Vdot", "right", "margin", "identity"],
    )


def margins(cfg: Config, pts: Points, barrier: str = "log", form: Form = DERIVED, t: float = 0.0):
    """(Vdot, margin of (37), identity residual) at each point, arrays of shape (N,)."""
    f = certificate(cfg, barrier, form).map(len(pts))
    vdot, _, margin, identity = f(
        pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, np.asarray(kernel_params(cfg)), t
    )
    return tuple(np.asarray(v).ravel() for v in (vdot, margin, identity))
