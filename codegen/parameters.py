"""The parameters of a controller build, described once.

Two lists are the contract between the config, the generated C and every tool that drives it:

* :data:`RUNTIME` — the members of ``<prefix>params_t`` (what a firmware may tune without
  regenerating): size, unit, the config value that fills it, and the rule init checks;
* :data:`KERNEL` — the kernel parameter vector ``k`` that init precomputes from them, so that
  the step needs no division by a constant. Each entry's formula is a small arithmetic
  expression over the members of params_t; it is printed as C into init, evaluated in numpy by
  :func:`kernel_values` (for the Python references and to check that a build's init accepts
  the defaults in its own real type), and written into the manifest.
"""

from __future__ import annotations

import ast
import operator
from dataclasses import dataclass

import numpy as np

from codegen.config import Config


@dataclass(frozen=True)
class RuntimeParam:
    """One member of params_t."""

    member: str
    size: str | int  # 1 for a scalar; an int, or "N1"/"N2" for the networks' node counts
    unit: str
    doc: str
    source: str  # attribute path on the Config holding the default value
    field: str  # the config field named in error messages
    rule: str  # "positive" (finite, > 0), "nonnegative" (finite, >= 0) or "finite"

    def length(self, n1: int, n2: int) -> int:
        return {"N1": n1, "N2": n2}.get(self.size, self.size)  # type: ignore[arg-type]

    def value(self, cfg: Config) -> float | tuple[float, ...]:
        obj = cfg
        for part in self.source.split("."):
            obj = getattr(obj, part)
        return float(obj) if self.size == 1 else tuple(float(v) for v in obj)


RUNTIME: tuple[RuntimeParam, ...] = (
    RuntimeParam(
        "c", 3, "1/s", "backstepping gains c1..c3", "controller.c", "controller.c", "positive",
    ),
    RuntimeParam(
        "kb", 3, "rad, rad/s, rad/s^2", "barrier widths: |z_i| < kb_i (log BLF)",
        "controller.kb", "controller.kb", "positive",
    ),
    RuntimeParam(
        "kc", 3, "rad, rad/s, rad/s^2", "state bounds: |x_i| < kc_i (log BLF)",
        "kc", "constraints.kc", "positive",
    ),
    RuntimeParam(
        "sigma", 2, "1", "adaptation: dW_i/dt = (xi S_i - tau_i W_i) / sigma_i",
        "controller.sigma", "1/controller.sigma_inv", "positive",
    ),
    RuntimeParam(
        "tau", 2, "1", "leakage tau_i of the adaptive laws (sigma-modification)",
        "controller.tau", "controller.tau", "positive",
    ),
    RuntimeParam(
        "Ts", 1, "s", "sample time: step runs every Ts, W += Ts dW/dt",
        "controller.Ts", "controller.Ts", "positive",
    ),
    RuntimeParam(
        "u_max", 1, "V", "valve voltage limit |u| <= u_max, 0 for none",
        "controller.u_max", "controller.u_max", "nonnegative",
    ),
    RuntimeParam(
        "W1_0", "N1", "1", "weights of network 1 after init and reset", "initial.W1",
        "initial.W1", "finite",
    ),
    RuntimeParam(
        "W2_0", "N2", "1", "weights of network 2 after init and reset", "initial.W2",
        "initial.W2", "finite",
    ),
    RuntimeParam("J", 1, "kg m^2", "inertia of motor and load", "plant.J", "plant.J", "positive"),
    RuntimeParam(
        "Dm", 1, "m^3/rad", "radian displacement of the motor", "plant.Dm", "plant.Dm",
        "positive",
    ),
    RuntimeParam(
        "beta_e", 1, "Pa", "effective bulk modulus", "plant.beta_e", "plant.beta_e", "positive",
    ),
    RuntimeParam(
        "Vt", 1, "m^3", "total control volume (both chambers)", "plant.Vt", "plant.Vt",
        "positive",
    ),
    RuntimeParam("kt", 1, "m^3/s/V/Pa^0.5", "valve flow gain", "plant.kt", "plant.kt", "positive"),
    RuntimeParam("Ps", 1, "Pa", "supply pressure", "plant.Ps", "plant.Ps", "positive"),
)  # fmt: skip

# Pairs (a, b) of params_t members init requires to satisfy a[i] <= b[i] elementwise: a barrier
# set no wider than the bounds it protects.
ORDERED = (("kb", "kc"),)


@dataclass(frozen=True)
class KernelParam:
    """One entry of the kernel parameter vector: its name and how init computes it."""

    name: str
    formula: str  # over params_t members; + - * / and parentheses, numbers, member[index]
    doc: str = ""


KERNEL: tuple[KernelParam, ...] = (
    KernelParam("c1", "c[0]"),
    KernelParam("c2", "c[1]"),
    KernelParam("c3", "c[2]"),
    KernelParam("kb1_sq", "kb[0] * kb[0]"),
    KernelParam("kb2_sq", "kb[1] * kb[1]"),
    KernelParam("kb3_sq", "kb[2] * kb[2]"),
    KernelParam("sigma1_inv", "1 / sigma[0]"),
    KernelParam("sigma2_inv", "1 / sigma[1]"),
    KernelParam("tau1", "tau[0]"),
    KernelParam("tau2", "tau[1]"),
    KernelParam(
        "g0",
        "4 * Dm * beta_e * kt / (J * Vt)",
        "g(x3, u) = g0 sqrt(Ps - sign(u) J x3 / Dm)",
    ),
    KernelParam("Ps", "Ps", "supply pressure"),
    KernelParam("J_by_Dm", "J / Dm", "converts x3 to load pressure"),
)
KERNEL_PARAM_NAMES = tuple(k.name for k in KERNEL)

_OPS = {ast.Add: ("+", operator.add), ast.Sub: ("-", operator.sub),
        ast.Mult: ("*", operator.mul), ast.Div: ("/", operator.truediv)}  # fmt: skip


def _walk(node: ast.AST, name, const, binop):
    """Fold a formula's syntax tree: names and subscripts, numbers, binary operations."""
    if isinstance(node, ast.Expression):
        return _walk(node.body, name, const, binop)
    if isinstance(node, ast.Name):
        return name(node.id, None)
    if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
        if isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, int):
            return name(node.value.id, node.slice.value)
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return const(float(node.value))
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return binop(
            type(node.op),
            _walk(node.left, name, const, binop),
            _walk(node.right, name, const, binop),
        )
    raise ValueError(f"kernel parameter formula: {ast.unparse(node)!r} is not supported")


def c_expression(formula: str, literal, params: str = "p") -> str:
    """The formula as C over ``params->member``; every operation parenthesised (MISRA 12.1)."""

    def binop(op, a, b):
        return f"({a} {_OPS[op][0]} {b})"

    text = _walk(
        ast.parse(formula, mode="eval"),
        lambda n, i: f"{params}->{n}" if i is None else f"{params}->{n}[{i}]",
        literal,
        binop,
    )
    return text[1:-1] if text.startswith("(") and text.endswith(")") else text


def kernel_values(cfg: Config, dtype=np.float64) -> list:
    """The config's kernel parameter vector, computed as init computes it in ``dtype``."""
    members = {p.member: p.value(cfg) for p in RUNTIME}

    def name(n, i):
        v = members[n]
        return dtype(v if i is None else v[i])

    with np.errstate(all="ignore"):
        return [
            _walk(
                ast.parse(k.formula, mode="eval"),
                name,
                dtype,
                lambda op, a, b: _OPS[op][1](a, b),
            )
            for k in KERNEL
        ]


def kernel_params(cfg: Config) -> list[float]:
    """The config's controller as a kernel parameter vector in double (the C init's values)."""
    return [float(v) for v in kernel_values(cfg)]
