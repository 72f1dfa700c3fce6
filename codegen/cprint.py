"""Print a CasADi SX Function as one static C99 function, for a double or a true float build.

CasADi's own CodeGenerator emits its generic calling convention (arg/res/iw/w/mem pointers,
sparsity tables, name strings, checkout/release) whose unused parameters fail
``-Wextra -Werror`` and which a firmware step does not need, and its float mode still prints
``exp(`` and double literals. This printer walks the same CSE'd SX algorithm (CasADi's
instruction list) and prints only the arithmetic: one backend per real type, differing only
in how a literal and a math call are spelled.
"""

from __future__ import annotations

from collections.abc import Mapping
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


def _divisor_uses(f: ca.Function) -> dict[tuple[int, int], int]:
    """How often each value divides, in CasADi's instruction list: {(register, instruction that
    wrote it): uses as the divisor of OP_DIV or the argument of OP_INV}. Registers are reused,
    so a value is named by the register and the instruction that last wrote it."""
    written: dict[int, int] = {}
    uses: dict[tuple[int, int], int] = {}
    for k in range(f.n_instructions()):
        op, a, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op in (ca.OP_DIV, ca.OP_INV):
            reg = a[1] if op == ca.OP_DIV else a[0]
            key = (reg, written.get(reg, -1))
            uses[key] = uses.get(key, 0) + 1
        if op != ca.OP_OUTPUT:
            written[o[0]] = k
    return uses


def shared_divisors(f: ca.Function) -> set[tuple[int, int]]:
    """The values that divide more than once: each gets one reciprocal, and its divisions
    become multiplications (see :func:`print_function`)."""
    return {key for key, n in _divisor_uses(f).items() if n > 1}


def print_function(
    f: ca.Function,
    name: str,
    real: RealType,
    ctype: str,
    share_reciprocals: bool = False,
    notes: Mapping[str, str] | None = None,
) -> str:
    """C source of ``static void name(const ctype *in0, ..., ctype *out0, ...)``, after a
    comment giving its inputs and outputs with their sizes.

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
    share_reciprocals : bool
        For a value that divides more than once, print ``r = 1 / d`` once and multiply by r
        (a division costs 10-20 times a multiplication on an FPU: 14 cycles against 1 on a
        Cortex-M4F). CasADi's own graph cannot hold this form: its SX simplifier turns
        ``a * (1 / d)`` back into ``a / d``. It changes the rounding of those terms by an ulp.
    notes : mapping of str to str, optional
        A few words on an input or output, by name, for the signature comment (e.g. where
        the index enum of a parameter vector is declared).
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
    unknown = sorted(set(notes or {}) - set(ins) - set(outs))
    if unknown:
        raise ValueError(f"{f.name()}: notes name no input or output: {', '.join(unknown)}")
    lines: list[str] = []
    used: set[int] = set()
    read: set[int] = set()
    zero, one = real.literal(0.0), real.literal(1.0)
    shared = shared_divisors(f) if share_reciprocals else set()
    written: dict[int, int] = {}
    reciprocal: dict[tuple[int, int], str] = {}

    def reciprocal_of(reg: int) -> str | None:
        """The name holding 1 / w<reg> if that value is shared, printing it on first use."""
        key = (reg, written.get(reg, -1))
        if key not in shared:
            return None
        if key not in reciprocal:
            reciprocal[key] = f"r{len(reciprocal)}"
            lines.append(f"{INDENT}{reciprocal[key]} = {one} / w{reg};")
        return reciprocal[key]

    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        a = f.instruction_input(k)
        o = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            lines.append(f"{INDENT}{outs[o[0]]}[{o[1]}] = w{a[0]};")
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
        elif op == ca.OP_DIV and (rec := reciprocal_of(a[1])) is not None:
            rhs = f"{w[0]} * {rec}"
        elif op == ca.OP_INV and (rec := reciprocal_of(a[0])) is not None:
            rhs = rec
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
        lines.append(f"{INDENT}{r} = {rhs};")
        written[o[0]] = k
    params = [f"const {ctype} *{n}" for n in ins] + [f"{ctype} *{n}" for n in outs]
    sig = wrap_call(f"static void {name}(", params, ")")
    body = [f"{INDENT}{ctype} w{i};" for i in sorted(used)]  # one per declaration (MISRA 12.3)
    body += [f"{INDENT}{ctype} {n};" for n in reciprocal.values()]
    body += [
        f"{INDENT}(void){n};  /* does not enter this function */"
        for i, n in enumerate(ins)
        if i not in read
    ]
    head = _signature_comment(f, name, notes or {}, read)
    return "\n".join([head, sig, "{", *body, *lines, "}"]) + "\n"


def operation_counts(f: ca.Function, share_reciprocals: bool = False) -> dict[str, int]:
    """How many of each CasADi operation the printed kernel performs (for benchmarks/docs),
    with ``share_reciprocals`` as :func:`print_function` was given it: a shared divisor then
    costs one ``inv`` and each of its divisions a ``mul``."""
    names = {v: k[3:].lower() for k, v in vars(ca).items() if k.startswith("OP_")}
    counts: dict[str, int] = {}
    for k in range(f.n_instructions()):
        op = names.get(f.instruction_id(k), "?")
        if op in ("input", "output", "const", "assign"):
            continue
        counts[op] = counts.get(op, 0) + 1
    if share_reciprocals:
        uses = _divisor_uses(f)
        divs = {k: 0 for k in uses}
        written: dict[int, int] = {}
        for k in range(f.n_instructions()):
            op, a, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
            if op == ca.OP_DIV:
                key = (a[1], written.get(a[1], -1))
                divs[key] += 1
            if op != ca.OP_OUTPUT:
                written[o[0]] = k
        for key in shared_divisors(f):
            invs = uses[key] - divs[key]  # the OP_INV uses of this value: now a plain copy
            counts["div"] = counts.get("div", 0) - divs[key]
            counts["mul"] = counts.get("mul", 0) + divs[key]
            counts["inv"] = counts.get("inv", 0) - invs + 1
    return dict(sorted((k, v) for k, v in counts.items() if v))


def _size(sp: ca.Sparsity) -> str:
    """``[n]`` for a vector or scalar, ``[n] (r x c, column-major)`` for a matrix."""
    r, c = sp.shape
    return f"[{r * c}]" if 1 in (r, c) else f"[{r * c}] ({r} x {c}, column-major)"


def _signature_comment(f: ca.Function, name: str, notes: Mapping[str, str], read) -> str:
    """What the printed function takes and gives: every argument with its size, from the
    CasADi Function's names and sparsities, and the notes given for some of them."""

    def entries(names, sparsity, unread=()):
        out = []
        for i, n in enumerate(names):
            text = f"{n}{_size(sparsity(i))}"
            extra = [notes[n]] if n in notes else []
            extra += ["unused"] if i in unread else []
            out.append(f"{text} ({'; '.join(extra)})" if extra else text)
        return out

    unread = {i for i in range(f.n_in()) if i not in read}
    ins = entries(f.name_in(), f.sparsity_in, unread)
    outs = entries(f.name_out(), f.sparsity_out)
    return "\n".join(
        [
            *wrap_words(
                f"{name}: the CasADi Function {f.name()!r} as straight-line C.".split(),
                "/* ",
                " * ",
            ),
            *wrap_words(["inputs: ", *_commas(ins)], " * ", " *          "),
            *wrap_words(["outputs:", *_commas(outs)], " * ", " *          "),
            " * Dense arrays; an output must not overlap an input or another output. */",
        ]
    )


def _commas(items: list[str]) -> list[str]:
    return [f"{t}," for t in items[:-1]] + items[-1:]


INDENT = "    "  # of the printed bodies: the runtime's around them uses 4 spaces too
WIDTH = 100  # the longest generated line


def wrap_words(words: list[str], first: str, rest: str, width: int = WIDTH) -> list[str]:
    """Words joined by spaces into lines of at most ``width`` columns (a word longer than a
    line gets one of its own), the first line starting with ``first``, the others ``rest``."""
    lines: list[str] = []
    line, empty = first, True
    for w in words:
        if not empty and len(line) + 1 + len(w) > width:
            lines.append(line.rstrip())
            line, empty = rest, True
        line += w if empty else f" {w}"
        empty = False
    lines.append(line.rstrip())
    return lines


def wrap_call(head: str, args: list[str], tail: str, width: int = WIDTH) -> str:
    """``head`` + args joined by ", " + ``tail``, wrapped at ``width`` columns: continuation
    lines aligned after the opening parenthesis, or, if that leaves no room, indented by
    :data:`INDENT` on a line after it."""
    items = [f"{a}," for a in args[:-1]] + [f"{args[-1]}{tail}"] if args else [tail]
    one = f"{head}{' '.join(items)}"
    if len(one) <= width:
        return one
    longest = max(len(i) for i in items)
    if len(head) + longest <= width:
        return "\n".join(wrap_words(items, head, " " * len(head), width))
    return "\n".join([head.rstrip(), *wrap_words(items, INDENT, INDENT, width)])


def wrap_list(items: list[str], indent: str, width: int = WIDTH) -> str:
    """Initialiser items joined by ", " into lines of at most ``width`` columns that start
    with ``indent``; the first line without it (the template's text puts it there)."""
    return "\n".join(wrap_words(_commas(items), indent, indent, width))[len(indent) :]


def doc_comment(text: str, indent: str = "", width: int = WIDTH) -> str:
    """``text`` as a Doxygen comment, ``/** text */`` on one line if it fits ``width`` columns
    after ``indent``, else wrapped over lines that continue with `` *  ``."""
    one = f"{indent}/** {text} */"
    if len(one) <= width:
        return one
    lines = wrap_words(text.split(), f"{indent}/** ", f"{indent} *  ", width - 3)
    return "\n".join([*lines[:-1], f"{lines[-1]} */"])
