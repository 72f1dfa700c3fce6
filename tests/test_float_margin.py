"""The conservative barrier check (codegen/rounding.py): the first-order rounding bound, the
scales printed into the builds, and the claim measured near the barriers (verify/float_margin):
the float build never says OK where the exact |z_i| >= kb_i, while the plain check did."""

from __future__ import annotations

import re
import shutil

import casadi as ca
import numpy as np
import pytest

from codegen import manifest, rounding, scenario
from conftest import GENERATED, PAPER
from verify import build, float_margin


def test_first_order_bound_of_a_small_function():
    """f = x y + w: two rounded operations, each result within rho of itself."""
    x, y, w = (ca.SX.sym(n) for n in "xyw")
    f = ca.Function("f", [x, y, w], [x * y + w])
    pts = [np.array([[3.0, -2.0]]), np.array([[5.0, 7.0]]), np.array([[-14.0, 1.0]])]
    rho = 1e-3
    got = rounding.first_order_bound(f, pts, 0, {"default": rho}, lambda i: 0.0)[:, 0]
    xy = pts[0][0] * pts[1][0]
    # rounding of x y propagates with d f / d(xy) = 1; rounding of the sum is the sum itself
    assert got == pytest.approx(rho * (np.abs(xy) + np.abs(xy + pts[2][0])), rel=1e-15)


def test_inputs_count_with_their_own_rounding():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [x - y])
    pts = [np.array([[2.0]]), np.array([[1.5]])]
    got = rounding.first_order_bound(f, pts, 0, {"default": 0.0}, lambda i: 0.1 if i else 0.0)
    assert got[0, 0] == pytest.approx(0.1 * 1.5)  # only y is rounded, by 10 %


@pytest.mark.parametrize("role", ["log", "f32"])
def test_the_header_documents_the_scales_the_source_uses(role):
    b = manifest.load(GENERATED).build(role)
    source = (GENERATED / b.source).read_text()
    header = " ".join(line.lstrip(" *") for line in (GENERATED / b.header).read_text().splitlines())
    s = np.asarray(b.barrier_scale)
    m = re.search(rf"{b.prefix}barrier_scale\[{len(s)}\] =\s*\{{([^}}]*)\}};", source)
    assert m, "the source defines no barrier_scale array"
    assert np.allclose([float(v.strip().rstrip("f")) for v in m.group(1).split(",")], s, rtol=1e-6)
    m = re.search(r"s = \(([^)]*)\)", header)
    assert m, "the header states no s"
    assert np.allclose([float(v) for v in m.group(1).split(",")], s, rtol=1e-6)
    u = rounding.UNIT_ROUNDOFF[b.real]
    assert np.all(s >= 4 * u) and np.all(s < 1e-3 if b.real == "float" else s < 1e-12)


@pytest.mark.slow
def test_near_the_barriers_only_the_margin_keeps_float_from_saying_ok(tmp_path):
    """The committed builds: no OK beyond a barrier and no rounding beyond the margin. The same
    points with the scales set to 0 (the plain |z_i| < kb_i of the check before the margin):
    the float build says OK beyond a barrier."""
    cfg = scenario.load(PAPER)
    m = manifest.load(GENERATED)
    s = m.build("f32").barrier_scale
    ffi, lib = build.build(GENERATED, tmp_path / "cffi")
    intact = float_margin.measure(ffi, lib, cfg, m, 50_000)
    assert intact.points > 1000 and intact.exact_outside > 100
    assert intact.unsafe == {"log": 0, "f32": 0}
    assert intact.beyond_margin == 0 and 0 < intact.largest_share < 1
    plain = tmp_path / "plain"
    shutil.copytree(GENERATED, plain)
    for b in m.builds:
        src = plain / b.source
        text = re.sub(r"(barrier_scale\[\d+\] =\s*\{)[^}]*(\};)",
                      lambda g: g.group(1) + ", ".join(["0"] * len(s)) + g.group(2),
                      src.read_text())  # fmt: skip
        src.write_text(text)
    ffi, lib = build.build(plain, tmp_path / "cffi-plain")
    r = float_margin.measure(ffi, lib, cfg, m, 50_000)  # m: the intact scales set the band
    assert r.unsafe["f32"] > 0


def test_float_defaults_of_the_checked_bounds_never_lie_beyond_the_configs(clib, cfg):
    """kb and kc of the float build's params_default are the config's values rounded toward
    zero (the nearest float may lie above, and the check would then admit a value beyond)."""
    ffi, lib = clib
    b = manifest.load(GENERATED).build("f32")
    p = ffi.new(f"{b.prefix}params_t *")
    getattr(lib, f"{b.prefix}params_default")(p)
    rounded_up = 0
    for member, want in (("kb", cfg.controller.kb), ("kc", cfg.kc)):
        for i, v in enumerate(want):
            got = getattr(p, member)[i]
            assert got <= v, f"{member}[{i}] = {got!r} > {v!r}"
            assert got == float(np.float32(v)) or got == float(
                np.nextafter(np.float32(v), np.float32(0))
            )
            rounded_up += float(np.float32(v)) > v
    assert rounded_up > 0  # the paper's values include some whose nearest float lies above
