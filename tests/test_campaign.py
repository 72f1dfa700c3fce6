"""The Monte Carlo campaign: seeded runs are reproducible alone, the same code runs on a
process pool and on a (local) Dask cluster with identical results, and a broken constraint is
reported as such."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json

import numpy as np
import pytest

from conftest import GENERATED, REPO
from verify import build, campaign, campaign_runs

CONFIG = REPO / "configs" / "paper.toml"
RUNS = 16  # two of each kind
DURATION = 0.3


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cffi")
    build.build(GENERATED, cache)  # built once; every worker loads it
    return campaign.tasks(RUNS, 7, DURATION, CONFIG, GENERATED, cache)


@pytest.fixture(scope="module")
def pooled(work):
    with cf.ProcessPoolExecutor(2) as ex:
        return campaign.run_campaign(work, ex)


@pytest.mark.slow
def test_every_kind_runs_and_nominal_kinds_keep_the_constraints(pooled):
    assert [r.index for r in pooled] == list(range(RUNS))
    assert {r.kind for r in pooled} == set(campaign.KINDS)
    for r in pooled:
        assert sum(r.statuses.values()) == round(
            DURATION / campaign_runs.config_of(str(CONFIG)).controller.Ts
        )
        assert r.held == (r.margin > 0 and not any(k.startswith("ERR") for k in r.statuses))
    # the mildest kinds, at these spreads, keep every bound in a short run
    for r in pooled:
        if r.kind in ("friction and leakage", "timing jitter", "disturbances"):
            assert r.held, r


@pytest.mark.slow
def test_a_run_reruns_alone_to_the_same_numbers(work, pooled):
    for i in (3, RUNS - 1):
        assert campaign.run_one(work[i]) == pooled[i]


def test_the_draws_differ_between_runs_and_seeds():
    cfg = campaign_runs.config_of(str(CONFIG))
    a = campaign.draw(cfg, "plant mismatch", np.random.default_rng([7, 0]), 10)[5]
    b = campaign.draw(cfg, "plant mismatch", np.random.default_rng([7, 8]), 10)[5]
    c = campaign.draw(cfg, "plant mismatch", np.random.default_rng([8, 0]), 10)[5]
    assert a != b and a != c


@pytest.mark.slow
def test_a_valve_too_weak_to_follow_breaks_a_constraint_and_says_so(work):
    weak = dataclasses.replace(
        work[4], kind="valve limit", spread=campaign.Spread(u_max=(0.01, 0.02))
    )
    r = campaign.run_one(weak)
    assert not r.held and r.margin < 0
    assert r.statuses.get("ERR_BARRIER", 0) + r.statuses.get("ERR_STATE", 0) > 0
    assert r.first_fault is not None


@pytest.mark.slow
@pytest.mark.dask
def test_the_same_code_runs_on_a_dask_cluster(work, pooled):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = campaign.run_campaign(work, client.get_executor())
    assert on_dask == pooled


@pytest.mark.slow
def test_summary_and_report(pooled, tmp_path):
    rows = campaign.summary(pooled)
    assert [r["kind"] for r in rows] == list(campaign.KINDS)
    for row in rows:
        rs = [r for r in pooled if r.kind == row["kind"]]
        assert row["held"] == sum(r.held for r in rs) / len(rs)
        assert row["worst_margin"] == min(r.margin for r in rs if r.held == min(x.held for x in rs))
    text = campaign.markdown(pooled, rows, DURATION, 7)
    assert f"python -m verify.campaign --seed 7 --runs {RUNS} --duration {DURATION:g}" in text


@pytest.mark.slow
@pytest.mark.drift  # the command's guard refuses any byte change of generated/
def test_the_command_writes_the_report_and_reruns_one_case(tmp_path, capsys):
    args = ["--runs", "8", "--duration", "0.2", "--seed", "3", "--out", str(tmp_path / "md"),
            "--data", str(tmp_path), "--workers", "2", "--config", str(CONFIG),
            "--generated", str(GENERATED)]  # fmt: skip
    assert campaign.main(args) == 0
    assert (tmp_path / "md" / "campaign.md").is_file()
    assert (tmp_path / "md" / "figures" / "campaign_margins.png").stat().st_size > 1000
    assert json.loads((tmp_path / "campaign.json").read_text())["runs"] == 8
    runs = json.loads((tmp_path / "runs.json").read_text())
    assert [r["index"] for r in runs] == list(range(8))
    assert "[campaign] 8/8 runs" in capsys.readouterr().err  # progress was shown
    assert campaign.main([*args, "--only", "5"]) == 0
    assert json.loads(capsys.readouterr().out) == runs[5]


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(SystemExit) as e:
        campaign.main(["--runs", "0", "--out", str(tmp_path)])
    assert e.value.code == 2
    with pytest.raises(SystemExit):
        campaign.main(["--runs", "4", "--only", "9", "--out", str(tmp_path)])
