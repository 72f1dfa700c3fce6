"""The soak (verify.soak): short soaks whose figures are checked against the whole log of one
unchunked run, chunking that changes nothing, planted faults, non-finite values and broken
contracts that are caught, and the report that carries the figures."""

from __future__ import annotations

import dataclasses
import itertools
import json

import numpy as np
import pytest

from conftest import GENERATED, MANIFEST, REPO
from verify import build, simulate, soak

STEPS = 30_000  # 1.5 s of the paper's loop: ~0.1 s per soak
LOUD = 1e-2  # noise std / kc_i: trips ERR_STATE and ERR_BARRIER every few samples
ROLES = [b.role for b in MANIFEST.builds]


def figures(r: soak.BuildSoak) -> soak.BuildSoak:
    """The result without its timings (which differ from run to run)."""
    return dataclasses.replace(r, timing=None)


def episodes_of(status: np.ndarray) -> list[tuple[int, int, bool]]:
    """(first sample, length, recovered) of each maximal run of error samples: the oracle."""
    out, k = [], 0
    for error, run in itertools.groupby(status < 0):
        n = len(list(run))
        if error:
            out.append((k, n, k + n < len(status)))
        k += n
    return out


def one_run(clib, cfg, role, steps, std, seed, x0=None) -> simulate.Trajectory:
    """The same soak as one closed_loop call over the whole log, with the same noise."""
    ffi, lib = clib
    noise = np.random.default_rng(seed).standard_normal((steps, len(std))) * np.asarray(std)
    im = dataclasses.replace(cfg.implementation, noise_std=(0.0,) * len(std))
    return simulate.closed_loop(
        ffi, lib, cfg, barrier=role, duration=steps * cfg.controller.Ts, x0=x0,
        implementation=im, noise=noise if np.any(std) else None,
    )  # fmt: skip


@pytest.mark.parametrize("role", ROLES)
def test_chunks_continue_one_another_exactly(clib, cfg, role):
    ffi, lib = clib
    std, _ = soak.noise_std(cfg, LOUD)  # faults across the chunk boundaries too
    whole = soak.soak(ffi, lib, cfg, role, STEPS, std, 5, chunk=STEPS)
    assert sum(whole.statuses.values()) == STEPS
    for chunk in (STEPS // 3, 7_001, 1_000):
        parts = soak.soak(ffi, lib, cfg, role, STEPS, std, 5, chunk=chunk)
        assert figures(parts) == figures(whole), chunk
    other = soak.soak(ffi, lib, cfg, role, STEPS, std, 6, chunk=STEPS)
    assert figures(other) != figures(whole)  # the seed matters


@pytest.mark.parametrize("role", ROLES)
def test_the_figures_are_the_whole_logs(clib, cfg, role):
    ffi, lib = clib
    std, _ = soak.noise_std(cfg, LOUD)  # planted faults: the noise trips the state bounds
    r = soak.soak(ffi, lib, cfg, role, STEPS, std, 5, chunk=4_999)
    tr = one_run(clib, cfg, role, STEPS, std, 5)
    names = simulate.status_names(lib, MANIFEST.build(role).prefix)
    assert r.statuses == {names[c]: int(np.count_nonzero(tr.status == c)) for c in names}
    assert list(r.statuses)[:2] == ["OK", "SATURATED"]  # then the errors, -1, -2, ...
    assert set(r.statuses) == set(names.values())
    assert sum(r.statuses.values()) == r.steps == STEPS
    eps = episodes_of(tr.status)
    e = r.episodes
    assert e.count == len(eps) == sum(e.lengths.values())
    assert e.recovered == sum(rec for _, _, rec in eps)
    assert e.open_at_end == (bool(eps) and not eps[-1][2])
    if eps:
        longest = max(eps, key=lambda p: (p[1], -p[0]))
        assert (e.longest, e.longest_start) == (longest[1], longest[0])
        assert e.first_start == eps[0][0]
        assert e.first_status == names[int(tr.status[eps[0][0]])]
        lengths = np.array([n for _, n, _ in eps])
        assert list(e.lengths.values()) == [
            int(np.count_nonzero(lengths == 1)),
            int(np.count_nonzero((lengths >= 2) & (lengths <= 10))),
            int(np.count_nonzero((lengths >= 11) & (lengths <= 100))),
            int(np.count_nonzero((lengths >= 101) & (lengths <= 1000))),
            int(np.count_nonzero(lengths > 1000)),
        ]
    rx, rz = tr.ratios(cfg.kc, cfg.controller.kb)
    assert r.ratio_x == tuple(rx) and r.ratio_z == tuple(rz)
    assert len(r.weights) == len(tr.W)
    for w, W in zip(r.weights, tr.W, strict=True):
        assert np.isfinite([w.min, w.max, w.norm_max]).all()
        assert (w.min, w.max) == (W.min(), W.max())
        np.testing.assert_allclose(w.norm_max, np.linalg.norm(W, axis=1).max(), rtol=1e-15)
    np.testing.assert_array_equal(r.x_end, tr.x_end)
    assert r.nonfinite == soak.NonFinite(0, 0, 0, 0, None, None)
    assert r.contract == soak.Contract(0, 0, 0)
    assert r.clean


def test_loud_noise_gives_faults_that_recover(clib, cfg):
    ffi, lib = clib
    quiet = soak.soak(ffi, lib, cfg, "log", STEPS, (0.0,) * 3, 1)
    assert quiet.episodes.count == 0 and quiet.statuses["OK"] > 0.99 * STEPS
    loud = soak.soak(ffi, lib, cfg, "log", STEPS, soak.noise_std(cfg, LOUD)[0], 1)
    e = loud.episodes
    assert loud.statuses["ERR_STATE"] > 0 and loud.statuses["ERR_BARRIER"] > 0
    assert e.count > 100 and e.recovered >= e.count - 1 and e.longest >= 2
    assert loud.clean  # faults are measured; the contract held on every error sample


def test_a_start_beyond_a_barrier_is_an_episode(clib, cfg):
    ffi, lib = clib
    x0 = np.array(cfg.initial.x)
    x0[0] += 2 * cfg.controller.kb[0]  # z1(0) = 2 kb1 (x1 still inside kc1)
    r = soak.soak(ffi, lib, cfg, "log", STEPS, (0.0,) * 3, 1, x0=x0, chunk=1_000)
    tr = one_run(clib, cfg, "log", STEPS, (0.0,) * 3, 1, x0=x0)
    eps = episodes_of(tr.status)
    e = r.episodes
    assert (e.first_start, e.first_status) == (0, "ERR_BARRIER")
    assert e.longest_start == 0 and e.longest == eps[0][1] > 1_000  # it spans chunks
    assert (e.count, e.recovered) == (len(eps), sum(rec for *_, rec in eps))
    assert e.recovered >= 1  # the reference comes back to x1 held by u = 0
    # a soak that ends inside the episode: counted, not recovered
    short = soak.soak(ffi, lib, cfg, "log", 100, (0.0,) * 3, 1, x0=x0, chunk=30)
    assert (short.episodes.count, short.episodes.recovered) == (1, 0)
    assert short.episodes.open_at_end and short.episodes.longest == 100


def test_a_non_finite_state_is_reported_with_its_first_sample(clib, cfg):
    ffi, lib = clib
    r = soak.soak(ffi, lib, cfg, "log", 300, (0.0,) * 3, 1, x0=[np.nan, 0.0, 0.0], chunk=70)
    assert r.nonfinite.x == 300 and r.nonfinite.first == 0 and r.nonfinite.first_what == "x"
    assert r.statuses["ERR_NONFINITE"] == 300 and not r.clean
    assert np.isnan(r.ratio_x[0])


def _trajectory(status, u, W, x=None) -> simulate.Trajectory:
    n = len(status)
    x = np.zeros((n, 3)) if x is None else np.asarray(x, float)
    return simulate.Trajectory(
        t=np.arange(n, dtype=float), x=x, yd=np.zeros((n, 4)), u=np.asarray(u, float),
        z=np.zeros((n, 3)), status=np.asarray(status), W=(np.asarray(W, float)[:, None],),
        x_end=x[-1], x_absmax=np.abs(x).max(axis=0), faults=int(np.sum(np.less(status, 0))),
    )  # fmt: skip


def test_the_tally_across_chunk_boundaries(cfg):
    names = {0: "OK", 1: "SATURATED", -3: "ERR_BARRIER", -6: "ERR_STATE"}
    build_entry = MANIFEST.build("log")
    # episodes: [1, 2] (inside chunk 1), [4, 7] (over chunks 1 to 3), [9] open at the end
    chunks = [[0, -3, -3, 0, -3], [-6], [-6, -6, 1], [-3]]
    t = soak._Tally(cfg, names, 3, 1, u_max=10.0)
    k0 = 0
    for c in chunks:
        t.add(_trajectory(c, np.zeros(len(c)), np.ones(len(c))), k0)
        k0 += len(c)
    r = t.result(build_entry, k0, np.zeros(3), soak.Timing(0, 0, 0))
    assert r.statuses == {"OK": 2, "SATURATED": 1, "ERR_BARRIER": 4, "ERR_STATE": 3}
    assert r.episodes == soak.Episodes(
        count=3, recovered=2, open_at_end=True, longest=4, longest_start=4, first_start=1,
        first_status="ERR_BARRIER", lengths={"1": 1, "2-10": 2, "11-100": 0, "101-1000": 0,
                                             "> 1000": 0},
    )  # fmt: skip
    assert r.contract == soak.Contract(0, 0, 0) and r.clean
    # broken contracts: u != 0 on an error, |u| > u_max, weights moved by an error sample
    # (the last one between chunks)
    t = soak._Tally(cfg, names, 3, 1, u_max=10.0)
    t.add(_trajectory([0, -3, 0, -3], [11.0, 0.5, -10.0, 0.0], [1, 1, 1, 1]), 0)
    t.add(_trajectory([0, 0], [0.0, 0.0], [2, 2]), 4)
    r = t.result(build_entry, 6, np.zeros(3), soak.Timing(0, 0, 0))
    assert r.contract == soak.Contract(u_on_error=1, over_limit=1, weights_moved_on_error=1)
    assert not r.clean
    # an infinity in one row of the second chunk, and a NaN weight
    t = soak._Tally(cfg, names, 3, 1, u_max=0.0)
    t.add(_trajectory([0, 0], [0.0, 0.0], [1, 1]), 0)
    x = np.zeros((3, 3))
    x[1, 2] = np.inf
    t.add(_trajectory([0, 0, 0], [0.0, 0.0, 0.0], [1, np.nan, 1], x=x), 2)
    r = t.result(build_entry, 5, np.zeros(3), soak.Timing(0, 0, 0))
    assert r.nonfinite == soak.NonFinite(u=0, z=0, x=1, W=1, first=3, first_what="x, W")
    assert np.isnan(r.weights[0].min) and r.ratio_x[2] == np.inf


def test_the_noise_and_its_source(cfg):
    std, source = soak.noise_std(cfg)  # configs/paper.toml has none: the default
    np.testing.assert_array_equal(std, soak.DEFAULT_NOISE * np.asarray(cfg.kc))
    assert "default" in source
    std, source = soak.noise_std(cfg, 0.0)
    assert std == (0.0, 0.0, 0.0) and "--noise 0" in source
    own = dataclasses.replace(
        cfg, implementation=dataclasses.replace(cfg.implementation, noise_std=(1e-5, 0.0, 2.0))
    )
    assert soak.noise_std(own) == ((1e-5, 0.0, 2.0), "the config's noise_std")


@pytest.mark.drift  # the command's guard refuses any byte change of generated/
def test_the_command_writes_the_figures(tmp_path, cffi_cache, monkeypatch, capsys):
    monkeypatch.setattr(build, "default_cache", lambda: cffi_cache)
    out, data = tmp_path / "md", tmp_path / "data"
    args = ["--config", str(REPO / "configs" / "paper.toml"), "--generated", str(GENERATED),
            "--steps", "2e4", "--chunk", "6000", "--noise", str(LOUD), "--seed", "3",
            "--workers", "1", "--out", str(out), "--data", str(data)]  # fmt: skip
    assert soak.main(args) == 0
    assert not (out / "soak.json").exists() and not (data / "soak.md").exists()
    md = (out / "soak.md").read_text()
    got = json.loads((data / "soak.json").read_text())
    assert got["premises"]["seed"] == 3 and got["premises"]["steps"] == 20_000
    assert "--noise 0.01" in got["premises"]["command"]
    assert f"`{got['premises']['command']}`" in md
    assert len(got["premises"]["c_sha256"]) == 16 and got["premises"]["c_sha256"] in md
    assert [b["role"] for b in got["builds"]] == ROLES
    for b in got["builds"]:
        assert sum(b["statuses"].values()) == 20_000
    assert got["builds"][0]["episodes"]["count"] > 0  # the loud noise faults
    for name in got["builds"][0]["statuses"]:
        cells = " | ".join(f"{b['statuses'][name]:,}" for b in got["builds"])
        assert f"| status {name} | {cells} |" in md
    cells = " | ".join(f"{b['episodes']['count']:,}" for b in got["builds"])
    assert f"| fault episodes | {cells} |" in md
    cells = " | ".join(f"{b['ratio_z'][1]:.4g}" for b in got["builds"])
    assert f"| max abs(z2)/kb2 | {cells} |" in md
    cells = " | ".join(f"{b['weights'][1]['norm_max']:.4g}" for b in got["builds"])
    assert f"| max norm of W2 | {cells} |" in md
    assert "| non-finite rows u / z / x / W | 0 / 0 / 0 / 0 |" in md
    assert "numpy.random.default_rng(3)" in md and "after a fault" in md
    assert "[soak log] 100%" in capsys.readouterr().err  # progress was shown


@pytest.mark.slow  # builds each chain's C: 5-10 s
@pytest.mark.parametrize("name", ["dc_motor", "flexible_joint"])
def test_a_chain_config_soaks_too(tmp_path, cffi_cache, monkeypatch, name):
    monkeypatch.setattr(build, "default_cache", lambda: cffi_cache)
    args = ["--config", str(REPO / "configs" / f"{name}.toml"), "--steps", "3000",
            "--workers", "1", "--out", str(tmp_path), "--data", str(tmp_path)]  # fmt: skip
    assert soak.main(args) == 0
    got = json.loads((tmp_path / "soak.json").read_text())
    for b in got["builds"]:
        assert sum(b["statuses"].values()) == 3000
        assert len(b["ratio_x"]) == len(b["x_end"]) == len(got["premises"]["noise_std"])
    assert "# Soak: 3,000 closed-loop samples per build" in (tmp_path / "soak.md").read_text()


@pytest.mark.parametrize("steps", ["0", "1.5", "x", "-3"])
def test_bad_arguments_are_refused(tmp_path, steps):
    with pytest.raises(SystemExit) as e:
        soak.main(["--steps", steps, "--out", str(tmp_path)])
    assert e.value.code == 2
