"""The C printer: literals round-trip, unknown operations are refused, shared reciprocals."""

from __future__ import annotations

import importlib.machinery
import importlib.util

import casadi as ca
import cffi
import numpy as np
import pytest

from codegen.cprint import DOUBLE, FLOAT, print_function


def _values(seed: int, n: int = 5000) -> np.ndarray:
    rng = np.random.default_rng(seed)
    mant = rng.uniform(-1, 1, n)
    return np.concatenate([mant * 10.0 ** rng.integers(-30, 30, n), [0.0, 1.0, -1.0, 0.1, 1 / 3]])


def _parse(text: str) -> str:
    return text.strip("()")


def test_double_literals_round_trip():
    for v in _values(1):
        assert float(_parse(DOUBLE.literal(float(v)))) == v


def test_float_literals_round_trip_to_the_same_float32():
    for v in _values(2):
        text = _parse(FLOAT.literal(float(v)))
        assert text.endswith("f")
        assert np.float32(text[:-1]) == np.float32(v)


@pytest.mark.parametrize("v", [1e39, -1e39, 1e-39, float("nan"), float("inf")])
def test_float_refuses_values_it_cannot_hold(v):
    with pytest.raises(ValueError, match=r"float|finite"):
        FLOAT.literal(v)


def test_unknown_operation_is_refused():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.atan2(x, 2.0)], ["x"], ["y"])
    with pytest.raises(ValueError, match="no C printing rule"):
        print_function(f, "f", DOUBLE, "double")


def _compile_and_call(tmp_path, source: str, n_out: int, args) -> list[float]:
    """Compile a printed ``static void f(const double *x, double *y)`` and call it once."""
    ffi = cffi.FFI()
    ffi.cdef("void call(const double *x, double *y);")
    ffi.set_source(f"_cprint_{tmp_path.name}", source + "\nvoid call(const double *x, double *y)"
                   " { f(x, y); }\n", extra_compile_args=["-std=c99", "-O2"])  # fmt: skip
    so = ffi.compile(tmpdir=str(tmp_path), verbose=False)
    name = f"_cprint_{tmp_path.name}"
    spec = importlib.util.spec_from_file_location(
        name, so, loader=importlib.machinery.ExtensionFileLoader(name, so)
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    x, y = mod.ffi.new("double[]", list(args)), mod.ffi.new("double[]", n_out)
    mod.lib.call(x, y)
    return list(y)


def test_shared_reciprocals_turn_repeated_divisions_into_multiplications(tmp_path):
    x = ca.SX.sym("x", 4)
    d = x[3] * x[3] + 1.0  # divides three times; x[2] divides once
    f = ca.Function("f", [x], [ca.vertcat(x[0] / d, x[1] / d / d, 1.0 / d, x[0] / x[2])],
                    ["x"], ["y"])  # fmt: skip
    plain = print_function(f, "f", DOUBLE, "double")
    shared = print_function(f, "f", DOUBLE, "double", share_reciprocals=True)
    assert plain.count(" / ") == 5 and shared.count(" / ") == 2  # 1/d once, x0/x2 untouched
    args = [0.3, -1.7, 2.5, 0.8]
    expected = [float(v) for v in np.asarray(f(args)).ravel()]
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    got_plain = _compile_and_call(tmp_path / "a", plain, 4, args)
    got_shared = _compile_and_call(tmp_path / "b", shared, 4, args)
    assert got_plain == expected  # the instruction list as CasADi runs it
    np.testing.assert_allclose(got_shared, expected, rtol=4e-16)  # an ulp per shared division


def test_signature_comment_sizes_notes_and_wrapping():
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2, 2)
    f = ca.Function("g", [x, p], [x * p[0, 1], ca.sum1(x)], ["x", "p"], ["y", "s"])
    name = "a_rather_long_kernel_name_" * 2
    text = print_function(f, name, DOUBLE, "double", notes={"x": "indices X_* in a.h"})
    head = text[: text.index("static void")]
    assert "x[3] (indices X_* in a.h), p[4] (2 x 2, column-major)" in head
    assert "outputs: y[3], s[1]" in head
    assert all(len(line) <= 100 for line in text.splitlines())
    body = text[text.index("{") + 1 : text.rindex("}")].strip("\n").splitlines()
    assert all(line.startswith("    ") and not line.startswith("     ") for line in body)
    with pytest.raises(ValueError, match="notes name no input or output: q"):
        print_function(f, "g", DOUBLE, "double", notes={"q": "?"})
