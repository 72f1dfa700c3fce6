"""Independent reference implementation of the controller and the plant, for checking the C code.

The generated C kernel comes from a CasADi graph that ``codegen.backstepping`` builds by a
generic loop over the backstepping steps, with partial derivatives from CasADi AD. To check that
code against something that can not share its mistakes, this module derives the same control law
a second way:

- by hand-written, straight-line SymPy steps (step 1, step 2, step 3 of Section 3.1 of Jiang, Sui
  & Tong 2022, with the corrections listed below), partial derivatives by ``sympy.diff``, and
  evaluation through ``sympy.lambdify(..., modules="numpy")`` so that many points are evaluated
  at once;
- the RBF bases, the reference signal and the true plant are typed in again here.

It imports nothing of the toolchain except ``codegen.config`` (data only): no ``casadi``, and none
of ``codegen.backstepping``, ``codegen.rbf``, ``codegen.plant``, ``codegen.trajectory`` or
``codegen.emit``. Keep it that way, or a shared error would pass unnoticed.

Conventions: SI units, angles in radians; x = (x1, x2, x3) = (y [rad], dy/dt [rad/s],
Dm PL / J [rad/s^2]); yd = (y_d, y_d', y_d'', y_d'''). The barrier slot is xi_i = mu_i z_i with
mu_i = 1/(kb_i^2 - z_i^2) for the log barrier Lyapunov function (15) and mu_i = 1 for the
quadratic V_i = z_i^2/2 of the paper's comparison controller.

Where this differs from the printed paper (each follows from the Lyapunov derivation):

- (34)/(35) print (d alpha2/d W1) * W1; the chain rule needs (d alpha2/d W1) * dW1/dt.
- alpha2 reads y_d'' (through d alpha1/dt), so d alpha2/dt has a (d alpha2/d y_d'') y_d''' term.
- (34) is u = -(1/g)[... + Xi]; cancelling -d alpha2/dt in (26) needs +Xi inside v = g u.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from codegen.config import BARRIERS, Config

# Names of the gain and plant parameters, in the order the lambdified functions take them.
_GAIN_NAMES = ("c1", "c2", "c3", "kb1", "kb2", "kb3", "sigma1", "sigma2", "tau1", "tau2")
_PLANT_NAMES = ("J", "Dm", "beta_e", "Vt", "kt", "Ps")

# Keys of the controller's result, in the order the lambdified function returns them.
_SCALAR_OUTPUTS = (
    "z1",
    "z2",
    "z3",
    "alpha1",
    "alpha2",
    "Xi",
    "dalpha2_dx2",
    "v",
    "dalpha2_dx1",
    "dalpha2_dyd0",
    "dalpha2_dyd1",
    "dalpha2_dyd2",
    "dalpha2_known",
)


# ---------------------------------------------------------------------------------------------
# Symbolic building blocks.


def _gaussians_1(x2: sp.Symbol, centres: tuple, width: sp.Symbol) -> list[sp.Expr]:
    """S1_j(x2) = exp(-(x2 - o_j)^2 / w^2), (11) and (46)."""
    return [sp.exp(-((x2 - o) ** 2) / width**2) for o in centres]


def _gaussians_2(x2: sp.Symbol, x3: sp.Symbol, centres: tuple, widths: tuple) -> list[sp.Expr]:
    """S2_j(x2, x3) = exp(-(x2 - a_j)^2 / w2^2) * exp(-(x3 - b_j)^2 / w3^2), (47)."""
    w2, w3 = widths
    return [sp.exp(-((x2 - a) ** 2) / w2**2) * sp.exp(-((x3 - b) ** 2) / w3**2) for a, b in centres]


def _barrier_weight(z: sp.Expr, kb: sp.Symbol, barrier: str) -> sp.Expr:
    """mu = 1/(kb^2 - z^2) for the log barrier, 1 for the quadratic Lyapunov function, 1/kb^2
    for the normalised quadratic z^2/(2 kb^2)."""
    if barrier == "log":
        return 1 / (kb**2 - z**2)
    if barrier == "normalised":
        return 1 / kb**2
    return sp.Integer(1)


def _dot(a: list, b: list) -> sp.Expr:
    return sp.Add(*[p * q for p, q in zip(a, b, strict=True)])


@cache
def _controller_expressions(r1: int, r2: int, barrier: str):
    """The control law as SymPy expressions, parameters left symbolic.

    Returns
    -------
    args : list of sympy.Symbol
        x1, x2, x3, y_d, y_d', y_d'', y_d''', W1_0.., W2_0.., then the gains (``_GAIN_NAMES``),
        the RBF centres o_j, a_j, b_j and the widths w, w2, w3. The plant nominals enter only
        through g, see ``_valve_gain_expression``.
    outputs : list of sympy.Expr
        ``_SCALAR_OUTPUTS`` followed by dW1_0.. and dW2_0...
    """
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    yd0, yd1, yd2, yd3 = sp.symbols("y_d y_d1 y_d2 y_d3", real=True)
    W1 = list(sp.symbols(f"W1_0:{r1}", real=True))
    W2 = list(sp.symbols(f"W2_0:{r2}", real=True))
    c1, c2, c3, kb1, kb2, kb3, sigma1, sigma2, tau1, tau2 = sp.symbols(_GAIN_NAMES, positive=True)
    o = sp.symbols(f"o_0:{r1}", real=True)
    a = sp.symbols(f"a_0:{r2}", real=True)
    b = sp.symbols(f"b_0:{r2}", real=True)
    w, w2, w3 = sp.symbols("w w2 w3", positive=True)

    # Step 1: z1 = x1 - y_d, virtual control (17). dx1/dt = x2 is exact, so d alpha1/dt is known.
    z1 = x1 - yd0
    mu1 = _barrier_weight(z1, kb1, barrier)
    xi1 = mu1 * z1
    alpha1 = yd1 - c1 * z1
    dalpha1 = sp.diff(alpha1, x1) * x2 + sp.diff(alpha1, yd0) * yd1 + sp.diff(alpha1, yd1) * yd2

    # Step 2: z2 = x2 - alpha1, virtual control (24) and adaptive law (25).
    z2 = x2 - alpha1
    mu2 = _barrier_weight(z2, kb2, barrier)
    xi2 = mu2 * z2
    S1 = _gaussians_1(x2, o, w)
    alpha2 = -c2 * z2 - _dot(W1, S1) - xi2 - xi1 / mu2 + dalpha1
    dW1 = [(xi2 * s - tau1 * wj) / sigma1 for s, wj in zip(S1, W1, strict=True)]

    # Step 3: z3 = x3 - alpha2, adaptive law (35) and the actual control v = g u of (34).
    z3 = x3 - alpha2
    mu3 = _barrier_weight(z3, kb3, barrier)
    xi3 = mu3 * z3
    S2 = _gaussians_2(x2, x3, list(zip(a, b, strict=True)), (w2, w3))
    dW2 = [(xi3 * s - tau2 * wj) / sigma2 for s, wj in zip(S2, W2, strict=True)]
    # Known part of d alpha2/dt (27): dx2/dt = x3 + phi1 + d1, and phi1 + d1 is the unknown h.
    dalpha2_dx2 = sp.diff(alpha2, x2)
    known = (
        sp.diff(alpha2, x1) * x2
        + dalpha2_dx2 * x3
        + sp.Add(*[sp.diff(alpha2, wj) * dwj for wj, dwj in zip(W1, dW1, strict=True)])
        + sp.diff(alpha2, yd0) * yd1
        + sp.diff(alpha2, yd1) * yd2
        + sp.diff(alpha2, yd2) * yd3
    )
    # Young's inequality on h = (d alpha2/d x2)(W1*^T S1 + eps1 + d1).
    S1_sq = sp.Add(*[s**2 for s in S1])
    Xi = known - xi3 * dalpha2_dx2**2 * (1 + S1_sq / 2)
    v = -c3 * z3 - _dot(W2, S2) - xi3 - xi2 / mu3 + Xi

    args = [
        x1,
        x2,
        x3,
        yd0,
        yd1,
        yd2,
        yd3,
        *W1,
        *W2,
        c1,
        c2,
        c3,
        kb1,
        kb2,
        kb3,
        sigma1,
        sigma2,
        tau1,
        tau2,
        *o,
        *a,
        *b,
        w,
        w2,
        w3,
    ]
    partials = [sp.diff(alpha2, s) for s in (x1, yd0, yd1, yd2)]
    outputs = [z1, z2, z3, alpha1, alpha2, Xi, dalpha2_dx2, v, *partials, known, *dW1, *dW2]
    return args, outputs


@cache
def _valve_gain_expression():
    """g(x3, s) of (9) with s = sign(u) in {+1, -1}; returns (args, expression)."""
    x3, s = sp.symbols("x3 s", real=True)
    J, Dm, beta_e, Vt, kt, Ps = sp.symbols(_PLANT_NAMES, positive=True)
    g = 4 * Dm * beta_e * kt / (J * Vt) * sp.sqrt(Ps - s * J * x3 / Dm)
    return [x3, s, J, Dm, beta_e, Vt, kt, Ps], g


# ---------------------------------------------------------------------------------------------
# Numeric functions. The expressions depend only on (r1, r2, barrier) and are lambdified once
# per structure; every number of the config enters as an argument, so it reaches numpy as the
# exact double (no decimal printing of constants) and configs of one shape share the work.


@cache
def _controller_lambdified(r1: int, r2: int, barrier: str):
    args, outputs = _controller_expressions(r1, r2, barrier)
    return sp.lambdify(args, outputs, modules="numpy", cse=True)


@cache
def _valve_gain_lambdified():
    args, g = _valve_gain_expression()
    return sp.lambdify(args, g, modules="numpy")


def _parameter_values(cfg: Config) -> list[float]:
    """The numbers for the parameter symbols of ``_controller_expressions``, in its order."""
    ct = cfg.controller
    return [
        *ct.c,
        *ct.kb,
        *ct.sigma,
        *ct.tau,
        *cfg.rbf1.centres,
        *(a for a, _ in cfg.rbf2.centres),
        *(b for _, b in cfg.rbf2.centres),
        cfg.rbf1.width,
        *cfg.rbf2.widths,
    ]


_BOUND: dict[tuple[str, str], tuple] = {}


def _bound_functions(cfg: Config, barrier: str) -> tuple:
    """(controller fn, valve gain fn, controller parameters, plant nominals) for a config.

    Cached by (``cfg.digest()``, barrier).
    """
    key = (cfg.digest(), barrier)
    if key not in _BOUND:
        r1, r2 = len(cfg.rbf1.centres), len(cfg.rbf2.centres)
        plant = [getattr(cfg.plant, k) for k in _PLANT_NAMES]
        _BOUND[key] = (
            _controller_lambdified(r1, r2, barrier),
            _valve_gain_lambdified(),
            _parameter_values(cfg),
            plant,
        )
    return _BOUND[key]


# ---------------------------------------------------------------------------------------------
# Input checking.


def _rows(name: str, value, width: int) -> tuple[np.ndarray, bool]:
    """``value`` as a float (N, width) array, and whether it was given as a single 1-D point."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape[0] == width:
        return arr[np.newaxis, :], True
    if arr.ndim == 2 and arr.shape[1] == width:
        return arr, False
    raise ValueError(f"{name}: expected shape ({width},) or (N, {width}), got {arr.shape}")


def _common_length(named: dict[str, np.ndarray]) -> int:
    """The shared N of several (N, k) arrays, where N = 1 broadcasts."""
    lengths = {name: a.shape[0] for name, a in named.items()}
    longer = {n for n in lengths.values() if n != 1}
    if len(longer) > 1:
        listing = ", ".join(f"{name} has N = {n}" for name, n in lengths.items())
        raise ValueError(f"inputs disagree on the number of points: {listing}")
    return longer.pop() if longer else 1


# ---------------------------------------------------------------------------------------------
# Public API.


def controller(
    cfg: Config,
    x,
    yd,
    W1,
    W2,
    barrier: str = "log",
) -> dict[str, np.ndarray]:
    """Evaluate the adaptive NN backstepping controller at one or many points.

    Parameters
    ----------
    cfg : Config
        Scenario; uses ``cfg.controller`` (c, kb, sigma, tau), ``cfg.plant`` (J, Dm, beta_e, Vt,
        kt, Ps) and the bases ``cfg.rbf1``, ``cfg.rbf2``. ``cfg.controller.barrier`` is ignored:
        ``barrier`` chooses.
    x : array_like, shape (N, 3) or (3,)
        State (x1 [rad], x2 [rad/s], x3 = Dm PL / J [rad/s^2]).
    yd : array_like, shape (N, 4) or (4,)
        Reference and its derivatives (y_d [rad], y_d' [rad/s], y_d'' [rad/s^2],
        y_d''' [rad/s^3]).
    W1 : array_like, shape (N, r1) or (r1,)
        Estimated weights of network 1, r1 = ``len(cfg.rbf1.centres)``.
    W2 : array_like, shape (N, r2) or (r2,)
        Estimated weights of network 2, r2 = ``len(cfg.rbf2.centres)``.
    barrier : {"log", "quadratic"}
        Log barrier Lyapunov function (the paper's controller) or quadratic (its comparison).

    Returns
    -------
    dict of numpy.ndarray
        ``"u"`` (N,) unsaturated valve voltage [V]; ``"z"`` (N, 3) errors (z1 [rad],
        z2 [rad/s], z3 [rad/s^2]); ``"dW1"`` (N, r1) and ``"dW2"`` (N, r2) weight rates [1/s];
        for inspection ``"alpha1"`` [rad/s], ``"alpha2"`` [rad/s^2], ``"Xi"`` [rad/s^3],
        ``"dalpha2_dx2"`` [1/s] and ``"v"`` = g u [rad/s^3], each (N,). Inputs with N = 1
        broadcast against the others. If every input is a single 1-D point, the leading N axis
        is dropped (``"u"`` is then 0-d).

    Raises
    ------
    ValueError
        On an unknown ``barrier``, on an input of the wrong shape (naming it), or if the inputs
        disagree on N.

    Notes
    -----
    The formulas are evaluated as written everywhere: outside a log barrier (|z_i| >= kb_i) the
    weight mu_i is infinite or negative, and where Ps - sign(u) J x3 / Dm < 0 the valve gain is
    NaN. Check ``"z"`` against ``cfg.controller.kb`` before trusting ``"u"``.
    """
    if barrier not in BARRIERS:
        raise ValueError(f"barrier = {barrier!r}: must be one of {', '.join(BARRIERS)}")
    r1, r2 = len(cfg.rbf1.centres), len(cfg.rbf2.centres)
    xs, x_single = _rows("x", x, 3)
    yds, yd_single = _rows("yd", yd, 4)
    W1s, W1_single = _rows("W1", W1, r1)
    W2s, W2_single = _rows("W2", W2, r2)
    n = _common_length({"x": xs, "yd": yds, "W1": W1s, "W2": W2s})

    control, valve_gain, params, plant = _bound_functions(cfg, barrier)
    columns = [*xs.T, *yds.T, *W1s.T, *W2s.T]
    values = [np.broadcast_to(np.asarray(e, dtype=float), (n,)) for e in control(*columns, *params)]
    named = dict(zip(_SCALAR_OUTPUTS, values[: len(_SCALAR_OUTPUTS)], strict=True))
    dW1 = np.stack(values[len(_SCALAR_OUTPUTS) : len(_SCALAR_OUTPUTS) + r1], axis=1)
    dW2 = np.stack(values[len(_SCALAR_OUTPUTS) + r1 :], axis=1)

    # sign(u) = sign(v) because g > 0; sign(0) = +1 as in (4).
    v = named["v"]
    s = np.where(v >= 0, 1.0, -1.0)
    x3 = np.broadcast_to(xs[:, 2], (n,))
    u = v / valve_gain(x3, s, *plant)

    result = {
        "u": u,
        "z": np.stack([named["z1"], named["z2"], named["z3"]], axis=1),
        "dW1": dW1,
        "dW2": dW2,
        "alpha1": named["alpha1"],
        "alpha2": named["alpha2"],
        "Xi": named["Xi"],
        "dalpha2_dx2": named["dalpha2_dx2"],
        "v": v,
        **{k: named[k] for k in _SCALAR_OUTPUTS if k.startswith("dalpha2_") and k != "dalpha2_dx2"},
    }
    if x_single and yd_single and W1_single and W2_single:
        result = {k: val[0] for k, val in result.items()}
    return result


@cache
def _sine_derivatives():
    """d^i/dt^i of a sin(w t + p), i = 0..3, as one lambdified function of (t, a, w, p)."""
    t, a, w, p = sp.symbols("t a w p", real=True)
    y = a * sp.sin(w * t + p)
    derivatives = [y, sp.diff(y, t), sp.diff(y, t, 2), sp.diff(y, t, 3)]
    return sp.lambdify([t, a, w, p], derivatives, modules="numpy")


def reference_signal(cfg: Config, t) -> np.ndarray:
    """Reference y_d(t) = sum_k a_k sin(w_k t + p_k) and its first three time derivatives.

    Parameters
    ----------
    cfg : Config
        Uses ``cfg.reference.terms`` (amplitude [rad], omega [rad/s], phase [rad]).
    t : float or array_like, shape (N,)
        Time [s].

    Returns
    -------
    numpy.ndarray, shape (N, 4), or (4,) for a scalar ``t``
        Columns y_d [rad], y_d' [rad/s], y_d'' [rad/s^2], y_d''' [rad/s^3].

    Raises
    ------
    ValueError
        If ``t`` has more than one dimension.
    """
    ts = np.asarray(t, dtype=float)
    if ts.ndim > 1:
        raise ValueError(f"t: expected a scalar or shape (N,), got {ts.shape}")
    scalar = ts.ndim == 0
    ts = np.atleast_1d(ts)
    sine = _sine_derivatives()
    total = np.zeros((ts.shape[0], 4))
    for term in cfg.reference.terms:
        parts = sine(ts, term.amplitude, term.omega, term.phase)
        total += np.stack([np.broadcast_to(p, ts.shape) for p in parts], axis=1)
    return total[0] if scalar else total


def plant_rhs(cfg: Config, x, u, t) -> np.ndarray:
    """Right-hand side dx/dt of the true plant (1), (2), (5), with friction, leakage, disturbance.

    Parameters
    ----------
    cfg : Config
        Uses ``cfg.plant`` and its ``friction``, ``leakage`` and ``disturbance``.
    x : array_like, shape (N, 3) or (3,)
        State (x1 [rad], x2 [rad/s], x3 = Dm PL / J [rad/s^2]).
    u : float or array_like, shape (N,)
        Valve voltage [V], already saturated if the caller wants that.
    t : float or array_like, shape (N,)
        Time [s], for the disturbances f(t) and Q(t).

    Returns
    -------
    numpy.ndarray, shape (N, 3), or (3,) for a 1-D ``x`` with scalar ``u`` and ``t``
        (dx1/dt [rad/s], dx2/dt [rad/s^2], dx3/dt [rad/s^3]).

    Raises
    ------
    ValueError
        If ``x``, ``u`` or ``t`` has the wrong shape, or they disagree on N.

    Notes
    -----
    sign(u) = +1 for u >= 0, as in (4). Where Ps - sign(u) PL < 0 the orifice law is continued
    as sign(dp) sqrt(|dp|) (flow reverses), and dp = 0 gives no flow.
    """
    xs, x_single = _rows("x", x, 3)
    us = np.asarray(u, dtype=float)
    ts = np.asarray(t, dtype=float)
    for name, arr in (("u", us), ("t", ts)):
        if arr.ndim > 1:
            raise ValueError(f"{name}: expected a scalar or shape (N,), got {arr.shape}")
    n = _common_length({"x": xs, "u": us.reshape(-1, 1), "t": ts.reshape(-1, 1)})
    _, x2, x3 = (np.broadcast_to(c, (n,)) for c in xs.T)  # x1 does not enter the dynamics
    single = x_single and us.ndim == 0 and ts.ndim == 0
    us = np.broadcast_to(us.reshape(-1), (n,))
    ts = np.broadcast_to(ts.reshape(-1), (n,))

    pl, fr, lk, di = cfg.plant, cfg.plant.friction, cfg.plant.leakage, cfg.plant.disturbance
    PL = pl.J * x3 / pl.Dm
    stribeck = fr.coulomb + (fr.static - fr.coulomb) * np.exp(-((x2 / fr.stribeck_velocity) ** 2))
    F = pl.B * x2 + stribeck * np.tanh(x2 / fr.smoothing_velocity)
    Qt = pl.Ct * PL * (1 + lk.quadratic * (PL / pl.Ps) ** 2)
    f = di.torque_amplitude * np.sin(di.torque_omega * ts)
    Q = di.flow_amplitude * np.sin(di.flow_omega * ts)
    sgn_u = np.where(us >= 0, 1.0, -1.0)
    dp = pl.Ps - sgn_u * PL
    QL = pl.kt * us * np.sign(dp) * np.sqrt(np.abs(dp))

    dx1 = x2
    dx2 = (pl.Dm * PL - F + f) / pl.J
    dx3 = (pl.Dm / pl.J) * (4 * pl.beta_e / pl.Vt) * (-pl.Dm * x2 - Qt + Q + QL)
    out = np.stack([dx1, dx2, dx3], axis=1)
    if single:
        return out[0]
    return out
