"""The generated controller on Cortex-M: cross-compiled, checked on the linked image, run on
QEMU's emulated boards against the host's double build, resources measured.

The full report is `make firmware`; these runs are shorter (0.2 s replayed, 50 ms of closed
loop) but go through the same functions."""

from __future__ import annotations

import collections
import shutil

import numpy as np
import pytest

from conftest import GENERATED, MANIFEST, require_tool
from verify import cross, firmware, native, qemu, static_analysis
from verify.tolerances import F32_VS_DOUBLE, TARGET_DOUBLE_VS_HOST

TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size", "qemu-system-arm")


@pytest.fixture(scope="module")
def tools():
    for name in TOOLS:
        require_tool(name)


@pytest.fixture(scope="module")
def builds(tools, cfg, tmp_path_factory):
    results = firmware.measure_builds(
        cfg, GENERATED, tmp_path_factory.mktemp("fw"), 0.2, count_steps=(10, 30)
    )
    return {(r.core, r.build): r for r in results}


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_every_core_and_build_replays_like_the_host_double_build(builds):
    assert set(builds) == {(c, b) for c in cross.CORES for b in cross.BUILDS}
    for (core, build), r in builds.items():
        bound = F32_VS_DOUBLE if build == "float" else TARGET_DOUBLE_VS_HOST
        assert r.replay_error <= bound, (core, build, r.replay_error)
        assert r.status_mismatches == 0
        assert all(ok for _, ok in r.checks), (core, build, r.checks)


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_the_comparison_tells_float_from_double(builds):
    # float really is float on the target: its error is far above the double build's bound
    for core in cross.CORES:
        assert builds[(core, "float")].replay_error > 100 * TARGET_DOUBLE_VS_HOST


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_float_image_on_m4f_has_no_double_arithmetic_and_the_check_sees_it_elsewhere(builds):
    assert builds[("cortex-m4f", "float")].double_symbols == []
    soft = builds[("cortex-m4f", "double")].double_symbols
    assert {"__aeabi_dmul", "__aeabi_ddiv", "exp"} <= set(soft)
    # no FPU: the float build needs libgcc's soft float, but still no double
    assert builds[("cortex-m3", "float")].double_symbols == []


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_no_heap_in_any_image_and_the_check_finds_malloc(builds, tools, tmp_path):
    assert all(r.heap_symbols == [] for r in builds.values())
    src = tmp_path / "uses_heap.c"
    src.write_text("#include <stdlib.h>\nvoid *grab(void) { return malloc(16); }\n")
    tc = cross.Toolchain.find()
    obj = tc.compile(cross.CORES["cortex-m4f"], src, tmp_path, GENERATED)
    assert cross.heap_symbols(tc.undefined(obj)) == ["malloc"]


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_stack_static_bound_and_measured_high_water_mark(builds):
    for r in builds.values():
        assert r.stack_static.bounded
        assert r.stack_static.path[0].endswith("step")
        assert 0 < r.stack_static.bytes <= r.stack_measured < 4096
    assert "expf" in builds[("cortex-m4f", "float")].stack_static.external


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_sizes_are_read_from_the_objects_and_images(builds):
    for r in builds.values():
        assert r.controller["text"] > 1000
        assert r.image["text"] >= r.controller["text"]
        assert r.controller["data"] == r.controller["bss"] == 0  # no mutable globals


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_instruction_counts_per_step(builds):
    m4f = builds[("cortex-m4f", "float")].cost
    assert m4f.steps == 20
    assert m4f.mix["vdiv.f32"] == pytest.approx(round(m4f.mix["vdiv.f32"]))  # same every step
    assert m4f.mix["vsqrt.f32"] == 1.0  # one sqrt in the law: in g(x3, u)
    # soft float costs an order of magnitude on a core without an FPU
    assert builds[("cortex-m3", "float")].cost.instructions > 5 * m4f.instructions


def test_m4_cycle_model_follows_the_manual():
    mix = collections.Counter({"vdiv.f32": 2, "vmul.f32": 3, "push{4}": 1, "beq.w": 1, "bic": 1})
    assert qemu.m4_cycles(mix) == 2 * 14 + 3 * 1 + 5 + 3 + 1


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_closed_loop_on_the_target_stays_inside_every_bound(tools, cfg, tmp_path):
    loops = firmware.measure_loops(cfg, GENERATED, tmp_path, 0.05)
    assert [lp.build for lp in loops] == list(cross.BUILDS)
    for lp in loops:
        assert lp.held and lp.faults == 0
        assert np.all(lp.ratios_x < 1) and np.all(lp.ratios_z < 1)
    double, single = loops
    assert np.all(double.vs_host < 1e-12)  # the host's own loop, on the target
    assert np.all(single.vs_host < 1e-4)


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.qemu
def test_a_wrong_gain_in_the_float_build_fails_the_replay(tools, cfg, tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    src = gen / MANIFEST.build("f32").source
    text = src.read_text()
    assert "p->c[2] = 2.56e+02f;" in text
    src.write_text(text.replace("p->c[2] = 2.56e+02f;", "p->c[2] = 2.5856e+02f;"))  # c3 + 1 %
    (r,) = [
        r
        for r in firmware.measure_builds(
            cfg, gen, tmp_path / "work", 0.1, count_steps=(1, 2), cores=("cortex-m4f",)
        )
        if r.build == "float"
    ]
    assert r.replay_error > F32_VS_DOUBLE
    assert not all(ok for _, ok in r.checks)


@pytest.fixture(scope="module")
def analysis(tools):
    for name in ("cppcheck", "clang-tidy"):
        require_tool(name)
    return static_analysis.run(GENERATED)


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.cppcheck
@pytest.mark.clang_tidy
def test_static_analysis_leaves_only_explained_findings(analysis):
    assert static_analysis.unexplained(analysis) == []
    tools_seen = {f.tool for f in analysis.findings}
    assert "misra" in tools_seen  # the addon ran (the advisory rules below stay)
    assert not [f for f in analysis.findings if f.tool in ("cppcheck", "gcc-analyzer")]


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.cppcheck
@pytest.mark.clang_tidy
def test_an_unexplained_finding_fails(analysis):
    source = MANIFEST.build("log").source
    bogus = static_analysis.Finding("misra", "misra-c2012-99.9", source, 1, "made up")
    worse = static_analysis.Analysis((*analysis.findings, bogus), analysis.versions,
                                     analysis.explained)  # fmt: skip
    assert static_analysis.unexplained(worse) == [f"misra misra-c2012-99.9 ({source}:1: made up)"]


@pytest.mark.slow
@pytest.mark.firmware
@pytest.mark.valgrind
def test_callgrind_counts_per_step(tools, cfg, tmp_path):
    require_tool("valgrind")
    per_step = native.measure_host(cfg, GENERATED, tmp_path, steps=200)
    assert set(per_step) == set(cross.BUILDS)
    assert all(500 < v < 20000 for v in per_step.values())


def test_the_rate_requirement_is_read_only_from_a_full_report_of_this_build(cfg, tmp_path):
    """verify.firmware takes the sample-time requirement from `make verify`'s JSON only when
    that run verified this config and these generated files in full; else it says why not."""
    import json

    from codegen import manifest
    from verify import sampling

    report = tmp_path / "verification.json"
    d = f"{cfg.implementation.delay:g}"
    full = {
        "config_sha256": cfg.digest(),
        "generated_files": manifest.load(GENERATED).files,
        "quick": False,
        "ts_map": {"plants": list(sampling.REPORT_PLANTS), "largest_ts": {d: 6.5e-5}},
    }
    cases = {
        "missing": None,
        "of another config": {**full, "config_sha256": "0" * 64},
        "of other generated files": {**full, "generated_files": {}},
        "a --quick run": {**full, "quick": True},
        "maps other plants": {**full, "ts_map": {**full["ts_map"], "plants": ["nominal"]}},
    }
    for why, data in cases.items():
        report.unlink(missing_ok=True)
        if data is not None:
            report.write_text(json.dumps(data))
        ts, reason = firmware._report_ts(cfg, GENERATED, report)
        assert ts is None and (why in reason or data is None), (why, reason)
    report.write_text(json.dumps(full))
    assert firmware._report_ts(cfg, GENERATED, report) == (6.5e-5, "")
