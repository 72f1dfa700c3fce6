"""How far a build's rounding can move z: a first-order error bound, and the barrier margin.

The barrier check compares the computed z_i with kb_i. Computed in float (unit roundoff
u = 2^-24), z_i = x_i - alpha_{i-1} carries the rounding of every operation of alpha_{i-1},
amplified by cancellation and by the 1/(kb^2 - z^2) terms near the barriers; the adversarial
pass of issue 14 found float reporting OK where double had |z_3| > kb_3. So each constrained
build checks |z_i| < kb_i - m_i G_i, G_i = prod_{j<i} (1 - z_j^2 / kb_j^2)^-2 (G_1 = 1), with
the absolute margin m_i = s_i kb_i of the config's kb_i (codegen.emit.barrier_margins; absolute
because the rounding of z_i comes from alpha_{i-1}, not from kb_i, so a kb_i lowered at run
time keeps it):

* **Error model.** The kernel is CasADi's instruction list, printed in that order (codegen
  .cprint). Each operation's result is rounded at most twice (a division the printer turns into
  a shared reciprocal and a product rounds twice), so fl(v) = v (1 + d) with |d| <= 2u; a libm
  function's result is within its error bound in ulps (:data:`LIBM_ULPS`, glibc's; one ulp is
  at most 2u). The inputs x, y_d and W are the build's own values (exact); the kernel constants
  k, computed by init in the build's type from a few operations, carry |d| <= K_INPUT_ROUNDINGS
  u. Compiled without -ffast-math (the runtime refuses -ffinite-math-only; -fassociative-math
  would reorder the list and void the model); FMA contraction only removes roundings.
* **First-order bound.** To first order in u, |fl(z_i) - z_i| <= E_i = sum_v rho_v |dz_i/dv| |v|
  over every intermediate v, with rho_v its relative rounding bound. The adjoints dz_i/dv of
  all intermediates come from one reverse sweep over the instruction list (:func:`first_order
  _bound`); terms of order u^2 are neglected.
* **Over which set.** E_i depends on the point, and grows near the earlier barriers as G_i
  (alpha_{i-1} holds derivatives of 1/(kb_j^2 - z_j^2)). The scale takes the largest
  E_i / (kb_i G_i) over up to :data:`SAMPLES` (at least :data:`MIN_POINTS`) seeded points of
  the set it is sampled from (:func:`sample`): y_d on the config's reference, each |z_j| <= kb_j
  (half of the points with one z_j within 2 % of its barrier), the weights W0 plus N(0, 10) per
  entry, x_i = alpha_{i-1} + z_i inside its bound kc_i, every output finite, the config's own
  parameters. That largest value is an estimate of a supremum, not a proof; SAFETY covers
  points the sample missed, and `make verify` measures the claim on fresh points. Weights far
  outside that spread (|W| ~ 1e4 for the paper's config) or other run-time parameters are not
  covered: there the scale may be too small.
* **Scale.** s_i = SAFETY max E_i / (kb_i G_i) + 4u (the check computes kb_i - m_i G_i in
  three roundings, and kb_i itself is the build's rounding of the config's value), rounded up
  to two significant digits. Then wherever E_i <= SAFETY max(E_i / (kb_i G_i)) kb_i G_i, a build
  that says OK has the exact |z_i| < kb_i.

The same holds for double, whose scales are about 1e-9 of float's.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from codegen import design as designs
from codegen.parameters import kernel_params, runtime
from codegen.trajectory import reference_function

UNIT_ROUNDOFF = {"double": 2.0**-53, "float": 2.0**-24}
ROUNDINGS_PER_OPERATION = 2  # a shared reciprocal: 1/b, then a * (1/b); libm within 1 ulp
K_INPUT_ROUNDINGS = 8  # init computes each kernel constant from a few fields in the build's type
SAMPLES = 10_000
CHUNK = 1_000  # points per reverse sweep (bounds its memory: instructions x CHUNK values)
MIN_POINTS = 1_000  # fewer points of the checked set: the sampled supremum means little
MAX_BATCHES = 8
SEED = 14
SAFETY = 2.0
WEIGHT_SPREAD = 10.0  # standard deviation of the sampled weights around W0
NEAR_BARRIER = 0.98  # half of the points have one |z_j| in [0.98, 1] kb_j

# Operations that round (their result is a new float) and those that are exact.
_EXACT = {ca.OP_NEG, ca.OP_FABS, ca.OP_ASSIGN, ca.OP_LE, ca.OP_LT, ca.OP_EQ, ca.OP_NE,
          ca.OP_NOT, ca.OP_AND, ca.OP_OR, ca.OP_SIGN, ca.OP_IF_ELSE_ZERO, ca.OP_TWICE,
          ca.OP_FMIN, ca.OP_FMAX}  # fmt: skip
_TWO_ARGS = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_LE, ca.OP_LT, ca.OP_EQ, ca.OP_NE,
             ca.OP_AND, ca.OP_OR, ca.OP_IF_ELSE_ZERO, ca.OP_POW, ca.OP_CONSTPOW, ca.OP_FMIN,
             ca.OP_FMAX}  # fmt: skip
# libm's error bound in ulps (glibc's own tables for the float functions: tanhf 2, the others
# at most 1; sqrt is correctly rounded). One ulp is at most 2u relative, so a function's
# result is within 2u per ulp; every other operation rounds once (twice for a shared
# reciprocal): ROUNDINGS_PER_OPERATION u.
LIBM_ULPS = {ca.OP_EXP: 1, ca.OP_SQRT: 0.5, ca.OP_SIN: 1, ca.OP_COS: 1, ca.OP_LOG: 1,
             ca.OP_TANH: 2, ca.OP_POW: 1, ca.OP_CONSTPOW: 1}  # fmt: skip


def rounding_of(op: int, u: float) -> float:
    """The relative error bound of one operation's result."""
    if op in _EXACT:
        return 0.0
    return max(ROUNDINGS_PER_OPERATION, 2 * LIBM_ULPS.get(op, 0)) * u


def _value(op: int, a: list[np.ndarray], constant: float, npts: int) -> np.ndarray:
    if op == ca.OP_CONST:
        return np.full(npts, constant)
    x = a[0]
    y = a[1] if len(a) > 1 else None
    table = {
        ca.OP_ADD: lambda: x + y,
        ca.OP_SUB: lambda: x - y,
        ca.OP_MUL: lambda: x * y,
        ca.OP_DIV: lambda: x / y,
        ca.OP_NEG: lambda: -x,
        ca.OP_SQ: lambda: x * x,
        ca.OP_TWICE: lambda: 2 * x,
        ca.OP_INV: lambda: 1 / x,
        ca.OP_EXP: lambda: np.exp(x),
        ca.OP_SQRT: lambda: np.sqrt(x),
        ca.OP_SIN: lambda: np.sin(x),
        ca.OP_COS: lambda: np.cos(x),
        ca.OP_TANH: lambda: np.tanh(x),
        ca.OP_LOG: lambda: np.log(x),
        ca.OP_ASSIGN: lambda: x,
        ca.OP_FABS: lambda: np.abs(x),
        ca.OP_SIGN: lambda: np.sign(x),
        ca.OP_LE: lambda: (x <= y).astype(float),
        ca.OP_LT: lambda: (x < y).astype(float),
        ca.OP_EQ: lambda: (x == y).astype(float),
        ca.OP_NE: lambda: (x != y).astype(float),
        ca.OP_AND: lambda: ((x != 0) & (y != 0)).astype(float),
        ca.OP_OR: lambda: ((x != 0) | (y != 0)).astype(float),
        ca.OP_POW: lambda: x**y,
        ca.OP_CONSTPOW: lambda: x**y,
        ca.OP_FMIN: lambda: np.minimum(x, y),
        ca.OP_FMAX: lambda: np.maximum(x, y),
        ca.OP_NOT: lambda: (x == 0).astype(float),
        ca.OP_IF_ELSE_ZERO: lambda: np.where(x != 0, y, 0.0),
    }
    if op not in table:
        names = {v: k for k, v in vars(ca).items() if k.startswith("OP_")}
        raise ValueError(f"rounding: no error model for CasADi operation {names.get(op, op)}")
    return table[op]()


def _partials(op: int, a: list[np.ndarray], v: np.ndarray) -> list:
    """d(result)/d(argument) for each argument."""
    x = a[0]
    y = a[1] if len(a) > 1 else None
    if op == ca.OP_ADD:
        return [1.0, 1.0]
    if op == ca.OP_SUB:
        return [1.0, -1.0]
    if op == ca.OP_MUL:
        return [y, x]
    if op == ca.OP_DIV:
        return [1 / y, -v / y]
    if op == ca.OP_SQ:
        return [2 * x]
    if op == ca.OP_INV:
        return [-v * v]
    if op == ca.OP_EXP:
        return [v]
    if op == ca.OP_SQRT:
        return [0.5 / v]
    if op == ca.OP_SIN:
        return [np.cos(x)]
    if op == ca.OP_COS:
        return [-np.sin(x)]
    if op == ca.OP_TANH:
        return [1 - v * v]
    if op == ca.OP_LOG:
        return [1 / x]
    if op == ca.OP_NEG:
        return [-1.0]
    if op == ca.OP_TWICE:
        return [2.0]
    if op == ca.OP_ASSIGN:
        return [1.0]
    if op == ca.OP_FABS:
        return [np.sign(x)]
    if op == ca.OP_IF_ELSE_ZERO:
        return [0.0, (x != 0).astype(float)]
    if op in (ca.OP_POW, ca.OP_CONSTPOW):
        return [y * x ** (y - 1), v * np.log(np.abs(x))]
    if op == ca.OP_FMIN:
        return [(x <= y).astype(float), (x > y).astype(float)]
    if op == ca.OP_FMAX:
        return [(x >= y).astype(float), (x < y).astype(float)]
    return [0.0] * len(a)  # comparisons, not, sign: piecewise constant


def first_order_bound(
    f: ca.Function, inputs: list[np.ndarray], output: int, rho, rho_input
) -> np.ndarray:
    """(points, size of output ``output``): sum over intermediates v of rho |d out / dv| |v|.

    ``inputs[i]`` is (size of input i, points); ``rho(op)`` the relative rounding bound of an
    operation's result; ``rho_input(i)`` that of input i's entries.
    """
    npts = inputs[0].shape[1]
    values, args, ops, weight = [], [], [], []
    register, outs = {}, {}
    with np.errstate(all="ignore"):
        for k in range(f.n_instructions()):
            op, a, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
            if op == ca.OP_OUTPUT:
                outs[(o[0], o[1])] = register[a[0]]
                continue
            if op == ca.OP_INPUT:
                v, used, r = inputs[a[0]][a[1]].astype(float), (), rho_input(a[0])
            else:
                used = tuple(register[i] for i in (a[:2] if op in _TWO_ARGS else a[:1]))
                v = _value(op, [values[i] for i in used], float(f.instruction_constant(k)), npts)
                r = rho(op)
            values.append(v)
            args.append(used)
            ops.append(op)
            weight.append(r)
            register[o[0]] = len(values) - 1
        size = f.size1_out(output) * f.size2_out(output)
        bound = np.zeros((npts, size))
        for e in range(size):
            adjoint = [np.zeros(npts) for _ in values]
            adjoint[outs[(output, e)]] = np.ones(npts)
            for i in range(len(values) - 1, -1, -1):
                if args[i] and np.any(adjoint[i]):
                    parts = _partials(ops[i], [values[j] for j in args[i]], values[i])
                    for j, d in zip(args[i], parts, strict=True):
                        adjoint[j] = adjoint[j] + adjoint[i] * d
            bound[:, e] = sum(
                w * np.abs(adjoint[i]) * np.abs(values[i]) for i, w in enumerate(weight) if w
            )
    return bound


def _runtime_value(cfg, member: str):
    for p in runtime(designs.of(cfg)):
        if p.member == member:
            return np.asarray(p.value(cfg), dtype=float)
    raise KeyError(member)


def alpha_maps(law, count: int) -> list[ca.Function]:
    """alpha_1 .. alpha_{n-1} of the derivation, each mapped over ``count`` points (built once:
    for a kernel of many nodes, building the map costs as much as evaluating it)."""
    n = law.x.numel()
    return [ca.Function("a", law.inputs, [law.terms[f"alpha{i}"]]).map(count) for i in range(1, n)]


def draw(
    cfg, law, count: int, rng, band=(NEAR_BARRIER, 1.0), every: int = 2, alphas=None
) -> list[np.ndarray]:
    """``count`` candidate points (before the bound and finiteness filter): every ``every``-th
    has one |z_j| / kb_j uniform in ``band`` (one (low, high) pair, or one per step), the
    others |z_j| <= kb_j. ``alphas``: :func:`alpha_maps` of ``count``, if already built."""
    d = designs.of(cfg)
    n = d.n
    kb = _runtime_value(cfg, "kb")
    k = np.tile(np.asarray(kernel_params(cfg), dtype=float)[:, None], (1, count))
    ref = reference_function(cfg.reference, n + 1).map(count)
    slowest = min((t.omega for t in cfg.reference.terms if t.omega > 0), default=1.0)
    yd = np.asarray(ref(rng.uniform(0, 2 * math.pi / slowest, count)))
    W = [
        _runtime_value(cfg, f"W{j + 1}_0")[:, None] + rng.normal(0, WEIGHT_SPREAD, (s, count))
        for j, s in enumerate(d.sizes)
    ]
    z = rng.uniform(-1, 1, (n, count)) * kb[:, None]
    near = np.flatnonzero(np.arange(count) % every == every - 1)
    step = rng.integers(0, n, len(near))
    lo, hi = (np.broadcast_to(np.asarray(band, dtype=float), (n, 2))[step, e] for e in (0, 1))
    z[step, near] = rng.choice([-1.0, 1.0], len(near)) * rng.uniform(lo, hi)
    z[step, near] *= kb[step]
    x = np.zeros((n, count))
    x[0] = yd[0] + z[0]
    for i, alpha in enumerate(alphas or alpha_maps(law, count), start=1):
        x[i] = np.asarray(alpha(x, yd, *W, k)).ravel() + z[i]
    return [x, yd, *W, k]


def sample(cfg, law, count: int = SAMPLES, seed: int = SEED) -> list[np.ndarray]:
    """Up to ``count`` points of the checked set as the law Function's inputs, each (size,
    points): see the module's docstring. Drawn in batches of ``count`` candidates, at most
    MAX_BATCHES of them. ``law`` is the derivation (codegen.backstepping.Law)."""
    return _sample(cfg, law, count, seed)[0]


def _sample(cfg, law, count: int, seed: int) -> tuple[list[np.ndarray], dict[str, int]]:
    """:func:`sample`, and why candidates were dropped: {"candidates", "outside kc",
    "non-finite"} (a candidate may be both)."""
    rng = np.random.default_rng(seed)
    kc = _runtime_value(cfg, "kc")
    kept, have = [], 0
    why = {"candidates": 0, "outside kc": 0, "non-finite": 0}
    f = law.function().map(count)
    alphas = alpha_maps(law, count)
    for _ in range(MAX_BATCHES):
        inputs = draw(cfg, law, count, rng, alphas=alphas)
        with np.errstate(all="ignore"):
            outs = f(*inputs)
        inside = np.all(np.abs(inputs[0]) < kc[:, None], axis=0)
        finite = np.ones(count, dtype=bool)
        for o in outs:
            finite &= np.all(np.isfinite(np.asarray(o)), axis=0)
        keep = inside & finite
        why["candidates"] += count
        why["outside kc"] += int(np.sum(~inside))
        why["non-finite"] += int(np.sum(~finite))
        kept.append([a[:, keep] for a in inputs])
        have += int(keep.sum())
        if have >= count:
            break
    pts = [np.concatenate(parts, axis=1)[:, :count] for parts in zip(*kept, strict=True)]
    return pts, why


def relative_bound(cfg, f: ca.Function, inputs: list[np.ndarray], real: str) -> np.ndarray:
    """E_i / kb_i at each point (points, n) for the build type ``real``."""
    u = UNIT_ROUNDOFF[real]
    k_index = len(inputs) - 1
    npts = inputs[0].shape[1]
    # in chunks of points: the sweep holds every intermediate of the list at every point of
    # a chunk (a kernel of a thousand nodes would need GBs for 10,000 points at once)
    E = np.concatenate(
        [
            first_order_bound(
                f,
                [a[:, lo : lo + CHUNK] for a in inputs],
                1,  # z
                lambda op: rounding_of(op, u),
                lambda i: K_INPUT_ROUNDINGS * u if i == k_index else 0.0,
            )
            for lo in range(0, npts, CHUNK)
        ]
    )
    return E / _runtime_value(cfg, "kb")


def round_up(v: float, digits: int = 2) -> float:
    if v <= 0:
        return 0.0
    e = math.floor(math.log10(v)) - (digits - 1)
    return float(f"{math.ceil(round(v / 10.0**e, 9)) * 10.0**e:.{digits}g}")


def amplification(z: np.ndarray, kb: np.ndarray) -> np.ndarray:
    """(points, n): G_i = prod_{j<i} g_j^2 with g_j = 1 / (1 - z_j^2 / kb_j^2) (G_1 = 1)."""
    g = 1.0 / (1.0 - (z / kb) ** 2)
    G = np.ones_like(z)
    G[:, 1:] = np.cumprod(g[:, :-1] ** 2, axis=1)
    return G


def barrier_scales(cfg, f: ca.Function, law, real: str) -> tuple[tuple[float, ...], int]:
    """s_i, per step, of the check |z_i| < kb_i - s_i kb_i G_i: SAFETY sup_S (E_i / kb_i) / G_i
    + 4u (the check's own three roundings), rounded up to two digits; and the number of points
    of S they come from. ValueError if S yields fewer than MIN_POINTS."""
    pts, why = _sample(cfg, law, SAMPLES, SEED)
    count = pts[0].shape[1]
    if count < MIN_POINTS:
        raise ValueError(
            f"the barrier check's rounding margin needs at least {MIN_POINTS} seeded points with"
            f" every |z_j| <= kb_j, x inside kc and u, z, dW/dt finite; only {count} of"
            f" {why['candidates']} candidates were: {why['non-finite']} gave a non-finite"
            " output (gains or rates too large for the build's type: controller.c, tau,"
            f" sigma_inv), {why['outside kc']} had x outside kc (kc too tight for kb and the"
            " reference, or gains so large that alpha leaves kc)"
        )
    rel = relative_bound(cfg, f, pts, real)
    z = np.asarray(ca.Function("z", law.inputs, [law.z]).map(count)(*pts)).T
    worst = np.max(rel / amplification(z, _runtime_value(cfg, "kb")), axis=0)
    u = UNIT_ROUNDOFF[real]
    return tuple(round_up(SAFETY * float(w) + 4 * u) for w in worst), count
