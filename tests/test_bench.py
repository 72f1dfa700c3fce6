"""The benchmark compares like with like: its peers compute our law, its C loop replays the
recording faithfully. No timing is asserted here (figures only: `make bench`)."""

from __future__ import annotations

import numpy as np
import pytest

from verify import bench, kernel, points, sympy_c
from verify.tolerances import C_VS_REFERENCE, normwise_error


@pytest.mark.slow
def test_the_sympy_generated_c_computes_our_law(cfg, compiled, tmp_path):
    ffi, lib, m = compiled
    s_ffi, s_lib = sympy_c.build(cfg, tmp_path)
    pts = points.sample(cfg, 300, seed=11)
    ours = kernel.evaluate_c(ffi, lib, m.build("log").prefix, cfg, pts)
    r = len(cfg.initial.W1) + len(cfg.initial.W2)
    inp, out = s_ffi.new("double[]", 7 + r), s_ffi.new("double[]", 4 + r)
    got = []
    for k in range(len(pts)):
        inp[0 : 7 + r] = [*pts.x[k], *pts.yd[k], *pts.W1[k], *pts.W2[k]]
        s_lib.sympy_law(inp, out)
        got.append(list(out))
    got = np.asarray(got)
    assert normwise_error(got[:, 0], ours["u"]) < C_VS_REFERENCE
    assert normwise_error(got[:, 1:4], ours["z"]) < C_VS_REFERENCE
    assert normwise_error(got[:, 4:], np.hstack([ours["dW1"], ours["dW2"]])) < C_VS_REFERENCE


def test_the_c_timing_loop_replays_what_python_would(cfg, compiled):
    """ehs_bench_step (the product build, by role) returns its faults and the sum of u: the
    same as stepping the recording from Python."""
    ffi, lib, m = compiled
    prefix = m.build("log").prefix
    rows = bench.recorded(cfg, ffi, lib)[:300]
    c = bench.simulate.new_controller(ffi, lib, cfg)
    u_sum = ffi.new("double *")
    faults = lib.ehs_bench_step(c, ffi.from_buffer("double[]", rows), len(rows), 2 * len(rows),
                                u_sum)  # fmt: skip
    d = bench.simulate.new_controller(ffi, lib, cfg)
    inp, out = ffi.new(f"{prefix}input_t *"), ffi.new(f"{prefix}output_t *")
    step, reset = getattr(lib, f"{prefix}step"), getattr(lib, f"{prefix}reset")
    total, statuses = 0.0, []
    for _ in range(2):  # two passes, reset before each: the same steps twice
        reset(d)
        for row in rows:
            inp.x, inp.yd = list(row[:3]), list(row[3:])
            statuses.append(step(d, inp, out))
            total += out.u
    assert faults == sum(s < 0 for s in statuses)
    assert u_sum[0] == total
    assert set(statuses) <= {
        getattr(lib, f"{m.build('log').macro}{s}") for s in ("OK", "SATURATED")
    }


@pytest.mark.slow
def test_operation_counts_put_our_exp_and_sqrt_at_the_least(cfg):
    table = {name: (ours, peer, least) for name, ours, peer, least in bench.operation_table(cfg)}
    assert table["exp"][0] == table["exp"][2] == len(cfg.rbf1.centres) + len(cfg.rbf2.centres)
    assert table["sqrt"][0] == 1
    assert table["exp"][1] >= table["exp"][0]  # the peer's count is read from its source
