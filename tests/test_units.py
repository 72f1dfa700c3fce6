"""Dimensional analysis of the paper (verify/units.py over verify/data/units.toml)."""

from __future__ import annotations

import copy
import tomllib

import pytest

from verify import paper_check as pc
from verify import units

# The unit checks that fail on the paper as printed and on the derived law, each for a reason
# docs/paper-check.md gives: Young's inequality with weight 1, (34)'s W1 for dW1/dt, one width
# for the vector input of (11)/(47), (7)'s missing Dm/J, (42)'s V for dV/dt, (6)'s missing dot.
FAILING = {
    "(6a) printed",
    "(7)",
    "(11) Z2",
    "(37)",
    "(39)",
    "(42)",
    "(42) b",
    "(47)",
    "(24)",
    "(34u)",
    "(34Xi)",
    "(49)",
    "(50u)",
    "(50Xi)",
    "derived alpha2",
    "derived Xi",
    "derived u",
}


@pytest.fixture(scope="module")
def raw():
    return tomllib.loads(units.DATA.read_text())


@pytest.fixture(scope="module")
def result():
    return pc.check_units()


def _found(result, symbol):
    return next(q for q in result.quantities if q.symbol == symbol)


@pytest.mark.parametrize(
    "text, vec",
    [
        ("m**3/s/V/Pa**(1/2)", (-0.5, 3.5, 0, -1, 0)),
        ("N/(rad*kg*m)", (0, 0, -2, 0, -1)),
        ("deg/s", (0, 0, -1, 0, 1)),
        ("N*m*s/rad", (1, 2, -1, 0, -1)),
        ("1", (0, 0, 0, 0, 0)),
    ],
)
def test_parse_unit(text, vec):
    assert tuple(float(v) for v in units.parse_unit(text)) == vec


@pytest.mark.parametrize("bad", ["furlong/s", "m + s", "2**m"])
def test_a_bad_unit_is_refused(bad):
    with pytest.raises(ValueError, match="unit"):
        units.parse_unit(bad)


def test_every_symbol_gets_a_unit(result):
    assert all(q.determined for q in result.quantities), [
        q.symbol for q in result.quantities if not q.determined
    ]


def test_exactly_the_expected_checks_fail(result):
    assert {e.id for e in result.failed} == FAILING


@pytest.mark.parametrize(
    "symbol, unit",
    [
        ("c1", "s^-1"),
        ("c2", "s^-1"),
        ("c3", "s^-1"),
        ("sigma1", "s^4"),
        ("sigma2", "s^6"),
        ("tau1", "s^3"),
        ("tau2", "s^5"),
        ("kb3", "s^-2"),
        ("x3", "s^-2"),
        ("W1", "s^-2"),
        ("W2", "s^-3"),
        ("rho1sq_46", "s^-2"),
        ("g", "s^-3 V^-1"),
        ("b", "s^-1"),
    ],
)
def test_implied_units(result, symbol, unit):
    assert _found(result, symbol).unit == unit


def test_young_terms_are_named(result):
    (fail,) = result.equation("(24)").failures
    assert fail.term == "-z2/(kb2**2 - z2**2)" and (fail.got, fail.want) == ("s", "s^-2")
    terms = {f.term for f in result.equation("(34Xi)").failures}
    assert "W1*P(alpha2, W1)" in terms  # (34)'s W1 where dW1/dt belongs: s^-2 vs s^-3


def test_printed_kt_is_a_unit_misprint(result):
    (m,) = result.misprints
    assert m.symbol == "kt" and {"(5)", "(3)-(5) kt"} <= set(m.breaks)
    assert result.equation("(5)").ok


def test_the_radian_matters_only_where_table_1_needs_rad_1(result):
    assert not result.equation("(1)").ok_angle  # J kg m^2 against Dm m^3/rad
    assert result.equation("(2)").ok_angle and result.equation("Assumption 2 x3").ok_angle


@pytest.mark.slow
def test_a_planted_wrong_unit_in_the_table_is_caught(raw):
    bad = copy.deepcopy(raw)
    b = next(q for q in bad["quantity"] if q["symbol"] == "B")
    b["unit"] = "N*m/rad"  # viscous friction without the s
    res = units.check(units.table_from_dict(bad), pc.unit_equations())
    assert not res.equation("Table 1 B").ok
    assert res.equation("(1)").ok  # B appears nowhere else in the model


@pytest.mark.slow
def test_a_planted_term_with_a_wrong_unit_is_caught(raw):
    bad = copy.deepcopy(raw)
    eq = next(e for e in bad["equation"] if e["id"] == "(6b)")
    eq["text"] = "D(x2) = x3 + phi1 + d1 + x2"  # a velocity in an acceleration equation
    res = units.check(units.table_from_dict(bad), pc.unit_equations())
    (fail,) = res.equation("(6b)").failures
    assert (fail.term, fail.got, fail.want) == ("x2", "s^-1", "s^-2")


def test_a_quantity_needs_exactly_one_of_unit_or_implied_by(raw):
    bad = copy.deepcopy(raw)
    bad["quantity"][0]["implied_by"] = "(1)"
    with pytest.raises(ValueError, match="exactly one"):
        units.table_from_dict(bad)


def test_a_symbol_without_a_unit_is_refused(raw):
    bad = copy.deepcopy(raw)
    bad["equation"].append({"id": "x", "where": "", "text": "x1 = nowhere"})
    with pytest.raises(ValueError, match="nowhere"):
        units.check(units.table_from_dict(bad), pc.unit_equations())
