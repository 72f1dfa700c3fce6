"""Ablations: each variant does what its name says, the normalised-quadratic build is the law
it claims to be, and the table tells the variants apart where the parts matter."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses

import numpy as np
import pytest

from conftest import GENERATED
from verify import ablation, build, kernel, points
from verify import tolerances as tol


@pytest.fixture(scope="module")
def normalised(cfg, cffi_cache):
    folder = ablation.normalised_build(cfg, cffi_cache)
    return folder, build.build(folder, cffi_cache)


@pytest.mark.slow
def test_the_normalised_build_is_the_normalised_law(cfg, normalised):
    """Its comparison build against the SymPy reference with mu = 1/kb^2, and not the paper's
    quadratic (mu = 1)."""
    _, (ffi, lib) = normalised
    comparison = build.manifest_of(lib).build("quadratic")
    assert comparison.barrier == "normalised"  # in the role of the paper's quadratic
    pts = points.sample(cfg, 2000, 11)
    c = kernel.evaluate_c(ffi, lib, comparison.prefix, cfg, pts)
    ref = kernel.evaluate_reference(cfg, pts, "normalised")
    quad = kernel.evaluate_reference(cfg, pts, "quadratic")
    for o in kernel.OUTPUTS:
        assert tol.normwise_error(c[o], ref[o]) <= tol.C_VS_REFERENCE
    assert tol.normwise_error(c["u"], quad["u"]) > 1e-3


def _task(cfg, cffi_cache, variant):
    libs = (("generated", str(GENERATED)), ("normalised", ""))
    return ablation.Task(cfg, variant, ablation.Scenario(), libs, str(cffi_cache))


@pytest.mark.slow
def test_each_variant_does_what_its_name_says(cfg, clib, cffi_cache):
    """Through the ablation's own path: networks off runs on W = 0 throughout, adaptation off
    on W(0) throughout, the derived controller adapts."""
    short = dataclasses.replace(cfg, simulation=dataclasses.replace(cfg.simulation, duration=0.05))
    _, off = ablation.trajectory(_task(short, cffi_cache, "networks off"))
    assert np.all(off.W1 == 0) and np.all(off.W2 == 0)
    _, frozen = ablation.trajectory(_task(short, cffi_cache, "adaptation off"))
    assert np.all(frozen.W1 == np.asarray(cfg.initial.W1))
    assert np.all(frozen.W2 == np.asarray(cfg.initial.W2))
    _, adapting = ablation.trajectory(_task(short, cffi_cache, "derived"))
    assert np.abs(adapting.W1 - np.asarray(cfg.initial.W1)).max() > 0


def _table(cfg, cffi_cache, scenario):
    with cf.ThreadPoolExecutor(2) as ex:
        return {
            o.variant: o
            for o in ablation._run_all(
                cfg, GENERATED, cffi_cache, ex,
                [(v, scenario) for v in ("derived", "networks off")],
            )
        }  # fmt: skip


@pytest.mark.slow
def test_the_table_changes_when_the_networks_matter(cfg, clib, cffi_cache, normalised):
    """With initial weights large enough that W^T S dominates (x300, x30000) the derived
    controller breaks a bound and switching the networks off keeps it; in the default
    scenario both hold with the same margin to 1e-3."""
    big = dataclasses.replace(
        cfg,
        initial=dataclasses.replace(
            cfg.initial,
            W1=tuple(300 * w for w in cfg.initial.W1),
            W2=tuple(30000 * w for w in cfg.initial.W2),
        ),
    )
    t = _table(big, cffi_cache, ablation.Scenario())
    assert not t["derived"].held and t["networks off"].held
    base = _table(cfg, cffi_cache, ablation.Scenario())
    assert base["derived"].held and base["networks off"].held
    assert abs(base["derived"].margin - base["networks off"].margin) < 1e-3


@pytest.mark.slow
def test_scenarios_drawn_by_the_search_are_admissible(cfg):
    rng = np.random.default_rng(1)
    for sc in ablation.draw(cfg, rng, 10):
        c, x0 = ablation.apply(cfg, sc)
        assert c.reference.bounds[1] < cfg.kc[1]
        assert np.all(np.abs(x0) < np.asarray(cfg.kc))
        assert c.reference.bounds[0] <= cfg.reference.bounds[0] * (1 + 1e-12)


def test_a_scenario_changes_what_it_names(cfg):
    sc = ablation.Scenario(amplitude=0.5, speed=2.0, torque=10.0, torque_omega=3.0, friction=2.0)
    c, _ = ablation.apply(cfg, sc)
    assert c.reference.bounds[0] == pytest.approx(0.5 * cfg.reference.bounds[0])
    assert c.reference.bounds[1] == pytest.approx(cfg.reference.bounds[1])
    assert c.plant.friction.coulomb == 2 * cfg.plant.friction.coulomb
    assert c.plant.disturbance.torque_amplitude == 10.0
