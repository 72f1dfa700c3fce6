"""The C-heavy host tests once more, with the cffi extension built under AddressSanitizer and
UndefinedBehaviorSanitizer (gcc's runtimes preloaded into Python), and a planted
out-of-bounds write to show that the sanitizers are really on in that set-up."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import GENERATED, IN_CI, MANIFEST, REPO, require_tool
from verify.build import SANITIZE_ENV

pytestmark = [pytest.mark.slow, pytest.mark.sanitizers]

SANITIZED_TESTS = ("test_faults.py", "test_kernel.py", "test_closed_loop.py", "test_lyapunov.py")
PRODUCT = MANIFEST.build("log")


def _sanitized_env(cache) -> dict[str, str]:
    gcc = require_tool("gcc")
    runtimes = []
    for name in ("libasan.so", "libubsan.so"):
        path = subprocess.run([gcc, f"-print-file-name={name}"], capture_output=True,
                              text=True).stdout.strip()  # fmt: skip
        if not os.path.isabs(path):
            message = f"gcc has no {name} (the sanitizer runtimes; .ci/run's gcc brings them)"
            pytest.fail(message) if IN_CI else pytest.skip(message)
        runtimes.append(path)
    env = dict(os.environ)
    env.update(
        {
            SANITIZE_ENV: "address,undefined",
            "CC": gcc,  # the preloaded runtimes are gcc's
            "LD_PRELOAD": " ".join(runtimes),
            "ASAN_OPTIONS": "detect_leaks=0",  # CPython's own allocations are not ours to judge
            "UBSAN_OPTIONS": "print_stacktrace=1",
            "XDG_CACHE_HOME": str(cache),
        }
    )
    return env


def test_host_tests_pass_under_asan_and_ubsan(tmp_path):
    env = _sanitized_env(tmp_path / "cache")
    junit = tmp_path / "junit.xml"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         *(str(REPO / "tests" / t) for t in SANITIZED_TESTS), "--basetemp", str(tmp_path / "t"),
         "--junitxml", str(junit)],
        cwd=REPO, env=env, capture_output=True, text=True,
    )  # fmt: skip
    tail = (proc.stdout + proc.stderr)[-3000:]
    assert proc.returncode == 0, tail
    # every test of every file ran and passed: none failed, errored or was skipped
    cases = ET.parse(junit).getroot().findall(".//testcase")
    outcomes = [(c.get("classname"), [e.tag for e in c]) for c in cases]
    assert not [o for o in outcomes if set(o[1]) & {"failure", "error", "skipped"}], tail
    files = {name.split(".")[-1] for name, _ in outcomes}
    assert files == {t.removesuffix(".py") for t in SANITIZED_TESTS}, files
    assert len(cases) > 400, tail
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr, tail


# Each planted defect is one only its sanitizer sees: the index past an array inside the
# instance struct stays inside the struct (UBSan's bounds check); zeroing one real too many of
# step's local dW1 writes past a stack array through a pointer (ASan).
P, M = PRODUCT.prefix, PRODUCT.macro
PLANTED = {
    "undefined": (
        f"for (i = 0; i < {M}N1; ++i) {{\n        c->W1[i] = c->p.W1_0[i];",
        f"i < {M}N1",
        f"i <= {M}N1",
        "out of bounds",
    ),
    "address": (
        f"    if (dW1 != NULL) {{\n        {P}zero(dW1, {M}N1);",
        f"{P}zero(dW1, {M}N1)",
        f"{P}zero(dW1, {M}N1 + 1)",
        "stack-buffer-overflow",
    ),
}


@pytest.mark.parametrize("sanitizer", list(PLANTED))
def test_the_sanitizers_catch_a_planted_defect(sanitizer, tmp_path):
    where, old, new, report = PLANTED[sanitizer]
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    src = gen / PRODUCT.source
    text = src.read_text()
    assert where in text
    src.write_text(text.replace(where, where.replace(old, new)))
    script = (
        "from verify import build\n"
        f"ffi, lib = build.build({str(gen)!r}, {str(tmp_path / 'cache')!r})\n"
        f"p = ffi.new('{P}params_t *'); lib.{P}params_default(p)\n"
        f"c = ffi.new('{P}t *'); lib.{P}init(c, p)\n"
        f"i = ffi.new('{P}input_t *'); o = ffi.new('{P}output_t *')\n"
        "i.x = [0.0349, 0.1745, 78.54]; i.yd = [0.0, 0.5236, 0.0, -0.5236]\n"
        f"lib.{P}step(c, i, o)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=REPO, env=_sanitized_env(tmp_path / "cache"),
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode != 0
    assert report in proc.stderr, proc.stderr[-2000:]
