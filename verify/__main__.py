"""``python -m verify``: the generated C against CasADi, the independent reference, and the
closed loop; prints one table and exits non-zero if any check fails."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from codegen import config
from verify import build, kernel, points, simulate
from verify import tolerances as tol

N_POINTS = 10_000
SEED = 20260514


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m verify", description=__doc__)
    ap.add_argument("--config", type=Path, default=Path("configs/paper.toml"))
    ap.add_argument("--generated", type=Path, default=Path("generated"))
    ap.add_argument("--points", type=int, default=N_POINTS)
    ap.add_argument(
        "--cache", type=Path, default=None, help="cffi build folder (default: user cache)"
    )
    args = ap.parse_args(argv)
    try:
        cfg = config.load(args.config)
        print(f"building {args.generated} with cffi ...", flush=True)
        ffi, lib = build.build(args.generated, args.cache)
    except (ValueError, build.BuildError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rows: list[tuple[str, str, str, bool]] = []

    def check(name: str, value: float, bound: float, ok: bool | None = None) -> None:
        rows.append((name, f"{value:.3g}", f"{bound:.3g}", value <= bound if ok is None else ok))

    print(f"sampling {args.points} points inside the barriers (seed {SEED}) ...", flush=True)
    pts = points.sample(cfg, args.points, SEED)
    pts32 = kernel.as_float32(pts)
    for barrier, prefix in (("log", "ehs_ctrl_"), ("quadratic", "ehs_ctrl_quad_")):
        c = kernel.evaluate_c(ffi, lib, prefix, cfg, pts)
        cas = kernel.evaluate_casadi(cfg, pts, barrier)
        ref = kernel.evaluate_reference(cfg, pts, barrier)
        check(f"{prefix}step: statuses OK at every point", int(np.sum(c["status"] != 0)), 0)
        check(
            f"{prefix} vs CasADi, max normwise error",
            max(tol.normwise_error(c[o], cas[o]) for o in kernel.OUTPUTS),
            tol.C_VS_CASADI,
        )
        check(
            f"{prefix} vs SymPy reference, max normwise error",
            max(tol.normwise_error(c[o], ref[o]) for o in kernel.OUTPUTS),
            tol.C_VS_REFERENCE,
        )
    c64 = kernel.evaluate_c(ffi, lib, "ehs_ctrl_", cfg, pts32)
    c32 = kernel.evaluate_c(ffi, lib, "ehs_ctrl_f32_", cfg, pts32)
    for o in kernel.OUTPUTS:
        check(
            f"ehs_ctrl_f32_ vs double, {o}", tol.normwise_error(c32[o], c64[o]), tol.F32_VS_DOUBLE
        )

    t0 = time.perf_counter()
    tr = simulate.closed_loop(ffi, lib, cfg)
    wall = time.perf_counter() - t0
    rx, rz = tr.ratios(cfg.kc, cfg.controller.kb)
    dur = cfg.simulation.duration
    check(f"closed loop {dur:g} s: samples with an error status", tr.faults, 0)
    for i in range(3):
        check(f"closed loop: max|x{i + 1}|/kc{i + 1}", rx[i], 1.0, bool(rx[i] < 1.0))
    for i in range(3):
        check(f"closed loop: max|z{i + 1}|/kb{i + 1}", rz[i], 1.0, bool(rz[i] < 1.0))

    w = max(len(r[0]) for r in rows)
    print(f"\n{'check':<{w}}  {'value':>10}  {'bound':>10}  result")
    for name, value, bound, ok in rows:
        print(f"{name:<{w}}  {value:>10}  {bound:>10}  {'pass' if ok else 'FAIL'}")
    print(
        f"\n(closed loop of {dur:g} s = {len(tr.t)} samples, one C call, {wall:.3f} s wall;"
        " a figure, not a check)"
    )
    n1, n2 = (np.linalg.norm(W, axis=1) for W in (tr.W1, tr.W2))
    print(
        f"figures: max|u| = {np.abs(tr.u).max():.3g} V (after 0.1 s: "
        f"{np.abs(tr.u[tr.t > 0.1]).max():.3g} V); |W1| {n1[0]:.3g} -> {n1[-1]:.3g}, "
        f"|W2| {n2[0]:.3g} -> {n2[-1]:.3g} over the run"
    )
    failed = sum(not r[3] for r in rows)
    print(f"{len(rows) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
