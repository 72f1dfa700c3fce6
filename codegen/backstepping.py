"""Adaptive NN backstepping with barrier Lyapunov functions, (13)-(35), derived by a loop.

The derivation runs over the steps of a strict-feedback chain

    dx_i/dt = x_{i+1} + phi_i(.) + d_i       (i < n; phi_i learned by a network, or absent)
    dx_n/dt = g(x, u) u + phi_n(.) + d_n

with the EHS (6) as its instance (x1 has no uncertainty; network 1 learns phi1(x2) on x2;
network 2 learns phi2(x2, x3) on x3). At step i, with z_i = x_i - alpha_{i-1} (alpha_0 = y_d)
and the barrier slot xi_i = mu_i z_i (mu_i = 1/(kb_i^2 - z_i^2) for the log BLF (15), mu_i = 1
for the quadratic V_i = z_i^2/2 of the comparison controller), the Lyapunov argument asks for

    v_i = -c_i z_i + [d alpha_{i-1}/dt]_known            complete: every signal alpha_{i-1} reads
          - xi_i sum_j (d alpha_{i-1}/d x_j)^2 (1 + |S_j|^2/2)   Young on the unknown h terms (28)
          - xi_{i-1} / mu_i                               cancels xi_{i-1} z_i from step i-1
          - W_i^T S_i - xi_i                              network step only: estimate + Young
    dW_i/dt = sigma_i^-1 (xi_i S_i - tau_i W_i)           (25), (35)

and sets alpha_i = v_i, or at the last step g(x, u) u = v_n. The partial derivatives come from
CasADi AD, never typed in by hand.

Differences from the print, all kept as derived (README, "The paper, checked"):
- (34) prints Xi with (d alpha2/d W1) * W1; the derivation needs (d alpha2/d W1) * dW1/dt.
- alpha2 reads y_d'' (through d alpha1/dt), so Xi needs (d alpha2/d y_d'') y_d'''; (34) drops it.
- (34) is u = -(1/g)[... + Xi] with Xi = [d alpha2/dt]_known - robust; cancelling -d alpha2/dt
  in (26) needs u = (1/g)[... + Xi], i.e. the opposite sign of Xi. Here Xi keeps the paper's
  definition and enters u with the sign the derivation needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from codegen.config import BARRIERS, Config
from codegen.parameters import KERNEL_PARAM_NAMES, kernel_params
from codegen.plant import valve_sign
from codegen.rbf import basis1, basis2
from codegen.trajectory import N_DERIVATIVES, reference_function


@dataclass(frozen=True)
class Form:
    """How Xi, the known part of d alpha_{n-1}/dt in the last step, is written and entered.

    ``DERIVED`` is what the Lyapunov argument gives; ``PRINTED`` is (34) as the paper prints
    it. Each flag is separate so that the effect of each misprint can be shown on its own.
    """

    xi_sign: int = 1  # u = (1/g)[... + xi_sign * Xi]; (34) has the opposite sign
    weights_by_rate: bool = True  # (d alpha/d W) dW/dt; (34) prints (d alpha/d W) W
    top_reference: bool = True  # keep (d alpha/d y_d^(k)) y_d^(k+1) for the highest k read


DERIVED = Form()
PRINTED = Form(xi_sign=-1, weights_by_rate=False, top_reference=False)


@dataclass
class Network:
    """An RBF network learning the uncertainty of one chain state."""

    name: str
    weights: ca.SX  # (r, 1) symbols W_hat
    basis: ca.SX  # (r, 1) expression S(x)
    sigma_inv: ca.SX
    tau: ca.SX


@dataclass
class Step:
    state: int  # index into x
    c: ca.SX
    kb_sq: ca.SX
    network: Network | None = None


@dataclass
class Law:
    """The derived controller: symbols, the outputs, and every named intermediate."""

    x: ca.SX
    yd: ca.SX
    weights: list[ca.SX]
    k: ca.SX
    u: ca.SX
    z: ca.SX
    dW: list[ca.SX]
    terms: dict[str, ca.SX] = field(default_factory=dict)

    @property
    def inputs(self) -> list[ca.SX]:
        return [self.x, self.yd, *self.weights, self.k]

    def function(self, name: str = "law") -> ca.Function:
        """(x[3], yd[4], W1[r1], W2[r2], k[13]) -> (u, z[3], dW1[r1], dW2[r2]); u unsaturated."""
        return ca.Function(
            name,
            self.inputs,
            [self.u, self.z, *self.dW],
            ["x", "yd", "W1", "W2", "k"],
            ["u", "z", "dW1", "dW2"],
        )

    def term_function(self, name: str) -> ca.Function:
        """One named intermediate (e.g. "alpha2", "Xi", "dalpha2_dx2") as a Function."""
        return ca.Function(
            name, self.inputs, [self.terms[name]], ["x", "yd", "W1", "W2", "k"], [name]
        )


def _known_rate(
    alpha: ca.SX,
    x: ca.SX,
    n_states: int,
    yd: ca.SX,
    nets: list[Network],
    laws: dict[str, ca.SX],
    label: str,
    terms: dict[str, ca.SX],
    form: Form = DERIVED,
) -> ca.SX:
    """[d alpha/dt]_known: every signal alpha depends on contributes its term (27).

    States contribute with their nominal drift x_{j+1}; weights with their adaptive law;
    y_d^(k) with y_d^(k+1). A dependence on the last reference derivative would need one more.
    """
    rate = 0
    for j in range(n_states):
        d = ca.jacobian(alpha, x[j])
        terms[f"d{label}_dx{j + 1}"] = d
        if j + 1 < n_states:
            rate += d * x[j + 1]
        elif not ca.depends_on(alpha, x[j]):
            continue
        else:
            raise ValueError(
                f"{label} depends on the input state x{j + 1}: not a strict-feedback chain"
            )
    for net in nets:
        d = ca.jacobian(alpha, net.weights)
        terms[f"d{label}_d{net.name}"] = d
        rate += ca.mtimes(d, laws[net.name] if form.weights_by_rate else net.weights)
    top = max((k for k in range(N_DERIVATIVES) if ca.depends_on(alpha, yd[k])), default=-1)
    for k in range(N_DERIVATIVES):
        d = ca.jacobian(alpha, yd[k])
        terms[f"d{label}_dyd{k}"] = d
        if k == top and not form.top_reference:
            continue
        if k + 1 < N_DERIVATIVES:
            rate += d * yd[k + 1]
        elif ca.depends_on(alpha, yd[k]):
            raise ValueError(f"{label} depends on y_d^({k}); its rate needs a higher derivative")
    return rate


def derive(cfg: Config, barrier: str | None = None, form: Form = DERIVED) -> Law:
    """Derive the EHS controller of the config, with the log BLF or the quadratic V.

    Parameters
    ----------
    cfg : Config
        Node counts, centres and widths of the networks are taken from here (compile time);
        gains, bounds and plant nominals are symbols of the kernel parameter vector ``k``.
    barrier : {"log", "quadratic", "normalised"}, optional
        Defaults to ``cfg.controller.barrier``.
    form : Form
        ``DERIVED`` (default) or ``PRINTED``, the paper's (34) with its misprints, to show
        their effect.
    """
    barrier = barrier or cfg.controller.barrier
    if barrier not in BARRIERS:
        raise ValueError(f"barrier = {barrier!r}: must be one of {', '.join(BARRIERS)}")
    x = ca.SX.sym("x", 3)
    yd = ca.SX.sym("yd", N_DERIVATIVES)
    k = ca.SX.sym("k", len(KERNEL_PARAM_NAMES))
    K = dict(zip(KERNEL_PARAM_NAMES, ca.vertsplit(k), strict=True))
    W1 = ca.SX.sym("W1", len(cfg.rbf1.centres))
    W2 = ca.SX.sym("W2", len(cfg.rbf2.centres))
    net1 = Network("W1", W1, basis1(x[1], cfg.rbf1), K["sigma1_inv"], K["tau1"])
    net2 = Network("W2", W2, basis2(x[1], x[2], cfg.rbf2), K["sigma2_inv"], K["tau2"])
    chain = [
        Step(0, K["c1"], K["kb1_sq"]),
        Step(1, K["c2"], K["kb2_sq"], net1),
        Step(2, K["c3"], K["kb3_sq"], net2),
    ]

    def input_gain(v: ca.SX) -> ca.SX:
        # g(x3, u) of (9). It reads u only through sign(u); because g > 0, sign(u) = sign(v)
        # for u = v/g, so evaluating g at sign(v) solves u = v / g(x3, u) exactly.
        return K["g0"] * ca.sqrt(K["Ps"] - valve_sign(v) * K["J_by_Dm"] * x[2])

    terms: dict[str, ca.SX] = {}
    laws: dict[str, ca.SX] = {}
    done_nets: list[Network] = []
    z, dW = [], []
    alpha = yd[0]
    xi_prev = None
    u = None
    for i, step in enumerate(chain):
        n = i + 1
        zi = x[step.state] - alpha
        mu = {"log": 1 / (step.kb_sq - zi**2), "normalised": 1 / step.kb_sq}.get(barrier, 1)
        xi = mu * zi
        terms[f"z{n}"], terms[f"xi{n}"] = zi, xi
        last = n == len(chain)
        step_form = form if last else DERIVED
        known = (
            _known_rate(alpha, x, 3, yd, done_nets, laws, f"alpha{i}", terms, step_form)
            if i
            else yd[1]
        )
        # Young's inequality on every unknown term of d alpha_{i-1}/dt: (d alpha/d x_j)(phi_j+d_j)
        robust = 0
        for net_step in chain[:i]:
            if net_step.network is not None:
                d = terms[f"dalpha{i}_dx{net_step.state + 1}"]
                s = net_step.network.basis
                robust += xi * d**2 * (1 + ca.dot(s, s) / 2)
        v = -step.c * zi + step_form.xi_sign * (known - robust)
        if xi_prev is not None:
            v -= xi_prev / mu
        if step.network is not None:
            net = step.network
            v -= ca.dot(net.weights, net.basis) + xi
            laws[net.name] = net.sigma_inv * (xi * net.basis - net.tau * net.weights)
            terms[f"d{net.name}"] = laws[net.name]
            dW.append(laws[net.name])
            done_nets.append(net)
        if i > 0:
            terms[f"dalpha{i}_known"] = known
        if not last:
            alpha = v
            terms[f"alpha{n}"] = alpha
        else:
            terms["Xi"] = known - robust  # the paper's name for this part of (34)
            terms["v"] = v
            terms["g"] = input_gain(v)
            u = v / terms["g"]
        z.append(zi)
        xi_prev = xi
    terms["u"] = u
    return Law(x, yd, [W1, W2], k, u, ca.vertcat(*z), dW, terms)


def initial_errors(cfg: Config) -> list[float]:
    """z(0) at the config's initial state, weights and y_d(0), as floats."""
    law = derive(cfg)
    f = ca.Function("z0", law.inputs, [law.z])
    yd0 = reference_function(cfg.reference)(0.0)
    z = f(cfg.initial.x, yd0, cfg.initial.W1, cfg.initial.W2, kernel_params(cfg))
    return [float(v) for v in ca.vertsplit(ca.DM(z))]
