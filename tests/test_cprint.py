"""The C printer: literals round-trip, unknown operations are refused."""

from __future__ import annotations

import casadi as ca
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
