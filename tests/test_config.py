"""Config loading and validation: every error names the field, the value and the rule."""

from __future__ import annotations

import copy
import tomllib

import pytest

from codegen import config, scenario
from conftest import REPO

PAPER = REPO / "configs" / "paper.toml"
AS_PRINTED = REPO / "configs" / "paper_as_printed.toml"


@pytest.fixture
def raw() -> dict:
    return tomllib.loads(PAPER.read_text())


def reasons(raw: dict) -> list[str]:
    with pytest.raises(config.ConfigError) as info:
        scenario.from_dict(raw)
    assert isinstance(info.value, ValueError)
    return info.value.reasons


def test_default_loads_in_si_units(cfg):
    assert cfg.controller.sigma == pytest.approx((1 / 1.7, 1 / 1.5))
    assert cfg.kc[0] == pytest.approx(11 * 3.141592653589793 / 180)
    assert cfg.reference.bounds[0] == pytest.approx(10 * 3.141592653589793 / 180)
    assert cfg.kc[2] < cfg.plant.x3_of_supply


def test_paper_as_printed_is_rejected_with_every_reason():
    with pytest.raises(config.ConfigError) as info:
        scenario.load(AS_PRINTED)
    found = info.value.reasons
    # kc3 = 18000 and x3(0) = 10000 are load pressures above the supply: g in (9) undefined.
    assert any(r.startswith("constraints.kc[2] = 18000.0") and "supply" in r for r in found)
    assert any(r.startswith("initial.x[2] = 10000.0") and "supply" in r for r in found)
    # network 2's centres on [-2, 2] leave x3 (bound 18000) uncovered
    assert any(r.startswith("rbf.s2.centres") and "x3" in r for r in found)
    assert len(found) == 3, found


def test_digest_is_stable_and_value_sensitive(cfg, raw):
    assert cfg.digest() == scenario.load(PAPER).digest()
    raw["controller"]["c"][0] = 227.0
    assert scenario.from_dict(raw).digest() != cfg.digest()


@pytest.mark.parametrize("field", ["J", "Dm", "Ct", "kt", "B", "beta_e", "Vt", "Ps"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_physical_parameter(raw, field, value):
    raw["plant"][field] = value
    assert any(r.startswith(f"plant.{field} = {value!r}") and "> 0" in r for r in reasons(raw))


@pytest.mark.parametrize(
    "section, key, index",
    [
        ("controller", "c", 1),
        ("controller", "tau", 0),
        ("controller", "kb", 2),
        ("controller", "sigma_inv", 1),
        ("constraints", "kc", 1),
    ],
)
def test_non_positive_design_value(raw, section, key, index):
    raw[section][key][index] = -2.0
    assert any(r.startswith(f"{section}.{key}[{index}] = -2.0") for r in reasons(raw))


def test_assumption_1_reference_must_stay_inside_kc1(raw):
    raw["reference"]["terms"][0]["amplitude"] = 0.2  # A0 = 0.235 rad > kc1 = 0.192 rad
    found = reasons(raw)
    assert any(r.startswith("constraints.kc[0]") and "Assumption 1" in r for r in found)


def test_kc3_reaching_supply_pressure(raw):
    raw["constraints"]["kc"][2] = 2900.0  # exactly Dm*Ps/J
    assert any(r.startswith("constraints.kc[2] = 2900.0") and "supply" in r for r in reasons(raw))


@pytest.mark.parametrize("i, value", [(0, 0.06), (1, -0.9), (2, 2500.0)])
def test_initial_state_outside_its_barrier(raw, i, value):
    raw["initial"]["x"][i] = value
    if i == 1:
        raw["constraints"]["kc"][1] = 1.0  # keep |x2(0)| < kc2 so only the barrier rule fires
    elif i == 2:
        raw["controller"]["kb"][2] = 1000.0
    found = reasons(raw)
    assert any(f"z{i + 1}(0)" in r and "outside its barrier" in r for r in found), found


@pytest.mark.parametrize(
    "table, key, value, state",
    [("s1", "width", 0.05, "x2"), ("s2", "widths", [0.3490658503988659, 10.0], "x3")],
)
def test_rbf_nodes_must_cover_the_state_bounds(raw, table, key, value, state):
    raw["rbf"][table][key] = value
    found = reasons(raw)
    assert any(r.startswith(f"rbf.{table}.centres") and state in r for r in found), found


@pytest.mark.parametrize("width", [1e-25, 1e25])
def test_rbf_width_must_fit_a_float(raw, width):
    raw["rbf"]["s1"]["width"] = width
    assert any(r.startswith(f"rbf.s1.width = {width!r}") for r in reasons(raw))


def test_reference_frequency_range(raw):
    raw["reference"]["terms"][0]["omega"] = 1e110
    assert any(r.startswith("reference.terms[0].omega = 1e+110") for r in reasons(raw))


def test_kb1_wider_than_kc1_minus_a0(raw):
    raw["controller"]["kb"][0] = 0.05
    assert any(r.startswith("controller.kb[0] = 0.05") and "kb1 + A0" in r for r in reasons(raw))


@pytest.mark.parametrize("i", [1, 2])
def test_barrier_wider_than_its_state_bound(raw, i):
    raw["controller"]["kb"][i] = raw["constraints"]["kc"][i] * 1.01
    assert any(
        r.startswith(f"controller.kb[{i}] = ") and f"must be <= kc{i + 1}" in r
        for r in reasons(raw)
    )


def test_unknown_field_is_named(raw):
    raw["controller"]["gain"] = 1.0
    assert any(r.startswith("controller.gain: unknown field") for r in reasons(raw))


def test_missing_field_is_named(raw):
    del raw["plant"]["Vt"]
    assert "plant.Vt: missing required field" in reasons(raw)


@pytest.mark.parametrize("value", ["fast", True, [1.0]])
def test_wrong_type_is_named(raw, value):
    raw["controller"]["Ts"] = value
    assert any(r.startswith(f"controller.Ts = {value!r}: must be a number") for r in reasons(raw))


def test_wrong_vector_length(raw):
    raw["initial"]["W1"] = [1.0, 2.0]
    assert any(r.startswith("initial.W1") and "exactly 5" in r for r in reasons(raw))


def test_bad_barrier_choice(raw):
    raw["controller"]["barrier"] = "logarithmic"
    assert any(r.startswith("controller.barrier = 'logarithmic'") for r in reasons(raw))


def test_every_problem_is_listed_at_once(raw):
    bad = copy.deepcopy(raw)
    bad["plant"]["J"] = 0.0
    bad["controller"]["tau"][1] = 0.0
    bad["simulation"]["substeps"] = 0
    found = reasons(bad)
    assert len(found) >= 3
    assert {r.split(" ")[0] for r in found} >= {
        "plant.J",
        "controller.tau[1]",
        "simulation.substeps",
    }


def test_malformed_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant\nJ = 1\n")
    with pytest.raises(config.ConfigError, match="malformed TOML"):
        scenario.load(bad)


def test_missing_file(tmp_path):
    with pytest.raises(config.ConfigError, match="cannot read file"):
        scenario.load(tmp_path / "nope.toml")
