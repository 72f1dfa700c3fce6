"""``python -m verify.bench``: wall time of the 10 s closed loop in C (median of repeats).

A figure, not a test: the machine is shared and noisy, so no number here is asserted.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

from codegen import config
from verify import build, simulate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m verify.bench", description=__doc__)
    ap.add_argument("--config", type=Path, default=Path("configs/paper.toml"))
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    cfg = config.load(args.config)
    ffi, lib = build.build("generated")
    simulate.closed_loop(ffi, lib, cfg, duration=0.1)  # warm up
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        tr = simulate.closed_loop(ffi, lib, cfg)
        times.append(time.perf_counter() - t0)
    n = len(tr.t)
    med = statistics.median(times)
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}"
        f" python {platform.python_version()}"
    )
    print(
        f"closed loop {cfg.simulation.duration:g} s ({n} controller steps, "
        f"{n * cfg.simulation.substeps} RK4 steps), {args.repeats} repeats:"
    )
    print(f"  median {med:.4f} s  (min {min(times):.4f}, max {max(times):.4f})")
    print(
        f"  {n / med:,.0f} controller samples per second of wall time, "
        f"{cfg.simulation.duration / med:.1f}x real time"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
