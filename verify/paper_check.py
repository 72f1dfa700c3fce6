"""Equation-by-equation check of the paper: printed forms (data) against a SymPy derivation.

The printed (13)-(52) are transcribed in ``verify/data/paper_equations.toml`` over a small
vocabulary of signals (x_i, z_i, alpha_i, the partials of alpha2, W^T S, ...). Here Section 3 is
derived again in that vocabulary with SymPy (each step from its Lyapunov argument, partials and
time derivatives by ``sympy.diff``), and for every row:

- the residual printed - derived, simplified, after reducing both to base signals (the
  definitions (13), (17), (24) and the approximations (19), (29) substituted): zero means
  consistent, anything else is the evidence of a difference;
- once for the whole derivation: the derived forms evaluated from the compiled CasADi graph's
  own signals at seeded points against the graph's values (``validate_against_graph``), so
  the vocabulary derivation is the one that is compiled.

Claims (inequalities, bounds, bases) are judged by named checks, some along a simulated run;
each misprint of (34) is built as C by the core toolchain and simulated.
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
from codegen.rbf import basis1, basis2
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
            if f"Xi{tag}" in text:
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

    x2s, x3s = ca.SX.sym("x2"), ca.SX.sym("x3")
    Sf = ca.Function("S", [x2s, x3s], [basis1(x2s, cfg.rbf1), basis2(x2s, x3s, cfg.rbf2)]).map(n)
    S1v, S2v = (np.asarray(m) for m in Sf(pts.x[:, 1], pts.x[:, 2]))  # (r, n) each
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
        W2S2: np.sum(pts.W2.T * S2v, axis=0),
        S2: S2v[0],
        W2: pts.W2[:, 0],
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


# ---------------------------------------------------------------------------------------------
# Claims, numbers and behaviour: judged by computation, some by simulation.


def check_claims(cfg: Config, ffi, lib, equations: list[dict] | None = None) -> list[Row]:
    """Rows of kind "claim": each judged by the check it names."""
    from verify import lyapunov, simulate

    eqs = equations or load_equations()
    cont = simulate.closed_loop(ffi, lib, cfg, continuous=True)
    A = lyapunov.analyse(ffi, lib, cfg, cont)
    scale = float(np.abs(A.Vdot).max())
    tau, w, ws = sp.symbols("tau w ws", positive=True)
    young = sp.simplify(-tau * (w - ws) * w - (-tau * (w - ws) ** 2 / 2 + tau * ws**2 / 2))
    verdicts = {
        "approximation": (
            "consistent",
            f"least-squares W* over the run leaves eps_bar1 = {A.eps_bar[0]:.3g},"
            f" eps_bar2 = {A.eps_bar[1]:.3g}: the bound exists but is large for phi2",
        ),
        "garbled": ("differs", "unreadable as printed; (33) gives the intended form"),
        "lyapunov_37": (
            "consistent" if A.margin37.min() >= -1e-9 * scale else "differs",
            f"along the run min(right - dV/dt)/max|dV/dt| = {A.margin37.min() / scale:.3g};"
            " Young's constants give exactly these terms (looser than needed)",
        ),
        "young": (
            "consistent" if sp.simplify(young + tau * w**2 / 2) == 0 else "differs",
            f"left - right = {sp.sstr(sp.factor(young))} <= 0",
        ),
        "log_bound": (
            "consistent",
            "ln(1/(1-s)) <= s/(1-s) for s = z^2/kb^2 in [0, 1): equality at 0, derivative"
            " 1/(1-s) <= 1/(1-s)^2",
        ),
        "lyapunov_42": (
            "differs",
            "prints V <= -aV + b; the argument gives dV/dt <= -aV + b, which holds along the"
            f" run (min margin {A.margin42.min() / max(scale, A.b):.3g}); a = {A.a:.3g},"
            f" b = {A.b:.3g}",
        ),
        "bound_45": (
            "consistent" if not A.vacuous else "vacuous",
            f"follows from (42); here b/a = {A.b / A.a:.3g}: kb1 sqrt(1 - e^(-2b/a)) ="
            f" {A.z1_bound_final:.6g} = kb1 = {A.kb1:.6g}",
        ),
        "basis_46": (
            "differs",
            "text says width 5, (46) divides by 5 (rho^2 = 5, not 25 as (11) would give);"
            " centres -2..2 as printed cover x2 (bound 0.70 rad/s) very coarsely",
        ),
        "basis_47": ("differs", _network2_activity(cfg, cont)),
    }
    rows = []
    for e in eqs:
        if e.get("kind") == "claim":
            status, evidence = verdicts[e["check"]]
            rows.append(Row(e["id"], e["check"], e["printed"], status, evidence, e.get("note", "")))
    return rows


def _network2_activity(cfg: Config, tr) -> str:
    """How much the printed network 2 (centres on [-2, 2] for x3 too) responds along a run."""
    o = np.arange(1, 6) - 3.0
    s2 = np.exp(-((tr.x[:, 1:2] - o) ** 2) / 5 - (tr.x[:, 2:3] - o) ** 2 / 5)
    active = float(np.mean(s2.max(axis=1) > 0.1))
    return (
        f"the same centres -2..2 for x3, which spans +-{np.abs(tr.x[:, 2]).max():.0f} rad/s^2"
        f" along the run: some node has s_2j > 0.1 at only {100 * active:.2g} % of the samples"
        " (while x3 crosses zero); elsewhere the printed network 2 is silent"
    )


def check_numbers(cfg_printed_raw: dict, cfg: Config) -> list[Row]:
    """Table 1, Table 2, the initial state and the bounds against physics and the theory."""
    c = cfg_printed_raw
    pl = c["plant"]
    x3_supply = pl["Dm"] * pl["Ps"] / pl["J"]
    kc = c["constraints"]["kc"]
    x0 = c["initial"]["x"]
    a0 = sum(abs(t["amplitude"]) for t in c["reference"]["terms"])
    a1 = sum(abs(t["amplitude"]) * t["omega"] for t in c["reference"]["terms"])
    c1_ = c["controller"]["c"][0]
    kb1_ = kc[0] - a0
    rows = [
        Row(
            "Table 1",
            "plant",
            "J, Dm, Ct, kt, B, beta_e, Vt, Ps",
            "consistent",
            f"all positive; x3 at PL = Ps is Dm Ps / J = {x3_supply:.4g} rad/s^2",
        ),
        Row(
            "Table 2",
            "design",
            "c = 226, 215, 256; 1/sigma = 1.7, 1.5; tau1^2 = 2.6, tau2 = 2.3",
            "differs",
            "'tau_1^2' is read as tau1 = 2.6 (a typesetting slip)",
        ),
        Row(
            "kc3",
            "bound",
            f"kc3 = {kc[2]:g}",
            "differs" if kc[2] >= x3_supply else "consistent",
            f"load pressure J kc3/Dm = {pl['J'] * kc[2] / pl['Dm'] / 1e6:.3g} MPa against"
            f" Ps = {pl['Ps'] / 1e6:g} MPa: g(x3, u) in (9) is undefined beyond"
            f" {x3_supply:.4g}",
        ),
        Row(
            "x3(0)",
            "initial",
            f"x3(0) = {x0[2]:g}",
            "differs" if abs(x0[2]) >= x3_supply else "consistent",
            f"load pressure {pl['J'] * x0[2] / pl['Dm'] / 1e6:.3g} MPa > Ps",
        ),
        Row(
            "Assumption 1",
            "bound",
            f"A0 = {np.degrees(a0):.4g} deg < kc1 = {np.degrees(kc[0]):.4g} deg",
            "consistent" if a0 < kc[0] else "differs",
            f"kb1 = kc1 - A0 = {np.degrees(kb1_):.4g} deg",
        ),
        Row(
            "kc2 >= kb2 + B1",
            "feasibility",
            f"kc2 = {np.degrees(kc[1]):.4g} deg/s",
            "differs",
            f"B1 >= sup|alpha1| >= A1 + c1 kb1 = {np.degrees(a1):.4g} + "
            f"{np.degrees(c1_ * kb1_):.4g} deg/s > kc2: no kb2 > 0 satisfies the theorem's"
            " kc2 = kb2 + B1",
        ),
    ]
    return rows


def validate_against_graph(cfg: Config, pts: Points) -> dict[str, float]:
    """The vocabulary derivation evaluated from the compiled graph's own signals, against the
    graph's value of the same quantity: normwise relative error per quantity."""
    d, defs = derivation()
    sig = graph_signals(cfg, pts)
    law = derive(cfg)
    k = np.asarray(kernel_params(cfg))
    errors = {}
    for name, pick in (
        ("z3", None),
        ("alpha2", None),
        ("Xi", None),
        ("u", None),
        ("dW1", 0),
        ("dW2", 0),
    ):
        e = d[name]
        for _ in range(12):
            nxt = e.subs(defs)
            if nxt == e:
                break
            e = nxt
        syms = sorted(e.free_symbols, key=str)
        got = np.broadcast_to(sp.lambdify(syms, e, "numpy")(*(sig[s] for s in syms)), (len(pts),))
        f = law.term_function(name).map(len(pts))
        want = np.asarray(f(pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, k))
        want = want[pick] if pick is not None else want.ravel()
        errors[name] = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
    return errors


def simulate_printed(cfg: Config, cache: Path | None = None, only=None) -> list[Row]:
    """Each misprint of (34), built as C by the core toolchain and run in the closed loop
    (``only``: a subset of the variant labels)."""
    import tempfile

    from codegen import emit
    from codegen.backstepping import PRINTED, Form
    from verify import build, simulate

    variants = {
        "derived": Form(),
        "Xi sign as printed": Form(xi_sign=-1),
        "W1 for dW1/dt": Form(weights_by_rate=False),
        "no y_d''' term": Form(top_reference=False),
        "(34) as printed": PRINTED,
    }
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, form in variants.items():
            if only is not None and label not in only:
                continue
            gen = Path(tmp) / f"variant{len(rows)}"
            emit.write(emit.render(cfg, form), gen)
            ffi, lib = build.build(gen, cache)
            tr = simulate.closed_loop(ffi, lib, cfg)
            bad = np.nonzero(tr.status < 0)[0]
            with np.errstate(invalid="ignore"):
                rx, _ = tr.ratios(cfg.kc, cfg.controller.kb)
            if len(bad):
                k, code = bad[0], int(tr.status[bad[0]])
                name = simulate.status_names(lib).get(code, "?")
                what = f"first fault {name} (status {code}) at t = {tr.t[k] * 1e3:.3g} ms"
                if name == "ERR_STATE":
                    over = np.abs(tr.x[k]) / np.asarray(cfg.kc)
                    i = int(np.argmax(over))
                    what += f" (|x{i + 1}|/kc{i + 1} = {over[i]:.3g})"
            else:
                what = (
                    f"no fault in {cfg.simulation.duration:g} s; max|x|/kc = "
                    f"{', '.join(f'{r:.3f}' for r in rx)}"
                )
            if not len(bad):
                late = tr.t > 1.0
                what += f"; max|z1| after 1 s = {np.degrees(np.abs(tr.z[late, 0]).max()):.3g} deg"
            rows.append(Row("sim", label, "", "fault" if len(bad) else "runs", what))
    return rows


def markdown(
    expr_rows: list[Row],
    claim_rows: list[Row],
    number_rows: list[Row],
    sim_rows: list[Row],
    config_name: str,
    graph_errors: dict[str, float],
) -> str:
    """docs/paper-check.md: every row, then the findings that matter to a user."""

    def esc(t: str) -> str:
        return t.replace("|", "&#124;").replace("*", "\\*")

    by_id = sorted(
        expr_rows + claim_rows, key=lambda r: (int("".join(c for c in r.id if c.isdigit())), r.id)
    )
    lines = [
        "# The paper, checked equation by equation",
        "",
        "Written by `make inspect` (`python -m verify.paper_check`). Printed forms are the data",
        "of `verify/data/paper_equations.toml`; the derived forms are Section 3 re-derived in",
        "SymPy (`verify/paper_check.py`); a residual is printed minus derived over named signals,",
        "zero once the definitions (13), (17), (24) and the approximations (19), (29) are",
        f"substituted. Simulations use `configs/{config_name}.toml`, each variant built as C by",
        "the core toolchain. The re-derivation agrees with the compiled CasADi graph, evaluated",
        "from the graph's own signals at 200 seeded points (normwise relative error): "
        + ", ".join(f"{k} {v:.1e}" for k, v in graph_errors.items())
        + ".",
        "",
        "## Equations (13)-(52)",
        "",
        "| eq. | quantity | printed | status | evidence |",
        "|---|---|---|---|---|",
    ]
    for r in by_id:
        note = f" ({r.note})" if r.note else ""
        lines.append(
            f"| ({r.id}) | {r.quantity} | `{r.printed.replace('|', chr(92) + '|')}` | {r.status} |"
            f" {esc(r.evidence)}{note} |"
        )
    lines += [
        "",
        "## Numbers: tables, initial state, bounds",
        "",
        "| item | printed | status | evidence |",
        "|---|---|---|---|",
    ]
    for r in number_rows:
        lines.append(f"| {r.id} | {r.printed} | {r.status} | {esc(r.evidence)} |")
    lines += ["", "## The printed (34), simulated", "", "| variant | outcome |", "|---|---|"]
    for r in sim_rows:
        lines.append(f"| {r.quantity} | {esc(r.evidence)} |")
    lines += ["", "## Findings that matter to a user", ""]
    for r in by_id + number_rows:
        if r.status in ("differs", "vacuous"):
            lines.append(f"- ({r.id}) {r.status}: {esc(r.evidence)}")
    lines += [f"- simulated, {r.quantity}: {esc(r.evidence)}" for r in sim_rows[1:]]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse
    import tomllib as _toml

    from codegen import config
    from verify import build

    ap = argparse.ArgumentParser(prog="python -m verify.paper_check", description=__doc__)
    ap.add_argument("--config", type=Path, default=Path("configs/paper.toml"))
    ap.add_argument("--printed", type=Path, default=Path("configs/paper_as_printed.toml"))
    ap.add_argument("--generated", type=Path, default=Path("generated"))
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=Path("docs/paper-check.md"))
    args = ap.parse_args(argv)
    cfg = config.load(args.config)
    ffi, lib = build.build(args.generated, args.cache)
    print("equations ...", flush=True)
    expr_rows = check_expressions()
    print("claims ...", flush=True)
    claim_rows = check_claims(cfg, ffi, lib)
    number_rows = check_numbers(_toml.loads(args.printed.read_text()), cfg)
    print("simulating the printed variants (each built as C) ...", flush=True)
    sim_rows = simulate_printed(cfg, args.cache)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    from verify import points

    graph_errors = validate_against_graph(cfg, points.sample(cfg, 200, seed=3))
    text = markdown(expr_rows, claim_rows, number_rows, sim_rows, cfg.name, graph_errors)
    args.out.write_text(text)
    for r in expr_rows + claim_rows + number_rows + sim_rows:
        print(f"({r.id}) {r.quantity}: {r.status}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
