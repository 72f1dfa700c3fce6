"""Evaluate the compiled controller, the CasADi Function and the reference at the same points."""

from __future__ import annotations

import numpy as np

from codegen.config import Config
from codegen.emit import kernel_function
from codegen.parameters import kernel_params
from verify import reference
from verify.points import Points
from verify.simulate import fill_params

OUTPUTS = ("u", "z", "dW1", "dW2")


UNBOUNDED = 1e30  # a state bound no point reaches (and finite in float)


def evaluate_c(ffi, lib, prefix: str, cfg: Config, pts: Points) -> dict[str, np.ndarray]:
    """``<prefix>law`` at each point and its weights; also returns each call's status.

    Without saturation, so that u is the law's own, and without the state bounds: the points
    fill the barrier set, where x_i = z_i + alpha_{i-1} may pass kc_i (that check is
    tests/test_faults.py's). Every other parameter is the config's.
    """
    p = fill_params(ffi, prefix, cfg)
    p.u_max = 0.0
    p.kc = [UNBOUNDED] * 3
    c = ffi.new(f"{prefix}t *")
    if getattr(lib, f"{prefix}init")(c, p) != 0:
        raise ValueError(f"{prefix}init rejected the parameters of {cfg.name}")
    law = getattr(lib, f"{prefix}law")
    real = f"{prefix}real[]"
    inp, out = ffi.new(f"{prefix}input_t *"), ffi.new(f"{prefix}output_t *")
    n, r1, r2 = len(pts), pts.W1.shape[1], pts.W2.shape[1]
    W1, W2, dW1, dW2 = ffi.new(real, r1), ffi.new(real, r2), ffi.new(real, r1), ffi.new(real, r2)
    res = {
        "u": np.empty(n),
        "z": np.empty((n, 3)),
        "dW1": np.empty((n, r1)),
        "dW2": np.empty((n, r2)),
        "status": np.empty(n, dtype=int),
    }
    for k in range(n):
        inp.x, inp.yd = list(pts.x[k]), list(pts.yd[k])
        W1[0:r1], W2[0:r2] = list(pts.W1[k]), list(pts.W2[k])
        res["status"][k] = law(c, inp, W1, W2, out, dW1, dW2)
        res["u"][k] = out.u
        res["z"][k] = list(out.z)
        res["dW1"][k] = list(dW1)
        res["dW2"][k] = list(dW2)
    return res


def evaluate_casadi(cfg: Config, pts: Points, barrier: str = "log") -> dict[str, np.ndarray]:
    """The CasADi Function the C was printed from, evaluated by CasADi (mapped over points)."""
    f = kernel_function(cfg, barrier).map(len(pts))
    u, z, dW1, dW2 = f(pts.x.T, pts.yd.T, pts.W1.T, pts.W2.T, np.asarray(kernel_params(cfg)))
    return {
        "u": np.asarray(u).ravel(),
        "z": np.asarray(z).T,
        "dW1": np.asarray(dW1).T,
        "dW2": np.asarray(dW2).T,
    }


def evaluate_reference(cfg: Config, pts: Points, barrier: str = "log") -> dict[str, np.ndarray]:
    """The independent SymPy-derived reference."""
    r = reference.controller(cfg, pts.x, pts.yd, pts.W1, pts.W2, barrier)
    return {k: r[k] for k in OUTPUTS}


def as_float32(pts: Points) -> Points:
    """The points rounded to float, so a float-vs-double comparison sees only the build's error."""
    return Points(
        *(np.asarray(a, dtype=np.float32).astype(float) for a in (pts.x, pts.yd, pts.W1, pts.W2))
    )


def law_points(ffi, lib, prefix: str, cfg, x, yd, weights, real: str):
    """u, z, dW of the compiled law at each point (u unsaturated: u_max = 0), and statuses:
    any chain (x (points, n), one weight array (points, size) per network)."""
    p = fill_params(ffi, prefix, cfg)
    p.u_max = 0.0
    c = ffi.new(f"{prefix}t *")
    if getattr(lib, f"{prefix}init")(c, p) != 0:
        raise ValueError(f"{prefix}init rejected {cfg.name}'s parameters")
    law = getattr(lib, f"{prefix}law")
    inp, out = ffi.new(f"{prefix}input_t *"), ffi.new(f"{prefix}output_t *")
    sizes = [w.shape[1] for w in weights]
    W = [ffi.new(f"{real}[]", s) for s in sizes]
    dW = [ffi.new(f"{real}[]", s) for s in sizes]
    n = x.shape[1]
    u, z, rates, status = [], [], [], []
    for k in range(len(x)):
        inp.x = list(x[k])
        inp.yd = list(yd[k])
        for j, w in enumerate(weights):
            W[j][0 : sizes[j]] = list(w[k])
        status.append(law(c, inp, *W, out, *dW))
        u.append(out.u)
        z.append([out.z[i] for i in range(n)])
        rates.append([d[i] for d, s in zip(dW, sizes, strict=True) for i in range(s)])
    return np.array(u), np.array(z), np.array(rates), np.array(status)
