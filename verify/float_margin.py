"""The conservative barrier check measured near the barriers (codegen/rounding.py derives it).

Seeded points with one |z_j| within 3 m_j of kb_j (m_j the float build's margin; the others
anywhere inside), x inside the state bounds, every input rounded to float so that both builds
see the same numbers. The double build's z stands for the exact z of those inputs: its own
first-order rounding bound is below 1e-9 of the float build's margin. Counted, for the float
build and for the double build:

* unsafe: the build says OK (or SATURATED) where some exact |z_i| >= kb_i. The claim is that
  this never happens; it must be 0.
* beyond the margin: points where the float build's z_i is further from the exact one than
  the margin m_i G_i it allows for (m_i = s_i kb_i, absolute) (the premise of the claim).
* refused inside: the build says ERR_BARRIER where every exact |z_i| < kb_i: the price of the
  margin (and of the points in the band whose exact z is inside).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen import rounding
from codegen.backstepping import derive
from codegen.manifest import Manifest
from verify import kernel, simulate

BAND = 3  # |z_j| / kb_j within BAND s_j of 1: the margin's own scale
SEED = 1414


@dataclass(frozen=True)
class Measured:
    points: int
    unsafe: dict[str, int]  # per build role: OK where some exact |z_i| >= kb_i
    beyond_margin: int  # float points whose rounding of z exceeds the margin allowed for
    refused_inside: dict[str, int]  # per build role: ERR_BARRIER with every exact |z_i| < kb_i
    exact_outside: int  # points whose exact z has some |z_i| >= kb_i
    largest_share: float  # max over points and i of |z_f - z| / (m_i G_i)
    near: tuple[int, ...]  # points with |z_j| within BAND m_j of kb_j, per step j


def measure(ffi, lib, cfg, m: Manifest, count: int = 100_000) -> Measured:
    """Both builds of the generated folder of manifest ``m`` (compiled into ``lib``) at
    ``count`` candidate points."""
    law = derive(cfg, None)
    rng = np.random.default_rng(SEED)
    kb = np.asarray(rounding._runtime_value(cfg, "kb"))
    margin = np.asarray(m.build("f32").barrier_margin)
    w = BAND * margin / kb  # s_j at the config's own kb; wider where kb is set lower
    band = np.stack([1 - w, 1 + w], axis=1)
    inputs = rounding.draw(cfg, law, count, rng, band=band, every=1)
    x, yd = (np.asarray(a, dtype=np.float32).astype(float).T for a in inputs[:2])
    weights = [np.asarray(w, dtype=np.float32).astype(float).T for w in inputs[2:-1]]
    kc = np.asarray(rounding._runtime_value(cfg, "kc"))
    inside_kc = np.all(np.abs(x) < kc, axis=1)
    x, yd, weights = x[inside_kc], yd[inside_kc], [w[inside_kc] for w in weights]
    res = {}
    for role in ("log", "f32"):
        b = m.build(role)
        _, z, _, status = kernel.law_points(ffi, lib, b.prefix, cfg, x, yd, weights, b.real)
        res[role] = (z, status)
    code = {v: k for k, v in simulate.status_names(lib, m.build("log").prefix).items()}
    z_exact, s_double = res["log"]
    computed = np.all(np.isfinite(z_exact), axis=1) & (s_double != code["ERR_STATE"])
    outside = np.any(np.abs(z_exact) >= kb, axis=1) & computed
    unsafe, refused = {}, {}
    barrier = code["ERR_BARRIER"]
    for role, (_, status) in res.items():
        unsafe[role] = int(np.sum(outside & (status >= 0)))
        refused[role] = int(np.sum(computed & ~outside & (status == barrier)))
    z_f = res["f32"][0]
    with np.errstate(all="ignore"):
        allowed = margin * rounding.amplification(z_exact, kb)
        share = np.abs(z_f - z_exact) / allowed
    ok = computed & ~outside & np.all(np.isfinite(share), axis=1)
    return Measured(
        points=int(computed.sum()),
        unsafe=unsafe,
        beyond_margin=int(np.sum(np.any(share[ok] > 1, axis=1))),
        refused_inside=refused,
        exact_outside=int(outside.sum()),
        largest_share=float(np.max(share[ok])) if ok.any() else 0.0,
        near=tuple(
            int(v) for v in np.sum(computed[:, None] & (np.abs(np.abs(z_exact) / kb - 1) <= w), 0)
        ),
    )


def rows(section: str, r: Measured) -> list[tuple]:
    """Report rows (verify.report.Row arguments) for a measurement."""
    near = ", ".join(f"z{j + 1}: {c}" for j, c in enumerate(r.near))
    where = (
        f"{r.points} points with one abs(z_j) within {BAND} m_j of kb_j ({near}), x inside kc,"
        f" inputs rounded to float, the config's parameters; {r.exact_outside} have some exact"
        " abs(z_i) >= kb_i (the double build's z, whose own bound is ~1e-9 of float's margin)"
    )
    idle = [f"z{j + 1}" for j, c in enumerate(r.near) if c == 0]
    if idle:
        where += (
            f"; {', '.join(idle)} never came that near inside kc (x leaves kc first): this"
            " measures nothing about their barriers"
        )
    return [
        (section, "float build says OK where the exact |z_i| >= kb_i", r.unsafe["f32"], 0,
         r.unsafe["f32"] == 0, where),
        (section, "float rounding of z beyond the margin m_i G_i", r.beyond_margin, 0,
         r.beyond_margin == 0,
         f"largest abs(z_f - z) / (m_i G_i) = {r.largest_share:.3g} (the premise: <= 1)"),
        (section, "float build refuses points whose exact z is inside", r.refused_inside["f32"],
         None, None, f"of the {r.points - r.exact_outside} inside: the margin's price, ERR_BARRIER"
         " within m_i G_i of a barrier"),
    ]  # fmt: skip
