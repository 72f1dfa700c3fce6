"""The paper check's results: which printed equations differ, by what, and what it does."""

from __future__ import annotations

import tomllib

import pytest
import sympy as sp

from conftest import REPO
from verify import paper_check as pc
from verify import points
from verify import tolerances as tol

DIFFERING = {"27", "34u", "34Xi", "50u", "50Xi"}


@pytest.fixture(scope="module")
def rows():
    return {r.id: r for r in pc.check_expressions()}


def test_every_equation_13_to_52_has_a_row():
    ids = {e["id"] for e in pc.load_equations()}
    numbers = {int("".join(ch for ch in i if ch.isdigit())) for i in ids}
    assert numbers == set(range(13, 53))


def test_exactly_the_expected_rows_differ(rows):
    assert {i for i, r in rows.items() if r.status == "differs"} == DIFFERING
    assert all(r.status == "consistent" for i, r in rows.items() if i not in DIFFERING)


def _residual(row) -> sp.Expr:
    return sp.sympify(row.evidence.removeprefix("printed - derived = "))


def test_the_residuals_name_each_misprint(rows):
    a_yd2, yd3, a_W1_W1, a_W1_dW1, Xi, Xi_p, g, c3, k3, z3 = sp.symbols(
        "a_yd2 yd3 a_W1_W1 a_W1_dW1 Xi Xi_p g c3 k3 z3"
    )
    # (27): the y_d''' term is missing from d alpha2/dt
    assert sp.simplify(_residual(rows["27"]) - (-a_yd2 * yd3)) == 0
    # (34) Xi: W1 where dW1/dt belongs, and the same missing term
    assert sp.simplify(_residual(rows["34Xi"]) - (a_W1_W1 - a_W1_dW1 - a_yd2 * yd3)) == 0
    # (34) u: Xi enters with the wrong sign (printed + derived, not their difference)
    assert sp.simplify(_residual(rows["34u"]) + (Xi + Xi_p) / g) == 0
    # (50) u: the same, and k3 printed for c3
    assert sp.simplify(_residual(rows["50u"]) - (c3 * z3 - k3 * z3 - Xi - Xi_p) / g) == 0


def test_a_wrong_printed_form_would_be_caught():
    eqs = [{"id": "17", "quantity": "alpha1", "printed": "yd1 + c1*z1"}]
    (row,) = pc.check_expressions(eqs)
    assert row.status == "differs"


def test_vocabulary_derivation_matches_the_compiled_graph(cfg):
    errors = pc.validate_against_graph(cfg, points.sample(cfg, 100, seed=4))
    assert max(errors.values()) <= tol.VOCABULARY_VS_GRAPH, errors


def test_numbers_against_physics_and_theory(cfg):
    raw = tomllib.loads((REPO / "configs" / "paper_as_printed.toml").read_text())
    status = {r.id: r.status for r in pc.check_numbers(raw, cfg)}
    assert status["kc3"] == status["x3(0)"] == status["kc2 >= kb2 + B1"] == "differs"
    assert status["Assumption 1"] == status["Table 1"] == "consistent"


def test_printed_xi_sign_breaches_a_barrier_and_the_derived_law_does_not(cfg, tmp_path):
    sims = {
        r.quantity: r
        for r in pc.simulate_printed(cfg, tmp_path, only=["derived", "Xi sign as printed"])
    }
    assert sims["derived"].status == "runs"
    assert sims["Xi sign as printed"].status == "fault"
    # the wrong sign drives a state out of its bound within the first milliseconds
    assert "ERR_STATE (status -6)" in sims["Xi sign as printed"].evidence
