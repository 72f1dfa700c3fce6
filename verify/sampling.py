"""The sample-time requirement as a map: every constraint over a log grid of Ts, times the
computation delay, times perturbed plants, in the C closed loop.

A bisection assumes the constraint margin falls monotonically with Ts; near the edge it does
not (a larger Ts can hold where a smaller one broke, and narrow dips fall between grid
points), so the requirement is read off a dense grid instead, refined where the margin runs
low: the largest evaluated Ts such that it and *every evaluated Ts below it* keep every
constraint with a margin of at least MIN_MARGIN, for every plant of the map. The margin asked
for is what guards against a dip between two points; the dips seen had a margin below it at
the neighbouring grid points. Each point is a full run of the config's scenario
(duration, reference, initial state) under its implementation model (encoder quantisation,
noise) with the delay of the point, the plant integrated by RK4 at steps of at most 10 us.

``python -m verify.sampling`` prints the map; ``make verify`` runs it and puts it in the
report. Runs are spread over a ``concurrent.futures`` executor, as the campaign's are.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.config import Config, Plant
from codegen.plant import param_values
from verify import build, cli, simulate
from verify.constraints import (
    constraints_held,
    with_controller,
    with_implementation,
    with_plant_step,
)

TS_RANGE = (1e-5, 5e-4)  # [s] the grid's ends
TS_POINTS = 41  # log-spaced; the configured Ts is added to them
DELAYS = (0.0, 1.0)  # computation delay, in samples (the configured one is added)
# The requirement asks every point below it for this margin (1 - max ratio), a third of the
# 0.03 that the reference's own speed (0.97 kc2) leaves: dips to a broken bound between grid
# points were seen next to grid points with a margin of 0.004.
MIN_MARGIN = 0.01
REFINE = 6  # extra Ts inside each of the two grid intervals below the first low-margin point


def _heavy_soft(p: Plant) -> Plant:
    return dataclasses.replace(p, J=p.J * 1.3, beta_e=p.beta_e * 0.7)


def _light_stiff(p: Plant) -> Plant:
    return dataclasses.replace(p, J=p.J * 0.7, beta_e=p.beta_e * 1.3)


def _worn(p: Plant) -> Plant:
    fr = p.friction
    return dataclasses.replace(
        p,
        Ct=p.Ct * 5,
        friction=dataclasses.replace(fr, coulomb=fr.coulomb * 2, static=fr.static * 2),
        leakage=dataclasses.replace(p.leakage, quadratic=2.0),
    )


# The plants of the map: the controller keeps its nominal parameters throughout.
PLANTS: dict[str, Callable[[Plant], Plant]] = {
    "nominal": lambda p: p,
    "J +30 %, beta_e -30 % (slower hydraulics)": _heavy_soft,
    "J -30 %, beta_e +30 % (faster hydraulics)": _light_stiff,
    "worn: friction x2, Ct x5, leakage quadratic 2": _worn,
}
# The plants `make verify` maps (the worn plant, never the first to break in a full map, is left
# to `python -m verify.sampling`, which maps them all).
REPORT_PLANTS = tuple(PLANTS)[:3]


def ts_grid(cfg: Config, points: int = TS_POINTS, span: tuple[float, float] = TS_RANGE):
    """The log grid of sample times [s], ascending, with the configured Ts among them."""
    if points < 2 or not 0 < span[0] < span[1]:
        raise ValueError(f"points = {points}, span = {span}: need >= 2 points, 0 < lo < hi")
    grid = set(np.geomspace(*span, points).tolist()) | {cfg.controller.Ts}
    return tuple(sorted(grid))


@dataclass(frozen=True)
class Task:
    cfg: Config
    plant: str  # a key of PLANTS
    Ts: float  # [s]
    delay: float  # in samples
    generated: str
    cache: str


@dataclass(frozen=True)
class Point:
    plant: str
    Ts: float  # [s]
    delay: float  # samples
    held: bool  # every constraint over the whole run, no fault status
    margin: float  # 1 - max over max|x_i|/kc_i and max|z_i|/kb_i (negative: broken)
    faults: int  # samples with an error status
    saturated: int  # samples with u clipped to u_max
    samples: int


def run_point(task: Task) -> Point:
    """One grid point in the C closed loop (in a worker process)."""
    cfg = with_plant_step(with_controller(task.cfg, Ts=task.Ts))
    cfg = with_implementation(cfg, delay=task.delay)
    ffi, lib = build.shared(task.generated, task.cache)
    pp = param_values(PLANTS[task.plant](cfg.plant))
    tr = simulate.closed_loop(ffi, lib, cfg, plant=pp, stop_on_fault=True)
    held, margin = constraints_held(cfg, tr)
    return Point(
        task.plant, task.Ts, task.delay, held, margin, tr.faults, int(np.sum(tr.status == 1)),
        len(tr.t),
    )  # fmt: skip


@dataclass(frozen=True)
class Map:
    points: tuple[Point, ...]
    plants: tuple[str, ...]
    grid: tuple[float, ...]
    delays: tuple[float, ...]
    seconds: float  # wall time of the map

    def at(self, delay: float) -> list[Point]:
        return [p for p in self.points if p.delay == delay]

    def evaluated(self, delay: float) -> list[float]:
        """Every Ts run at this delay (the grid and its refinement), ascending."""
        return sorted({p.Ts for p in self.at(delay)})

    def largest_ts(self, delay: float, min_margin: float = MIN_MARGIN) -> float:
        """The largest evaluated Ts such that it and every evaluated Ts below it keep every
        constraint with a margin >= ``min_margin``, for every plant (nan if the smallest
        does not)."""
        good = np.nan
        for ts in self.evaluated(delay):
            if all(p.held and p.margin >= min_margin for p in self.at(delay) if p.Ts == ts):
                good = ts
            else:
                break
        return good

    def first_broken(self, delay: float) -> float:
        """The smallest grid Ts at which some plant breaks a constraint (nan if none)."""
        bad = [p.Ts for p in self.at(delay) if not p.held]
        return min(bad) if bad else np.nan

    def held_again_above(self, delay: float) -> list[float]:
        """Grid Ts above the first broken one where every plant held again: the margin is not
        monotone in Ts, which a bisection would have missed."""
        first = self.first_broken(delay)
        return [
            ts
            for ts in self.evaluated(delay)
            if ts > first and all(p.held for p in self.at(delay) if p.Ts == ts)
        ]

    def margin(self, plant: str, delay: float) -> tuple[np.ndarray, np.ndarray]:
        """(Ts, margin) of one plant and delay, ascending in Ts."""
        pts = sorted((p for p in self.at(delay) if p.plant == plant), key=lambda p: p.Ts)
        return np.array([p.Ts for p in pts]), np.array([p.margin for p in pts])


def run_map(
    cfg: Config,
    generated: Path,
    cache: Path,
    executor: cf.Executor,
    plants: tuple[str, ...] = tuple(PLANTS),
    grid: tuple[float, ...] | None = None,
    delays: tuple[float, ...] = DELAYS,
    progress: Callable[[int, int], None] | None = None,
) -> Map:
    """Every (plant, Ts, delay) of the map through ``executor`` (a ProcessPoolExecutor, or
    anything with ``submit``). The extension must already be built in ``cache``."""
    unknown = [p for p in plants if p not in PLANTS]
    if unknown:
        raise ValueError(f"plants: {unknown[0]!r} is not one of {', '.join(PLANTS)}")
    grid = ts_grid(cfg) if grid is None else tuple(sorted(grid))
    delays = tuple(sorted(set(delays) | {cfg.implementation.delay}))
    t0 = time.perf_counter()

    def run_all(pairs) -> list[Point]:
        tasks = [Task(cfg, pl, ts, d, str(generated), str(cache)) for pl in plants
                 for ts, d in pairs]  # fmt: skip
        futures = [executor.submit(run_point, t) for t in tasks]
        out = []
        for k, fut in enumerate(cf.as_completed(futures), 1):
            out.append(fut.result())
            if progress is not None:
                progress(k, len(futures))
        return out

    points = run_all([(ts, d) for d in delays for ts in grid])
    # refine the two grid intervals below the first point short of MIN_MARGIN
    extra = []
    for d in delays:
        low = [p.Ts for p in points if p.delay == d and not (p.held and p.margin >= MIN_MARGIN)]
        j = grid.index(min(low)) if low else 0
        for a, b in zip(grid[max(0, j - 2) : j], grid[max(1, j - 1) : j + 1], strict=False):
            extra += [(float(ts), d) for ts in np.geomspace(a, b, REFINE + 2)[1:-1]]
    points += run_all(extra)
    points.sort(key=lambda p: (plants.index(p.plant), p.delay, p.Ts))
    return Map(tuple(points), plants, grid, delays, time.perf_counter() - t0)


def requirement(
    cfg: Config,
    generated: Path,
    cache: Path,
    executor: cf.Executor,
    progress: Callable[[int, int], None] | None = None,
) -> float:
    """The sample-time requirement at the configured delay [s]: ``largest_ts`` of the map
    ``make verify`` runs (``REPORT_PLANTS`` over the default grid, refined), mapped at that
    delay only. The extension must already be built in ``cache``."""
    d = cfg.implementation.delay
    m = run_map(cfg, generated, cache, executor, REPORT_PLANTS, delays=(d,), progress=progress)
    return m.largest_ts(d)


def text(m: Map) -> str:
    """The map as plain text: margins per Ts, one column per plant and delay."""
    cols = [(pl, d) for d in m.delays for pl in m.plants]
    head = "Ts [ms]   " + "  ".join(
        f"{'P' + str(m.plants.index(pl))}/d{d:g}".rjust(9) for pl, d in cols
    )
    lines = [head]
    table = {(p.plant, p.delay, p.Ts): p for p in m.points}
    for ts in m.grid:
        cells = []
        for pl, d in cols:
            p = table.get((pl, d, ts))
            cells.append("" if p is None else f"{p.margin:+9.3f}{'' if p.held else '!'}")
        cells = [c.rjust(9) for c in cells]
        lines.append(f"{ts * 1e3:8.4f}  " + "  ".join(cells))
    lines.append("(margin 1 - max ratio; ! a constraint broke or a fault; grid points only)")
    lines += [f"P{i}: {pl}" for i, pl in enumerate(m.plants)]
    for d in m.delays:
        lines.append(
            f"delay {d:g} sample: largest Ts with margin >= {MIN_MARGIN:g} below it"
            f" {m.largest_ts(d) * 1e3:.4g} ms"
            f" ({1 / m.largest_ts(d) / 1e3:.3g} kHz); first broken at"
            f" {m.first_broken(d) * 1e3:.4g} ms; held again above it at"
            f" {len(m.held_again_above(d))} grid Ts"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("python -m verify.sampling", __doc__)
    cli.scenario_options(ap)
    ap.add_argument("--workers", type=cli.count, default=os.cpu_count(), help="processes")
    ap.add_argument(
        "--points", type=cli.count, default=TS_POINTS, help="grid points, 10 us-0.5 ms (>= 2)"
    )
    args = ap.parse_args(argv)
    cfg, _ = cli.load(args.config, args.generated)
    try:
        cache = build.default_cache()
        build.build(args.generated, cache)
        grid = ts_grid(cfg, args.points)
    except (ValueError, build.BuildError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    with cf.ProcessPoolExecutor(args.workers) as ex:
        m = run_map(cfg, args.generated.resolve(), cache, ex, grid=grid, progress=progress)
    print(text(m))
    print(f"{len(m.points)} runs in {m.seconds:.0f} s")
    d, ts = cfg.implementation.delay, cfg.controller.Ts
    if not ts <= m.largest_ts(d):  # nan included
        print(
            f"FAILED: the configured Ts = {ts * 1e3:g} ms exceeds the requirement"
            f" {m.largest_ts(d) * 1e3:.4g} ms at the configured delay {d:g}"
        )
        return 1
    return 0


def progress(k: int, n: int) -> None:
    """A line every tenth of the map, on stderr."""
    if k == n or k % max(1, n // 10) == 0:
        print(f"  [sample-time map] {k}/{n} runs", file=sys.stderr, flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
