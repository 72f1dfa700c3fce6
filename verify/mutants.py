"""Mutants of the generated C: planted defects of the runtime and of the printed kernel.

A mutant is one small, deliberate change to one build's source in a copy of a generated
folder: the nine semantic defects an adversarial review planted by hand (issue 14: NaN reported
as the domain fault, init accepting kb > kc, a barrier violation returned as OK, ...), further
comparison and constant changes of the runtime, and operator, constant and index changes of the
kernel printed from CasADi. Each is written against the text the templates print (anchored by
prefix, never by line number) and refuses to apply if its anchor is not found exactly as many
times as it expects, so a template change cannot silently turn a mutant into the original.

:func:`catalogue` lists the mutants of a generated folder's build; :func:`apply` writes one
into a copy.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from codegen import manifest

# Mutant classes, in the order reports list them.
DEFECT = "planted defect"  # the nine semantic defects of issue 14
RUNTIME = "runtime"  # comparisons, constants and statements of the runtime around the kernel
OPERATOR = "kernel operator"  # + - * / swapped in a kernel statement
CONSTANT = "kernel constant"  # a literal or an input index of the kernel changed
CLASSES = (DEFECT, RUNTIME, OPERATOR, CONSTANT)


@dataclass(frozen=True)
class Mutant:
    name: str  # unique, a short slug
    kind: str  # one of CLASSES
    what: str  # the change, in words
    role: str  # the build whose source it changes (manifest role: log, f32, quadratic)
    change: Callable[[str], str]  # source text -> mutated text; ValueError if the anchor is off


class AnchorError(ValueError):
    """A mutant's anchor is not in the source as often as it expects."""


def _replace(old: str, new: str, count: int | None = 1) -> Callable[[str], str]:
    """Replace ``old`` by ``new``; ``count`` occurrences expected (None: at least one)."""

    def change(text: str) -> str:
        found = text.count(old)
        if (count is None and found == 0) or (count is not None and found != count):
            raise AnchorError(f"{old!r} occurs {found} times, expected {count or '>= 1'}")
        return text.replace(old, new)

    return change


def _sub(pattern: str, new: str, count: int | None = 1) -> Callable[[str], str]:
    """Regular-expression replacement; ``count`` matches expected (None: at least one)."""

    def change(text: str) -> str:
        out, found = re.subn(pattern, new, text)
        if (count is None and found == 0) or (count is not None and found != count):
            raise AnchorError(f"/{pattern}/ matches {found} times, expected {count or '>= 1'}")
        return out

    return change


def _in_function(function: str, inner: Callable[[str], str]) -> Callable[[str], str]:
    """Apply ``inner`` to the body of the C function ``function`` only (its definition up to
    the first closing brace in column 0)."""

    def change(text: str) -> str:
        m = re.search(rf"\n[^\n]*\b{re.escape(function)}\([^;{{]*\)\n\{{\n.*?\n\}}\n", text, re.S)
        if m is None:
            raise AnchorError(f"no definition of {function}")
        return text[: m.start()] + inner(m.group(0)) + text[m.end() :]

    return change


def _runtime_mutants(role: str, p: str, zero: str, has_domain: bool) -> list[Mutant]:
    """The runtime's mutants for the build with lower-case prefix ``p`` (``ehs_ctrl_``)."""
    P = p.upper()
    domain = f"{P}ERR_PRESSURE" if has_domain else f"{P}ERR_STATE"
    fabs = "fabsf" if zero.endswith("f") else "fabs"
    m = [
        # the nine of issue 14
        (DEFECT, "nan-as-domain", f"a non-finite input is reported as {domain[len(P):]}",
         _replace(f"return {P}ERR_NONFINITE;", f"return {domain};")),
        (DEFECT, "init-accepts-kb-above-kc", "init no longer checks kb_i <= kc_i",
         _sub(r"\n\s*\|\| !\(p->kb\[\d+\] <= p->kc\[\d+\]\)", "", None)),
        (DEFECT, "barrier-as-ok", "a barrier violation is returned as OK",
         _replace(f"status = {P}ERR_BARRIER;", f"status = {P}OK;")),
        (DEFECT, "reset-does-nothing", "reset leaves the weights as they are",
         _in_function(f"{p}reset", _sub(r"c->W(\d+)\[i\] = c->p\.W\1_0\[i\];", "(void)0;", None))),
        (DEFECT, "no-adaptation", "step never stores the advanced weights",
         _in_function(f"{p}step", _sub(r"c->W(\d+)\[i\] = W\1\[i\];", "(void)0;", None))),
        (DEFECT, "clip-to-half", "the output is clipped to u_max / 2",
         _replace("? c->p.u_max : -c->p.u_max;", "? (c->p.u_max / 2) : (-c->p.u_max / 2);")),
        (DEFECT, "saturated-never-returned", "a clipped output is returned as OK",
         _replace(f"status = {P}SATURATED;", f"status = {P}OK;")),
        (DEFECT, "state-check-removed", "|x_i| >= kc_i is no longer refused",
         _replace(f"return {P}ERR_STATE;", "(void)0;")),
        (DEFECT, "sign-of-u-flipped", "the output has the wrong sign",
         _replace("out->u = u;", "out->u = -u;")),
        # further runtime mutants
        (RUNTIME, "barrier-check-inclusive", "|z_i| = kb_i counts as inside the barrier",
         _sub(rf"({fabs}\(z\[i\]\)) < ", r"\1 <= ")),
        (RUNTIME, "state-check-inclusive", "|x_i| = kc_i counts as inside the bound",
         _sub(rf"({fabs}\(in->x\[i\]\)) < ", r"\1 <= ")),
        (RUNTIME, "saturation-inclusive", "|u| = u_max counts as saturated",
         _sub(rf"({fabs}\(u\)) > c->p\.u_max", r"\1 >= c->p.u_max")),
        (RUNTIME, "u-max-zero-limits", "u_max = 0 limits u to 0 instead of meaning no limit",
         _replace(f"(c->p.u_max > {zero}) &&", f"(c->p.u_max >= {zero}) &&")),
        (RUNTIME, "nan-z-is-barrier", "a NaN z_i is reported as a barrier fault",
         _replace("!isnan(z[i]) && ", "")),
        (RUNTIME, "init-kb-equal-kc-refused", "init refuses kb_i = kc_i",
         _sub(r"!\(p->kb\[(\d+)\] <= p->kc\[(\d+)\]\)", r"!(p->kb[\1] < p->kc[\2])", None)),
        (RUNTIME, "error-leaves-u-unset", "an error returns without setting u to 0",
         _sub(r"\n    out->u = [^;]*;  /\* the safe value[^\n]*", "")),
        (RUNTIME, "euler-sign", "step moves the weights against dW/dt",
         _sub(r"(W\d+\[i\] = c->W\d+\[i\]) \+ \(c->p\.Ts", r"\1 - (c->p.Ts", None)),
        (RUNTIME, "rates-kept-on-error", "law leaves dW/dt as computed on a numerical fault",
         _in_function(f"{p}law", _sub(rf"(if \(status != {P}OK\) \{{\n)(\s*{p}zero\([^\n]*\n)+",
                                      r"\1"))),
        (RUNTIME, "nonfinite-weights-accepted", "law no longer checks the given weights are finite",
         _sub(rf"\n\s*\|\| !{p}all_finite\(W\d+, {P}N\d+\)", "", None)),
    ]  # fmt: skip
    return [Mutant(name, kind, what, role, change) for kind, name, what, change in m]


# The kernel statements the operator and constant mutants pick from: `wN = wA op wB;`.
_BINARY = re.compile(r"^(\s*w\d+ = w\d+) ([-+*/]) (w\d+;)$", re.M)
_RECIPROCAL = re.compile(r"^(\s*r\d+ = )(1\.0(?:e\+00)?f?)( / w\d+;)$", re.M)
_INPUT = re.compile(r"^(\s*w\d+ = )(x|yd|k)\[(\d+)\];$", re.M)
_SWAP = {"+": "-", "-": "+", "*": "+", "/": "*"}
OPERATOR_MUTANTS = 8  # kernel statements changed, evenly spread over the kernel
INPUT_MUTANTS = 4


def _kernel_span(text: str) -> tuple[int, int]:
    start, end = text.find("/* ---- kernel:"), text.find("/* ---- runtime ----")
    if start < 0 or end < start:
        raise AnchorError("no kernel section (the '---- kernel:' and '---- runtime ----' marks)")
    return start, end


def _spread(items: list, count: int) -> list:
    """``count`` items evenly spaced through ``items`` (deterministic)."""
    if len(items) <= count:
        return items
    return [items[(2 * i + 1) * len(items) // (2 * count)] for i in range(count)]


def _at(start: int, end: int, new: str) -> Callable[[str], str]:
    """Replace text[start:end] by ``new`` in the kernel section (offsets within it)."""

    def change(text: str) -> str:
        k0, _ = _kernel_span(text)
        return text[: k0 + start] + new + text[k0 + end :]

    return change


def _kernel_mutants(role: str, text: str) -> list[Mutant]:
    k0, k1 = _kernel_span(text)
    kernel = text[k0:k1]
    out = []
    for m in _spread(list(_BINARY.finditer(kernel)), OPERATOR_MUTANTS):
        op = m.group(2)
        line = m.group(0).strip()
        new = f"{m.group(1)} {_SWAP[op]} {m.group(3)}"
        out.append(Mutant(f"kernel-op-{line.split()[0]}-{len(out)}", OPERATOR,
                          f"`{line}` with {_SWAP[op]} for {op}", role,
                          _at(m.start(), m.end(), new)))  # fmt: skip
    recips = _spread(list(_RECIPROCAL.finditer(kernel)), 2)
    for m in recips:
        two = m.group(2).replace("1.0", "2.0")
        line = m.group(0).strip()
        new = f"{m.group(1)}{two}{m.group(3)}"
        out.append(Mutant(f"kernel-const-{line.split()[0]}", CONSTANT, f"`{line}` with {two}",
                          role, _at(m.start(), m.end(), new)))  # fmt: skip
    for m in _spread(list(_INPUT.finditer(kernel)), INPUT_MUTANTS):
        index = int(m.group(3))
        other = index + 1 if index == 0 else index - 1
        line = m.group(0).strip()
        new = f"{m.group(1)}{m.group(2)}[{other}];"
        out.append(Mutant(f"kernel-index-{line.split()[0]}-{m.group(2)}{index}", CONSTANT,
                          f"`{line}` reads {m.group(2)}[{other}]", role,
                          _at(m.start(), m.end(), new)))  # fmt: skip
    return out


def catalogue(generated: str | Path, roles: tuple[str, ...] = ("log",)) -> list[Mutant]:
    """Every mutant of the sources of ``roles`` in the generated folder (default: the double
    build, the product): the runtime's and the kernel's."""
    m = manifest.load(generated)
    out = []
    for role in roles:
        b = m.build(role)
        text = (Path(generated) / b.source).read_text()
        zero = "0.0e+00f" if b.real == "float" else "0.0"
        has_domain = f"{b.prefix.upper()}ERR_PRESSURE" in text
        out += _runtime_mutants(role, b.prefix, zero, has_domain)
        out += _kernel_mutants(role, text)
    names = [x.name for x in out]
    assert len(set(names)) == len(names), "mutant names must be unique"
    return out


def by_name(generated: str | Path, name: str, roles: tuple[str, ...] = ("log",)) -> Mutant:
    for m in catalogue(generated, roles):
        if m.name == name:
            return m
    raise KeyError(f"no mutant {name!r}")


def apply(generated: str | Path, mutant: Mutant, out: str | Path) -> Path:
    """A copy of the generated folder at ``out`` with ``mutant`` applied to its build's source;
    the manifest is left as it was (so the copy is *not* what the generator writes)."""
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(generated, out)
    src = out / manifest.load(out).build(mutant.role).source
    text = src.read_text()
    changed = mutant.change(text)
    if changed == text:
        raise AnchorError(f"{mutant.name}: the change leaves the source as it was")
    src.write_text(changed)
    return out
