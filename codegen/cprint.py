"""Print a CasADi SX Function as one static C99 function, for a double or a true float build.

CasADi's own CodeGenerator emits its generic calling convention (arg/res/iw/w/mem pointers,
sparsity tables, name strings, checkout/release) whose unused parameters fail
``-Wextra -Werror`` and which a firmware step does not need, and its float mode still prints
``exp(`` and double literals. This printer walks the same CSE'd SX algorithm (CasADi's
instruction list) and prints only the arithmetic: one backend per real type, differing only
in how a literal and a math call are spelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class RealType:
    """How one C floating type spells its literals and its libm calls."""

    name: str  # "double" or "float"
    suffix: str  # literal suffix, "" or "f"
    math_suffix: str  # libm suffix, "" or "f"

    def literal(self, v: float) -> str:
        if not np.isfinite(v):
            raise ValueError(f"constant {v!r} is not finite: it cannot be printed as a C literal")
        if self.name == "float":
            lo, hi = float(np.finfo(np.float32).tiny), float(np.finfo(np.float32).max)
            if v != 0 and not lo <= abs(v) <= hi:
                raise ValueError(
                    f"constant {v!r} does not fit a normal float (|v| must lie in"
                    f" [{lo:.3g}, {hi:.3g}]): the float build cannot represent it"
                )
            # Shortest text that rounds back to the same float32.
            text = np.format_float_scientific(np.float32(v), unique=True, trim="0", exp_digits=2)
        else:
            text = repr(float(v))  # shortest text that rounds back to the same double
        if not any(ch in text for ch in ".e"):
            text += ".0"
        return f"{text}{self.suffix}" if v >= 0 else f"({text}{self.suffix})"

    def call(self, fn: str) -> str:
        return fn + self.math_suffix


DOUBLE = RealType("double", "", "")
FLOAT = RealType("float", "f", "f")

_BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
_COMPARE = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}
_LOGICAL = {ca.OP_AND: "&&", ca.OP_OR: "||"}
_UNARY_CALL = {
    ca.OP_EXP: "exp",
    ca.OP_SQRT: "sqrt",
    ca.OP_TANH: "tanh",
    ca.OP_SIN: "sin",
    ca.OP_COS: "cos",
    ca.OP_FABS: "fabs",
    ca.OP_LOG: "log",
}
_BINARY_CALL = {ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax"}


def print_function(f: ca.Function, name: str, real: RealType, ctype: str) -> str:
    """C source of ``static void name(const ctype *in0, ..., ctype *out0, ...)``.

    Parameters
    ----------
    f : casadi.Function
        An SX Function with dense inputs and outputs (structural zeros are written as 0).
    name : str
        The C function's name.
    real : RealType
        The literal and math-call spelling, ``DOUBLE`` or ``FLOAT``.
    ctype : str
        The C type name to declare (a typedef of ``real.name``).
    """
    if not f.is_a("SXFunction"):
        raise ValueError(f"{f.name()}: only SX Functions can be printed")
    for i in range(f.n_out()):
        if not f.sparsity_out(i).is_dense():
            f = ca.Function(
                f.name(),
                f.sx_in(),
                [ca.densify(e) for e in f.call(f.sx_in())],
                f.name_in(),
                f.name_out(),
            )
            break
    ins, outs = f.name_in(), f.name_out()
    lines: list[str] = []
    used: set[int] = set()
    read: set[int] = set()
    zero, one = real.literal(0.0), real.literal(1.0)
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        a = f.instruction_input(k)
        o = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            lines.append(f"  {outs[o[0]]}[{o[1]}] = w{a[0]};")
            continue
        r = f"w{o[0]}"
        used.add(o[0])
        w = [f"w{i}" for i in a]
        if op == ca.OP_INPUT:
            rhs = f"{ins[a[0]]}[{a[1]}]"
            read.add(a[0])
        elif op == ca.OP_CONST:
            rhs = real.literal(float(f.instruction_constant(k)))
        elif op == ca.OP_ASSIGN:
            rhs = w[0]
        elif op in _LOGICAL:  # on reals: nonzero (NaN too) is true, as in C and CasADi
            rhs = f"(({w[0]} != {zero}) {_LOGICAL[op]} ({w[1]} != {zero})) ? {one} : {zero}"
        elif op in _COMPARE:  # a real 1 or 0, without converting C's int result (MISRA 10.5)
            rhs = f"({w[0]} {_COMPARE[op]} {w[1]}) ? {one} : {zero}"
        elif op in _BINARY:
            rhs = f"{w[0]} {_BINARY[op]} {w[1]}"
        elif op == ca.OP_NEG:
            rhs = f"-{w[0]}"
        elif op == ca.OP_SQ:
            rhs = f"{w[0]} * {w[0]}"
        elif op == ca.OP_TWICE:
            rhs = f"{w[0]} + {w[0]}"
        elif op == ca.OP_INV:
            rhs = f"{one} / {w[0]}"
        elif op == ca.OP_NOT:
            rhs = f"({w[0]} == {zero}) ? {one} : {zero}"
        elif op == ca.OP_SIGN:
            rhs = f"({w[0]} > {zero}) ? {one} : (({w[0]} < {zero}) ? -{one} : {zero})"
        elif op == ca.OP_IF_ELSE_ZERO:
            rhs = f"({w[0]} != {zero}) ? {w[1]} : {zero}"
        elif op in _UNARY_CALL:
            rhs = f"{real.call(_UNARY_CALL[op])}({w[0]})"
        elif op in _BINARY_CALL:
            rhs = f"{real.call(_BINARY_CALL[op])}({w[0]}, {w[1]})"
        else:
            raise ValueError(f"{f.name()}: CasADi operation {op} has no C printing rule")
        lines.append(f"  {r} = {rhs};")
    params = [f"const {ctype} *{n}" for n in ins] + [f"{ctype} *{n}" for n in outs]
    sig = f"static void {name}({', '.join(params)})"
    body = [f"  {ctype} w{i};" for i in sorted(used)]  # one per declaration (MISRA 12.3)
    body += [
        f"  (void){n};  /* does not enter this function */"
        for i, n in enumerate(ins)
        if i not in read
    ]
    return "\n".join([sig, "{", *body, *lines, "}"]) + "\n"


def operation_counts(f: ca.Function) -> dict[str, int]:
    """How many of each CasADi operation the printed kernel performs (for benchmarks/docs)."""
    names = {v: k[3:].lower() for k, v in vars(ca).items() if k.startswith("OP_")}
    counts: dict[str, int] = {}
    for k in range(f.n_instructions()):
        op = names.get(f.instruction_id(k), "?")
        if op in ("input", "output", "const", "assign"):
            continue
        counts[op] = counts.get(op, 0) + 1
    return dict(sorted(counts.items()))
