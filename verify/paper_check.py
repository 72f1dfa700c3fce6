"""Equation-by-equation check of the paper: printed forms (data) against a SymPy derivation.

The printed (13)-(52) are transcribed in ``verify/data/paper_equations.toml`` over a small
vocabulary of signals (x_i, z_i, alpha_i, the partials of alpha2, W^T S, ...). Here Section 3 is
derived again in that vocabulary with SymPy (each step from its Lyapunov argument, partials and
time derivatives by ``sympy.diff``), and for every row:

- the residual printed - derived, simplified, after reducing both to base signals (the
  definitions (13), (17), (24) and the approximations (19), (29) substituted): zero means
  consistent, anything else is the evidence of a difference;
- where the derived quantity exists in the compiled CasADi graph, the derived form evaluated
  from the graph's own signals at seeded points against the graph (this validates the
  vocabulary derivation), and the printed form against it (the size of the difference).

Claims (inequalities, bounds, bases) are judged by named checks, some from simulation.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from codegen.backstepping import derive, kernel_params
from codegen.config import Config
from codegen.rbf import basis1
from verify.points import Points

DATA = Path(__file__).with_name("data") / "paper_equations.toml"

S = sp.symbols
x1, x2, x3, yd, yd1, yd2, yd3 = S("x1 x2 x3 yd yd1 yd2 yd3")
c1, c2, c3, kb1, kb2, kb3, sigma1, sigma2, tau1, tau2 = S(
    "c1 c2 c3 kb1 kb2 kb3 sigma1 sigma2 tau1 tau2", positive=True
)
W1S1, W2S2, W1sS1, W2sS2, S1sq, S1, W1, S2, W2 = S("W1S1 W2S2 W1sS1 W2sS2 S1sq S1 W1 S2 W2")
a_x1, a_x2, a_yd, a_yd1, a_yd2, a_W1_dW1, a_W1_W1 = S("a_x1 a_x2 a_yd a_yd1 a_yd2 a_W1_dW1 a_W1_W1")
g, u, eps1, eps2, d1, d2 = S("g u eps1 eps2 d1 d2")
dW1_Wt1, dW2_Wt2, Wt1sq, Wt2sq = S("dW1_Wt1 dW2_Wt2 Wt1sq Wt2sq")
phi1, phi2, k3 = S("phi1 phi2 k3")


z1, z2, z3, alpha1, alpha2, dalpha1, dalpha2, h = S("z1 z2 z3 alpha1 alpha2 dalpha1 dalpha2 h")


def derivation() -> tuple[dict[str, sp.Expr], dict[sp.Symbol, sp.Expr]]:
    """Section 3 derived again in the vocabulary.

    Returns the derived quantities, written over named signals (z_i, alpha_i, ...), and the
    one-level definitions of those signals, so residuals stay readable and cheap to reduce.
    """
    zz = sp.Symbol("zz")

    def barrier(kb, z):  # (15): B(z) and dB/dz, by sympy.diff
        B = sp.log(kb**2 / (kb**2 - zz**2)) / 2
        return B.subs(zz, z), sp.diff(B, zz).subs(zz, z)

    def along(e, rates):  # d/dt along the given signal rates
        return sum(sp.diff(e, s) * r for s, r in rates.items())

    defs: dict[sp.Symbol, sp.Expr] = {}
    d: dict[str, sp.Expr] = {}
    defs[z1] = x1 - yd
    d["z1"] = defs[z1]
    d["dz1"] = along(defs[z1], {x1: x2, yd: yd1})
    B1, xi1 = barrier(kb1, z1)
    d["V1"], d["dV1"] = B1, xi1 * d["dz1"]
    defs[alpha1] = yd1 - c1 * z1  # cancels dz1's known part, leaves -c1 z1 xi1
    d["alpha1"] = defs[alpha1]
    defs[dalpha1] = along(yd1 - c1 * (x1 - yd), {x1: x2, yd: yd1, yd1: yd2})
    defs[z2] = x2 - alpha1
    d["z2"] = defs[z2]
    d["dz2"] = (x3 + phi1 + d1) - dalpha1
    B2, xi2 = barrier(kb2, z2)
    mu2 = xi2 / z2
    d["V2"] = B2 + sigma1 * Wt1sq / 2
    d["dV2"] = xi2 * d["dz2"] + sigma1 * dW1_Wt1
    # -c2 z2; the estimate; Young on eps1 + d1; cancel xi1 z2 from V1-dot; cancel -dalpha1
    defs[alpha2] = -c2 * z2 - W1S1 - xi2 - xi1 / mu2 + dalpha1
    d["alpha2"] = defs[alpha2]
    d["dW1"] = (xi2 * S1 - tau1 * W1) / sigma1
    defs[z3] = x3 - alpha2
    d["z3"] = defs[z3]
    known = a_x1 * x2 + a_x2 * x3 + a_W1_dW1 + a_yd * yd1 + a_yd1 * yd2 + a_yd2 * yd3
    defs[h] = a_x2 * (phi1 + d1)
    d["h"] = defs[h]
    defs[dalpha2] = known + h
    d["dalpha2"] = defs[dalpha2]
    d["dz3"] = g * u + phi2 + d2 - dalpha2
    B3, xi3 = barrier(kb3, z3)
    mu3 = xi3 / z3
    d["V3"] = B3 + sigma2 * Wt2sq / 2
    d["dV3"] = xi3 * d["dz3"] + sigma2 * dW2_Wt2
    d["Xi"] = known - xi3 * a_x2**2 * (1 + S1sq / 2)
    d["u"] = (-c3 * z3 - W2S2 - xi3 - xi2 / mu3 + d["Xi"]) / g
    d["dW2"] = (xi3 * S2 - tau2 * W2) / sigma2
    d["V"] = d["V1"] + d["V2"] + d["V3"]
    d["dV"] = d["dV1"] + d["dV2"] + d["dV3"]
    defs[phi1] = W1sS1 + eps1  # (19)
    defs[phi2] = W2sS2 + eps2  # (29)
    return d, defs


def residual(printed: sp.Expr, derived: sp.Expr, defs: dict) -> tuple[sp.Expr, bool]:
    """(printed - derived over named signals, whether it vanishes once they are expanded).

    Whether it vanishes is decided by evaluating the fully expanded residual at random points
    (a rational function that is zero at several random points is zero with probability one);
    symbolic cancellation of the expanded forms takes minutes for (34).
    """
    r0 = sp.factor_terms(sp.cancel(sp.together(printed - derived)))
    if r0 == 0:
        return r0, True
    full = r0
    for _ in range(12):
        nxt = full.subs(defs)
        if nxt == full:
            break
        full = nxt
    symbols = sorted(full.free_symbols, key=str)
    f = sp.lambdify(symbols, full, "numpy")
    rng = np.random.default_rng(0)
    values = []
    for _ in range(8):
        point = rng.uniform(0.3, 1.7, len(symbols))
        with np.errstate(all="ignore"):
            values.append(complex(f(*point)))
    vals = np.array(values)
    vals = vals[np.isfinite(vals)]
    return r0, bool(len(vals) >= 4 and np.all(np.abs(vals) < 1e-9))


@dataclass
class Row:
    id: str
    quantity: str
    printed: str
    status: str  # "consistent", "differs", or a claim's verdict
    evidence: str
    note: str = ""


def load_equations(path: Path = DATA) -> list[dict]:
    return tomllib.loads(path.read_text())["eq"]


def check_expressions(equations: list[dict] | None = None) -> list[Row]:
    """Every expression row: the residual printed - derived and whether it vanishes."""
    eqs = equations or load_equations()
    d, defs = derivation()
    printed_xi = {e["id"]: e["printed"] for e in eqs if e.get("quantity") == "Xi"}
    names = {str(s): s for s in _all_symbols()}
    rows = []
    for e in eqs:
        if e.get("kind", "expression") != "expression":
            continue
        text = e["printed"]
        for tag in ("34", "50"):  # u's printed Xi is the same equation's printed Xi
            text = text.replace(f"Xi{tag}", f"({printed_xi[tag + 'Xi']})")
        r0, vanishes = residual(sp.sympify(text, locals=names), d[e["quantity"]], defs)
        if "Xi" in e["printed"] and e["quantity"] == "u":
            # evidence over Xi itself: the printed (Xi_p) and the derived (Xi) stay symbols
            Xi, Xi_p = sp.symbols("Xi Xi_p")
            p_u = sp.sympify(
                e["printed"].replace("Xi34", "Xi_p").replace("Xi50", "Xi_p"),
                locals={**names, "Xi_p": Xi_p},
            )
            r0 = sp.factor_terms(sp.cancel(p_u - d["u"].subs(d["Xi"], Xi)))
        if vanishes:
            status, evidence = "consistent", "residual 0"
        else:
            status, evidence = "differs", f"printed - derived = {sp.sstr(r0)}"
        rows.append(Row(e["id"], e["quantity"], e["printed"], status, evidence, e.get("note", "")))
    return rows


def _all_symbols() -> list[sp.Symbol]:
    return [
        x1,
        x2,
        x3,
        yd,
        yd1,
        yd2,
        yd3,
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
        W1S1,
        W2S2,
        W1sS1,
        W2sS2,
        S1sq,
        S1,
        W1,
        S2,
        W2,
        a_x1,
        a_x2,
        a_yd,
        a_yd1,
        a_yd2,
        a_W1_dW1,
        a_W1_W1,
        g,
        u,
        eps1,
        eps2,
        d1,
        d2,
        dW1_Wt1,
        dW2_Wt2,
        Wt1sq,
        Wt2sq,
        phi1,
        phi2,
        k3,
        *S("z1 z2 z3 alpha1 alpha2 dalpha1 dalpha2 h"),
    ]


def graph_signals(cfg: Config, pts: Points) -> dict[sp.Symbol, np.ndarray]:
    """The vocabulary's signals at each point, taken from the compiled CasADi graph."""
    law = derive(cfg)
    k = np.asarray(kernel_params(cfg))
    n = len(pts)

    def term(name):
        f = law.term_function(name).map(n)
        return np.asarray(f(pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, k))

    x2s = ca.SX.sym("x2")
    S1f = ca.Function("S1", [x2s], [basis1(x2s, cfg.rbf1)]).map(n)
    S1v = np.asarray(S1f(pts.x[:, 1]))  # (r1, n)
    dW1 = term("dW1")  # (r1, n)
    dA = term("dalpha2_dW1")  # (1, r1*n) row blocks
    dA = dA.reshape(len(cfg.rbf1.centres), n, order="F") if dA.size == S1v.size else dA
    ct = cfg.controller
    out = {
        x1: pts.x[:, 0],
        x2: pts.x[:, 1],
        x3: pts.x[:, 2],
        yd: pts.yd[:, 0],
        yd1: pts.yd[:, 1],
        yd2: pts.yd[:, 2],
        yd3: pts.yd[:, 3],
        c1: ct.c[0],
        c2: ct.c[1],
        c3: ct.c[2],
        kb1: ct.kb[0],
        kb2: ct.kb[1],
        kb3: ct.kb[2],
        sigma1: ct.sigma[0],
        sigma2: ct.sigma[1],
        tau1: ct.tau[0],
        tau2: ct.tau[1],
        W1S1: np.sum(pts.W1.T * S1v, axis=0),
        S1sq: np.sum(S1v**2, axis=0),
        S1: S1v[0],
        W1: pts.W1[:, 0],
        a_x1: term("dalpha2_dx1").ravel(),
        a_x2: term("dalpha2_dx2").ravel(),
        a_yd: term("dalpha2_dyd0").ravel(),
        a_yd1: term("dalpha2_dyd1").ravel(),
        a_yd2: np.broadcast_to(term("dalpha2_dyd2").ravel(), (n,)),
        a_W1_dW1: np.sum(dA * dW1, axis=0),
        a_W1_W1: np.sum(dA * pts.W1.T, axis=0),
        g: term("g").ravel(),
    }
    return out


__all__ = ["Row", "check_expressions", "derivation", "graph_signals", "load_equations"]
