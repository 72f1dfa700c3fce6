"""``python -m verify.fuzz`` (``make fuzz``): libFuzzer over the generated C runtime.

The target (``verify/csrc/fuzz/fuzz_ctrl.c``) decodes each input into a sequence of calls
(init with the defaults or perturbed, invalid parameters, reset, law at the instance's or at
given weights, step, NULL arguments) over two instances of the double or the float build,
under AddressSanitizer and UndefinedBehaviorSanitizer, and checks after every call the
documented contract against an oracle: a shadow of each instance (ready, parameters, weights)
and the runtime's rules re-implemented around the build's own kernel, which the target
#includes with the build's source; any difference traps (its header comment lists the rules).
The target is written against ``ehs_binding.h`` (sizes, networks, the parameters' rules), so
it builds for any config: ``--config configs/dc_motor.toml`` fuzzes generated/dc_motor/. Runs
start from the committed corpus (``verify/data/fuzz/<build>/`` for the EHS's configs,
``verify/data/fuzz/<chain name>/<build>/`` for a chain config's: an input's bytes mean other
fields for other sizes), copied, so a run never changes the repository; ``--update-corpus``
merges what a run found back into it, minimised. Coverage of the generated source by the
corpus is measured with clang's source-based coverage (llvm-profdata, llvm-cov).
"""

from __future__ import annotations

import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from codegen import cprint, manifest
from codegen.chain_config import ChainConfig
from verify import binding, cli
from verify.cross import BUILDS, FIRMWARE_SRC, firmware_build, tool

FUZZ_SRC = Path(__file__).with_name("csrc") / "fuzz" / "fuzz_ctrl.c"
CORPUS = Path(__file__).with_name("data") / "fuzz"


def corpus_of(cfg, build_name: str) -> Path:
    """The committed corpus of a config's build: the EHS's (any EHS config: the same input
    layout) or the chain's own, ``CORPUS/<chain name>/<build>`` (absent until
    ``--update-corpus`` writes it; a run then starts empty)."""
    if isinstance(cfg, ChainConfig):
        return CORPUS / cfg.chain.name / build_name
    return CORPUS / build_name


class FuzzFailure(RuntimeError):
    """The fuzzer found an input that breaks a property; the message has its report."""


def domain_fault(generated: Path, build_name: str) -> str | None:
    """The build's domain fault (``ERR_PRESSURE`` for the EHS), or None: the return code -4
    the header declares, if any (codegen.runtime_text: a chain's domain fault is always -4)."""
    entry = firmware_build(generated, build_name)[0]
    text = (generated / entry.header).read_text()
    found = re.search(rf"\b{re.escape(entry.prefix.upper())}(ERR_\w+) = -4,", text)
    return found.group(1) if found else None


def domain_oracle(cfg, generated: Path, build_name: str) -> str | None:
    """C for the oracle's model of the build's domain check, or None for a chain without one:
    ``domain_holds(p, x)``, the condition of the config's chain (``[domain] condition``; the
    EHS's ``abs(x3) * J_by_Dm < Ps``, codegen/chains/ehs.toml) over the states x and the
    kernel constants it reads, each recomputed from the parameters p by its formula (as init
    computes c->k, in the build's real type), and ``FUZZ_DOMAIN_FAULT``, its code's name.
    Taken from the config, not from the generated source, so that a changed check in the
    source (a threshold, a comparison) differs from the oracle; the fault's name is checked
    against the code -4 the header declares. ValueError if the two disagree."""
    from codegen import design, parameters

    dom = design.of(cfg).chain.domain
    declared = domain_fault(generated, build_name)
    if dom is None or declared is None:
        if dom is not None or declared is not None:
            raise ValueError(
                f"{generated}: the config's chain has "
                + (f"the domain fault ERR_{dom.fault}" if dom else "no domain condition")
                + f" but the {build_name} build's header declares "
                + (f"{declared} = -4" if declared else "no domain fault")
            )
        return None
    if declared != f"ERR_{dom.fault}":
        raise ValueError(
            f"{generated}: the {build_name} build's header declares {declared} = -4, the"
            f" config's chain ERR_{dom.fault}"
        )
    entry = firmware_build(generated, build_name)[0]
    real = cprint.FLOAT if entry.real == "float" else cprint.DOUBLE
    ch = design.of(cfg).chain
    states = {f"x{i + 1}": i for i in range(ch.n)}
    formulas = {k.name: k.formula for k in parameters.kernel(ch)}
    used = sorted(dom.condition.names - set(states))
    lines = [
        f"/* The domain condition of the config's chain, {dom.condition.text} (its",
        " * [domain]), for verify/csrc/fuzz/fuzz_ctrl.c: written by verify/fuzz.py. */",
        f"#define FUZZ_DOMAIN_FAULT ERR_{dom.fault}",
        f"#define FUZZ_DOMAIN_CONDITION {json.dumps(dom.condition.text)}",
        "static int domain_holds(const params_t *p, const ctrl_real *x)",
        "{",
        *(
            f"    const ctrl_real k_{n} = {parameters.c_expression(formulas[n], real.literal)};"
            for n in used
        ),
        "    (void)p;",
        "    (void)x;",
        "    return "
        + dom.condition.c_text(
            lambda n: f"x[{states[n]}]" if n in states else f"k_{n}", real.call, real.literal
        )
        + ";",
        "}",
        "",
    ]
    return "\n".join(lines)


def build(generated: Path, out: Path, build_name: str, cfg, coverage: bool = False) -> Path:
    """Compile the fuzz target for one build of ``cfg``'s C in ``generated``: sanitized, or
    instrumented for coverage. The target #includes the build's source (its oracle calls the
    static kernel) and the oracle's domain condition (:func:`domain_oracle`), compiled with
    -ffp-contract=off so that the oracle's arithmetic matches the runtime's bit for bit."""
    entry, defines = firmware_build(generated, build_name)
    clang = tool("clang", "clang and libclang-rt-14-dev")
    flags = (
        ["-O0", "-fsanitize=fuzzer", "-fprofile-instr-generate", "-fcoverage-mapping"]
        if coverage
        else ["-O1", "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all"]
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    domain = domain_oracle(cfg, generated, build_name)
    if domain is not None:
        oracle = out.parent / f"{out.name}-domain.h"
        oracle.write_text(domain)
        defines = (*defines, f'-DFUZZ_DOMAIN_SOURCE="{oracle.resolve()}"')
    defines = (*defines, f'-DFUZZ_RUNTIME_SOURCE="{entry.source}"')
    cmd = [
        clang, "-std=c99", "-g", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", *flags,
        *defines, "-I", str(generated), "-I", str(binding.include_dir(generated, out.parent)),
        "-I", str(FIRMWARE_SRC), str(FUZZ_SRC),
        str(generated / manifest.load(generated).plant["source"]), "-lm", "-o", str(out),
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"building the fuzz target failed ({' '.join(cmd)}):\n{proc.stderr}")
    return out


@dataclass(frozen=True)
class FuzzRun:
    build: str
    seconds: float
    executions: int
    edges: int  # libFuzzer's "cov": instrumented edges reached (target, runtime and libm)
    features: int  # libFuzzer's "ft"
    corpus_in: int  # committed inputs the run started from
    corpus_out: int  # inputs after the run


_STAT = re.compile(r"stat::number_of_executed_units:\s*(\d+)")
_COV = re.compile(r"cov: (\d+) ft: (\d+)")


RSS_HEADROOM_MB = 1024  # what a fuzzing run may use beyond its inherited peak


def run(
    exe: Path, build_name: str, seconds: float, work: Path, corpus: Path | None = None
) -> FuzzRun:
    """Fuzz for ``seconds`` from a copy of the corpus; raises FuzzFailure on a finding."""
    corpus = CORPUS / build_name if corpus is None else corpus
    live = work / f"corpus-{build_name}"
    if live.exists():
        shutil.rmtree(live)
    shutil.copytree(corpus, live) if corpus.is_dir() else live.mkdir(parents=True)
    start = len(list(live.iterdir()))
    # Linux carries a process's peak RSS across fork and exec, and libFuzzer reads that peak:
    # launched from a large Python process it would start "out of memory". So the RSS limit
    # sits RSS_HEADROOM_MB above what this process has used; one allocation stays capped.
    inherited = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024  # KiB -> MiB
    cmd = [
        str(exe), f"-max_total_time={max(1, round(seconds))}", "-print_final_stats=1",
        f"-artifact_prefix={work}/", "-timeout=10",
        f"-rss_limit_mb={inherited + RSS_HEADROOM_MB}", f"-malloc_limit_mb={RSS_HEADROOM_MB}",
        str(live),
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FuzzFailure(
            f"{build_name}: libFuzzer exited {proc.returncode}:\n{proc.stderr[-4000:]}"
        )
    execs = _STAT.search(proc.stderr)
    cov = _COV.findall(proc.stderr)
    return FuzzRun(
        build_name,
        seconds,
        int(execs.group(1)) if execs else 0,
        int(cov[-1][0]) if cov else 0,
        int(cov[-1][1]) if cov else 0,
        start,
        len(list(live.iterdir())),
    )


def time_to_find(
    exe: Path, seconds: float, work: Path, corpus: Path | None, seed: int = 1
) -> float | None:
    """Wall time [s] until the fuzzer reports a finding, from a copy of ``corpus`` (None: an
    empty corpus; the time includes replaying the copy), or None if it found nothing within
    ``seconds``. ``seed`` is libFuzzer's, so a measurement can be repeated."""
    live = work / "corpus-ttf"
    if live.exists():
        shutil.rmtree(live)
    shutil.copytree(corpus, live) if corpus is not None else live.mkdir(parents=True)
    inherited = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
    cmd = [
        str(exe), f"-max_total_time={max(1, round(seconds))}", f"-seed={seed}",
        f"-artifact_prefix={work}/", "-timeout=10",
        f"-rss_limit_mb={inherited + RSS_HEADROOM_MB}", f"-malloc_limit_mb={RSS_HEADROOM_MB}",
        str(live),
    ]  # fmt: skip
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    elapsed = time.monotonic() - start
    return elapsed if proc.returncode != 0 else None


def replay(exe: Path, corpus: Path) -> subprocess.CompletedProcess:
    """Run every input of a corpus once (no mutation); a crash's input goes to a temporary
    folder, not the working directory."""
    with tempfile.TemporaryDirectory(prefix="ehs-fuzz-") as work:
        return subprocess.run([str(exe), "-runs=0", f"-artifact_prefix={work}/", str(corpus)],
                              capture_output=True, text=True, cwd=work)  # fmt: skip


def coverage(generated: Path, build_name: str, cfg, corpus: Path, work: Path) -> dict[str, float]:
    """Line, branch and function coverage [%] of the build's generated source by ``corpus``."""
    source = firmware_build(generated, build_name)[0].source
    exe = build(generated, work / f"fuzz-cov-{build_name}", build_name, cfg, coverage=True)
    raw, data = work / f"{build_name}.profraw", work / f"{build_name}.profdata"
    proc = subprocess.run(
        [str(exe), "-runs=0", f"-artifact_prefix={work}/", str(corpus)],
        capture_output=True,
        text=True,
        cwd=work,
        env={**os.environ, "LLVM_PROFILE_FILE": str(raw)},
    )
    if proc.returncode != 0:
        raise RuntimeError(f"coverage run failed:\n{proc.stderr[-2000:]}")
    profdata = tool("llvm-profdata", "llvm")
    subprocess.run([profdata, "merge", "-sparse", str(raw), "-o", str(data)], check=True)
    out = subprocess.run(
        [tool("llvm-cov", "llvm"), "export", "-summary-only", str(exe),
         f"-instr-profile={data}", str(generated / source)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    files = json.loads(out)["data"][0]["files"]
    (summary,) = [f["summary"] for f in files if f["filename"].endswith(source)]
    return {k: summary[k]["percent"] for k in ("lines", "branches", "functions")}


def update_corpus(exe: Path, build_name: str, found: Path, target: Path | None = None) -> int:
    """Merge ``found`` into the committed corpus ``target`` (default the EHS's of the build),
    keeping only inputs that add coverage: new edges, not new hit counts of an edge
    (``-use_counters=0``), which keeps the committed corpus to about a hundred inputs (with
    hit counts, a five-minute run's merge keeps about a thousand) for the same coverage of
    the runtime."""
    target = CORPUS / build_name if target is None else target
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as merged:
        subprocess.run([str(exe), "-merge=1", "-use_counters=0", merged, str(target), str(found)],
                       capture_output=True, check=True)  # fmt: skip
        for old in target.iterdir():
            old.unlink()
        for new in Path(merged).iterdir():
            shutil.copy(new, target / new.name)
    return len(list(target.iterdir()))


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("python -m verify.fuzz", __doc__)
    cli.scenario_options(ap)
    ap.add_argument("--seconds", type=cli.positive, default=60.0, help="of fuzzing per build")
    ap.add_argument(
        "--work",
        type=Path,
        metavar="DIR",
        default=Path("build/fuzz"),
        help="build folder: fuzzer binaries, the run's corpus, coverage",
    )
    ap.add_argument(
        "--update-corpus",
        action="store_true",
        help=f"merge what the run found into the config's committed corpus (under {CORPUS})",
    )
    args = ap.parse_args(argv)
    cfg, _ = cli.load(args.config, args.generated)
    cli.output_folders(args.work)
    work = args.work.resolve()
    status = 0
    for name in BUILDS:
        corpus = corpus_of(cfg, name)
        exe = build(args.generated.resolve(), work / f"fuzz-{name}", name, cfg)
        start = corpus if corpus.is_dir() else "an empty corpus (none committed)"
        print(f"{name}: fuzzing {args.seconds:g} s from {start} ...", flush=True)
        try:
            r = run(exe, name, args.seconds, work, corpus)
        except FuzzFailure as e:
            print(f"FAILED: {e}", file=sys.stderr)
            status = 1
            continue
        cov = coverage(args.generated.resolve(), name, cfg, work / f"corpus-{name}", work)
        print(
            f"{name}: {r.executions:,} executions, {r.edges} edges / {r.features} features, "
            f"corpus {r.corpus_in} -> {r.corpus_out}; the corpus after the run covers "
            f"{cov['lines']:.1f} % of lines, {cov['branches']:.1f} % of branches, "
            f"{cov['functions']:.0f} % of functions of"
            f" {firmware_build(args.generated, name)[0].source}"
        )
        if args.update_corpus:
            n = update_corpus(exe, name, work / f"corpus-{name}", corpus)
            print(f"{name}: committed corpus now {n} inputs ({corpus})")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
