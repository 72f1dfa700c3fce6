"""``python -m verify.mutants`` (``make mutants``): mutation testing of the generated C, the
runtime and the printed kernel, against the test suite and the fuzz target.

A mutant is one small, deliberate change to one build's source in a copy of a generated
folder: the nine semantic defects an adversarial review planted by hand (issue 14: NaN reported
as the domain fault, init accepting kb > kc, a barrier violation returned as OK, ...), further
comparison and constant changes of the runtime (the domain check's among them), and operator,
constant, index and comparison changes of the kernel printed from CasADi. Each is written
against the text the templates print (anchored by prefix, never by line number) and refuses
to apply if its anchor is not found exactly as many times as it expects, so a template change
cannot silently turn a mutant into the original.

:func:`catalogue` lists the mutants of a generated folder's build; :func:`apply` writes one
into a copy.

The command applies each mutant of the config's generated folder (default: the double build,
``--roles log``) to a copy, compiles it strictly (``gcc -std=c99 -pedantic -Wall -Wextra
-Werror -c``; a mutant that does not compile is an error of the run, not a kill) and runs

- the test suite against the copy: ``pytest -x -m "not slow and not drift and ..."`` (the
  markers of ``make test-fast`` plus ``drift``, the checks that fail on any byte change of
  generated/), with ``EHS_TEST_GENERATED`` naming the copy (tests/conftest.py), the files most
  likely to kill first; killed means pytest's exit status 1 (a test failed or errored), any
  other status but 0 is an error of the run;
- the fuzz target (``verify/csrc/fuzz/fuzz_ctrl.c``, :mod:`verify.fuzz`) of the mutated build
  for ``--fuzz-seconds`` from the committed corpus; killed means a finding.

The suite tests configs/paper.toml's C only: for another config (``--config
configs/dc_motor.toml``) only the fuzz target runs. The intact copy runs first through both
(the baseline: it must survive, or every kill is void); ``--jobs`` runs (default 2) go in
parallel. Writes ``mutants.md`` into ``--out`` (``make mutants``: build/mutants; ``make
docs-measured``: docs) and ``mutants.json`` (every run, its log's tail, the timings) into
``--data`` (build/mutants), the runs' work folders under ``--data``/work. A mutant that
neither tool kills is a survivor: it carries the reason it is equivalent
(:attr:`Mutant.equivalent`), or it fails the command. Exit status 0 if every mutant is killed
or justified as equivalent; 1 if one survived unjustified, a justified one was killed anyway,
the baseline was killed, or a run erred; 2 for bad usage. ``--quick`` is CI's subset: a few
mutants of every class, only the fastest killing test files, a short fuzz.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from codegen import manifest

# Mutant classes, in the order reports list them.
DEFECT = "planted defect"  # the nine semantic defects of issue 14
RUNTIME = "runtime"  # comparisons, constants and statements of the runtime around the kernel
OPERATOR = "kernel operator"  # + - * / swapped in a kernel statement
CONSTANT = "kernel constant"  # a literal or an input index of the kernel changed
COMPARISON = "kernel comparison"  # a comparison of the kernel changed (<= to <, == to !=, ...)
CLASSES = (DEFECT, RUNTIME, OPERATOR, CONSTANT, COMPARISON)


@dataclass(frozen=True)
class Mutant:
    name: str  # unique, a short slug
    kind: str  # one of CLASSES
    what: str  # the change, in words
    role: str  # the build whose source it changes (manifest role: log, f32, quadratic)
    change: Callable[[str], str]  # source text -> mutated text; ValueError if the anchor is off
    # why no test or input can tell it from the original (the runner reports it, and fails if
    # such a mutant is killed after all); None: it must be killed
    equivalent: str | None = None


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
    """The runtime's mutants for the build with lower-case prefix ``p`` (the manifest's)."""
    P = p.upper()
    domain = f"{P}ERR_PRESSURE" if has_domain else f"{P}ERR_STATE"
    fabs = "fabsf" if zero.endswith("f") else "fabs"
    half = "5.0e-01f" if zero.endswith("f") else "0.5"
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
        (RUNTIME, "barrier-margin-sign", "the rounding margin widens the barrier check",
         _sub(r"(limit = c->p\.kb\[i\]) - (\(\w+barrier_margin\[i\] \* amplification\))",
              r"\1 + \2")),
        (RUNTIME, "barrier-margin-ungrown", "the margin grows with G_i, not G_i squared",
         _replace("amplification = amplification * (gain * gain);",
                  "amplification = amplification * gain;")),
    ]  # fmt: skip
    if has_domain:  # the domain check the template prints from ${domain_check}
        check = rf"(    if \(!\(.*) < (\S[^\n]*)\)\) \{{(\n\s*return {re.escape(domain)};)"
        m += [
            (RUNTIME, "domain-threshold-halved",
             "the domain check's threshold halved (the EHS: |J x3 / Dm| < Ps / 2)",
             _sub(check, rf"\1 < (\2 * {half}))) {{\3")),
            (RUNTIME, "domain-check-inclusive",
             "the domain boundary counts as inside (the EHS: |J x3 / Dm| = Ps accepted)",
             _sub(check, r"\1 <= \2)) {\3")),
        ]  # fmt: skip
    return [Mutant(name, kind, what, role, change) for kind, name, what, change in m]


# Survivors that are equivalent mutants, with the reason.
EQUIVALENT: dict[str, str] = {}

# The EHS's (a build with the ERR_PRESSURE domain check): the first comparison of its kernel is
# sign(u) of the last gain g(x3, u) = g0 sqrt(Ps - sign_u J_by_Dm x3), decided on the numerator.
_SIGN_U_BOUNDARY = (
    "`0 <= v` (v the numerator of u = v / d, d = g0 sqrt(Ps - sign_u J_by_Dm x3); the result"
    " feeds sign_u only: +1 if 0 <= v, else -1) and `0 < v` differ only at v = +0 or -0 (a NaN"
    " or infinite v compares alike), where sign_u is -1 instead of +1. u = v / d is then a zero"
    " with v's sign in both: d > 0 in both, since the runtime's domain check has proved"
    " fl(|x3| J_by_Dm) < Ps, the radicand subtracts the same magnitude fl(J_by_Dm x3), so"
    " Ps -+ that is > 0 and its sqrt > 0, and g0 > 0 (init) with 0 / +inf = 0 if the product"
    " overflows. z and dW do not read sign_u, the runtime tests u only (finite, |u| > u_max)."
    " The one difference left: d rounding to 0 in exactly one of the two (0 / 0 = NaN,"
    " ERR_NUMERIC instead of OK) at an input whose v is exactly 0, which needs g0 sqrt(Ps -+"
    " fl(J_by_Dm x3)) to underflow (below 2^-1075 in double, 2^-150 in float): with the"
    " config's parameters impossible, as the smallest positive radicand, half an ulp of Ps"
    " (Ps - t is exact for t >= Ps / 2 and a multiple of ulp(t)), gives d >= 83.8 sqrt(9.3e-10)"
    " = 2.6e-3 in double (83.8 sqrt(0.5) = 59 in float); reachable only with run-time"
    " parameters that make g0 or Ps subnormal-small."
    " Not killable by a test of the documented contract short of such parameters and an"
    " input with v = 0 exactly, which no test or fuzz input constructs."
)
EHS_EQUIVALENT: dict[str, str] = {
    "kernel-cmp-w25-0-lt-for-le": _SIGN_U_BOUNDARY,  # log and f32
    "kernel-cmp-w21-0-lt-for-le": _SIGN_U_BOUNDARY,  # quadratic
}


# The kernel statements the operator and constant mutants pick from: `wN = wA op wB;`.
_BINARY = re.compile(r"^(\s*w\d+ = w\d+) ([-+*/]) (w\d+;)$", re.M)
_RECIPROCAL = re.compile(r"^(\s*r\d+ = )(1\.0(?:e\+00)?f?)( / w\d+;)$", re.M)
_INPUT = re.compile(r"^(\s*w\d+ = )(x|yd|k)\[(\d+)\];$", re.M)
_SWAP = {"+": "-", "-": "+", "*": "+", "/": "*"}
OPERATOR_MUTANTS = 8  # kernel statements changed, evenly spread over the kernel
INPUT_MUTANTS = 4
# `wN = (wA op b) ? ... : ...;`, CasADi's printing of its comparison operations (the EHS: the
# sign of u in the last gain g(x3, u)); each relation gets its boundary moved and its direction
# turned, each equality test its negation
_COMPARE = re.compile(r"^(\s*w\d+ = \(w\d+ )(<=|<|>=|>|==|!=)( [^()\s]+\) \? [^;]+;)$", re.M)
_COMPARE_TO = {"<=": ("<", ">="), "<": ("<=", ">"), ">=": (">", "<="), ">": (">=", "<"),
               "==": ("!=",), "!=": ("==",)}  # fmt: skip
_OP_NAME = {"<=": "le", "<": "lt", ">=": "ge", ">": "gt", "==": "eq", "!=": "ne"}
COMPARISON_SITES = 6  # kernel comparisons changed at most, evenly spread over the kernel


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
    for site, m in enumerate(_spread(list(_COMPARE.finditer(kernel)), COMPARISON_SITES)):
        op, line = m.group(2), m.group(0).strip()
        for to in _COMPARE_TO[op]:
            new = f"{m.group(1)}{to}{m.group(3)}"
            tag = f"{line.split()[0]}-{site}-{_OP_NAME[to]}-for-{_OP_NAME[op]}"
            out.append(Mutant(f"kernel-cmp-{tag}",
                              COMPARISON, f"`{line}` with {to} for {op}", role,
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
        equivalent = {**EQUIVALENT, **(EHS_EQUIVALENT if has_domain else {})}
        out += [
            dataclasses.replace(x, equivalent=equivalent.get(x.name))
            for x in (*_runtime_mutants(role, b.prefix, zero, has_domain),
                      *_kernel_mutants(role, text))
        ]  # fmt: skip
    names = [x.name for x in out]
    if len(set(names)) != len(names):
        raise ValueError(f"mutant names must be unique: {sorted(names)}")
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


# ---------------------------------------------------------------------------------------------
# Running the mutants: against the test suite and the fuzz target.

REPO = Path(__file__).resolve().parents[1]
TESTS = REPO / "tests"
PAPER = REPO / "configs" / "paper.toml"
# The test files most likely to kill, run first (pytest runs files in the order given and -x
# stops at the first failure): the runtime's fault cases, then the kernel against CasADi.
FIRST_TESTS = ("test_faults.py", "test_kernel.py")
QUICK_TESTS = FIRST_TESTS  # --quick runs only these
NOT_SUITE = ("test_mutants.py",)  # runs mutants itself: not part of the suite a mutant faces
# make test-fast's selection (Makefile FAST) less the drift checks: tests/test_mutants.py
# checks that the two agree
MARKERS = (
    "not slow and not drift and not firmware and not qemu and not valgrind and not clang"
    " and not llvm_cov and not cppcheck and not clang_tidy and not sanitizers and not dask"
)
STRICT = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror")
FUZZ_SECONDS = 30.0  # of fuzzing per mutant (libFuzzer's -max_total_time), after the replay
QUICK_FUZZ_SECONDS = 5.0
TEST_TIMEOUT = 1800.0  # s per suite run: past it the run is an error, not a kill
LOG_TAIL = 3000  # characters of a run's output kept in mutants.json
# pytest killed by a signal: the compiled C crashed it (a kill), or something outside the run
# stopped it (retried once, then an error of the run)
CRASHED = {signal.SIGSEGV, signal.SIGABRT, signal.SIGFPE, signal.SIGBUS, signal.SIGILL}
STOPPED = {signal.SIGTERM, signal.SIGKILL, signal.SIGINT, signal.SIGHUP}
# --quick's mutants: per class, these by name where present, else the class's first
QUICK = {
    DEFECT: ("barrier-as-ok", "sign-of-u-flipped"),
    RUNTIME: ("barrier-check-inclusive",),
    OPERATOR: (),
    CONSTANT: (),
    COMPARISON: ("kernel-cmp-w25-0-ge-for-le",),
}
BASELINE = "(intact)"  # the unmutated copy, run first: it must survive
_FAILED = re.compile(r"^(FAILED|ERROR) (.+?)(?: - .*)?$", re.M)  # pytest's -ra summary lines


def fuzz_build_of(role: str) -> str | None:
    """The fuzz target's build name (verify.cross.BUILDS) of a manifest role; None if the
    target does not drive that build (the quadratic comparison)."""
    from verify.cross import BUILDS

    return next((name for name, (r, _) in BUILDS.items() if r == role), None)


def suite_files(quick: bool = False) -> list[Path]:
    """The test files a mutant faces, in order: :data:`FIRST_TESTS`, then the rest by name
    (``quick``: only :data:`QUICK_TESTS`)."""
    first = [TESTS / f for f in (QUICK_TESTS if quick else FIRST_TESTS)]
    if quick:
        return first
    rest = [
        p for p in sorted(TESTS.glob("test_*.py")) if p not in first and p.name not in NOT_SUITE
    ]
    return [*first, *rest]


def suite_stages(quick: bool = False) -> list[list[Path]]:
    """:func:`suite_files` in the pytest runs a mutant faces: the first files, then the rest."""
    files = suite_files(quick)
    first = len(QUICK_TESTS if quick else FIRST_TESTS)
    return [files[:first], files[first:]] if len(files) > first else [files]


def pytest_command(files: list[Path], basetemp: Path) -> list[str]:
    """The suite run of one mutant (its folder comes through ``EHS_TEST_GENERATED``)."""
    return [
        sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m", MARKERS,
        "--basetemp", str(basetemp), *map(str, files),
    ]  # fmt: skip


@dataclass(frozen=True)
class Verdict:
    """What one tool made of one mutant."""

    killed: bool | None  # None: not run, or the run erred
    seconds: float  # wall time of the run (the fuzzer's: to its finding, replay included)
    detail: str  # the first failing test, the fuzzer's finding, or what ran
    error: str | None = None  # why the run says nothing (a compile error, pytest's usage error)
    log: str = ""  # the tail of the run's output (the failure, the fuzzer's report)
    stage: int | None = None  # the suite's run (suite_stages) that killed or erred


NOT_RUN = Verdict(None, 0.0, "not run")


def compile_check(folder: Path, source: str, out: Path) -> str | None:
    """``gcc`` STRICT ``-c`` of one source of ``folder``: None, or the compiler's message."""
    cmd = ["gcc", *STRICT, "-c", str(folder / source), "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    return None if proc.returncode == 0 else f"{' '.join(cmd)}: {proc.stderr.strip()[-1500:]}"


def run_tests(
    folder: Path, stages: list[list[Path]], work: Path, timeout: float = TEST_TIMEOUT
) -> Verdict:
    """The suite against ``folder``, stage after stage (:func:`suite_stages`: a mutant the
    first files kill never waits for the rest to be collected): killed if a stage's pytest
    exits 1 (a test failed or errored), survived if every stage exits 0; any other exit is an
    error of the run. The logs go to ``work``/tests-<stage>.log."""
    work.mkdir(parents=True, exist_ok=True)
    env = {
        **os.environ,
        "EHS_TEST_GENERATED": str(folder),
        # one core per run: --jobs runs share the machine
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }
    t0 = time.perf_counter()
    summaries = []
    for k, files in enumerate(stages):
        cmd = pytest_command(files, work / "pytest")
        for attempt in (1, 2):  # once more if something outside the run stopped it
            left = timeout - (time.perf_counter() - t0)
            try:
                proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True,
                                      timeout=max(left, 1.0))  # fmt: skip
            except subprocess.TimeoutExpired:
                error = f"pytest ran past {timeout:g} s"
                return Verdict(None, time.perf_counter() - t0, "", error, stage=k)
            finally:
                shutil.rmtree(work / "pytest", ignore_errors=True)
            if -proc.returncode not in STOPPED or attempt == 2:
                break
        log = proc.stdout + proc.stderr
        if -proc.returncode in CRASHED:  # the C crashed the process: the mutant's doing
            name = signal.Signals(-proc.returncode).name
            tail = log[-LOG_TAIL:]
            return Verdict(True, time.perf_counter() - t0, f"(pytest died of {name})", log=tail,
                           stage=k)  # fmt: skip
        (work / f"tests-{k}.log").write_text(log)
        summary = log.strip().splitlines()[-1] if log.strip() else ""
        tail = log[-LOG_TAIL:]
        seconds = time.perf_counter() - t0
        if proc.returncode == 1:
            found = _FAILED.search(log)
            first = found.group(2) if found else "(no FAILED line)"
            kind = " (error)" if found and found.group(1) == "ERROR" else ""
            first = first.replace(f"{TESTS}/", "tests/") + kind
            return Verdict(True, seconds, first, log=tail, stage=k)
        if proc.returncode != 0:
            error = f"pytest exited {proc.returncode}: {summary}"
            return Verdict(None, seconds, summary, error, tail, k)
        summaries.append(summary.strip("= "))
    return Verdict(False, time.perf_counter() - t0, "; ".join(summaries), log=tail)


def _finding(report: str) -> str:
    """The line of a fuzzer's report that says what broke."""
    patterns = (r"fuzz_ctrl: [^\n]*", r"runtime error:[^\n]*", r"ERROR: AddressSanitizer[^\n]*",
                r"ERROR: libFuzzer: [^\n]*", r"SUMMARY: [^\n]*")  # fmt: skip
    for pattern in patterns:
        m = re.search(pattern, report)
        if m:
            return m.group(0).strip()[:200]
    return report.strip().splitlines()[-1][:200] if report.strip() else "(no report)"


def _replay_finding(exe: Path, work: Path) -> str:
    """The whole report of the input a fuzzing run left in ``work`` (crash-*, timeout-*, ...),
    run once more: the run's own message keeps only the tail of a long stack trace."""
    found = sorted(p for p in work.iterdir() if re.match(r"(crash|timeout|oom|leak)-", p.name))
    if not found:
        return ""
    proc = subprocess.run([str(exe), str(found[0])], capture_output=True, text=True,
                          cwd=work, timeout=60)  # fmt: skip
    return f"{found[0].name}:\n{proc.stderr}"


def run_fuzz(folder: Path, role: str, cfg, seconds: float, work: Path) -> Verdict:
    """The fuzz target of the mutated build for ``seconds`` from the committed corpus: killed
    if it reports a finding. A target that does not compile is an error of the run."""
    from verify import fuzz

    name = fuzz_build_of(role)
    if name is None:
        return Verdict(None, 0.0, f"the fuzz target does not drive the {role} build")
    work.mkdir(parents=True, exist_ok=True)
    try:
        exe = fuzz.build(folder, work / f"fuzz-{name}", name, cfg)
    except (RuntimeError, ValueError) as e:  # a compile error (ToolMissing is one too)
        return Verdict(None, 0.0, "", f"the fuzz target does not build: {str(e)[-1500:]}")
    t0 = time.perf_counter()
    try:
        r = fuzz.run(exe, name, seconds, work, fuzz.corpus_of(cfg, name))
    except fuzz.FuzzFailure as e:
        seconds = time.perf_counter() - t0
        try:
            report = _replay_finding(exe, work) or str(e)
        except (OSError, subprocess.SubprocessError):
            report = str(e)
        (work / "fuzz.log").write_text(f"{e}\n\n---- the input replayed ----\n{report}")
        return Verdict(True, seconds, _finding(report), log=report[:LOG_TAIL])
    finally:  # what a rerun rebuilds: the corpus copy and the binary
        shutil.rmtree(work / f"corpus-{name}", ignore_errors=True)
        (work / f"fuzz-{name}").unlink(missing_ok=True)
    return Verdict(False, time.perf_counter() - t0, f"{r.executions:,} executions")


@dataclass(frozen=True)
class Outcome:
    """One mutant (or the baseline, mutant None) through the tests and the fuzz target."""

    name: str
    kind: str
    what: str
    role: str
    equivalent: str | None
    tests: Verdict
    fuzz: Verdict
    error: str | None = None  # the mutant does not apply or compile: neither ran

    @property
    def killed(self) -> bool:
        return bool(self.tests.killed or self.fuzz.killed)

    @property
    def errors(self) -> list[str]:
        return [e for e in (self.error, self.tests.error, self.fuzz.error) if e]

    @property
    def verdict(self) -> str:
        if self.kind == "baseline":  # the intact copy: it must pass
            return "killed" if self.killed else "error" if self.errors else "passed"
        if self.killed:
            return "killed (listed as equivalent!)" if self.equivalent else "killed"
        if self.errors:
            return "error"
        return "equivalent" if self.equivalent else "SURVIVED"


def select(cat: list[Mutant], only: list[str] | None, quick: bool) -> list[Mutant]:
    """The mutants to run: ``only`` by name (an unknown name is a ValueError), else every one
    (``quick``: :data:`QUICK`'s, or each class's first)."""
    if only:
        names = {m.name for m in cat}
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ValueError(f"no mutant {', '.join(unknown)}; the catalogue: {sorted(names)}")
        return [m for m in cat if m.name in only]
    if not quick:
        return cat
    chosen = []
    for kind, names in QUICK.items():
        of_kind = [m for m in cat if m.kind == kind]
        picked = [m for m in of_kind if m.name in names] or of_kind[:1]
        chosen += picked
    return chosen


def run(
    generated: Path,
    cfg,
    selected: list[Mutant],
    work: Path,
    *,
    stages: list[list[Path]] | None,
    fuzz_seconds: float | None,
    jobs: int = 2,
    progress=print,
) -> list[Outcome]:
    """Every mutant of ``selected`` (and first the baseline, the intact copy) through the test
    suite (``stages``, :func:`suite_stages`; None: not run) and the fuzz target
    (``fuzz_seconds``; None: not run), ``jobs`` runs at a time. Work folders go under
    ``work``/<mutant>."""
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    entries: list[tuple[str, Mutant | None]] = [(BASELINE, None)] + [(m.name, m) for m in selected]
    folders: dict[str, Path] = {}
    prepared: dict[str, str | None] = {}
    m0 = manifest.load(generated)
    for name, mutant in entries:
        folder = work / _slug(name) / "generated"
        try:
            if mutant is None:
                shutil.copytree(generated, folder)
                sources = [b.source for b in m0.builds]
            else:
                apply(generated, mutant, folder)
                sources = [m0.build(mutant.role).source]
            err = None
            for s in sources:
                err = err or compile_check(folder, s, work / _slug(name) / "check.o")
            prepared[name] = err and f"does not compile: {err}"
        except AnchorError as e:
            prepared[name] = f"does not apply: {e}"
        folders[name] = folder

    def tests_job(name: str) -> Verdict:
        if stages is None or prepared[name]:
            return NOT_RUN
        return run_tests(folders[name], stages, work / _slug(name))

    def fuzz_job(name: str, role: str) -> Verdict:
        if fuzz_seconds is None or prepared[name]:
            return NOT_RUN
        if name == BASELINE:  # both fuzzed builds of the intact copy
            found = [run_fuzz(folders[name], r, cfg, fuzz_seconds, work / _slug(name) / r)
                     for r in ("log", "f32")]  # fmt: skip
            killed = [v for v in found if v.killed or v.error]
            if killed:
                return killed[0]
            detail = ", ".join(
                f"{fuzz_build_of(r)} {v.detail}" for r, v in zip(("log", "f32"), found, strict=True)
            )
            return Verdict(False, sum(v.seconds for v in found), detail)
        return run_fuzz(folders[name], role, cfg, fuzz_seconds, work / _slug(name))

    results: dict[tuple[str, str], Verdict] = {}
    total = 2 * len(entries)
    t_start = time.perf_counter()
    with cf.ThreadPoolExecutor(max(1, jobs)) as ex:
        futures = {}
        for name, mutant in entries:
            role = "log" if mutant is None else mutant.role
            futures[ex.submit(tests_job, name)] = (name, "tests")
            futures[ex.submit(fuzz_job, name, role)] = (name, "fuzz")
        for k, fut in enumerate(cf.as_completed(futures), 1):
            name, tool = futures[fut]
            v = results[name, tool] = fut.result()
            what = (
                "not run" if v is NOT_RUN
                else f"error: {v.error.splitlines()[0][:120]}" if v.error
                else f"killed: {v.detail}" if v.killed
                else f"survived ({v.detail})"
            )  # fmt: skip
            elapsed = time.perf_counter() - t_start
            progress(f"[{k}/{total}, {elapsed:.0f} s] {name}: {tool} {what} ({v.seconds:.1f} s)")
    out = []
    for name, mutant in entries:
        kind, what, role, eq = (
            ("baseline", "the copy as generated", "all", None)
            if mutant is None
            else (mutant.kind, mutant.what, mutant.role, mutant.equivalent)
        )
        out.append(Outcome(name, kind, what, role, eq, results[name, "tests"],
                           results[name, "fuzz"], prepared[name]))  # fmt: skip
    return against_baseline(out)


def against_baseline(outcomes: list[Outcome]) -> list[Outcome]:
    """``outcomes`` (the baseline first) with every kill the intact copy shares turned into an
    error: one by a run of the suite (:func:`suite_stages`) that fails on the intact copy too,
    or by a fuzz target that finds something in the intact copy."""
    base, out = outcomes[0], [outcomes[0]]
    for o in outcomes[1:]:
        tests, fuzzed = o.tests, o.fuzz
        b = base.tests
        if tests.killed and (b.killed or b.error) and (b.stage is None or tests.stage >= b.stage):
            why = f"the intact copy fails this run of the suite too ({b.error or b.detail})"
            tests = dataclasses.replace(tests, killed=None, error=why)
        b = base.fuzz
        if fuzzed.killed and (b.killed or b.error):
            why = f"the fuzz target fails on the intact copy too ({b.error or b.detail})"
            fuzzed = dataclasses.replace(fuzzed, killed=None, error=why)
        out.append(dataclasses.replace(o, tests=tests, fuzz=fuzzed))
    return out


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name).strip("_") or "mutant"


def rates(outcomes: list[Outcome]) -> list[dict]:
    """Per class (and all): mutants, killed by tests, by fuzz, by either, equivalent, survived,
    erred."""
    rows = []
    for kind in (*CLASSES, "all"):
        os_ = [o for o in outcomes if kind in ("all", o.kind)]
        if not os_:
            continue
        rows.append({
            "class": kind,
            "mutants": len(os_),
            "tests": sum(bool(o.tests.killed) for o in os_),
            "tests_run": sum(o.tests.killed is not None for o in os_),
            "fuzz": sum(bool(o.fuzz.killed) for o in os_),
            "fuzz_run": sum(o.fuzz.killed is not None for o in os_),
            "either": sum(o.killed for o in os_),
            "equivalent": sum(o.verdict == "equivalent" for o in os_),
            "survived": sum(o.verdict == "SURVIVED" for o in os_),
            "error": sum(o.verdict == "error" for o in os_),
        })  # fmt: skip
    return rows


def _pct(k: int, n: int) -> str:
    return f"{k}/{n} ({100 * k / n:.0f} %)" if n else "-"


def _cell(v: Verdict, what: str) -> str:
    if v is NOT_RUN or (v.killed is None and not v.error):
        return "n/a"
    if v.error:
        return "error"
    if what == "tests":
        return f"y: `{v.detail}`" if v.killed else "n"
    return f"y, {v.seconds:.1f} s" if v.killed else "n"


def _baseline_note(b: Outcome) -> str:
    if b.killed or b.errors:
        tests = b.tests.error or b.tests.detail
        if b.tests.stage is not None:
            tests = f"run {b.tests.stage + 1} of the suite: {tests}"
        said = [f"tests: {tests}", f"fuzz: {b.fuzz.error or b.fuzz.detail}", b.error]
        return (
            f"**it fails** ({'; '.join(s for s in said if s)}): a kill by a run that fails"
            " on the intact copy too is an error below, not a kill; kills by the runs it"
            " passes still count"
        )
    tests = "not run" if b.tests is NOT_RUN else f"passed ({b.tests.detail})"
    fuzzed = "not run" if b.fuzz is NOT_RUN else f"found nothing ({b.fuzz.detail})"
    return f"tests {tests}, fuzz {fuzzed}: it survived, as it must"


def markdown(
    outcomes: list[Outcome], baseline: Outcome, premises: dict, command: str, wall: float
) -> str:
    """mutants.md: premises, the kill rates per class, every mutant, the survivors."""
    mutants_ = [o for o in outcomes if o is not baseline]
    lines = [
        "# Mutation testing of the generated C",
        "",
        f"Written by `{command}` (`make mutants` into build/mutants/, `make docs-measured` into"
        " docs/; `--quick` is CI's subset). Every run, its log's tail and the timings are in"
        f" `{premises['data']}`.",
        "",
        "## Premises",
        "",
        f"- **What is mutated**: the C of `{premises['config']}` in `{premises['generated']}`,"
        f" the {', '.join(premises['sources'])} source (builds {', '.join(premises['roles'])}):"
        " one change per mutant, written against the text the templates print"
        " (`verify/mutants.py`, anchored by text, refusing a missing anchor), into a copy of the"
        " folder with its manifest unchanged. Classes: *planted defect* (the nine semantic"
        " defects of issue 14), *runtime* (comparisons, constants and statements of the"
        " runtime around the kernel), *kernel operator* (+ - * / swapped in a kernel"
        " statement, spread evenly over the kernel), *kernel constant* (a literal or an input"
        " index of the kernel), *kernel comparison* (each comparison of the kernel, CasADi's"
        " `wN = (wA <= wB) ? ...`: a relation's boundary moved and its direction turned, an"
        " equality test negated; the EHS's decide sign(u) in g(x3, u)). Every mutant compiles"
        " under"
        f" `gcc {' '.join(STRICT)} -c` (else the run is an error, not a kill).",
        f"- **Tests**: {premises['tests']}",
        f"- **Fuzz target**: {premises['fuzz']}",
        "- **Killed** means a test failed or errored (pytest's exit status 1), or the fuzzer"
        " reported a finding; an exit status other than 0 and 1, a timeout or a target that"
        " does not build is an error of the run, listed, never counted as a kill.",
        f"- **Baseline**: the intact copy through the same runs (both fuzzed builds):"
        f" {_baseline_note(baseline)}.",
        "- **Not covered**: the slow tests and those needing tools other than gcc (they"
        " would kill more, not fewer); the float and quadratic builds' sources unless"
        " `--roles` names them (`tests/test_mutants.py` applies and compiles every mutant of"
        " both builds of every committed config); the fuzzer's time to a finding is one run's"
        " (libFuzzer seeds itself), not a distribution. The tests and the fuzz target are read"
        " from the working tree as the runs start: the baseline shows they pass on the intact"
        " copy, not that they did not change during the run.",
        "",
        "## Kill rate per class",
        "",
        "| class | mutants | killed by tests | killed by fuzz | killed by either | equivalent |"
        " survived | error |",
        "|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for r in rates(mutants_):
        lines.append(
            f"| {r['class']} | {r['mutants']} | {_pct(r['tests'], r['tests_run'])} |"
            f" {_pct(r['fuzz'], r['fuzz_run'])} | {_pct(r['either'], r['mutants'])} |"
            f" {r['equivalent']} | {r['survived']} | {r['error']} |"
        )
    lines += [
        "",
        "Tests and fuzz rates are over the mutants each ran on (the fuzz target drives the"
        " double and the float build, not the quadratic one).",
        "",
        "## Every mutant",
        "",
        "| mutant | class | change | tests: killed, first failing test | fuzz: killed, s to"
        " find | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for o in mutants_:
        what = o.what.replace("|", "\\|")
        lines.append(
            f"| `{o.name}` | {o.kind} | {what} | {_cell(o.tests, 'tests')} |"
            f" {_cell(o.fuzz, 'fuzz')} | {o.verdict} |"
        )
    found = [o for o in mutants_ if o.fuzz.killed]
    if found:
        lines += ["", "What the fuzz target reported, per mutant it killed:", ""]
        lines += [f"- `{o.name}`: {o.fuzz.detail}" for o in found]
    survivors = [o for o in mutants_ if not o.killed]
    lines += ["", "## Survivors", ""]
    if not survivors:
        lines.append("None: every mutant was killed.")
    for o in survivors:
        why = o.equivalent or "; ".join(o.errors) or "not justified: a test must kill it"
        lines.append(f"- `{o.name}` ({o.kind}: {o.what}): **{o.verdict}**. {why}")
    wrong = [o for o in mutants_ if o.killed and o.equivalent]
    if wrong:
        lines += ["", "Listed as equivalent but killed (the justification is wrong): "
                  + ", ".join(f"`{o.name}`" for o in wrong)]  # fmt: skip
    lines += [
        "",
        f"Wall time: {wall:.0f} s on {premises['cpus']} CPUs, {premises['jobs']} runs at a time"
        f" (this machine's, a snapshot); per run in `{premises['data']}`.",
        "",
    ]
    return "\n".join(lines)


def _outcome_json(o: Outcome) -> dict:
    d = dataclasses.asdict(o)
    d["verdict"] = o.verdict
    return d


def main(argv: list[str] | None = None) -> int:
    from codegen.chain_config import ChainConfig
    from verify import cli

    ap = cli.parser("python -m verify.mutants", __doc__)
    cli.scenario_options(ap)
    ap.add_argument("--quick", action="store_true",
                    help=f"CI's subset: a few mutants per class, tests of {', '.join(QUICK_TESTS)}"
                    f" only, {QUICK_FUZZ_SECONDS:g} s of fuzzing")  # fmt: skip
    ap.add_argument("--only", nargs="+", metavar="NAME", default=None,
                    help="run these mutants only (names: --list)")  # fmt: skip
    ap.add_argument("--list", action="store_true", help="print the catalogue and exit")
    ap.add_argument("--no-fuzz", action="store_true", help="the test suite only")
    ap.add_argument("--no-tests", action="store_true", help="the fuzz target only")
    ap.add_argument("--fuzz-seconds", type=cli.positive, default=None,
                    help=f"of fuzzing per mutant (default {FUZZ_SECONDS:g}, --quick"
                    f" {QUICK_FUZZ_SECONDS:g})")  # fmt: skip
    ap.add_argument("--roles", nargs="+", default=["log"],
                    help="the builds whose sources are mutated (manifest roles)")  # fmt: skip
    ap.add_argument("--jobs", type=cli.count, default=min(2, os.cpu_count() or 1),
                    help="runs at a time")  # fmt: skip
    ap.add_argument("--out", type=Path, metavar="DIR", default=Path("build/mutants"),
                    help="folder of mutants.md (`make docs-measured`: docs)")  # fmt: skip
    ap.add_argument("--data", type=Path, metavar="DIR", default=Path("build/mutants"),
                    help="folder of mutants.json and the runs' work folders (work/)")  # fmt: skip
    args = ap.parse_args(argv)
    cfg, m = cli.load(args.config, args.generated)
    generated = args.generated.resolve()
    unknown = [r for r in args.roles if r not in m.roles]
    if unknown:
        ap.error(f"--roles {' '.join(unknown)}: the manifest's roles are {', '.join(m.roles)}")
    try:
        cat = catalogue(generated, tuple(args.roles))
        selected = select(cat, args.only, args.quick)
    except ValueError as e:  # an anchor the templates no longer print, or an unknown --only
        raise cli.fail(str(e)) from None
    if args.list:
        for x in cat:
            print(f"{x.name:40} {x.kind:16} {x.role:10} {x.what}")
        return 0
    # the suite tests configs/paper.toml's C: another config's folder would fail every test
    # for its sizes, not for the mutant
    paper_c = not isinstance(cfg, ChainConfig) and manifest.c_digest(cfg) == manifest.c_digest(
        cli.load_config(PAPER)
    )
    stages = None if args.no_tests or not paper_c else suite_stages(args.quick)
    files = None if stages is None else [f for s in stages for f in s]
    seconds = None if args.no_fuzz else (
        args.fuzz_seconds or (QUICK_FUZZ_SECONDS if args.quick else FUZZ_SECONDS)
    )  # fmt: skip
    cli.output_folders(args.out, args.data)
    print(f"{len(selected)} mutants of {generated} ({', '.join(args.roles)}), {args.jobs} runs at"
          f" a time; tests: {'not run' if files is None else f'{len(files)} files'}, fuzz:"
          f" {'not run' if seconds is None else f'{seconds:g} s each'}", flush=True)  # fmt: skip
    t0 = time.perf_counter()
    outcomes = run(generated, cfg, selected, args.data.resolve() / "work", stages=stages,
                   fuzz_seconds=seconds, jobs=args.jobs,
                   progress=lambda s: print(s, flush=True))  # fmt: skip
    wall = time.perf_counter() - t0
    baseline, mutated = outcomes[0], outcomes[1:]
    command = "python -m verify.mutants " + " ".join(
        sys.argv[1:] if argv is None else argv
    )  # fmt: skip
    if files is None:
        tests_premise = (
            "not run"
            + ("" if args.no_tests else f" (the suite tests paper.toml's C, not {cfg.name}'s)")
        )  # fmt: skip
    else:
        names = ", ".join(f.name for f in stages[0])
        rest = (
            f", then, if they pass, a second run of the other {len(stages[1])} by name"
            if len(stages) > 1
            else ", nothing else"
        )
        tests_premise = (
            f'`pytest -x -m "{MARKERS}"` over {len(files)} files of tests/ ({names} first'
            f"{rest}; not {', '.join(NOT_SUITE)}), with `EHS_TEST_GENERATED` naming the mutated"
            " copy (tests/conftest.py; its byte-for-byte guard is then skipped, and the `drift`"
            " tests, those that fail on any byte change of generated/, are deselected)."
        )
    fuzz_premise = "not run" if seconds is None else (
        f"`verify/csrc/fuzz/fuzz_ctrl.c` (libFuzzer, ASan + UBSan, its contract oracle) built"
        f" from the mutated copy, {seconds:g} s of fuzzing per mutant after replaying the"
        " committed corpus (`verify/data/fuzz/`); only the mutated build is fuzzed (the"
        " double or the float one; the target does not drive the quadratic build). Its oracle"
        " #includes the build's source and computes u with the build's own kernel, so a kernel"
        " mutant changes the oracle too: the kernel is the tests' to check (tests/test_kernel.py"
        " against CasADi and the independent SymPy reference)."
    )  # fmt: skip
    premises = {
        "config": str(args.config),
        "generated": str(args.generated),
        "roles": args.roles,
        "sources": sorted({m.build(r).source for r in args.roles}),
        "tests": tests_premise,
        "fuzz": fuzz_premise,
        "jobs": args.jobs,
        "cpus": os.cpu_count(),
        "data": str(args.data / "mutants.json"),
    }
    (args.out / "mutants.md").write_text(markdown(outcomes, baseline, premises, command, wall))
    data = {
        "command": command,
        "premises": premises,
        "markers": MARKERS,
        "files": [str(f.relative_to(REPO)) for f in files or []],
        "fuzz_seconds": seconds,
        "wall_time_s": wall,
        "machine": platform.machine(),
        "rates": rates(mutated),
        "baseline": _outcome_json(baseline),
        "mutants": [_outcome_json(o) for o in mutated],
    }
    (args.data / "mutants.json").write_text(json.dumps(data, indent=1) + "\n")
    for r in rates(mutated):
        tests, fuzzed = _pct(r["tests"], r["tests_run"]), _pct(r["fuzz"], r["fuzz_run"])
        print(f"{r['class']:16} {r['mutants']:3} mutants: tests {tests}, fuzz {fuzzed},"
              f" either {_pct(r['either'], r['mutants'])}")  # fmt: skip
    problems = []
    if baseline.killed or baseline.errors:
        b = baseline
        problems.append(
            "the intact copy was killed or erred, so no kill counts: tests"
            f" {b.tests.detail} {b.tests.error or ''}; fuzz {b.fuzz.detail} {b.fuzz.error or ''}"
            f" {b.error or ''}".strip()
        )
    for o in mutated:
        if o.verdict not in ("killed", "equivalent"):
            problems.append(f"{o.name}: {o.verdict} {'; '.join(o.errors)}".strip())
    print(f"wrote {args.out / 'mutants.md'} and {args.data / 'mutants.json'} in {wall:.0f} s",
          file=sys.stderr)  # fmt: skip
    for p in problems:
        print(f"FAILED: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
