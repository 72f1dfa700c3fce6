"""The benchmark's peer: C for the same control law generated the way a SymPy user would,
from the independent derivation of ``verify.reference`` with the config's numbers substituted,
``sympy.cse`` and SymPy's C99 code printer. Built through cffi with the same flags as ours.

It computes what our kernel computes (u unsaturated, z, dW1/dt, dW2/dt) and a step with the
same forward-Euler weight update, but none of our runtime's checks (finite inputs, pressure,
state bounds, barriers, saturation): a lower bound on what such a step would cost.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import sys
from functools import cache
from pathlib import Path

import cffi
import sympy as sp
from sympy.printing.c import C99CodePrinter

from codegen.config import Config
from verify import reference
from verify.build import CFLAGS, default_cache

CDEF = """
void sympy_law(const double *in, double *out);
long sympy_bench_step(double *W, const double *W0, const double *rows, long m, long n,
                      double Ts, double *u_sum);
"""

_TEMPLATE = """#include <math.h>

/* in: x[3], yd[4], W1[R1], W2[R2]; out: u (unsaturated), z[3], dW1[R1], dW2[R2] */
void sympy_law(const double *in, double *out)
{
%(body)s
}

long sympy_bench_step(double *W, const double *W0, const double *rows, long m, long n,
                      double Ts, double *u_sum)
{
    enum { R = %(r)d };
    double in[7 + R], out[4 + R], acc = 0.0;
    long k;
    int i;
    for (k = 0; k < n; ++k) {
        const double *r = rows + 7 * (k %% m);
        if (k %% m == 0) {
            for (i = 0; i < R; ++i) W[i] = W0[i];
        }
        for (i = 0; i < 7; ++i) in[i] = r[i];
        for (i = 0; i < R; ++i) in[7 + i] = W[i];
        sympy_law(in, out);
        for (i = 0; i < R; ++i) W[i] += Ts * out[4 + i];
        acc += out[0];
    }
    *u_sum = acc;
    return 0;
}
"""


@cache
def _source_for(digest: str, cfg: Config) -> str:
    r1, r2 = len(cfg.rbf1.centres), len(cfg.rbf2.centres)
    args, outputs = reference._controller_expressions(r1, r2, "log")
    n_in = 7 + r1 + r2
    numbers = {s: sp.Float(repr(v), 17) for s, v in
               zip(args[n_in:], reference._parameter_values(cfg), strict=True)}  # fmt: skip
    g_args, g = reference._valve_gain_expression()
    plant = {s: sp.Float(repr(getattr(cfg.plant, n)), 17)
             for s, n in zip(g_args[2:], reference._PLANT_NAMES, strict=True)}  # fmt: skip
    x3, s = g_args[0], g_args[1]
    g = g.subs(plant).subs(x3, args[2])
    z, v, dW = outputs[0:3], outputs[7], outputs[-(r1 + r2) :]
    exprs = [e.subs(numbers) for e in (*z, v, *dW)] + [g.subs(s, 1), g.subs(s, -1)]
    replacements, reduced = sp.cse(exprs)
    printer = C99CodePrinter()
    names = {a: sp.Symbol(f"in[{i}]") for i, a in enumerate(args[:n_in])}
    lines = [f"    const double {printer.doprint(t)} = {printer.doprint(e.subs(names))};"
             for t, e in replacements]  # fmt: skip
    *rest, gp, gm = [printer.doprint(e.subs(names)) for e in reduced]
    zs, vs, dws = rest[0:3], rest[3], rest[4:]
    lines.append(f"    const double v = {vs};")
    lines.append(f"    out[0] = v / (v >= 0 ? ({gp}) : ({gm}));  /* g at sign(u) = sign(v) */")
    lines += [f"    out[{1 + i}] = {e};" for i, e in enumerate(zs)]
    lines += [f"    out[{4 + i}] = {e};" for i, e in enumerate(dws)]
    return _TEMPLATE % {"body": "\n".join(lines), "r": r1 + r2}


def source(cfg: Config) -> str:
    """The C source (cached per config)."""
    return _source_for(cfg.digest(), cfg)


def compile_module(cfg: Config, cache_dir: Path | None = None) -> tuple[str, Path]:
    """Compile the SymPy-generated law once (cached by its source); (module name, .so path)."""
    src = source(cfg)
    tag = hashlib.sha256((src + repr(CFLAGS) + sys.version).encode()).hexdigest()[:16]
    name = f"_ehs_sympy_{tag}"
    out = Path(cache_dir or default_cache()) / name
    so = next(out.glob(f"{name}*.so"), None) if out.is_dir() else None
    if so is None:
        out.mkdir(parents=True, exist_ok=True)
        ffi = cffi.FFI()
        ffi.cdef(CDEF)
        ffi.set_source(name, src, extra_compile_args=list(CFLAGS), libraries=["m"])
        so = Path(ffi.compile(tmpdir=str(out), verbose=False))
    return name, so


def build(cfg: Config, cache_dir: Path | None = None):
    """Compile and load the SymPy-generated law; returns ``(ffi, lib)``."""
    name, so = compile_module(cfg, cache_dir)
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.spec_from_file_location(
            name, so, loader=importlib.machinery.ExtensionFileLoader(name, str(so))
        )
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[name] = module
    return module.ffi, module.lib
