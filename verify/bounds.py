"""Bounds proven over the admissible set: interval arithmetic and branch-and-bound.

What is proven
--------------
For the derived law (the CasADi graph the C kernel is printed from, with the kernel parameter
vector of the config as exact binary64 numbers) this module encloses, over every point of a set
(not samples):

- ``sup|alpha_1|`` (the B1 of Theorem 1's proof) and ``sup|alpha_2|`` (B2), so that the proof's
  requirement ``kc_i >= kb_i + B_{i-1}`` (``kc1 = kb1 + A0``, ``kc2 = kb2 + B1``,
  ``kc3 = kb3 + B2``) can be checked (:func:`theorem_check`);
- ``sup|u|`` of the unsaturated law (the C saturates at u_max; this is the law's own value);
- that every divisor and every sqrt argument of the graph stays away from zero: the barrier
  denominators ``kb_i^2 - z_i^2``, the argument ``Ps - sign(v) J x3 / Dm`` of g, g itself, and
  whatever else divides. They are found by walking CasADi's instruction list (every OP_DIV
  divisor, OP_INV argument and OP_SQRT argument), not listed by hand (:func:`check_nonzero`).

Each sup is a bracket ``[lower_found, upper_proven]``: ``upper_proven`` is the largest interval
upper bound over the boxes still open when the search stopped, ``lower_found`` the value at a
point of the set (itself enclosed by intervals, so it is a proven lower bound on the sup too).
Each result names its set, its box count and its wall time.

The sets
--------
Error coordinates, as in the theorem: 17 of them, z1..z3, y_d^(0)..y_d^(3), W1 (5), W2 (5).
``S(rho)``: ``|z_i| <= rho kb_i``, ``|y_d^(k)| <= A_k`` (Assumption 1's sup-bounds, computed
exactly and rounded up) and the weight box below, with ``x1 = y_d + z1``, ``x2 = alpha1 + z2``,
``x3 = alpha2 + z3``. ``S(rho) & K`` adds the state bounds ``|x_i| <= kc_i``: the set the C runs
on (it refuses states outside kc). K is imposed by the evaluator, not the graph: the interval of
each x_i node is intersected with ``[-kc_i, kc_i]`` where it is written, boxes are cut to
``z_i in [-kc_i, kc_i] - alpha_{i-1}(box)`` (alpha_{i-1} does not read z_i) and boxes wholly
outside K are dropped. A state bound that reads a coordinate the quantity does not is left out
(the proven side then holds on a larger set, which the result says; the witness still keeps all
of K). ``rho < 1`` because the log-barrier terms ``z/(kb^2 - z^2)`` are unbounded as
``|z| -> kb``: at ``rho = 1`` the weight box, alpha_2 and u have no finite bound and the barrier
denominators reach zero.

The weight box is derived, not guessed. The adaptive law is
``dW_ij/dt = sigma_i^-1 (xi S_j - tau_i W_ij)`` with ``0 < S_j <= 1`` (Gaussians), network 1
driven by ``xi2``, network 2 by ``xi3`` (codegen.backstepping). While the state stays in
``S(rho)``, ``|xi| <= X = rho / ((1 - rho^2) kb)`` (``z/(kb^2 - z^2)`` grows with ``|z|``), so
``W_ij >= X / tau_i`` implies ``dW_ij/dt <= 0`` and ``W_ij <= -X / tau_i`` implies
``dW_ij/dt >= 0``: the box ``|W_ij| <= max(|W_ij(0)|, X / tau_i)`` is forward invariant as long
as z stays in ``S(rho)``. It is a box of the whole trajectory only on that premise.

What the rigour rests on
------------------------
- IEEE 754 binary64 with round-to-nearest for numpy's ``+ - * /`` and ``sqrt`` (correctly
  rounded), checked at run time (:func:`check_float_environment`, which also refuses
  flush-to-zero); every such result is widened by one ulp outward (``np.nextafter``).
- exp is not taken from libm: :func:`exp_enclosure` reduces ``x = k ln2 + r`` (Cody-Waite,
  ln 2 enclosed by a 32-bit head and two adjacent doubles), sums the degree-13 Taylor
  polynomial of ``e^r`` in floating point and widens it by an a priori bound on truncation and
  rounding (Higham's Horner bound, checked in exact rationals), then scales by ``2^k``. No other
  transcendental op occurs in the law; an op without a rule raises ValueError.
- The search itself: the natural interval extension of the instruction list, intersected at
  the continuous nodes (alpha1, alpha2, v) with the mean-value form ``f(m) + J(box)(box - m)``,
  J the interval Jacobian of CasADi's AD. A target whose cone holds an op that can jump (the
  valve's sign(v)) gets the mean-value form only on boxes where every such op takes one branch;
  where a comparison is undecided the box is evaluated once per branch, with the comparison's
  operands constrained to that branch, and the hull kept. A coordinate is fixed at its
  maximising end only where the target is smooth on the box, its slope has one sign there, and
  every imposed state bound that reads the coordinate holds on the whole box.
- The change to error coordinates is an identity on the set: the graph's own ``z_i`` nodes are
  replaced by the coordinates ``z_i`` (``z_i = x_i - alpha_{i-1}`` by construction of x); tests
  compare the composed graph with the kernel's Function at seeded points.

What it does not cover: the rounding of the C evaluation itself (the bound is on the real-valued
law with the kernel's parameter values), the float build, saturation, sampling and delays, and
whether the closed loop actually keeps z inside ``S(rho)`` (that is the theorem's claim, checked
along trajectories by ``make verify``).

Run ``python -m verify.bounds --config configs/paper.toml`` for the table; :func:`prove` is the
function the report calls (:func:`format_table` prints its result).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from codegen import scenario
from codegen.backstepping import Law, derive
from codegen.config import Config
from codegen.emit import kernel_function
from codegen.parameters import KERNEL_PARAM_NAMES, kernel_params

# ---------------------------------------------------------------------------------------------
# Outward-rounded interval arithmetic on numpy arrays: an interval array is a pair (lo, hi) of
# float64 arrays of one shape; [-inf, inf] stands for "any real" (and for "undefined here").

_INF = np.inf
_MAX = float(np.finfo(float).max)


def _dn(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a, -_INF)


def _up(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a, _INF)


def _whole_where(bad: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    return np.where(bad, -_INF, lo), np.where(bad, _INF, hi)


# Invariant of every interval below: lo < +inf and hi > -inf (a lower bound that overflows is
# rounded down to the largest double by nextafter), so sums never meet inf - inf. Products and
# quotients of endpoints can be 0 * inf or inf / inf (NaN): fmin/fmax skip those candidates,
# which is sound because 0 times an unbounded factor is 0 and another candidate is always <= 0
# <= another; if every candidate is NaN the result becomes the whole line.


def iv_add(a, b):
    return _dn(a[0] + b[0]), _up(a[1] + b[1])


def iv_sub(a, b):
    return _dn(a[0] - b[1]), _up(a[1] - b[0])


def _hull4(p1, p2, p3, p4):
    lo = np.fmax(_dn(np.fmin(np.fmin(p1, p2), np.fmin(p3, p4))), -_INF)
    hi = np.fmin(_up(np.fmax(np.fmax(p1, p2), np.fmax(p3, p4))), _INF)
    return lo, hi


def iv_mul(a, b):
    return _hull4(a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])


def iv_mul_point(a, c):
    """a * c for a point c (lo == hi), as every run feeds constants and the parameters."""
    p1, p2 = a[0] * c[0], a[1] * c[0]
    lo = np.fmax(_dn(np.fmin(p1, p2)), -_INF)
    hi = np.fmin(_up(np.fmax(p1, p2)), _INF)
    return lo, hi


def iv_div(a, b):
    zero_in = (b[0] <= 0) & (b[1] >= 0)
    lo, hi = _hull4(a[0] / b[0], a[0] / b[1], a[1] / b[0], a[1] / b[1])
    return _whole_where(zero_in, lo, hi)


def iv_inv(a):
    one = np.ones_like(a[0])
    return iv_div((one, one), a)


def iv_neg(a):
    return -a[1], -a[0]


def iv_twice(a):
    return _dn(a[0] + a[0]), _up(a[1] + a[1])  # exact but for overflow


def iv_sq(a):
    lo2, hi2 = a[0] * a[0], a[1] * a[1]
    pos, neg = a[0] >= 0, a[1] <= 0
    lo = np.where(pos, lo2, np.where(neg, hi2, 0.0))
    hi = np.maximum(lo2, hi2)
    return np.maximum(_dn(lo), 0.0), _up(hi)


def iv_sqrt(a):
    """sqrt; where the argument may be negative the result is undefined: the whole line."""
    with np.errstate(invalid="ignore"):
        lo = np.maximum(_dn(np.sqrt(np.maximum(a[0], 0.0))), 0.0)
        hi = _up(np.sqrt(np.maximum(a[1], 0.0)))
    return _whole_where(a[0] < 0, lo, hi)


def iv_fabs(a):
    lo = np.where(a[0] >= 0, a[0], np.where(a[1] <= 0, -a[1], 0.0))
    hi = np.maximum(-a[0], a[1])
    return lo, hi


def iv_sign(a):
    return np.sign(a[0]), np.sign(a[1])


def iv_fmin(a, b):
    return np.minimum(a[0], b[0]), np.minimum(a[1], b[1])


def iv_fmax(a, b):
    return np.maximum(a[0], b[0]), np.maximum(a[1], b[1])


def _truth(true: np.ndarray, false: np.ndarray):
    """A comparison's value as an interval: [1,1] proven true, [0,0] proven false, else [0,1]."""
    return np.where(true, 1.0, 0.0), np.where(false, 0.0, 1.0)


def iv_le(a, b):
    return _truth(a[1] <= b[0], a[0] > b[1])


def iv_lt(a, b):
    return _truth(a[1] < b[0], a[0] >= b[1])


def iv_not(a):
    is_zero = (a[0] == 0) & (a[1] == 0)
    nonzero = (a[0] > 0) | (a[1] < 0)
    return _truth(is_zero, nonzero)


def iv_if_else_zero(c, x):
    """c ? x : 0 (CasADi's OP_IF_ELSE_ZERO): x where c is surely nonzero, 0 where surely zero,
    the hull of both otherwise."""
    nonzero = (c[0] > 0) | (c[1] < 0)
    zero = (c[0] == 0) & (c[1] == 0)
    lo = np.where(nonzero, x[0], np.where(zero, 0.0, np.minimum(x[0], 0.0)))
    hi = np.where(nonzero, x[1], np.where(zero, 0.0, np.maximum(x[1], 0.0)))
    return lo, hi


# exp with a proven enclosure. ln 2 = LN2_C1 + c2 with c2 strictly between LN2_C2_LO and
# LN2_C2_HI (adjacent doubles; tests check it with mpmath at 50 digits). LN2_C1 has 32
# significant bits, so k * LN2_C1 is exact for |k| < 2^21 (Cody and Waite's reduction).
LN2_C1 = 2977044471 / 2**32
LN2_C2_LO = 1.9082149292705877e-10
LN2_C2_HI = 1.908214929270588e-10
_EXP_DEGREE = 13
_R_MAX = 0.35  # |r| after reduction is at most ln2/2 + (rounding) < 0.35
# Taylor coefficients 1/n! rounded to nearest (relative error <= u = 2^-53 each).
_TAYLOR = [float(Fraction(1, math.factorial(n))) for n in range(_EXP_DEGREE + 1)]
# A priori error of the float Horner sum p(r) of degree N = 13 at |r| <= 0.35, against e^r:
#   truncation  0.35^14 / 14! * e^0.35                     < 7e-18
#   rounding    gamma_{2N+1} * sum 1/n! |r|^n <= 27u/(1-27u) * e^0.35 < 2.2e-15
#               (Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., (5.3), with
#               the coefficients' own rounding as one more factor (1 + u))
#   underflow   at most 2 N * 2^-1075 (subnormal products of tiny r)
# so 1e-14 covers all three with room.
_EXP_ERROR = 1e-14


def _check_exp_error_budget() -> None:
    """The error budget above, recomputed in exact rationals (RuntimeError if it fails)."""
    u = Fraction(1, 2**53)
    n = _EXP_DEGREE
    e035 = Fraction(142, 100)  # e^0.35 = 1.419... < 1.42
    trunc = Fraction(35, 100) ** (n + 1) / math.factorial(n + 1) * e035
    gamma = (2 * n + 1) * u / (1 - (2 * n + 1) * u)
    under = 2 * n * Fraction(1, 2**1075)
    if not trunc + gamma * e035 + under < Fraction(_EXP_ERROR):
        raise RuntimeError("exp error budget does not hold")


def exp_enclosure(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Doubles ``lo <= exp(x) <= hi`` for each double ``x``, without libm's exp.

    Parameters
    ----------
    x : ndarray of float64, any shape (NaN gives ``[0, inf]``).

    Returns
    -------
    lo, hi : ndarray, the shape of ``x``.

    Notes
    -----
    ``x = k ln2 + r`` with ``k`` an integer and ln 2 in ``LN2_C1 + [LN2_C2_LO, LN2_C2_HI]``
    (``k LN2_C1`` exact), so r is enclosed in ``[r_lo, r_hi]`` by outward rounded arithmetic,
    ``|r| < 0.35``. ``e^r`` is the float
    Horner sum of its Taylor polynomial of degree 13 at a point of ``[r_lo, r_hi]``, widened by
    the a priori bound ``_EXP_ERROR`` on truncation and rounding and by
    ``e^0.35 (r_hi - r_lo)`` for the spread of r; the result is scaled by ``2^k`` (exact in the
    normal range; subnormal and overflow ends are rounded outward).
    """
    x = np.asarray(x, dtype=float)
    xc = np.nan_to_num(np.clip(x, -746.0, 710.0), nan=0.0)
    k = np.rint(xc * (1.0 / LN2_C1))
    head = xc - k * LN2_C1  # k * LN2_C1 is exact; the difference is rounded once
    a, b = k * LN2_C2_LO, k * LN2_C2_HI
    tl, th = _dn(np.minimum(a, b)), _up(np.maximum(a, b))
    rl, rh = _dn(_dn(head) - th), _up(_up(head) - tl)
    if np.any(np.maximum(-rl, rh) > _R_MAX):
        raise RuntimeError("exp_enclosure: argument reduction left |r| > 0.35 (internal error)")
    r = rl + (rh - rl) * 0.5
    r = np.minimum(np.maximum(r, rl), rh)
    p = np.full_like(xc, _TAYLOR[-1])
    for c in reversed(_TAYLOR[:-1]):
        p = p * r + c
    err = _up(_up(2.0 * _up(rh - rl)) + _EXP_ERROR)  # 2 > e^0.35
    ki = k.astype(np.int64)
    with np.errstate(over="ignore", under="ignore"):
        lo = _dn(np.ldexp(_dn(p - err), ki))
        hi = _up(np.ldexp(_up(p + err), ki))
    lo = np.where(np.isinf(lo), _MAX, np.maximum(lo, 0.0))
    lo = np.where(x < -745.0, 0.0, lo)
    hi = np.where(x > 709.0, _INF, hi)
    nan = np.isnan(x)
    return np.where(nan, 0.0, lo), np.where(nan, _INF, hi)


def iv_exp(a):
    n = a[0].shape
    lo, hi = exp_enclosure(np.concatenate([a[0].ravel(), a[1].ravel()]))
    m = a[0].size
    return lo[:m].reshape(n), hi[m:].reshape(n)


_UNARY = {
    ca.OP_NEG: iv_neg,
    ca.OP_SQ: iv_sq,
    ca.OP_TWICE: iv_twice,
    ca.OP_INV: iv_inv,
    ca.OP_SQRT: iv_sqrt,
    ca.OP_EXP: iv_exp,
    ca.OP_FABS: iv_fabs,
    ca.OP_SIGN: iv_sign,
    ca.OP_NOT: iv_not,
}
_BINARY = {
    ca.OP_ADD: iv_add,
    ca.OP_SUB: iv_sub,
    ca.OP_MUL: iv_mul,
    ca.OP_DIV: iv_div,
    ca.OP_LE: iv_le,
    ca.OP_LT: iv_lt,
    ca.OP_FMIN: iv_fmin,
    ca.OP_FMAX: iv_fmax,
    ca.OP_IF_ELSE_ZERO: iv_if_else_zero,
}
# Ops whose value jumps: a target whose cone holds one gets no mean-value form.
_DISCONTINUOUS = {
    ca.OP_SIGN,
    ca.OP_NOT,
    ca.OP_LE,
    ca.OP_LT,
    ca.OP_IF_ELSE_ZERO,
    ca.OP_EQ,
    ca.OP_NE,
    ca.OP_AND,
    ca.OP_OR,
    ca.OP_FLOOR,
    ca.OP_CEIL,
}
# Ops where the law's value is not everywhere defined: their operand is checked for zero.
_CHECKED = {ca.OP_DIV: ("divisor", 1), ca.OP_INV: ("divisor", 0), ca.OP_SQRT: ("sqrt argument", 0)}
_REFUSED = {
    ca.OP_LOG,
    ca.OP_POW,
    ca.OP_CONSTPOW,
    ca.OP_TANH,
    ca.OP_SIN,
    ca.OP_COS,
    ca.OP_TAN,
    ca.OP_ASIN,
    ca.OP_ACOS,
    ca.OP_ATAN,
    ca.OP_ATAN2,
    ca.OP_SINH,
    ca.OP_COSH,
    ca.OP_ERF,
}


def op_name(op: int) -> str:
    """CasADi's OP_ name of an op code."""
    for n in dir(ca):
        if n.startswith("OP_") and getattr(ca, n) == op:
            return n
    return f"op {op}"


def ops_of(f: ca.Function) -> dict[str, int]:
    """{OP_ name: count} over the instruction list of an SX Function."""
    counts: dict[str, int] = {}
    for k in range(f.n_instructions()):
        name = op_name(f.instruction_id(k))
        counts[name] = counts.get(name, 0) + 1
    return dict(sorted(counts.items()))


def check_float_environment() -> None:
    """RuntimeError unless binary64 rounds to nearest and keeps subnormals (the premises), and
    the exp error budget holds."""
    _check_exp_error_budget()
    one, eps = np.float64(1.0), np.float64(2.0**-52)
    ok = (
        one + eps / 2 == one  # a tie rounds to even: round-to-nearest
        and one + (eps / 2 + eps / 4) > one  # and above the tie rounds up
        and -one - (eps / 2 + eps / 4) < -one  # symmetric: not rounding toward zero
        and np.float64(2.2250738585072014e-308) / 2 > 0  # no flush-to-zero
        and np.nextafter(np.float64(0.0), 1.0) * 2 > 0
        and np.sqrt(np.float64(2.0)) == np.float64(1.4142135623730951)
    )
    if not ok:
        raise RuntimeError(
            "verify.bounds needs IEEE 754 binary64 with round-to-nearest and subnormals; this"
            " floating-point environment differs, so the outward rounding would not be sound"
        )


class Program:
    """An SX Function's instruction list, evaluated over arrays of intervals.

    Parameters
    ----------
    f : casadi.Function
        An SX Function with dense inputs and outputs.

    Raises
    ------
    ValueError
        If an instruction has no interval rule (the op is named).
    """

    def __init__(self, f: ca.Function, point_inputs: tuple[int, ...] = ()):
        if not f.is_a("SXFunction"):
            raise ValueError(f"{f.name()}: only SX Functions can be evaluated with intervals")
        self.name = f.name()
        self.n_in = [f.nnz_in(i) for i in range(f.n_in())]
        self.n_out = [f.nnz_out(i) for i in range(f.n_out())]
        self.code: list[tuple] = []
        self.writer_of_output: dict[tuple[int, int], int] = {}
        self.switches: list[int] = []  # code indices of ops whose value can jump
        # comparisons: code index -> (writer of a, writer of b, op) for a <= b / a < b
        self.comparisons: dict[int, tuple[int, int, int]] = {}
        # writers of values that are points in every run (constants, point inputs): a product
        # with one needs two candidate products, not four; refine leaves them alone
        self.point_writers: set[int] = set()
        point: set[int] = set()  # registers holding such a value now
        written: dict[int, int] = {}
        for k in range(f.n_instructions()):
            op, a, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
            if op == ca.OP_OUTPUT:
                self.writer_of_output[(o[0], o[1])] = written[a[0]]
                self.code.append(("out", o[0], o[1], a[0]))
                continue
            is_point = op == ca.OP_CONST or (op == ca.OP_INPUT and a[0] in point_inputs)
            if op == ca.OP_MUL and (a[0] in point) != (a[1] in point):
                iv, pt = (a[1], a[0]) if a[0] in point else (a[0], a[1])
                self.code.append(("b", o[0], iv_mul_point, iv, pt))
                point.discard(o[0])
                written[o[0]] = k
                continue
            if op == ca.OP_INPUT:
                self.code.append(("in", o[0], a[0], a[1]))
            elif op == ca.OP_CONST:
                self.code.append(("const", o[0], float(f.instruction_constant(k))))
            elif op == ca.OP_ASSIGN:
                self.code.append(("assign", o[0], a[0]))
            elif op in _UNARY:
                if op in _DISCONTINUOUS:
                    self.switches.append(len(self.code))
                self.code.append(("u", o[0], _UNARY[op], a[0]))
            elif op in _BINARY:
                if op in _DISCONTINUOUS:
                    self.switches.append(len(self.code))
                if op in (ca.OP_LE, ca.OP_LT):
                    self.comparisons[k] = (written.get(a[0], -1), written.get(a[1], -1), op)
                self.code.append(("b", o[0], _BINARY[op], a[0], a[1]))
            else:
                raise ValueError(
                    f"{self.name}: CasADi operation {op_name(op)} has no interval rule here"
                    " (add one with a proven enclosure before bounding a law that uses it)"
                )
            written[o[0]] = k
            if is_point:
                point.add(o[0])
                self.point_writers.add(k)
            else:
                point.discard(o[0])

    def run(
        self,
        inputs,
        refine: dict[int, tuple[np.ndarray, np.ndarray]] | None = None,
        raw: dict | None = None,
        decided: list | None = None,
        capture: dict | None = None,
    ):
        """Interval enclosures of every output.

        Parameters
        ----------
        inputs : list of (lo, hi)
            One pair of float64 arrays of shape (N, n_in[i]) per input.
        refine : dict, optional
            {instruction index: (lo, hi) of shape (N,)}: intersect the value written there with
            another enclosure of the same quantity (the mean-value form), or with the set.
        raw : dict, optional
            Filled with {instruction index: (lo, hi)} as computed before the intersection.
        decided : list, optional
            Gets one (N,) bool array: True where every op whose value can jump (comparison,
            if_else, sign) takes one branch over the whole box, so that the program is smooth
            there.
        capture : dict, optional
            {instruction index: None} to fill with the values written there (after refine).

        Returns
        -------
        list of (lo, hi), shape (N, n_out[j]) per output.
        """
        n = inputs[0][0].shape[0]
        reg: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        outs = [(np.empty((n, m)), np.empty((n, m))) for m in self.n_out]
        refine = refine or {}
        switches = set(self.switches) if decided is not None else ()
        fixed = np.ones(n, bool)
        for k, ins in enumerate(self.code):
            kind = ins[0]
            if k in switches:
                c = reg[ins[3]]  # the condition / argument
                if ins[2] is iv_sign:
                    fixed &= (c[0] > 0) | (c[1] < 0) | ((c[0] == 0) & (c[1] == 0))
                elif ins[2] is iv_if_else_zero or ins[2] is iv_not:
                    fixed &= (c[0] > 0) | (c[1] < 0) | ((c[0] == 0) & (c[1] == 0))
            if kind == "b":
                v = ins[2](reg[ins[3]], reg[ins[4]])
            elif kind == "u":
                v = ins[2](reg[ins[3]])
            elif kind == "in":
                lo, hi = inputs[ins[2]]
                v = (lo[:, ins[3]], hi[:, ins[3]])
            elif kind == "const":
                c = np.full(n, ins[2])
                v = (c, c)
            elif kind == "assign":
                v = reg[ins[2]]
            else:  # out
                lo, hi = reg[ins[3]]
                outs[ins[1]][0][:, ins[2]] = lo
                outs[ins[1]][1][:, ins[2]] = hi
                continue
            if k in refine and k not in self.point_writers:
                r = refine[k]
                if raw is not None:
                    raw[k] = v
                v = (np.maximum(v[0], r[0]), np.minimum(v[1], r[1]))
            if k in switches and ins[2] in (iv_le, iv_lt):
                fixed &= v[0] == v[1]
            if capture is not None and k in capture:
                capture[k] = v
            reg[ins[1]] = v
        if decided is not None:
            decided.append(fixed)
        return outs


# ---------------------------------------------------------------------------------------------
# The law in error coordinates.

N_REF = 4  # y_d .. y_d'''


@dataclass(frozen=True)
class Region:
    """A box of the error coordinates, with or without the state bounds K.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"S(0.95)"`` or ``"S(0.95) & K"``.
    description : str
        The set in words, with its numbers.
    variables : tuple of str
        Coordinate names: z1..z3, yd0..yd3, W1[j], W2[j].
    lo, hi : tuple of float
        The box, outward rounded, in SI units (rad, rad/s, rad/s^2; weights unitless).
    state_bounds : bool
        Whether ``|x_i| <= kc_i`` is imposed.
    rho : float
        Fraction of each barrier width.
    """

    name: str
    description: str
    variables: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    state_bounds: bool
    rho: float


def _round_up(q: Fraction) -> float:
    f = float(q)
    return f if Fraction(f) >= q else float(np.nextafter(f, _INF))


def reference_bounds(cfg: Config) -> tuple[float, ...]:
    """A0..A3, sup|y_d^(k)| = sum_i |a_i| omega_i^k, computed exactly and rounded up.

    Returns
    -------
    tuple of 4 floats [rad/s^k].
    """
    return tuple(
        _round_up(
            sum(
                (abs(Fraction(t.amplitude)) * Fraction(t.omega) ** k for t in cfg.reference.terms),
                Fraction(0),
            )
        )
        for k in range(N_REF)
    )


def _check_rho(rho: float) -> None:
    if not (isinstance(rho, (int, float)) and math.isfinite(rho) and 0 < rho <= 1):
        raise ValueError(f"rho = {rho!r}: must be a number in (0, 1] (fraction of each kb_i)")


def weight_box(cfg: Config, rho: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Half-widths of the forward-invariant weight box on ``S(rho)``, rounded up.

    ``|W_ij| <= max(|W_ij(0)|, X_i / tau_i)``, ``X_i = rho / ((1 - rho^2) kb)`` the sup of the
    log-barrier ``xi`` that drives network i (xi2 for W1, xi3 for W2); for the quadratic barrier
    ``xi = z`` and ``X_i = rho kb``, for the normalised one ``xi = z/kb^2`` and
    ``X_i = rho/kb``. See the module docstring for the argument.

    Parameters
    ----------
    cfg : Config
    rho : float in (0, 1)

    Returns
    -------
    (w1, w2) : tuples of half-widths (unitless), ``inf`` entries when rho = 1 (log barrier).
    """
    _check_rho(rho)
    ct = cfg.controller
    out = []
    for i, w0 in enumerate((cfg.initial.W1, cfg.initial.W2)):
        kb = Fraction(ct.kb[i + 1])
        r = Fraction(rho)
        if ct.barrier == "log":
            x = _INF if rho == 1 else r / ((1 - r * r) * kb)
        elif ct.barrier == "normalised":  # xi = z / kb^2
            x = r / kb
        else:  # quadratic: xi = z
            x = r * kb
        cap = _INF if x == _INF else _round_up(x / Fraction(ct.tau[i]))
        out.append(tuple(max(abs(float(w)), cap) for w in w0))
    return out[0], out[1]


def region(cfg: Config, rho: float = 0.95, state_bounds: bool = False) -> Region:
    """The box ``S(rho)`` (and K if ``state_bounds``) of the config, outward rounded.

    Parameters
    ----------
    cfg : Config
    rho : float in (0, 1]
        ``|z_i| <= rho kb_i``.
    state_bounds : bool
        Also impose ``|x_i| <= kc_i``.

    Raises
    ------
    ValueError
        For rho outside (0, 1].
    """
    _check_rho(rho)
    kb = cfg.controller.kb
    zmax = [kb_i if rho == 1 else _round_up(Fraction(rho) * Fraction(kb_i)) for kb_i in kb]
    A = reference_bounds(cfg)
    w1, w2 = weight_box(cfg, rho)
    names = (
        "z1",
        "z2",
        "z3",
        *(f"yd{k}" for k in range(N_REF)),
        *(f"W1[{j}]" for j in range(len(w1))),
        *(f"W2[{j}]" for j in range(len(w2))),
    )
    half = (*zmax, *A, *w1, *w2)
    name = f"S({rho:g})" + (" & K" if state_bounds else "")
    fmt = lambda v: ", ".join(f"{x:.4g}" for x in v)  # noqa: E731
    desc = (
        f"|z_i| <= {rho:g} kb_i = [{fmt(zmax)}]; |y_d^(k)| <= A_k = [{fmt(A)}] rad/s^k;"
        f" |W1_j| <= [{fmt(w1)}], |W2_j| <= [{fmt(w2)}] (the weight box forward-invariant while"
        f" |z| <= {rho:g} kb)"
    )
    if state_bounds:
        desc += f"; and |x_i| <= kc_i = [{fmt(cfg.kc)}]"
    return Region(name, desc, names, tuple(-h for h in half), tuple(half), state_bounds, rho)


@dataclass(frozen=True)
class Checked:
    """A value the law divides by or takes the square root of, in error coordinates."""

    kind: str  # "divisor" or "sqrt argument"
    expression: str  # readable, in the law's named terms
    uses: int  # instructions of the kernel graph that divide by / take sqrt of it


@dataclass(frozen=True)
class Programs:
    """Interval programs for one target: its value (with the nodes the search refines and the
    states) and the Jacobian rows the mean-value form and the branching need."""

    outputs: tuple[str, ...]  # of `value` and the rows of `jacobian`: target first, then the
    # centred outputs, then x1..x3
    value: Program  # (vars, k) -> outputs
    jacobian: Program  # (vars, k) -> d outputs / d vars, (len(outputs) * n_vars) column-major
    writers: dict[str, int]  # output -> the instruction writing it in `value`
    centred: tuple[str, ...]  # outputs given the mean-value form


@dataclass(frozen=True)
class Composed:
    """The law in error coordinates: named SX expressions of ``(vars, k)``.

    Attributes
    ----------
    outputs : names: alpha1, alpha2, v, g, u, x1, x2, x3, check0, check1, ...
    checked : what each ``check<i>`` is (kind, readable expression, uses in the kernel)
    exprs : the expressions, in ``outputs`` order
    continuous : outputs whose graph holds no discontinuous op
    depends : output -> indices of the variables it reads
    k : the kernel parameter vector (fed as exact point intervals)
    census : op counts of the kernel graph the C is printed from
    kc : the state bounds K
    """

    outputs: tuple[str, ...]
    checked: tuple[Checked, ...]
    exprs: tuple[ca.SX, ...] = field(repr=False)
    V: ca.SX = field(repr=False)
    K: ca.SX = field(repr=False)
    continuous: frozenset[str]
    depends: dict[str, frozenset[int]]
    k: np.ndarray
    census: dict[str, int]
    kc: tuple[float, float, float]
    _cache: dict = field(default_factory=dict, repr=False)

    def function(self, names: tuple[str, ...] | None = None) -> ca.Function:
        """(vars[n_vars], k[NK]) -> the named outputs stacked (all by default)."""
        names = names or self.outputs
        ex = [self.exprs[self.outputs.index(n)] for n in names]
        return ca.Function("bounds_value", [self.V, self.K], [ca.vertcat(*ex)], ["v", "k"], ["y"])

    @property
    def n_vars(self) -> int:
        return int(self.V.numel())

    def programs(self, target: str) -> Programs:
        """The interval programs of one target (cached)."""
        if target not in self.outputs:
            raise ValueError(f"target = {target!r}: must be one of {', '.join(self.outputs)}")
        if target not in self._cache:
            own = {
                "alpha1": ("alpha1",),
                "alpha2": ("alpha1", "alpha2"),
                "x1": (),
                "x2": ("alpha1",),
                "x3": ("alpha1", "alpha2"),
            }
            centred = [
                n for n in own.get(target, ("alpha1", "alpha2", "v")) if n in self.continuous
            ]
            if target in self.continuous and target not in centred:
                centred.append(target)
            names = tuple(dict.fromkeys([target, *centred, *_STATES]))
            ex = ca.vertcat(*[self.exprs[self.outputs.index(n)] for n in names])
            jac = ca.Function(
                "bounds_jacobian",
                [self.V, self.K],
                [ca.densify(ca.jacobian(ex, self.V))],
                ["v", "k"],
                ["J"],
            )
            value = Program(self.function(names), point_inputs=(1,))
            writers = {n: value.writer_of_output[(0, i)] for i, n in enumerate(names)}
            jacobian = Program(jac, point_inputs=(1,))
            self._cache[target] = Programs(names, value, jacobian, writers, tuple(centred))
        return self._cache[target]


_TERMS = ("alpha1", "alpha2", "v", "g", "Xi", "xi1", "xi2", "xi3")
_STATES = ("x1", "x2", "x3")


def _label(op: int, a: list[str]) -> str:
    binary = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
    if op in binary:
        return f"({a[0]}{binary[op]}{a[1]})"
    unary = {ca.OP_SQ: "sq", ca.OP_SQRT: "sqrt", ca.OP_EXP: "exp", ca.OP_FABS: "fabs"}
    if op in unary:
        return f"{unary[op]}({a[0]})"
    if op == ca.OP_NEG:
        return f"(-{a[0]})"
    if op == ca.OP_TWICE:
        return f"(2*{a[0]})"
    if op == ca.OP_INV:
        return f"(1/{a[0]})"
    return f"{op_name(op)[3:].lower()}({', '.join(a)})"


def _clip(s: str, n: int = 90) -> str:
    return s if len(s) <= n else s[: n - 3] + "..."


def compose(cfg: Config, law: Law | None = None) -> Composed:
    """The law's graph rewritten in error coordinates (z, y_d, W), with k kept symbolic.

    The source is ``cse([u, z, dW1, dW2, alpha1, alpha2, v, g, Xi, xi1..3])`` of the derivation,
    which holds exactly the operations of the printed kernel (``census`` records the kernel's;
    tests compare). Its instruction list is replayed symbolically with x1 = y_d + z1 and
    placeholders for x2, x3; the instructions that compute z_i return the coordinate z_i; then
    x2 = alpha1 + z2 and x3 = alpha2 + z3 are substituted. The state bounds K are not in the
    graph: :func:`search` intersects the x_i nodes with them while it evaluates.

    Raises
    ------
    ValueError
        If the law is not strict feedback (alpha1 reading x2, x3 or alpha2 reading x3), or an
        op has no interval rule.
    """
    law = law or derive(cfg)
    src_out = [law.u, law.z, law.dW[0], law.dW[1], *(law.terms[t] for t in _TERMS)]
    src = ca.Function("src", law.inputs, ca.cse(src_out))
    census = ops_of(kernel_function(cfg))
    prog_src = Program(src)  # refuses unknown ops early
    nz1, nz2 = len(cfg.initial.W1), len(cfg.initial.W2)
    nvar = 3 + N_REF + nz1 + nz2
    V = ca.SX.sym("v", nvar)
    K = ca.SX.sym("k", len(KERNEL_PARAM_NAMES))
    z = [V[i] for i in range(3)]
    yd = [V[3 + k] for k in range(N_REF)]
    W1 = [V[3 + N_REF + j] for j in range(nz1)]
    W2 = [V[3 + N_REF + nz1 + j] for j in range(nz2)]
    P2, P3 = ca.SX.sym("p2"), ca.SX.sym("p3")
    x1u = yd[0] + z[0]
    new_in = [[x1u, P2, P3], yd, W1, W2, [K[j] for j in range(K.numel())]]
    in_names = [
        ["x1", "x2", "x3"],
        [f"yd{k}" for k in range(N_REF)],
        [f"W1[{j}]" for j in range(nz1)],
        [f"W2[{j}]" for j in range(nz2)],
        list(KERNEL_PARAM_NAMES),
    ]
    w = prog_src.writer_of_output
    override = {w[(1, i)]: (z[i], f"z{i + 1}") for i in range(3)}
    labels = {w[(4 + t, 0)]: name for t, name in enumerate(_TERMS)}
    labels[w[(0, 0)]] = "u"
    vals: dict[int, ca.SX] = {}
    text: dict[int, str] = {}
    outs: dict[int, dict[int, ca.SX]] = {}
    checked: dict[int, tuple[str, ca.SX, str, int]] = {}  # writer instr -> record
    writer: dict[int, int] = {}
    for k in range(src.n_instructions()):
        op, a, o = src.instruction_id(k), src.instruction_input(k), src.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs.setdefault(o[0], {})[o[1]] = vals[a[0]]
            continue
        if op == ca.OP_INPUT:
            e, s = new_in[a[0]][a[1]], in_names[a[0]][a[1]]
        elif op == ca.OP_CONST:
            c = float(src.instruction_constant(k))
            e, s = ca.SX(c), repr(c)
        elif op == ca.OP_ASSIGN:
            e, s = vals[a[0]], text[a[0]]
        else:
            args = [vals[i] for i in a]
            if op in _CHECKED:
                kind, pos = _CHECKED[op]
                src_k = writer[a[pos]]
                prev = checked.get(src_k)
                checked[src_k] = (kind, args[pos], text[a[pos]], (prev[3] if prev else 0) + 1)
            if op in _UNARY:
                e = ca.SX.unary(op, args[0])
            else:
                e = ca.SX.binary(op, args[0], args[1])
            s = _label(op, [text[i] for i in a])
        if k in override:
            e, s = override[k]
        elif k in labels:
            s = labels[k]
        vals[o[0]], text[o[0]], writer[o[0]] = e, _clip(s), k
    term = {name: outs[4 + t][0] for t, name in enumerate(_TERMS)}
    A1 = term["alpha1"]
    if ca.depends_on(A1, ca.vertcat(P2, P3)):
        raise ValueError("alpha1 reads x2 or x3: not a strict-feedback chain")
    x2u = A1 + z[1]
    A2 = ca.substitute(term["alpha2"], P2, x2u)
    if ca.depends_on(A2, P3):
        raise ValueError("alpha2 reads x3: not a strict-feedback chain")
    x3u = A2 + z[2]
    names = ["alpha1", "alpha2", "v", "g", "u", *_STATES]
    exprs = [A1, A2, term["v"], term["g"], outs[0][0], x1u, x2u, x3u]
    records = list(checked.values())
    exprs += [r[1] for r in records]
    names += [f"check{i}" for i in range(len(records))]
    exprs = ca.substitute(exprs, [P2, P3], [x2u, x3u])
    if any(ca.depends_on(e, ca.vertcat(P2, P3)) for e in exprs):
        raise ValueError("internal error: a placeholder state survived the substitution")
    exprs = ca.cse(exprs)
    Program(ca.Function("bounds_value", [V, K], [ca.vertcat(*exprs)]))  # refuses unknown ops
    continuous, depends = set(), {}
    for n, e in zip(names, exprs, strict=True):
        ops = set(ops_of(ca.Function("t", [V, K], [e])))
        if not any(op_name(op) in ops for op in _DISCONTINUOUS):
            continuous.add(n)
        depends[n] = frozenset(i for i in range(nvar) if ca.depends_on(e, V[i]))
    return Composed(
        outputs=tuple(names),
        checked=tuple(Checked(r[0], r[2], r[3]) for r in records),
        exprs=tuple(exprs),
        V=V,
        K=K,
        continuous=frozenset(continuous),
        depends=depends,
        k=np.asarray(kernel_params(cfg), dtype=float),
        census=census,
        kc=tuple(float(v) for v in cfg.kc),
    )


# ---------------------------------------------------------------------------------------------
# Branch and bound.


def _mid(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A point of each box (its centre; 0 clipped into the box where the box is unbounded)."""
    with np.errstate(invalid="ignore", over="ignore"):
        m = lo + (hi - lo) / 2
    bad = ~np.isfinite(m)
    if bad.any():
        m = np.where(bad, np.clip(0.0, lo, hi), m)
    return np.clip(m, lo, hi)


_EVAL_FIELDS = ("lo", "hi", "jlo", "jhi", "mid", "mlo", "mhi", "slo", "shi", "smooth")


@dataclass(frozen=True)
class _Eval:
    lo: np.ndarray  # (N, n_out) enclosures over the boxes (mean-value form and K intersected)
    hi: np.ndarray
    jlo: np.ndarray  # (N, n_out, d) Jacobian enclosures over the boxes
    jhi: np.ndarray
    mid: np.ndarray  # (N, d) the centres
    mlo: np.ndarray  # (N, n_out) enclosures at the centres
    mhi: np.ndarray
    slo: np.ndarray  # (N, 3) enclosures of x1..x3 over the boxes, before K is intersected
    shi: np.ndarray
    smooth: np.ndarray  # (N,) every op that can jump takes one branch over the box

    def rows(self, r) -> _Eval:
        return _Eval(*(getattr(self, f)[r] for f in _EVAL_FIELDS))

    def put(self, r, part: _Eval) -> None:
        for f in _EVAL_FIELDS:
            getattr(self, f)[r] = getattr(part, f)


def _branches(prog: Program, rows, lo, hi, K, refine, cap, vlo, vhi) -> None:
    """Tighten (in place) the enclosures of boxes where a comparison ``a <= b`` (or ``<``) is
    undecided: evaluate once with it true and ``b >= a_lo``, ``a <= b_hi`` imposed on its
    operands, once with it false and the converse, and keep the hull of the branches that can
    occur. Every point of a box takes one branch, so the hull encloses the law there; one
    comparison at a time, each result intersected in."""
    take = {}
    for w, r in refine.items():
        take[w] = tuple(x[rows] if x.shape[:1] == (len(lo),) else x for x in r)
    sub = [(lo[rows], hi[rows]), K]
    for kc, (wa, wb, _op) in prog.comparisons.items():
        if wa < 0 or wb < 0:
            continue
        a = tuple(x[rows] for x in np.broadcast_arrays(*cap[wa], np.empty(len(lo)))[:2])
        b = tuple(x[rows] for x in np.broadcast_arrays(*cap[wb], np.empty(len(lo)))[:2])
        one, zero = np.ones(len(rows)), np.zeros(len(rows))
        results = []
        for truth, a_new, b_new, possible in (
            (one, (a[0], np.minimum(a[1], b[1])), (np.maximum(b[0], a[0]), b[1]), a[0] <= b[1]),
            (zero, (np.maximum(a[0], b[0]), a[1]), (b[0], np.minimum(b[1], a[1])), a[1] >= b[0]),
        ):
            forced = dict(take)
            forced[kc] = (truth, truth)
            forced[wa] = _meet(forced.get(wa), a_new)
            forced[wb] = _meet(forced.get(wb), b_new)
            with np.errstate(all="ignore"):
                ((rlo, rhi),) = prog.run(sub, forced)
            results.append((rlo, rhi, possible))
        (tl, th, pt), (fl, fh, pf) = results
        both = (pt & pf)[:, None]
        blo = np.where(both, np.minimum(tl, fl), np.where(pt[:, None], tl, fl))
        bhi = np.where(both, np.maximum(th, fh), np.where(pt[:, None], th, fh))
        vlo[rows] = np.maximum(vlo[rows], blo)
        vhi[rows] = np.minimum(vhi[rows], bhi)


def _meet(r, s):
    return s if r is None else (np.maximum(r[0], s[0]), np.minimum(r[1], s[1]))


def _evaluate(
    pr: Programs, k: np.ndarray, kc, lo: np.ndarray, hi: np.ndarray, imposed=(), jac=None
) -> _Eval:
    """Enclosures over boxes ``[lo, hi]`` (N, d).

    The centred outputs get ``f(m) + J(box)(box - m)`` intersected in at the node that writes
    them (so every later use profits); the states in ``imposed`` (0-based) are intersected with
    ``[-kc_i, kc_i]`` there. ``jac``, the Jacobian enclosures (jlo, jhi) of boxes containing
    these, saves evaluating them again.
    """
    n, d = lo.shape
    K = (k[None, :], k[None, :])
    m = _mid(lo, hi)
    ((mlo, mhi),) = pr.value.run([(m, m), K])
    if jac is None:
        ((jl, jh),) = pr.jacobian.run([(lo, hi), K])
        n_out = len(pr.outputs)
        jl = jl.reshape(n, d, n_out).transpose(0, 2, 1)  # CasADi stores column-major
        jh = jh.reshape(n, d, n_out).transpose(0, 2, 1)
    else:
        jl, jh = jac
    dlo, dhi = _dn(lo - m), _up(hi - m)
    flat = lo == hi  # a fixed coordinate contributes exactly nothing (even against an inf slope)

    def centred_form(i):
        acc = (mlo[:, i], mhi[:, i])
        for j in range(d):
            t = iv_mul((jl[:, i, j], jh[:, i, j]), (dlo[:, j], dhi[:, j]))
            acc = iv_add(acc, (np.where(flat[:, j], 0.0, t[0]), np.where(flat[:, j], 0.0, t[1])))
        return acc

    refine = {pr.writers[name]: centred_form(pr.outputs.index(name)) for name in pr.centred}
    raw: dict = {}
    writers = [pr.writers[s] for s in _STATES]
    everything = (np.full(n, -_INF), np.full(n, _INF))
    centred = [refine.get(w, everything) for w in writers]
    for i in imposed:
        c = centred[i]
        refine[writers[i]] = (np.maximum(c[0], -kc[i]), np.minimum(c[1], kc[i]))
    decided: list = []
    cap = {w: None for c in pr.value.comparisons.values() for w in c[:2] if w >= 0}
    ((vlo, vhi),) = pr.value.run([(lo, hi), K], refine, raw, decided, cap)
    smooth = decided[0]
    if pr.value.comparisons and not smooth.all():
        _branches(pr.value, np.flatnonzero(~smooth), lo, hi, K, refine, cap, vlo, vhi)
    if pr.outputs[0] not in pr.centred and smooth.any():
        # the target is smooth on boxes where its branches are decided: mean-value form there
        c = centred_form(0)
        vlo[:, 0] = np.where(smooth, np.maximum(vlo[:, 0], c[0]), vlo[:, 0])
        vhi[:, 0] = np.where(smooth, np.minimum(vhi[:, 0], c[1]), vhi[:, 0])
    slo, shi = np.empty((n, 3)), np.empty((n, 3))
    for i, (w, c) in enumerate(zip(writers, centred, strict=True)):
        r = raw.get(w)
        col = pr.outputs.index(_STATES[i])
        slo[:, i] = np.maximum(r[0], c[0]) if r is not None else vlo[:, col]
        shi[:, i] = np.minimum(r[1], c[1]) if r is not None else vhi[:, col]
    return _Eval(vlo, vhi, jl, jh, m, mlo, mhi, slo, shi, smooth)


@dataclass(frozen=True)
class SearchResult:
    """One branch-and-bound run: ``lower <= sup h <= upper`` over the region, h = sense * f."""

    lower: float  # h at `point`, a point of the region (proven: an interval's lower end)
    upper: float  # proven upper bound of h over the region
    point: tuple[float, ...]  # in Region.variables order
    reach: float  # the largest upper end of h's enclosure at a point of the region seen
    reach_point: tuple[float, ...]
    imposed: tuple[int, ...]  # state bounds imposed (0-based: x1..x3) when the region has K
    boxes: int  # boxes evaluated
    leaves: int  # boxes open at the end
    seconds: float
    converged: bool
    reason: str  # why it stopped


class _Search:
    """State of one branch-and-bound run (see :func:`search`).

    With K, the bound on x_i is imposed when x_i reads no variable the target does not (the
    bound is then over a superset of S & K; points found are completed into S & K). A box is
    cut to each imposed bound (z_i in [-kc_i, kc_i] - alpha_{i-1}(box), alpha_{i-1} not reading
    z_i). A coordinate the target is monotone in over a box is fixed at its maximising end when
    every imposed bound that reads it holds on the whole box (moving along it keeps the set).
    """

    def __init__(self, comp: Composed, reg: Region, target: str, sense: int):
        self.comp, self.reg, self.sense = comp, reg, sense
        self.pr = comp.programs(target)
        out = self.pr.outputs
        self.states = [out.index(s) for s in _STATES]
        self.alpha = [out.index(a) if a in out else None for a in ("alpha1", "alpha2")]
        self.kc = np.asarray(comp.kc)
        deps = comp.depends[target]
        self.rel = np.array(sorted(deps), dtype=int)
        n = len(reg.lo)
        self.fixed = np.ones(n, bool)
        self.fixed[self.rel] = False
        self.imposed = tuple(
            i for i in range(3) if reg.state_bounds and comp.depends[_STATES[i]] <= deps
        )
        self.reads = np.zeros((3, n), bool)  # reads[i, j]: x_{i+1} reads coordinate j
        for i in range(3):
            self.reads[i, sorted(comp.depends[_STATES[i]])] = True
        self.lo0, self.hi0 = np.asarray(reg.lo, float), np.asarray(reg.hi, float)
        self.width0 = self.hi0 - self.lo0
        self.smooth = target in comp.continuous
        # coordinates complete() may change: yd0 (x1 = yd0 + z1) and z2, z3 (x_i = alpha + z_i);
        # {coordinate: state} if each is read by that state alone, else {} (evaluate again)
        moved = [j for j in (3, 1, 2) if self.fixed[j]]
        readers = {j: [i for i in range(3) if self.reads[i, j]] for j in moved}
        state_of = {3: 0, 1: 1, 2: 2}
        ok = all(readers[j] == [state_of[j]] for j in moved)
        self.shiftable = {j: state_of[j] for j in moved} if ok and moved else {}
        self.best = -_INF  # proven: h >= best at `point`, a point of the set
        self.point = tuple(float(x) for x in _mid(self.lo0[None], self.hi0[None])[0])
        self.reach = -_INF  # h's enclosure at `reach_point` reaches up to this
        self.reach_point = self.point
        self.boxes = 0

    def h(self, lo: np.ndarray, hi: np.ndarray):
        return (lo[:, 0], hi[:, 0]) if self.sense > 0 else (-hi[:, 0], -lo[:, 0])

    def slope(self, ev: _Eval):
        if self.sense > 0:
            return ev.jlo[:, 0], ev.jhi[:, 0]
        return -ev.jhi[:, 0], -ev.jlo[:, 0]

    def evaluate(self, lo, hi, jac=None) -> _Eval:
        if jac is None:
            self.boxes += len(lo)
        with np.errstate(all="ignore"):
            return _evaluate(self.pr, self.comp.k, self.kc, lo, hi, self.imposed, jac)

    def at(self, p: np.ndarray):
        k = self.comp.k[None, :]
        with np.errstate(all="ignore"):
            ((plo, phi),) = self.pr.value.run([(p, p), (k, k)])
        return plo, phi

    def complete(self, p: np.ndarray, plo, phi):
        """Choose the coordinates the target does not read so that the point keeps every state
        bound if it can: z_i (y_d for x1) cancelling alpha_{i-1} as far as the box allows."""
        if not self.reg.state_bounds:
            return p, plo, phi
        q = p.copy()
        if self.fixed[3]:  # x1 = y_d + z1
            q[:, 3] = np.clip(-q[:, 0], self.lo0[3], self.hi0[3])
        for i in (1, 2):
            a = self.alpha[i - 1]
            if self.fixed[i] and a is not None:
                c = np.nan_to_num(-(plo[:, a] + phi[:, a]) / 2)
                q[:, i] = np.clip(c, self.lo0[i], self.hi0[i])
        if np.array_equal(q, p):
            return p, plo, phi
        if self.shiftable:
            # the changed coordinate enters one state additively and nothing the target reads:
            # shift that state's enclosure instead of evaluating again
            plo, phi = plo.copy(), phi.copy()
            for j, i in self.shiftable.items():
                d = (_dn(q[:, j] - p[:, j]), _up(q[:, j] - p[:, j]))
                s = self.states[i]
                plo[:, s], phi[:, s] = iv_add((plo[:, s], phi[:, s]), d)
            return q, plo, phi
        return (q, *self.at(q))

    def probe(self, n: int, seed: int) -> None:
        """Seeded points of the set, biased to its corners (Beta(0.3, 0.3) per coordinate):
        a first best value before any box is split, so that pruning starts early."""
        if n <= 0 or not np.all(np.isfinite(self.width0)):
            return
        rng = np.random.default_rng(seed)
        p = self.lo0 + self.width0 * rng.beta(0.3, 0.3, (n, len(self.lo0)))
        p = np.where(self.fixed, _mid(self.lo0[None], self.hi0[None]), p)
        self.take(p, *self.at(p))

    def take(self, p, plo, phi) -> None:
        """Complete points into the set and keep the best (and the highest reaching) one."""
        p, plo, phi = self.complete(p, plo, phi)
        val, top = self.h(plo, phi)
        ok = np.isfinite(val)
        if self.reg.state_bounds:
            s = self.states
            ok &= np.all((plo[:, s] >= -self.kc) & (phi[:, s] <= self.kc), axis=1)
        if ok.any():
            i = int(np.argmax(np.where(ok, val, -_INF)))
            if val[i] > self.best:
                self.best, self.point = float(val[i]), tuple(float(x) for x in p[i])
            i = int(np.argmax(np.where(ok, top, -_INF)))
            if top[i] > self.reach:
                self.reach, self.reach_point = float(top[i]), tuple(float(x) for x in p[i])

    def consider(self, ev: _Eval, lo, hi) -> None:
        """Improve the best point: each centre, and the corner the slope points to."""
        if len(lo) == 0:
            return
        gl, gh = self.slope(ev)
        with np.errstate(invalid="ignore"):
            corner = np.where(np.nan_to_num(gl + gh) > 0, hi, lo)
        corner = np.where(self.fixed, ev.mid, corner)
        clo, chi = self.at(corner)
        p = np.concatenate([ev.mid, corner])
        self.take(p, np.concatenate([ev.mlo, clo]), np.concatenate([ev.mhi, chi]))

    def shrink(self, lo, hi, ev: _Eval):
        """Cut boxes to the imposed state bounds and fix monotone coordinates.

        Returns lo, hi, empty (no point of the set left), changed."""
        lo0, hi0 = lo, hi
        lo, hi = lo.copy(), hi.copy()
        n = len(lo)
        inside = np.ones((n, 3), bool)
        empty = np.zeros(n, bool)
        for i in self.imposed:
            inside[:, i] = (ev.slo[:, i] >= -self.kc[i]) & (ev.shi[:, i] <= self.kc[i])
            empty |= (ev.slo[:, i] > self.kc[i]) | (ev.shi[:, i] < -self.kc[i])
            if i == 0:
                a_lo, a_hi = lo0[:, 3], hi0[:, 3]
            else:
                a = self.alpha[i - 1]
                a_lo, a_hi = ev.lo[:, a], ev.hi[:, a]
            with np.errstate(invalid="ignore"):
                zl = np.nan_to_num(_dn(-self.kc[i] - a_hi), nan=-_INF)
                zh = np.nan_to_num(_up(self.kc[i] - a_lo), nan=_INF)
            cut = ~inside[:, i]
            lo[:, i] = np.where(cut, np.maximum(lo[:, i], zl), lo[:, i])
            hi[:, i] = np.where(cut, np.minimum(hi[:, i], zh), hi[:, i])
        empty |= np.any(lo > hi, axis=1)
        if self.smooth or ev.smooth.any():
            gl, gh = self.slope(ev)
            free = (lo < hi) & ~self.fixed & (self.smooth | ev.smooth)[:, None]
            for i in self.imposed:
                free &= inside[:, [i]] | ~self.reads[i]
            inc, dec = (gl > 0) & free, (gh < 0) & free
            lo, hi = np.where(inc, hi, lo), np.where(dec, lo, hi)
        changed = ~empty & np.any((lo != lo0) | (hi != hi0), axis=1)
        return lo, hi, empty, changed

    def assess(self, lo, hi):
        """Evaluate boxes, shrink them, rank their branch variables (by the slopes over the box
        before it shrank: a heuristic only).

        Returns lo, hi, ub, rank (N, r) of coordinates by |slope| * width, keep."""
        ev = self.evaluate(lo, hi)
        ub = self.h(ev.lo, ev.hi)[1].copy()
        # the bounds of a box hold for the part shrink() keeps; that part is evaluated when it
        # is split (evaluating it again at once costs more than it prunes)
        lo, hi, empty, _ = self.shrink(lo, hi, ev)
        keep = ~empty
        self.consider(ev.rows(keep), lo[keep], hi[keep])
        gl, gh = self.slope(ev)
        w = hi - lo
        with np.errstate(invalid="ignore"):
            mag = np.nan_to_num(np.maximum(np.abs(gl), np.abs(gh)) * w, nan=_INF)
        with np.errstate(invalid="ignore"):
            relw = np.nan_to_num(w / np.where(self.width0 > 0, self.width0, 1.0))
        # infinite or all-zero slopes: fall back to the relatively widest coordinate
        score = np.where(np.isfinite(mag), mag, _INF)
        score = np.where(
            np.isinf(score).any(axis=1, keepdims=True) | (score.max(1, keepdims=True) <= 0),
            relw,
            score,
        )
        score = np.where(w > 0, score, -1.0)[:, self.rel]
        rank = self.rel[np.argsort(-score, axis=1, kind="stable")]
        return lo, hi, ub, rank, keep


def _split(lo, hi, rank, levels: int):
    """Bisect each box along its first ``levels`` ranked coordinates (those of width > 0).

    Returns the children's lo, hi and the index of each one's parent."""
    parent = np.arange(len(lo))
    for lev in range(levels):
        if lev >= rank.shape[1]:
            break
        v = rank[:, lev]
        rows = np.arange(len(lo))
        a, b = lo[rows, v], hi[rows, v]
        can = a < b
        cut = _mid(a, b)
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[rows, v] = cut
        right_lo[rows, v] = cut
        lo = np.concatenate([lo, right_lo[can]])
        hi = np.concatenate([left_hi, hi[can]])
        rank = np.concatenate([rank, rank[can]])
        parent = np.concatenate([parent, parent[can]])
    return lo, hi, parent


def search(
    comp: Composed,
    reg: Region,
    target: str,
    sense: int,
    seconds: float = 5.0,
    max_boxes: int = 200_000,
    rtol: float = 1e-3,
    batch: int = 64,
    stop_at: float | None = None,
    probe: int = 2048,
    seed: int = 0,
) -> SearchResult:
    """Branch and bound for ``sup (sense * f_target)`` over the region.

    Boxes are taken largest upper bound first and split on the coordinates with the largest
    ``|df/dx_j| width_j``; few open boxes are split along several coordinates at once so that
    each evaluation holds about ``batch`` boxes. Boxes whose upper bound falls below the best
    value found are closed.

    Parameters
    ----------
    comp : Composed
        The law in error coordinates (:func:`compose`).
    reg : Region
    target : str
        An output of ``comp`` ("alpha1", "alpha2", "u", "check0", ...).
    sense : {+1, -1}
        Maximise f (+1) or -f (-1).
    seconds, max_boxes : float, int
        Budget: wall time [s] and boxes evaluated (checked between steps).
    rtol : float
        Stop when ``upper - lower <= rtol * max(|lower|, |upper|)``.
    batch : int
        About this many boxes per evaluation.
    stop_at : float, optional
        Also stop as soon as h's enclosure at a point of the set reaches ``stop_at`` (``reach
        >= stop_at``: a point where h may be that large is a counterexample to ``h < stop_at``).
    probe, seed : int
        Seeded random points evaluated first (0: none).

    Returns
    -------
    SearchResult

    Raises
    ------
    ValueError
        For a bad sense, target or budget, or a region of another dimension.
    """
    if sense not in (1, -1):
        raise ValueError(f"sense = {sense!r}: must be +1 or -1")
    if target not in comp.outputs:
        raise ValueError(f"target = {target!r}: must be one of {', '.join(comp.outputs)}")
    if len(reg.lo) != comp.n_vars:
        raise ValueError(f"region {reg.name} has {len(reg.lo)} coordinates, the law {comp.n_vars}")
    for name, v in (("seconds", seconds), ("rtol", rtol)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: must be a positive number")
    if max_boxes < 1 or batch < 2:
        raise ValueError(f"max_boxes = {max_boxes!r}, batch = {batch!r}: must be >= 1 and >= 2")
    check_float_environment()
    t0 = time.perf_counter()
    st = _Search(comp, reg, target, sense)

    def done(ub, reason, converged):
        up = max(st.best, float(ub.max())) if ub.size else st.best
        return SearchResult(
            st.best,
            up,
            st.point,
            st.reach,
            st.reach_point,
            st.imposed,
            st.boxes,
            int(ub.size),
            time.perf_counter() - t0,
            converged,
            reason,
        )

    lo, hi = st.lo0[None].copy(), st.hi0[None].copy()
    unbounded = [reg.variables[i] for i in st.rel if not np.isfinite(st.width0[i])]
    if unbounded:
        ev = st.evaluate(lo, hi)
        st.consider(ev, lo, hi)
        return done(np.array([_INF]), f"the set is unbounded in {', '.join(unbounded)}", False)
    st.probe(probe, seed)
    lo, hi, ub, rank, keep = st.assess(lo, hi)
    while True:
        alive = keep & (ub >= st.best)
        lo, hi, ub, rank = lo[alive], hi[alive], ub[alive], rank[alive]
        if stop_at is not None and st.reach >= stop_at:
            return done(ub, "a point reached the stop value", False)
        if ub.size == 0:
            return done(ub, "every box closed", True)
        top = float(ub.max())
        if math.isfinite(top) and top - st.best <= rtol * max(abs(st.best), abs(top)):
            return done(ub, f"gap within rtol = {rtol:g}", True)
        if time.perf_counter() - t0 > seconds:
            return done(ub, f"time budget {seconds:g} s", False)
        if st.boxes >= max_boxes:
            return done(ub, f"box budget {max_boxes}", False)
        can = np.flatnonzero(np.any(lo < hi, axis=1))
        if can.size == 0:
            return done(ub, "every open box is a point", False)
        take = can[np.argsort(-ub[can], kind="stable")[: max(1, batch // 2)]]
        levels = max(1, int(math.log2(max(1.0, batch / len(take)))))
        rest = np.ones(len(ub), bool)
        rest[take] = False
        clo, chi, parent = _split(lo[take], hi[take], rank[take], levels)
        pub = ub[take][parent]  # a parent's upper bound holds for its children
        c = st.assess(clo, chi)
        lo = np.concatenate([lo[rest], c[0]])
        hi = np.concatenate([hi[rest], c[1]])
        ub = np.concatenate([ub[rest], np.minimum(c[2], pub)])
        rank = np.concatenate([rank[rest], c[3]])
        keep = np.concatenate([np.ones(int(rest.sum()), bool), c[4]])


# ---------------------------------------------------------------------------------------------
# What the report reads.


@dataclass(frozen=True)
class Bound:
    """A sup proven over a set: ``lower_found <= sup_set |f| <= upper_proven``.

    Attributes
    ----------
    quantity : str
        e.g. ``"sup|alpha2|"``.
    symbol : str
        The theorem's name (``"B1"``, ``"B2"``) or ``""``.
    unit : str
    set_name, set_description : str
        The set the bracket is about (:class:`Region`).
    lower_found : float
        ``|f|`` at ``witness``, a point of the set (its interval lower end: proven too);
        NaN when the law is undefined on the set.
    upper_proven : float
        Interval upper bound over every box left open; ``inf`` if none is finite.
    boxes, leaves : int
        Boxes evaluated, and left open when the search stopped (both senses of f together).
    seconds : float
        Wall time.
    converged : bool
        Whether ``upper - lower <= rtol * upper`` was reached within the budget.
    witness : tuple of float
        The point, in ``Region.variables`` order.
    note : str
    """

    quantity: str
    symbol: str
    unit: str
    set_name: str
    set_description: str
    lower_found: float
    upper_proven: float
    boxes: int
    leaves: int
    seconds: float
    converged: bool
    witness: tuple[float, ...]
    note: str


@dataclass(frozen=True)
class Nonzero:
    """A divisor or sqrt argument of the graph, proven away from zero over a set (or not).

    Attributes
    ----------
    quantity : str
        ``"<kind> <expression>"``.
    kind : {"divisor", "sqrt argument"}
    expression : str
        Readable, in the law's named terms (z_i, v, g, kernel parameter names).
    uses : int
        Instructions of the kernel graph that divide by it / take its square root.
    unit : str
    set_name, set_description : str
    sign : {+1, -1}
        The sign it keeps (+1 for a sqrt argument).
    lower_proven : float
        Proven ``inf sign * d`` over the set (> 0 means away from zero).
    lowest_found : float
        The upper end of ``sign * d``'s enclosure at ``witness``, a point of the set.
    holds : bool or None
        True: proven ``sign * d > 0`` on the set. False: at ``witness`` d cannot be told from
        zero (or has the other sign), or the law is undefined there. None: undecided within the
        budget.
    boxes, leaves, seconds, witness, note : as in :class:`Bound`
    """

    quantity: str
    kind: str
    expression: str
    uses: int
    unit: str
    set_name: str
    set_description: str
    sign: int
    lower_proven: float
    lowest_found: float
    holds: bool | None
    boxes: int
    leaves: int
    seconds: float
    witness: tuple[float, ...]
    note: str


@dataclass(frozen=True)
class StateBoundCheck:
    """Theorem 1's requirement ``kc_i >= kb_i + B_{i-1}`` (B_0 = A0) with proven bounds.

    ``holds`` is True when ``kb_i + upper <= kc_i``, False when ``kb_i + lower > kc_i`` (no
    smaller valid B exists), None in between; compared in exact rationals.
    """

    state: int  # i = 1..3
    kc: float
    kb: float
    symbol: str  # "A0", "B1", "B2"
    bound_lower: float
    bound_upper: float
    needed: float  # kb_i + bound_upper (rounded up)
    holds: bool | None
    set_name: str
    note: str


@dataclass(frozen=True)
class Proof:
    """Everything :func:`prove` established for one config and rho."""

    config: str
    rho: float
    regions: tuple[Region, ...]
    bounds: tuple[Bound, ...]
    nonzero: tuple[Nonzero, ...]
    theorem: tuple[StateBoundCheck, ...]
    kernel_ops: tuple[tuple[str, int], ...]  # op census of the kernel graph the C prints
    seconds: float
    premises: str

    def bound(self, quantity: str, set_name: str) -> Bound:
        """The :class:`Bound` of that quantity on that set (KeyError if absent)."""
        for b in self.bounds:
            if b.quantity == quantity and b.set_name == set_name:
                return b
        raise KeyError(f"{quantity} on {set_name}")


PREMISES = (
    "binary64 round-to-nearest (+ - * / sqrt correctly rounded, each widened one ulp outward);"
    " exp by range reduction and a degree-13 Taylor sum with an a priori error bound (no libm);"
    " the law as CasADi's instruction list with the kernel parameter vector as exact doubles;"
    " the weight box forward-invariant only while |z_i| <= rho kb_i. Not covered: the C's own"
    " rounding, the float build, saturation, sampling, and whether z stays in the set."
)

_UNITS = {"alpha1": "rad/s", "alpha2": "rad/s^2", "u": "V"}


def _check_unit(expr: str) -> str:
    units = {"z1": "rad^2", "z2": "(rad/s)^2", "z3": "(rad/s^2)^2"}
    for zi, unit in units.items():
        if expr == f"(kb{zi[1]}_sq-sq({zi}))":
            return unit
    if expr == "g":
        return "rad/s^3/V"
    if expr.startswith("(Ps-"):
        return "Pa"
    return ""


def _sup_abs(comp, reg, name, seconds, max_boxes, rtol, batch):
    """sup |f| as the larger of sup f and sup -f."""
    t0 = time.perf_counter()
    up = search(comp, reg, name, 1, seconds / 2, max_boxes, rtol, batch)
    left = max(seconds - (time.perf_counter() - t0), seconds / 4)
    dn = search(comp, reg, name, -1, left, max_boxes, rtol, batch)
    best = up if up.lower >= dn.lower else dn
    return best, max(up.upper, dn.upper), up, dn


def _imposed_note(reg: Region, res: SearchResult) -> str:
    if not reg.state_bounds or len(res.imposed) == 3:
        return ""
    if not res.imposed:
        return (
            " The proven side holds without K (each state bound reads coordinates this"
            " quantity does not); the witness keeps all of K."
        )
    kept = ", ".join(f"|x{i + 1}| <= kc{i + 1}" for i in res.imposed)
    return (
        f" The proven side holds on the larger set with only {kept} of K imposed (the other"
        " state bounds read coordinates this quantity does not); the witness keeps all of K."
    )


def _check_budget(v, name):
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise ValueError(f"{name} = {v!r}: must be a positive number")


NONZERO_BOXES = 500  # per divisor or sqrt argument: enough to prove each one here
NONZERO_SAFETY_S = 60.0  # [s] a time limit per check that only a very slow machine reaches
# The same for each direction of a sup search (B1, B2, sup|u|): paper.toml's sup|u| over
# S & K converges in about 7600 boxes, both directions together.
SUP_BOXES = 20_000
SUP_SAFETY_S = 120.0


def check_nonzero(
    cfg: Config,
    rho: float = 0.95,
    state_bounds: bool = False,
    seconds: float = 5.0,
    max_boxes: int = 200_000,
    rtol: float = 1e-2,
    batch: int = 64,
    comp: Composed | None = None,
) -> tuple[Nonzero, ...]:
    """Prove each divisor and sqrt argument of the law's graph away from zero on one set.

    Divisors keep the sign they have at the centre of the set; sqrt arguments must stay
    positive. A search stops at a point where the value cannot be told from zero (a
    counterexample), at the relative gap ``rtol``, or at its share of ``seconds``. A divisor
    that is undefined (non-finite) where a sqrt argument was found negative fails there too.

    Parameters
    ----------
    cfg : Config
    rho : float in (0, 1]
    state_bounds : bool
        The set ``S(rho) & K`` instead of ``S(rho)``.
    seconds : float
        Wall-time budget for all of them [s].
    max_boxes, rtol, batch : see :func:`search`.
    comp : Composed, optional
        The law in error coordinates, if already built.

    Returns
    -------
    tuple of Nonzero, sqrt arguments first, then in the graph's order.
    """
    _check_rho(rho)
    _check_budget(seconds, "seconds")
    _check_budget(rtol, "rtol")
    comp = comp or compose(cfg)
    reg = region(cfg, rho, state_bounds)
    t_end = time.perf_counter() + seconds
    order = sorted(range(len(comp.checked)), key=lambda i: comp.checked[i].kind != "sqrt argument")
    rows: dict[int, Nonzero] = {}
    failed: list[tuple[float, ...]] = []
    k = comp.k[None, :]
    for n_left, i in zip(range(len(order), 0, -1), order, strict=True):
        ch, name = comp.checked[i], f"check{i}"
        budget = max(0.05, (t_end - time.perf_counter()) / n_left)
        pr = comp.programs(name)
        sign = 1
        if ch.kind == "divisor":
            m = _mid(np.array([reg.lo]), np.array([reg.hi]))
            with np.errstate(all="ignore"):
                ((_, dh),) = pr.value.run([(m, m), (k, k)])
            sign = -1 if dh[0, 0] < 0 else 1
        undefined_at = None
        for w in failed:  # undefined where a sqrt argument was found negative?
            p = np.array([w])
            with np.errstate(all="ignore"):
                ((dl, dh),) = pr.value.run([(p, p), (k, k)])
            if not (np.isfinite(dl[0, 0]) and np.isfinite(dh[0, 0])):
                undefined_at = w
                break
        if undefined_at is not None:
            rows[i] = Nonzero(
                f"{ch.kind} {ch.expression}",
                ch.kind,
                ch.expression,
                ch.uses,
                _check_unit(ch.expression),
                reg.name,
                reg.description,
                sign,
                -_INF,
                math.nan,
                False,
                0,
                0,
                0.0,
                undefined_at,
                "Undefined at the point where a sqrt argument is negative.",
            )
            continue
        # a box budget, not a time share, ends the search: the same boxes on every run and
        # machine (the time budget stays as a safety net for a very slow one)
        res = search(
            comp, reg, name, -sign, max(budget, NONZERO_SAFETY_S),
            min(max_boxes, NONZERO_BOXES), rtol, batch, stop_at=0.0,
        )  # fmt: skip
        lower_proven, lowest = -res.upper, -res.reach
        holds = True if lower_proven > 0 else (False if res.reach >= 0 else None)
        note = _imposed_note(reg, res)
        witness = res.reach_point
        if ch.kind == "sqrt argument" and holds is False:
            failed.append(witness)
        if not res.converged and holds is None:
            note += f" Stopped: {res.reason}."
        rows[i] = Nonzero(
            f"{ch.kind} {ch.expression}",
            ch.kind,
            ch.expression,
            ch.uses,
            _check_unit(ch.expression),
            reg.name,
            reg.description,
            sign,
            lower_proven,
            lowest,
            holds,
            res.boxes,
            res.leaves,
            res.seconds,
            witness,
            note.strip(),
        )
    return tuple(rows[i] for i in order)


def prove(
    cfg: Config,
    rho: float = 0.95,
    seconds: float = 30.0,
    max_boxes: int = 200_000,
    rtol: float = 1e-3,
    batch: int = 64,
) -> Proof:
    """Prove B1, B2, sup|u| and the nonzero divisors over ``S(rho)`` and ``S(rho) & K``.

    Parameters
    ----------
    cfg : Config
    rho : float in (0, 1]
        Fraction of the barrier widths. At 1 the log-barrier terms are unbounded: B2, sup|u|
        and the weight box are infinite there and the barrier denominators reach zero.
    seconds : float
        Wall-time shares [s]: each search gets a share of what is left (about 60 % goes to
        sup|u|, the 16-dimensional one), but at least ``SUP_SAFETY_S`` (``NONZERO_SAFETY_S``
        for the divisor checks): the gap ``rtol`` or the box budget ends a search, so that a
        run does the same boxes on every machine, and the time only on a very slow one.
    max_boxes : int
        Box budget of each search (at most ``SUP_BOXES`` per direction of a sup search and
        ``NONZERO_BOXES`` per check).
    rtol : float
        Relative gap [found, proven] at which a sup search stops (the checks use 10 rtol).
    batch : int
        Boxes per interval evaluation.

    Returns
    -------
    Proof

    Raises
    ------
    ValueError
        For bad parameters. RuntimeError if the floating-point environment breaks the premises.
    """
    _check_rho(rho)
    _check_budget(seconds, "seconds")
    _check_budget(rtol, "rtol")
    check_float_environment()
    t_start = time.perf_counter()
    deadline = t_start + seconds
    comp = compose(cfg)
    S, SK = region(cfg, rho), region(cfg, rho, state_bounds=True)
    plan = {
        "alpha1": 0.01,
        "alpha2 S": 0.04,
        "alpha2 SK": 0.05,
        "checks S": 0.1,
        "checks SK": 0.1,
        "u S": 0.1,
        "u SK": 0.6,
    }

    def budget(key: str) -> float:
        w = plan.pop(key)
        return max(0.05, (deadline - time.perf_counter()) * w / (w + sum(plan.values())))

    bounds: list[Bound] = []

    def sup_row(name, reg, symbol, note, key):
        # as in check_nonzero: the box budget, not the time share, ends the search
        seconds, boxes = max(budget(key), SUP_SAFETY_S), min(max_boxes, SUP_BOXES)
        best, upper, up, dn = _sup_abs(comp, reg, name, seconds, boxes, rtol, batch)
        conv = up.converged and dn.converged
        reason = "" if conv else f" Stopped before the gap closed: {up.reason}; {dn.reason}."
        bounds.append(
            Bound(
                f"sup|{name}|",
                symbol,
                _UNITS[name],
                reg.name,
                reg.description,
                max(0.0, best.lower),  # |f| >= 0 whatever the rounding at the witness
                upper,
                up.boxes + dn.boxes,
                up.leaves + dn.leaves,
                up.seconds + dn.seconds,
                conv,
                best.point,
                (note + _imposed_note(reg, best) + reason).strip(),
            )
        )

    A = reference_bounds(cfg)
    c1 = cfg.controller.c[0]
    closed = _round_up(Fraction(A[1]) + Fraction(c1) * Fraction(S.hi[0]))
    sup_row(
        "alpha1",
        S,
        "B1",
        f"alpha1 = y_d' - c1 z1 is linear: closed form A1 + c1 rho kb1 = {closed:.17g};"
        " finite at rho = 1 too.",
        "alpha1",
    )
    growth = (
        "It grows without bound as rho -> 1 (xi1 (kb2^2 - z2^2) and xi2 = z2/(kb2^2 -"
        " z2^2)): infinite at rho = 1."
    )
    sup_row("alpha2", S, "B2", f"x2 and x3 unconstrained, as in the theorem. {growth}", "alpha2 S")
    sup_row("alpha2", SK, "", "Where the C runs (it refuses states outside kc).", "alpha2 SK")
    nonzero = check_nonzero(cfg, rho, False, budget("checks S"), max_boxes, 10 * rtol, batch, comp)
    nonzero += check_nonzero(cfg, rho, True, budget("checks SK"), max_boxes, 10 * rtol, batch, comp)
    u_note = (
        f"The unsaturated law (the C clips at u_max = {cfg.controller.u_max:g} V)."
        " Infinite at rho = 1."
    )
    sqrt_S = [n for n in nonzero if n.set_name == S.name and n.kind == "sqrt argument"]
    if all(n.holds for n in sqrt_S):
        sup_row("u", S, "", u_note, "u S")
    else:
        plan.pop("u S")
        bad = next(n for n in sqrt_S if not n.holds)
        what = "is negative" if bad.holds is False else "is not proven positive"
        bounds.append(
            Bound(
                "sup|u|",
                "",
                "V",
                S.name,
                S.description,
                math.nan,
                _INF,
                0,
                0,
                0.0,
                False,
                bad.witness,
                f"Undefined: g's sqrt argument Ps - sign(v) J x3/Dm {what} at the witness"
                " (x3 beyond the supply); see the row on S & K.",
            )
        )
    sup_row("u", SK, "", u_note, "u SK")
    theorem = theorem_check(cfg, bounds, S.name)
    return Proof(
        cfg.name,
        float(rho),
        (S, SK),
        tuple(bounds),
        nonzero,
        theorem,
        tuple(comp.census.items()),
        time.perf_counter() - t_start,
        PREMISES,
    )


def theorem_check(
    cfg: Config, bounds, set_name: str, rel_tol: float = 1e-12
) -> tuple[StateBoundCheck, ...]:
    """``kc_i >= kb_i + B_{i-1}`` (Theorem 1's proof) with B_0 = A0 and B1, B2 from ``bounds``.

    Compared in exact rationals of the doubles, allowing ``kb_i + B <= kc_i (1 + rel_tol)``: the
    proof *defines* kc1 = kb1 + A0, and the config's decimal literals (degrees converted to
    radians) meet that equality only to rounding (config.py allows the same 1e-12). The excess,
    if any, is in the note.

    Parameters
    ----------
    cfg : Config
    bounds : iterable of Bound
        Must hold ``sup|alpha1|`` and ``sup|alpha2|`` on ``set_name``.
    set_name : str
        The set the B's are taken on (``S(rho)``: the theorem's, x unconstrained).

    Returns
    -------
    tuple of 3 StateBoundCheck

    Raises
    ------
    ValueError
        If a needed bound is missing.
    """
    by = {(b.quantity, b.set_name): b for b in bounds}
    A0 = reference_bounds(cfg)[0]
    rows = []
    for i in range(3):
        kc, kb = cfg.kc[i], cfg.controller.kb[i]
        if i == 0:
            symbol, lo, hi = "A0", A0, A0
            note = "Assumption 1's sup|y_d| (exact sum of amplitudes, rounded up)."
        else:
            key = (f"sup|alpha{i}|", set_name)
            if key not in by:
                raise ValueError(f"theorem_check needs {key[0]} on {set_name}")
            b = by[key]
            symbol, lo, hi = f"B{i}", b.lower_found, b.upper_proven
            note = f"B{i} proven on {set_name}."
        exact_kc, exact_kb = Fraction(kc), Fraction(kb)
        allowed = exact_kc * (1 + Fraction(rel_tol))
        if math.isfinite(hi) and exact_kb + Fraction(hi) <= allowed:
            holds = True
            excess = exact_kb + Fraction(hi) - exact_kc
            if excess > 0:
                note += f" Equal up to rounding: kb + {symbol} - kc = {float(excess):.3g}."
        elif math.isfinite(lo) and exact_kb + Fraction(lo) > allowed:
            holds = False
            note += f" Short by {float(exact_kb + Fraction(lo) - exact_kc):.6g} at least."
        else:
            holds = None
        needed = _round_up(exact_kb + Fraction(hi)) if math.isfinite(hi) else _INF
        rows.append(StateBoundCheck(i + 1, kc, kb, symbol, lo, hi, needed, holds, set_name, note))
    return tuple(rows)


# ---------------------------------------------------------------------------------------------
# The table.


def _g(v: float) -> str:
    if isinstance(v, float) and math.isnan(v):
        return "undefined"
    if v == _INF:
        return "inf"
    if v == -_INF:
        return "-inf"
    return f"{v:.6g}"


def _verdict(h: bool | None) -> str:
    return {True: "holds", False: "FAILS", None: "undecided"}[h]


def format_table(proof: Proof) -> str:
    """The proof as plain text: sets, sups, nonzero checks, the theorem's requirement."""
    lines = [
        f"Bounds proven over the admissible set ({proof.config}, rho = {proof.rho:g},"
        f" {proof.seconds:.1f} s)",
        "",
    ]
    for r in proof.regions:
        lines.append(f"{r.name}: {r.description}")
    lines.append("")
    head = (
        f"{'quantity':<16}{'set':<14}{'found':>13}{'proven':>13}  {'unit':<9}{'boxes':>7}"
        f"{'open':>6}{'s':>6}"
    )
    lines += [head, "-" * len(head)]
    for b in proof.bounds:
        name = f"{b.quantity} {b.symbol}".strip()
        lines.append(
            f"{name:<16}{b.set_name:<14}{_g(b.lower_found):>13}{_g(b.upper_proven):>13}  "
            f"{b.unit:<9}{b.boxes:>7}{b.leaves:>6}{b.seconds:>6.1f}"
        )
    lines.append("")
    for b in proof.bounds:
        lines.append(f"  {b.quantity} on {b.set_name}: {b.note}")
    lines.append("")
    head = (
        f"{'away from zero':<44}{'set':<14}{'proven inf':>12}{'found':>12}  {'':<10}"
        f"{'boxes':>6}{'s':>6}"
    )
    lines += [head, "-" * len(head)]
    for n in proof.nonzero:
        q = _clip(("-" if n.sign < 0 else "") + n.quantity, 43)
        lines.append(
            f"{q:<44}{n.set_name:<14}{_g(n.lower_proven):>12}{_g(n.lowest_found):>12}  "
            f"{_verdict(n.holds):<10}{n.boxes:>6}{n.seconds:>6.1f}"
        )
    notes = [f"  {n.quantity} on {n.set_name}: {n.note}" for n in proof.nonzero if n.note]
    lines += notes
    lines.append("")
    lines.append("Theorem 1's proof: kc_i >= kb_i + B_{i-1}")
    for t in proof.theorem:
        lines.append(
            f"  x{t.state}: kc = {t.kc:.6g}, kb + {t.symbol} in [{_g(t.kb + t.bound_lower)},"
            f" {_g(t.needed)}]: {_verdict(t.holds)}  ({t.note})"
        )
    lines.append("")
    ops = ", ".join(f"{k[3:]} {v}" for k, v in proof.kernel_ops if k not in ("OP_OUTPUT",))
    lines.append(f"Ops of the kernel graph: {ops}")
    lines.append(f"Rigour rests on: {proof.premises}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m verify.bounds --config configs/paper.toml [--rho 0.95] [--seconds 30]``."""
    from verify import cli

    ap = cli.parser("python -m verify.bounds", __doc__.split("\n")[0])
    ap.add_argument("--config", default="configs/paper.toml", help="scenario")
    ap.add_argument("--rho", type=float, default=0.95, help="fraction of each kb_i (0 < rho <= 1)")
    ap.add_argument(
        "--seconds",
        type=float,
        default=30.0,
        help="time shares of the searches [s]; box budgets end them (see prove)",
    )
    ap.add_argument("--max-boxes", type=int, default=200_000, help="box budget per search")
    ap.add_argument("--rtol", type=float, default=1e-3, help="relative gap to stop at")
    args = ap.parse_args(argv)
    try:
        cfg = scenario.load(args.config)
        proof = prove(cfg, args.rho, args.seconds, args.max_boxes, args.rtol)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(format_table(proof))
    return 0


if __name__ == "__main__":
    sys.exit(main())
