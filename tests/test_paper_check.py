"""The paper check's results: which printed equations differ, by what, and what it does."""

from __future__ import annotations

import dataclasses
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


@pytest.mark.slow
def test_exactly_the_expected_rows_differ(rows):
    assert {i for i, r in rows.items() if r.status == "differs"} == DIFFERING
    assert all(r.status == "consistent" for i, r in rows.items() if i not in DIFFERING)


def _residual(row) -> sp.Expr:
    return sp.sympify(row.evidence.removeprefix("printed - derived = "))


@pytest.mark.slow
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


@pytest.mark.slow
def test_vocabulary_derivation_matches_the_compiled_graph(cfg):
    errors = pc.validate_against_graph(cfg, points.sample(cfg, 100, seed=4))
    assert max(errors.values()) <= tol.VOCABULARY_VS_GRAPH, errors


def test_numbers_against_physics_and_theory(cfg):
    raw = tomllib.loads((REPO / "configs" / "paper_as_printed.toml").read_text())
    status = {r.id: r.status for r in pc.check_numbers(raw, cfg)}
    assert status["kc3"] == status["x3(0)"] == status["kc2 >= kb2 + B1"] == "differs"
    assert status["Assumption 1"] == status["Table 1"] == "consistent"


@pytest.mark.slow
def test_printed_xi_sign_breaches_a_barrier_and_the_derived_law_does_not(sims):
    assert sims["derived"].status == "runs"
    assert sims["Xi sign as printed"].status == "fault"
    # the wrong sign drives a state out of its bound within the first milliseconds
    assert "ERR_STATE (status -6)" in sims["Xi sign as printed"].evidence
    assert sims["Xi sign as printed"].t_fault < 0.01


# ---------------------------------------------------------------------------------------------
# The premises, the theorem's constants, the prose, and the misprints against the derived law


def test_every_signal_the_law_reads_has_a_premise_row(cfg):
    rows = {r.signal: r for r in pc.check_signals(cfg)}
    read = pc.law_signals(cfg)
    assert set(read) <= set(rows)
    assert not [r.signal for r in rows.values() if r.status in ("unlisted", "not read")]
    # the derived law reads y_d''' (through Xi); Assumption 1 bounds y_d^(i) for i <= 2 only
    assert read["yd3"] == ("u",)
    assert rows["yd3"].status == "uncovered"
    assert rows["yd2"].status == rows["yd0"].status == "covered"
    assert rows["W1"].status == "conclusion"  # bounded weights: Theorem 1's claim, not a premise


def test_removing_a_premise_uncovers_its_signal(cfg):
    data = tomllib.loads(pc.ASSUMPTIONS.read_text())
    a1 = next(p for p in data["premise"] if p["id"] == "Assumption 1")
    a1["covers"].remove("yd2:bounded")
    rows = {r.signal: r for r in pc.check_signals(cfg, data)}
    assert rows["yd2"].status == "uncovered"
    assert [n.kind for n in rows["yd2"].needs if n.property == "bounded"] == ["none"]


def test_a_signal_the_law_reads_without_an_entry_is_flagged(cfg):
    data = tomllib.loads(pc.ASSUMPTIONS.read_text())
    data["signal"] = [s for s in data["signal"] if s["name"] != "x3"]
    rows = {r.signal: r for r in pc.check_signals(cfg, data)}
    assert rows["x3"].status == "unlisted"


def test_theorem_constants(cfg):
    rows = {r.quantity: r for r in pc.theorem_constants(cfg)}
    A1, c1, kb1 = cfg.reference.bounds[1], cfg.controller.c[0], cfg.controller.kb[0]
    assert f"{A1 + c1 * kb1:.6g}" in rows["B1 = sup|alpha1|"].printed
    assert rows["kc1 = kb1 + A0"].status == "consistent"
    assert rows["kc2 >= kb2 + B1"].status == "differs"
    assert rows["kc3 >= kb3 + B2"].status == "differs"  # B2 infinite over the open barrier set
    # a proven B2 from the hook (verify/bounds.py) decides kc3's row: with kb3 = kc3 (the
    # config) no B2 > 0 fits; with kb3 = kc3 - 3 a B2 <= 2 does
    small = {"B2": (1.0, 2.0, "a test box")}
    row = {r.quantity: r for r in pc.theorem_constants(cfg, proven=small)}["kc3 >= kb3 + B2"]
    assert row.status == "differs" and "a test box" in row.evidence
    kb = (*cfg.controller.kb[:2], cfg.kc[2] - 3.0)
    narrow = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, kb=kb))
    row = {r.quantity: r for r in pc.theorem_constants(narrow, proven=small)}["kc3 >= kb3 + B2"]
    assert row.status == "consistent"


@pytest.fixture(scope="module")
def unit_result():
    return pc.check_units()


def _claims():
    # check_claims judges these four "differs" without a simulation (its verdicts table)
    fixed = {"garbled", "lyapunov_42", "basis_46", "basis_47"}
    return [
        pc.Row(e["id"], e["check"], "", "differs", "")
        for e in pc.load_equations()
        if e.get("check") in fixed
    ]


def _numbers(cfg):
    raw = tomllib.loads((REPO / "configs" / "paper_as_printed.toml").read_text())
    return pc.check_numbers(raw, cfg)


@pytest.mark.slow
def test_every_misnaming_with_evidence_is_confirmed(cfg, rows, unit_result):
    text = pc.check_text(list(rows.values()), _claims(), _numbers(cfg), unit_result)
    assert not [r.note for r in text if r.status == "NOT confirmed"]
    status = {r.note: r.status for r in text}
    assert status["tau1-squared"] == "text"
    assert status["widths-5"] == status["k3"] == status["kt-unit"] == "confirmed"
    assert status["sigma-inverse"] == "consistent"


@pytest.mark.slow
def test_a_misnaming_whose_evidence_fails_is_not_confirmed(cfg, rows, unit_result):
    entry = next(e for e in pc.load_text() if e["id"] == "x3-as-PL-in-7")
    wrong = dict(entry, confirm=["units_pass:(7)"])  # (7) as printed does not pass
    (row,) = pc.check_text(list(rows.values()), [], [], unit_result, entries=[wrong])
    assert row.status == "NOT confirmed"
    (row,) = pc.check_text(
        list(rows.values()), [], [], unit_result, paper="no such text", entries=[entry]
    )
    assert row.status == "NOT confirmed" and "QUOTE NOT FOUND" in row.evidence


@pytest.fixture(scope="module")
def sims(cfg, tmp_path_factory):
    """Every variant of (34), 0.1 s each, against a derived run."""
    rows = pc.simulate_printed(cfg, tmp_path_factory.mktemp("variants"), duration=0.1)
    return {r.quantity: r for r in rows}


@pytest.mark.slow
def test_each_misprint_changes_u_and_the_derived_law_against_itself_does_not(sims):
    assert set(sims) == set(pc.VARIANTS)
    assert sims["derived"].delta_u == 0.0 and sims["derived"].delta_z1 == 0.0
    for label in pc.VARIANTS[1:]:
        assert sims[label].delta_u > 0, label
