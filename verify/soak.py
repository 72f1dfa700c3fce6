"""``python -m verify.soak`` (``make soak``): a long closed-loop run of each controller build in
the C simulator, with sensor noise, counting what went wrong.

Each build (the roles of the manifest: ``log``, the product in double; ``f32``, the same in
float; ``quadratic``, the comparison controller without barriers) gets its own soak of
``--steps`` samples (``make soak``: 1e8) from the config's x(0) and initial weights, under the
config's implementation model (delay, encoder quantisation) tracking its periodic reference
(the generated ``ehs_reference(t)`` inside the simulator), with seeded Gaussian measurement
noise added to the state the controller is given. The noise is the config's
``[implementation] noise_std`` or, if that is zero (as in configs/paper.toml), ``--noise`` times
each state bound kc_i, :data:`DEFAULT_NOISE` by default. Every build sees the same noise
sequence, ``numpy.random.default_rng(seed)``, seed the config's ``[implementation] seed`` unless
``--seed`` is given.

The run goes through ``verify.simulate.closed_loop`` in chunks of ``--chunk`` samples, each
continuing the last (sample index, plant state, held voltage and the controller instance), so
memory stays bounded; the figures are the same bit for bit for any chunk size. What a chunk's
log holds is folded into running figures and dropped: the count of each status code, the fault
episodes (maximal runs of consecutive error samples) and how many recovered (an OK or SATURATED
sample followed), the longest one, max |x_i|/kc_i (over every RK4 step, between samples too)
and max |z_i|/kb_i, each network's smallest and largest weight and largest weight norm, and the
rows holding a non-finite u, z, x or weight (the first one's sample too), with three contract
checks: u = 0 on every error sample, |u| <= u_max, and the weights unchanged by an error sample.

After a fault nothing is reset: the simulator applies the step's output, the safe value u = 0,
(after the delay, like any u), the step leaves the weights untouched, and the same instance is
stepped at the next sample as if nothing had happened; the episode ends at the first sample
whose status is OK or SATURATED again. A real drive would more likely stop; the soak measures
whether the law, left running, comes back by itself.

Writes ``soak.md`` into ``--out`` (``make soak``: build/soak; ``make docs-measured``: docs) and
``soak.json`` (every figure, the timings and the machine) into ``--data`` (build/soak). Exit
status 1 if a non-finite value or a broken contract check appeared, else 0: faults are
measured, not judged. Works for any config the simulator takes, the chain configs too
(``--config configs/dc_motor.toml``).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import hashlib
import json
import math
import os
import platform
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.chain_config import ChainConfig
from verify import build as host_build
from verify import campaign_runs, cli, simulate

DEFAULT_NOISE = 1e-3  # std of the noise on x_i as a fraction of kc_i, if the config has none
CHUNK = 100_000  # samples per simulator call: a log of 100k rows of 23 doubles is 18 MB
PROGRESS = 20  # progress lines per build (every 5 %)
# episode lengths [samples] counted by bin: 1, 2-10, 11-100, 101-1000, > 1000
BINS = (2, 11, 101, 1001)
BIN_NAMES = ("1", "2-10", "11-100", "101-1000", "> 1000")
ROLE_NAMES = {
    "log": "log barrier, double",
    "f32": "log barrier, float",
    "quadratic": "no barrier, double",
}


@dataclass(frozen=True)
class Timing:
    """Where one build's soak spent its time (this machine's: a snapshot, not a figure of the
    controller)."""

    wall_s: float  # the whole soak: noise, simulation, folding the logs
    cpu_s: float  # CPU time of the process that ran it
    sim_s: float  # wall time inside verify.simulate.closed_loop (the C loop and its log)

    def per_sample(self, steps: int) -> dict[str, float]:
        """ns per sample of each figure."""
        return {k: v / steps * 1e9 for k, v in dataclasses.asdict(self).items()}


@dataclass(frozen=True)
class Episodes:
    """Fault episodes: maximal runs of consecutive samples with an error status (< 0)."""

    count: int
    recovered: int  # followed by an OK or SATURATED sample
    open_at_end: bool  # the last one still running when the soak ended (not recovered)
    longest: int  # samples
    longest_start: int | None  # its first sample
    first_start: int | None  # the first error sample
    first_status: str | None  # its status
    lengths: dict[str, int]  # episodes by length bin (BIN_NAMES)


@dataclass(frozen=True)
class Weights:
    """One network's weights over every entry and every sample (before each step)."""

    min: float
    max: float
    norm_max: float  # max over samples of the Euclidean norm of the network's weight vector


@dataclass(frozen=True)
class NonFinite:
    """Log rows holding a NaN or an infinity, by quantity; must all be 0."""

    u: int
    z: int
    x: int
    W: int
    first: int | None  # the first such sample
    first_what: str | None  # what was not finite there, e.g. "x, z"


@dataclass(frozen=True)
class Contract:
    """The step's documented contract, checked on every sample; each must be 0."""

    u_on_error: int  # error samples whose u is not the safe value 0
    over_limit: int  # samples with |u| > u_max (u_max > 0)
    weights_moved_on_error: int  # error samples after which the weights differ


@dataclass(frozen=True)
class BuildSoak:
    """One build's soak: every figure (``timing`` aside, the same for any chunk size)."""

    role: str
    prefix: str
    real: str
    barrier: str
    steps: int
    statuses: dict[str, int]  # every status code of the build by name, 0 included
    episodes: Episodes
    ratio_x: tuple[float, ...]  # max |x_i|/kc_i over every RK4 step
    ratio_z: tuple[float, ...]  # max |z_i|/kb_i over the samples (partial z on error samples)
    weights: tuple[Weights, ...]  # network 1, 2, ...
    nonfinite: NonFinite
    contract: Contract
    x_end: tuple[float, ...]  # the plant state after the last sample
    timing: Timing

    @property
    def clean(self) -> bool:
        """No non-finite value and every contract check held."""
        nf, ct = self.nonfinite, self.contract
        return nf.first is None and not (
            ct.u_on_error or ct.over_limit or ct.weights_moved_on_error
        )


def noise_std(cfg, fraction: float | None = None) -> tuple[tuple[float, ...], str]:
    """The std of the noise on each state, and where it comes from: ``fraction`` x kc_i if
    given, else the config's noise_std if any is nonzero, else DEFAULT_NOISE x kc_i."""
    kc = np.asarray(cfg.kc, dtype=float)
    if fraction is None and any(cfg.implementation.noise_std):
        return tuple(float(v) for v in cfg.implementation.noise_std), "the config's noise_std"
    if fraction is None:
        return tuple(float(v) for v in DEFAULT_NOISE * kc), (
            f"the soak's default, {DEFAULT_NOISE:g} kc_i: the config's noise_std is zero"
        )
    return tuple(float(v) for v in fraction * kc), f"--noise {fraction:g}: {fraction:g} kc_i"


class _Tally:
    """The running figures of one soak, folded chunk by chunk (see :func:`soak`)."""

    def __init__(self, cfg, names: dict[int, str], states: int, networks: int, u_max: float):
        self.names = names
        self.kc = np.asarray(cfg.kc, dtype=float)
        self.kb = np.asarray(cfg.controller.kb, dtype=float)
        self.u_max = u_max
        self.codes: Counter = Counter()
        self.episodes = self.recovered = self.longest = 0
        self.longest_start = self.first_start = self.first_status = None
        self.lengths = np.zeros(len(BIN_NAMES), dtype=np.int64)
        self.open_len, self.open_start = 0, 0  # the episode running at the end of the chunk
        self.xmax = np.zeros(states)
        self.zmax = np.zeros(states)
        self.wmin = [math.inf] * networks
        self.wmax = [-math.inf] * networks
        self.wnorm = [0.0] * networks
        self.nonfinite = dict(u=0, z=0, x=0, W=0)
        self.first_nonfinite: tuple[int, str] | None = None
        self.u_on_error = self.over_limit = self.moved = 0
        self.last: tuple[bool, np.ndarray] | None = None  # last row's (error, weights)

    def _close(self, starts: np.ndarray, lengths: np.ndarray, recovered: np.ndarray) -> None:
        """Count finished episodes (global first samples, lengths, recovered flags)."""
        if not len(lengths):
            return
        self.episodes += len(lengths)
        self.recovered += int(recovered.sum())
        self.lengths += np.bincount(np.digitize(lengths, BINS), minlength=len(BIN_NAMES))
        i = int(np.argmax(lengths))  # the earliest of the longest
        if lengths[i] > self.longest:
            self.longest, self.longest_start = int(lengths[i]), int(starts[i])

    def add(self, tr: simulate.Trajectory, k0: int) -> None:
        """Fold one chunk's log, whose first sample is sample ``k0`` of the soak."""
        status, n = tr.status, len(tr.status)
        lo = int(status.min())
        counts = np.bincount(status - lo)
        self.codes.update({lo + c: int(k) for c, k in enumerate(counts.tolist()) if k})
        err = status < 0
        if self.first_start is None and err.any():
            i = int(np.argmax(err))
            self.first_start = k0 + i
            self.first_status = self.names.get(int(status[i]), str(int(status[i])))
        # the runs of error samples in this chunk: [starts, ends), local indices
        edges = np.flatnonzero(np.diff(np.concatenate(([0], err.view(np.int8), [0]))))
        starts, ends = edges[0::2], edges[1::2]
        lengths = (ends - starts).astype(np.int64)
        first = k0 + starts
        if self.open_len:
            if len(starts) and starts[0] == 0:  # the open episode goes on into this chunk
                lengths[0] += self.open_len
                first[0] = self.open_start
            else:  # it ended at the chunk's first sample, which is OK or SATURATED
                self._close(np.array([self.open_start]), np.array([self.open_len]), np.ones(1))
            self.open_len = 0
        if len(ends) and ends[-1] == n:  # the last run is still open at the chunk's end
            self.open_len, self.open_start = int(lengths[-1]), int(first[-1])
            first, lengths = first[:-1], lengths[:-1]
        self._close(first, lengths, np.ones(len(lengths), bool))  # each followed by OK/SAT.
        # bounds and weights; a NaN anywhere makes the figure NaN (np.maximum propagates it)
        with np.errstate(invalid="ignore"):
            self.xmax = np.maximum(self.xmax, np.maximum(np.abs(tr.x).max(axis=0), tr.x_absmax))
            self.zmax = np.maximum(self.zmax, np.abs(tr.z).max(axis=0))
            for j, W in enumerate(tr.W):
                norm = np.sqrt(np.einsum("ij,ij->i", W, W).max())
                self.wmin[j] = float(np.minimum(self.wmin[j], W.min()))
                self.wmax[j] = float(np.maximum(self.wmax[j], W.max()))
                self.wnorm[j] = float(np.maximum(self.wnorm[j], norm))
        # non-finite values, by quantity: one sum each tells whether there is any (a NaN or an
        # infinity makes it non-finite; a finite sum that overflows only sends it to the count)
        quantities = {"u": tr.u[:, None], "z": tr.z, "x": tr.x, "W": np.hstack(tr.W)}
        bad = {}
        with np.errstate(over="ignore", invalid="ignore"):
            for k, a in quantities.items():
                if not np.isfinite(a.sum()):
                    rows = ~np.isfinite(a).all(axis=1)
                    self.nonfinite[k] += int(rows.sum())
                    bad[k] = rows
        if self.first_nonfinite is None and bad:
            anywhere = np.any(list(bad.values()), axis=0)
            if anywhere.any():
                i = int(np.argmax(anywhere))
                what = ", ".join(k for k, rows in bad.items() if rows[i])
                self.first_nonfinite = (k0 + i, what)
        # the contract: u = 0 on error, |u| <= u_max, weights untouched by an error sample
        self.u_on_error += int(np.count_nonzero(tr.u[err] != 0))
        if self.u_max > 0:
            self.over_limit += int(np.count_nonzero(np.abs(tr.u) > self.u_max))
        W = quantities["W"]
        if self.last is not None and self.last[0]:
            self.moved += int(np.any(W[0] != self.last[1]))
        e = np.flatnonzero(err[:-1])  # error samples with a next row in this chunk
        self.moved += int(np.count_nonzero(np.any(W[e + 1] != W[e], axis=1)))
        self.last = (bool(err[-1]), W[-1].copy())

    def result(self, build, steps: int, x_end, timing: Timing) -> BuildSoak:
        if self.open_len:  # still in a fault at the end: counted, not recovered
            self._close(np.array([self.open_start]), np.array([self.open_len]), np.zeros(1))
        order = sorted(self.names, key=lambda c: (c < 0, abs(c)))  # OK, SATURATED, ERR_...
        statuses = {self.names[c]: int(self.codes.get(c, 0)) for c in order}
        statuses |= {str(c): int(k) for c, k in self.codes.items() if c not in self.names}
        nf = self.first_nonfinite
        return BuildSoak(
            role=build.role,
            prefix=build.prefix,
            real=build.real,
            barrier=build.barrier,
            steps=steps,
            statuses=statuses,
            episodes=Episodes(
                count=self.episodes,
                recovered=self.recovered,
                open_at_end=bool(self.open_len),
                longest=self.longest,
                longest_start=self.longest_start,
                first_start=self.first_start,
                first_status=self.first_status,
                lengths=dict(zip(BIN_NAMES, self.lengths.tolist(), strict=True)),
            ),
            ratio_x=tuple(float(v) for v in self.xmax / self.kc),
            ratio_z=tuple(float(v) for v in self.zmax / self.kb),
            weights=tuple(
                Weights(float(a), float(b), float(c))
                for a, b, c in zip(self.wmin, self.wmax, self.wnorm, strict=True)
            ),
            nonfinite=NonFinite(**self.nonfinite, first=nf and nf[0], first_what=nf and nf[1]),
            contract=Contract(self.u_on_error, self.over_limit, self.moved),
            x_end=tuple(float(v) for v in x_end),
            timing=timing,
        )


def soak(
    ffi,
    lib,
    cfg,
    role: str,
    steps: int,
    std,
    seed: int,
    *,
    chunk: int = CHUNK,
    x0=None,
    progress=None,
) -> BuildSoak:
    """``steps`` samples of the C closed loop of the build playing ``role``, in chunks.

    Parameters
    ----------
    ffi, lib
        The extension of ``verify.build.build`` for the config's generated/.
    cfg : Config or ChainConfig
        The scenario: plant, controller, reference, x(0), implementation model.
    role : str
        ``log``, ``f32`` or ``quadratic``.
    steps : int
        Samples (controller steps) in all.
    std : sequence (n,)
        Std of the Gaussian noise on each measured state [SI units]; all 0: none.
    seed : int
        Of ``numpy.random.default_rng``, drawn (chunk, n) at a time: the same sequence for any
        chunk size.
    chunk : int
        Samples per simulator call (bounds the memory: about 8 (log width + n) bytes each).
    x0 : array (n,), optional
        Initial plant state; default the config's.
    progress : callable(done, steps, tally, elapsed), optional
        Called after each chunk.
    """
    if steps < 1 or chunk < 1:
        raise ValueError(f"steps = {steps!r}, chunk = {chunk!r}: each must be >= 1")
    m = host_build.manifest_of(lib)
    build = m.build(role)
    states = m.sizes["n"]
    std = np.asarray(std, dtype=float)
    if std.shape != (states,) or not (np.all(np.isfinite(std)) and np.all(std >= 0)):
        raise ValueError(f"noise std {std.tolist()}: must be {states} finite values >= 0")
    Ts = cfg.controller.Ts
    names = simulate.status_names(lib, build.prefix)
    u_max = float(cfg.controller.u_max)
    if build.real == "float":  # the float build clips to u_max rounded to float
        u_max = max(u_max, float(np.float32(u_max)))
    tally = _Tally(cfg, names, states, m.networks, u_max)
    # the model without the config's own noise: the soak's noise is passed sample by sample
    im = dataclasses.replace(cfg.implementation, noise_std=tuple(0.0 for _ in range(states)))
    rng = np.random.default_rng(seed)
    c = simulate.new_controller(ffi, lib, cfg, role)
    x = np.array(cfg.initial.x if x0 is None else x0, dtype=float)
    u_held, k0, sim = 0.0, 0, 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    while k0 < steps:
        n = min(chunk, steps - k0)
        noise = rng.standard_normal((n, states)) * std if np.any(std) else None
        s0 = time.perf_counter()
        tr = simulate.closed_loop(
            ffi,
            lib,
            cfg,
            barrier=role,
            duration=n * Ts,
            controller=c,
            x0=x,
            start=k0,
            implementation=im,
            noise=noise,
            u_held=u_held,
        )
        sim += time.perf_counter() - s0
        tally.add(tr, k0)
        x, u_held, k0 = tr.x_end, tr.u_held, k0 + n
        del tr, noise
        if progress is not None:
            progress(k0, steps, tally, time.perf_counter() - t0)
    timing = Timing(time.perf_counter() - t0, time.process_time() - c0, sim)
    return tally.result(build, steps, x, timing)


def printer(role: str, Ts: float, every: int = PROGRESS):
    """A progress callback for :func:`soak` that prints a line on stderr every 1/every of the
    run (and at its end)."""
    shown = [0]

    def progress(done: int, steps: int, tally: _Tally, elapsed: float) -> None:
        step = done * every // steps
        if step == shown[0] and done < steps:
            return
        shown[0] = step
        errors = sum(k for c, k in tally.codes.items() if c < 0)
        eta = elapsed / done * (steps - done)
        print(
            f"[soak {role}] {done / steps:4.0%} {done:,}/{steps:,} samples"
            f" ({done * Ts:,.0f} s simulated), {elapsed:.0f} s, ETA {eta:.0f} s;"
            f" {errors:,} error samples, {tally.episodes + bool(tally.open_len):,} episodes",
            file=sys.stderr,
            flush=True,
        )

    return progress


@dataclass(frozen=True)
class Task:
    """One build's soak, for a worker process."""

    config: str
    generated: str
    cache: str
    role: str
    steps: int
    std: tuple[float, ...]
    seed: int
    chunk: int


def run_task(task: Task) -> BuildSoak:
    """:func:`soak` of one task (in a worker: loads the extension the parent built)."""
    cfg = campaign_runs.config_of(task.config)
    ffi, lib = host_build.shared(task.generated, task.cache)
    return soak(
        ffi,
        lib,
        cfg,
        task.role,
        task.steps,
        task.std,
        task.seed,
        chunk=task.chunk,
        progress=printer(task.role, cfg.controller.Ts),
    )


# ---------------------------------------------------------------------------------------------
# The report


def _g(v: float | None, digits: int = 4) -> str:
    return "none" if v is None else f"{v:.{digits}g}"


def _sample(k: int | None, Ts: float) -> str:
    return "none" if k is None else f"sample {k:,} (t = {k * Ts:.6g} s)"


def command(path: str, steps: int, seed: int, fraction: float | None, roles) -> str:
    """The command that reproduces the figures (the chunk size does not change them)."""
    parts = [f"python -m verify.soak --config {path} --steps {steps} --seed {seed}"]
    if fraction is not None:
        parts.append(f"--noise {fraction:g}")
    if tuple(roles) != simulate.BUILDS:
        parts.append("--builds " + " ".join(roles))
    return " ".join(parts)


def markdown(cfg, path: str, results: list[BuildSoak], premises: dict, machine: dict) -> str:
    """soak.md: the premises, then one column per build."""
    Ts, steps = cfg.controller.Ts, results[0].steps
    im, n = cfg.implementation, len(cfg.kc)
    sub = cfg.simulation.substeps
    std, source = premises["noise_std"], premises["noise_source"]
    res = ", ".join(
        f"x{i + 1}: {q:.3g}" + (f" ({im.encoder_counts} counts/rev)" if i == 0 else "")
        for i, q in enumerate(im.resolution)
        if q > 0
    )
    chain = isinstance(cfg, ChainConfig)
    safe = "u = 0" + (f" ({cfg.chain.safe_input})" if chain and cfg.chain.safe_input else "")
    if not chain:
        safe += " (valve centred: no flow, the actuator holds)"
    dirty = [r.role for r in results if not r.clean]
    lines = [
        f"# Soak: {steps:,} closed-loop samples per build",
        "",
        f"Written by `{premises['command']}` (`make soak` into build/soak/, `make docs-measured`"
        " into docs/; every figure and the timings also in `soak.json`, build/soak/). Each"
        f" build of {cfg.name}'s controller runs {steps:,} samples ({steps * Ts:,.6g} s"
        " simulated) in the C closed loop (`verify/csrc/ehs_sim_impl.h`) with sensor noise, in"
        " chunks that continue one another exactly (the figures are the same bit for bit for"
        " any chunk size: `tests/test_soak.py`).",
        "",
        "**"
        + (
            "No non-finite value and no broken contract in any build."
            if not dirty
            else f"A non-finite value or a broken contract in: {', '.join(dirty)}."
        )
        + "**",
        "",
        "## Premises",
        "",
        "| premise | value |",
        "|---|---|",
        f"| config | `{path}` ({cfg.name}) |",
        f"| generated C | `{premises['generated']}`, sha256 of its headers and sources"
        f" {premises['c_sha256']} |",
        f"| samples per build | {steps:,}: {steps * Ts:,.6g} s at Ts = {Ts * 1e3:g} ms |",
        f"| plant | the config's true plant, RK4 with {sub} substeps per sample"
        f" ({Ts / sub * 1e6:.3g} us each); x(0) = {list(cfg.initial.x)}, the config's initial"
        " weights |",
        "| reference | the config's periodic reference, the generated `ehs_reference(t)` |",
        f"| delay | {im.delay:g} Ts: u_k reaches the plant at t_k + {im.delay:g} Ts |",
        f"| quantisation | {res or 'none'}; other states exact |",
        "| noise | Gaussian, added to the state the controller is given (not the plant's),"
        f" before quantisation; std {', '.join(f'x{i + 1}: {s:.3g}' for i, s in enumerate(std))}"
        f" (SI): {source} |",
        f"| seed | `numpy.random.default_rng({premises['seed']})`, drawn chunk by chunk; the"
        " same sequence for every build |",
        f"| chunk | {premises['chunk']:,} samples per simulator call (no effect on the figures) |",
        f"| after a fault | the simulator applies the step's safe output {safe} after the delay"
        " like any u; the step leaves the weights untouched; nothing is reset: the same"
        " instance is stepped at the next sample. An episode (a maximal run of error samples)"
        " has recovered when an OK or SATURATED sample follows it |",
        "| simulated, not proven | one noise realisation on one trajectory of the nominal plant:"
        " the figures say what this run did, nothing beyond it. Not covered: plant mismatch,"
        " disturbances beyond the config's, timing jitter, other initial states or references"
        " (the Monte Carlo campaign draws those, over short runs); the proven statements are"
        " verification.md's (boxes named there) |",
        "",
        "## Figures",
        "",
        "| | " + " | ".join(f"{r.role} ({ROLE_NAMES.get(r.role, r.role)})" for r in results) + " |",
        "|---|" + "---:|" * len(results),
    ]

    def row(name: str, cells) -> None:
        lines.append(f"| {name} | " + " | ".join(cells) + " |")

    row("prefix, real", (f"`{r.prefix}`, {r.real}" for r in results))
    row("samples", (f"{r.steps:,}" for r in results))
    for name in results[0].statuses:
        row(f"status {name}", (f"{r.statuses.get(name, 0):,}" for r in results))
    row("fault episodes", (f"{r.episodes.count:,}" for r in results))
    row(
        "recovered",
        (
            f"{r.episodes.recovered:,}"
            + (" (the last still open)" if r.episodes.open_at_end else "")
            for r in results
        ),
    )
    row(
        "first fault",
        (
            "none"
            if r.episodes.first_start is None
            else f"{_sample(r.episodes.first_start, Ts)}, {r.episodes.first_status}"
            for r in results
        ),
    )
    row(
        "longest episode",
        (
            f"{r.episodes.longest:,} samples ({r.episodes.longest * Ts:.3g} s) from"
            f" {_sample(r.episodes.longest_start, Ts)}"
            if r.episodes.count
            else "none"
            for r in results
        ),
    )
    row(
        "episodes by length " + " / ".join(BIN_NAMES) + " samples",
        (" / ".join(f"{v:,}" for v in r.episodes.lengths.values()) for r in results),
    )
    for i in range(n):
        row(f"max abs(x{i + 1})/kc{i + 1}", (_g(r.ratio_x[i]) for r in results))
    for i in range(n):
        row(f"max abs(z{i + 1})/kb{i + 1}", (_g(r.ratio_z[i]) for r in results))
    for j in range(len(results[0].weights)):
        row(
            f"W{j + 1} min, max",
            (f"{_g(r.weights[j].min)}, {_g(r.weights[j].max)}" for r in results),
        )
        row(f"max norm of W{j + 1}", (_g(r.weights[j].norm_max) for r in results))
    row(
        "non-finite rows u / z / x / W",
        (f"{r.nonfinite.u} / {r.nonfinite.z} / {r.nonfinite.x} / {r.nonfinite.W}" for r in results),
    )
    row(
        "first non-finite",
        (
            "none"
            if r.nonfinite.first is None
            else f"{_sample(r.nonfinite.first, Ts)}: {r.nonfinite.first_what}"
            for r in results
        ),
    )
    row("error samples with u != 0", (f"{r.contract.u_on_error}" for r in results))
    row(
        f"samples with abs(u) > u_max = {cfg.controller.u_max:g}",
        (f"{r.contract.over_limit}" if cfg.controller.u_max > 0 else "no limit" for r in results),
    )
    row(
        "error samples that moved the weights",
        (f"{r.contract.weights_moved_on_error}" for r in results),
    )
    row("x after the last sample", (", ".join(_g(v) for v in r.x_end) for r in results))
    lines += [
        "",
        "max abs(x_i)/kc_i is over every RK4 step, between samples too, and over the whole run,"
        " fault episodes included; max abs(z_i)/kb_i over the samples (on an error sample z"
        " holds the errors as far as the step computed them, 0 beyond). The weights are those"
        " before each step. The three contract rows (u = 0 on error, abs(u) <= u_max, weights"
        " untouched by an error) and the non-finite rows must be 0; the command exits 1"
        " otherwise.",
        "",
        "## Timings",
        "",
        f"On {machine['machine']} with {machine['cpus']} CPUs, {machine['workers']}: a snapshot of"
        " this machine (shared, so the wall time varies), not a figure of the controller.",
        "",
        "| | " + " | ".join(r.role for r in results) + " |",
        "|---|" + "---:|" * len(results),
    ]
    row("wall time [s]", (f"{r.timing.wall_s:.1f}" for r in results))
    row("CPU time [s]", (f"{r.timing.cpu_s:.1f}" for r in results))
    row("ns per sample, wall / CPU", (
        "{wall_s:.0f} / {cpu_s:.0f}".format(**r.timing.per_sample(r.steps)) for r in results
    ))  # fmt: skip
    row(
        "of which in closed_loop [ns per sample]",
        (f"{r.timing.per_sample(r.steps)['sim_s']:.0f}" for r in results),
    )
    lines += ["", f"Wall time of the whole soak: {machine['wall_time_s']:.0f} s.", ""]
    return "\n".join(lines)


def c_digest(generated: Path, m) -> str:
    """sha256 of the generated C the soak ran (the manifest's headers and sources, in its
    order), 16 hex digits: which C the figures are of."""
    h = hashlib.sha256()
    for name in (*m.headers, *m.sources):
        h.update(name.encode() + b"\0" + (generated / name).read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _steps(text: str) -> int:
    """--steps: an integer >= 1, also written as 1e8."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 1 and v.is_integer()):
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer >= 1 (1e8 is one)")
    return int(v)


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("python -m verify.soak", __doc__)
    cli.scenario_options(ap)
    ap.add_argument("--steps", type=_steps, default=100_000_000, help="samples per build")
    ap.add_argument(
        "--seed", type=int, default=None, help="of the noise; None: the config's [implementation]"
    )
    ap.add_argument(
        "--noise",
        type=cli.nonnegative,
        default=None,
        metavar="FRACTION",
        help="noise std on x_i = FRACTION kc_i, in place of the config's noise_std; None: the"
        f" config's, or {DEFAULT_NOISE:g} if it has none",
    )
    ap.add_argument(
        "--builds", nargs="+", choices=simulate.BUILDS, default=list(simulate.BUILDS),
        help="the builds to soak, by role",
    )  # fmt: skip
    ap.add_argument("--chunk", type=cli.count, default=CHUNK, help="samples per simulator call")
    ap.add_argument(
        "--workers",
        type=cli.count,
        default=min(len(simulate.BUILDS), os.cpu_count() or 1),
        help="processes, one build each (1: in this process)",
    )
    ap.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path("build/soak"),
        help="folder of soak.md (`make docs-measured`: docs)",
    )
    ap.add_argument(
        "--data",
        type=Path,
        metavar="DIR",
        default=Path("build/soak"),
        help="folder of soak.json (every figure, timings, machine)",
    )
    args = ap.parse_args(argv)
    cfg, _ = cli.load(args.config, args.generated)
    roles = list(dict.fromkeys(args.builds))
    seed = cfg.implementation.seed if args.seed is None else args.seed
    std, source = noise_std(cfg, args.noise)
    generated = args.generated.resolve()
    cache = host_build.default_cache()
    try:
        _, lib = host_build.build(generated, cache)  # once, before any worker loads it
    except host_build.BuildError as e:
        raise cli.fail(str(e)) from None
    cli.output_folders(args.out, args.data)
    path = campaign_runs.shown(str(args.config))
    cmd = command(path, args.steps, seed, args.noise, roles)
    print(
        f"[soak] {cmd}: {len(roles)} build(s) x {args.steps:,} samples, noise std"
        f" {', '.join(f'{s:.3g}' for s in std)} ({source}), seed {seed}",
        file=sys.stderr,
    )
    tasks = [
        Task(str(args.config.resolve()), str(generated), str(cache), r, args.steps, std, seed,
             args.chunk)
        for r in roles
    ]  # fmt: skip
    workers = min(args.workers, len(tasks))
    t0 = time.perf_counter()
    if workers == 1:
        results = [run_task(t) for t in tasks]
        how = "the builds one after another in one process"
    else:
        with cf.ProcessPoolExecutor(workers) as ex:
            results = list(ex.map(run_task, tasks))
        how = f"the builds in {workers} processes at once"
    wall = time.perf_counter() - t0
    premises = {
        "config": path,
        "generated": campaign_runs.shown(str(generated)),
        "steps": args.steps,
        "Ts": cfg.controller.Ts,
        "substeps": cfg.simulation.substeps,
        "delay": cfg.implementation.delay,
        "resolution": list(cfg.implementation.resolution),
        "noise_std": list(std),
        "noise_source": source,
        "seed": seed,
        "chunk": args.chunk,
        "c_sha256": c_digest(generated, host_build.manifest_of(lib)),
        "command": cmd,
    }
    machine = {
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "workers": how,
        "wall_time_s": wall,
    }
    (args.out / "soak.md").write_text(markdown(cfg, path, results, premises, machine))
    data = {
        "premises": premises,
        "machine": machine,
        "builds": [dataclasses.asdict(r) for r in results],
    }
    (args.data / "soak.json").write_text(json.dumps(data, indent=1) + "\n")
    for r in results:
        e = r.episodes
        print(
            f"[soak {r.role}] {sum(v for k, v in r.statuses.items() if k.startswith('ERR')):,}"
            f" error samples in {e.count:,} episodes, {e.recovered:,} recovered;"
            f" non-finite rows {r.nonfinite.u + r.nonfinite.z + r.nonfinite.x + r.nonfinite.W};"
            f" {r.timing.wall_s:.0f} s",
            file=sys.stderr,
        )
    print(f"wrote {args.out / 'soak.md'}, {args.data / 'soak.json'}; {wall:.0f} s", file=sys.stderr)
    return 0 if all(r.clean for r in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
