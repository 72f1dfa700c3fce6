"""The C-heavy host tests once more, with the cffi extension built under AddressSanitizer and
UndefinedBehaviorSanitizer (gcc's runtimes preloaded into Python), and a planted
out-of-bounds write to show that the sanitizers are really on in that set-up."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pytest

from conftest import REPO, require_tool
from verify.build import SANITIZE_ENV

SANITIZED_TESTS = ("test_faults.py", "test_kernel.py", "test_closed_loop.py", "test_lyapunov.py")


def _sanitized_env(cache) -> dict[str, str]:
    gcc = require_tool("gcc")
    runtimes = []
    for name in ("libasan.so", "libubsan.so"):
        path = subprocess.run([gcc, f"-print-file-name={name}"], capture_output=True,
                              text=True).stdout.strip()  # fmt: skip
        if not os.path.isabs(path):
            pytest.fail(f"gcc has no {name} (install libgcc-12-dev / the sanitizer runtimes)")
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
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         *(str(REPO / "tests" / t) for t in SANITIZED_TESTS), "--basetemp", str(tmp_path / "t")],
        cwd=REPO, env=env, capture_output=True, text=True,
    )  # fmt: skip
    tail = (proc.stdout + proc.stderr)[-3000:]
    assert proc.returncode == 0, tail
    passed = re.search(r"(\d+) passed", proc.stdout)
    assert passed and int(passed.group(1)) > 400, tail
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr, tail


def test_the_sanitizers_catch_a_planted_out_of_bounds_write(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(REPO / "generated", gen)
    src = gen / "ehs_ctrl.c"
    text = src.read_text()
    loop = "for (i = 0; i < EHS_CTRL_N1; ++i) {\n        c->W1[i] = c->p.W1_0[i];"
    assert loop in text
    src.write_text(text.replace(loop, loop.replace("i < EHS_CTRL_N1", "i <= EHS_CTRL_N1")))
    script = (
        "from verify import build\n"
        f"ffi, lib = build.build({str(gen)!r}, {str(tmp_path / 'cache')!r})\n"
        "p = ffi.new('ehs_ctrl_params_t *'); lib.ehs_ctrl_params_default(p)\n"
        "c = ffi.new('ehs_ctrl_t *'); lib.ehs_ctrl_init(c, p)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=REPO, env=_sanitized_env(tmp_path / "cache"),
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode != 0
    assert "out of bounds" in proc.stderr, proc.stderr[-2000:]
