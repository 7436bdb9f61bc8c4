"""Studies: chunk-independent draws, the executor= convention (serial, process pool, Dask),
Monte Carlo of a mode and of a crane, and the ``inputshaping study`` command."""

import concurrent.futures as cf
import json
import math
import os
import pickle
import re
import signal
import subprocess
import sys
import threading
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy import stats

import inputshaping as ish
from inputshaping.cli import main
from inputshaping.study import chunk_ranges, draws, map_chunks
from inputshaping.study.executor import portable, unwrap

FS = 100.0
MOVE = ish.shape_velocity(ish.trapezoidal_velocity(1.0, 0.4, 0.5, FS), ish.zv(0.56), FS)
CRANE_PLANT = {"rope_length": ("uniform", 0.4, 1.0),
               "initial_swing_x": ("normal", 0.0, 0.01, -0.03, 0.03)}
MODE_PLANT = {"frequency": ("uniform", 3.0, 5.0), "damping": ("uniform", 0.01, 0.05)}


def crane_study(**kw):
    kw = {"crane": ish.Crane2D(), "plant": CRANE_PLANT, "n": 600, "seed": 7, "chunk": 150, **kw}
    return ish.monte_carlo(MOVE, **kw)


def same(a, b):
    assert a.table.keys() == b.table.keys()
    for k in a.table:
        assert np.array_equal(a.table[k], b.table[k]), k


# -- draws --------------------------------------------------------------------------------


def test_chunk_ranges_cover_and_bound():
    assert chunk_ranges(10, 3) == [(0, 3), (3, 6), (6, 9), (9, 10)]
    with pytest.raises(ish.ParameterError, match="chunk must be >= "):
        chunk_ranges(10**9, 1)


@pytest.mark.parametrize(("n", "chunk"), [(300, 1), (9001, 333), (9001, 4096), (9001, 5000),
                                          (9001, 20_000)])
def test_mode_draws_do_not_depend_on_chunk(n, chunk):
    ref = ish.monte_carlo(ish.zvd(4.0, 0.03), plant=MODE_PLANT, n=n, seed=3)
    same(ref, ish.monte_carlo(ish.zvd(4.0, 0.03), plant=MODE_PLANT, n=n, seed=3, chunk=chunk))


def test_mode_chunks_are_whole_blocks():
    # a chunk smaller than a block would evaluate the whole block and keep a slice of it
    calls = []
    mc = ish.monte_carlo(ish.zvd(4.0, 0.03), plant=MODE_PLANT, n=9001, seed=3, chunk=333,
                         progress=lambda done, total: calls.append((done, total)))
    assert mc.chunk == 4096
    assert calls == [(3, 3)]            # the three chunks run as one task (TASK_LEAST)
    assert ish.monte_carlo(ish.zv(4.0), plant=MODE_PLANT, n=100, seed=3, chunk=5000).chunk == 100


def test_mode_given_samples_on_a_dask_cluster(cluster):
    _, client = cluster
    f = np.random.default_rng(0).uniform(3.0, 5.0, 9000)
    kw = {"plant": {"frequency": f, "damping": ("uniform", 0.0, 0.05)}, "n": 9000, "seed": 4}
    ref = ish.monte_carlo(ish.zvd(4.0, 0.03), **kw)
    same(ref, ish.monte_carlo(ish.zvd(4.0, 0.03), executor=client, chunk=1000, **kw))
    np.testing.assert_array_equal(ref.table["frequency"], f)


def test_a_setup_pickles_once_and_unpickles_once_per_process():
    setup = ish.monte_carlo(ish.zvd(4.0, 0.03), plant=MODE_PLANT, n=10, seed=3)._setup
    data = pickle.dumps(setup)
    assert pickle.dumps(setup) == data
    got = pickle.loads(data)
    assert pickle.loads(data) is got        # the second chunk of a study reuses the first's
    assert got is not setup
    from inputshaping.study.montecarlo import _mode_chunk

    same_table = _mode_chunk(0, 10, got), _mode_chunk(0, 10, setup)
    assert all(np.array_equal(same_table[0][k], same_table[1][k]) for k in same_table[1])


def test_draws_follow_their_distributions():
    n = 40_000
    plant = {"frequency": ("normal", 4.0, 0.5, 3.5, 5.0), "damping": ("uniform", 0.0, 0.1)}
    mc = ish.monte_carlo(ish.zv(4.0), plant=plant, n=n, seed=11)
    f, z = mc.table["frequency"], mc.table["damping"]
    tn = stats.truncnorm((3.5 - 4.0) / 0.5, (5.0 - 4.0) / 0.5, loc=4.0, scale=0.5)
    # Kolmogorov-Smirnov against the exact laws; p < 1e-4 would be a real departure
    assert stats.kstest(f, tn.cdf).pvalue > 1e-4
    assert stats.kstest(z, stats.uniform(0.0, 0.1).cdf).pvalue > 1e-4
    assert f.min() >= 3.5
    assert f.max() <= 5.0
    # independent streams: the two parameters are uncorrelated, and other seeds differ
    assert abs(np.corrcoef(f, z)[0, 1]) < 4 / math.sqrt(n)
    other = ish.monte_carlo(ish.zv(4.0), plant=plant, n=n, seed=12)
    assert not np.array_equal(other.table["frequency"], f)


def test_adding_a_parameter_keeps_the_others_draws():
    a = ish.monte_carlo(ish.zv(4.0), plant={"frequency": ("uniform", 3, 5)}, n=5000, seed=1)
    b = ish.monte_carlo(ish.zv(4.0), plant=MODE_PLANT, n=5000, seed=1)
    assert np.array_equal(a.table["frequency"], b.table["frequency"])


def test_given_samples_and_constants():
    f = np.linspace(3.0, 5.0, 1000)
    mc = ish.monte_carlo(ish.zvd(4.0), plant={"frequency": f, "damping": 0.02}, n=1000,
                         seed=0, chunk=77)
    assert np.array_equal(mc.table["frequency"], f)
    assert np.all(mc.table["damping"] == 0.02)
    assert mc.plant["frequency"] == ["samples", 1000]


def test_seed_none_is_recorded_and_repeats():
    a = ish.monte_carlo(ish.zv(4.0), plant=MODE_PLANT, n=100)
    same(a, ish.monte_carlo(ish.zv(4.0), plant=MODE_PLANT, n=100, seed=a.seed))


# -- a vibration mode --------------------------------------------------------------------


def test_mode_matches_the_closed_form():
    s = ish.zvd(4.0, 0.03)
    mc = ish.monte_carlo(s, plant=MODE_PLANT, n=2000, seed=5)
    f, z = mc.table["frequency"], mc.table["damping"]
    # eq. (1) of the CV paper written out here, independently of sensitivity.py
    w, t, a = 2 * np.pi * f[:, None], np.asarray(s.times), np.asarray(s.amplitudes)
    wd = w * np.sqrt(1 - z[:, None] ** 2)
    e = a * np.exp(z[:, None] * w * t)
    v = np.exp(-z * 2 * np.pi * f * t[-1]) * np.hypot((e * np.cos(wd * t)).sum(1),
                                                      (e * np.sin(wd * t)).sum(1))
    np.testing.assert_allclose(mc.table["residual_vibration"], v, rtol=1e-10, atol=1e-14)
    worst = mc.worst("residual_vibration", 5)
    assert mc.rerun(worst[0]) == mc.table["residual_vibration"][worst[0]]
    assert mc.scenario(worst[0]) == {"frequency": f[worst[0]], "damping": z[worst[0]]}


def test_percentiles_and_worst_against_numpy():
    mc = ish.monte_carlo(ish.zv(4.0), plant=MODE_PLANT, n=3001, seed=2)
    v = mc.table["residual_vibration"]
    q = [0, 2.5, 50, 95, 99.9, 100]
    np.testing.assert_array_equal(mc.percentile("residual_vibration", q), np.percentile(v, q))
    assert mc.percentile("residual_vibration", 50) == np.median(v)
    assert mc.percentile("frequency", 10, method="lower") == np.percentile(
        mc.table["frequency"], 10, method="lower")
    top = mc.worst("residual_vibration", 7)
    np.testing.assert_array_equal(v[top], np.sort(v)[::-1][:7])


def test_percentile_next_to_never_settled_scenarios():
    mc = ish.monte_carlo(ish.zv(4.0), plant={"frequency": [1.0, 2.0, 3.0, 4.0, 5.0]}, n=5,
                         seed=0)
    mc.table["residual_vibration"][:] = [1.0, 2.0, 3.0, np.inf, np.inf]
    got = mc.percentile("residual_vibration", [0, 50, 62.5, 75, 87.5, 100])
    np.testing.assert_array_equal(got, [1.0, 3.0, np.inf, np.inf, np.inf, np.inf])


# -- a crane ------------------------------------------------------------------------------


def test_crane_is_the_batch_simulation_and_reruns_alone():
    mc = crane_study(n=300)
    p = mc.table
    cranes = [ish.Crane2D(rope_length=r) for r in p["rope_length"]]
    opts = mc._setup.options
    ref = ish.simulate_crane_batch(cranes, MOVE.velocity, initial_swing=np.column_stack(
        [p["initial_swing_x"], np.zeros(300)]), **opts)
    np.testing.assert_array_equal(p["residual_swing_x"], ref.metrics["residual_swing_x"])
    np.testing.assert_array_equal(p["residual_swing"], np.maximum(
        ref.metrics["residual_swing_x"], ref.metrics["residual_swing_y"]))
    i = int(mc.worst("residual_swing", 1)[0])
    one = mc.rerun(i)
    assert one.residual_swing_x == p["residual_swing_x"][i]
    assert one.settle_time == p["settle_time"][i]
    # and the shaper does its job: residual swing far below the unshaped move's
    raw = ish.monte_carlo(
        ish.trapezoidal_velocity(1.0, 0.4, 0.5, FS), crane=ish.Crane2D(), plant=CRANE_PLANT,
        n=300, seed=7)
    assert mc.percentile("residual_swing", 50) < 0.3 * raw.percentile("residual_swing", 50)


def test_crane_serial_equals_chunked_and_process_pool():
    ref = crane_study(chunk=600)
    same(ref, crane_study(chunk=71))
    same(crane_study(n=40), crane_study(n=40, chunk=1))
    same(ref, crane_study(workers=2))
    with cf.ProcessPoolExecutor(2) as pool:
        same(ref, crane_study(executor=pool, chunk=100))


def test_crane_metrics_do_not_depend_on_their_blocks(monkeypatch):
    # short blocks where malloc's thresholds are fixed (Dask workers), long ones elsewhere
    from inputshaping.crane import metrics

    ref = crane_study(n=150)
    monkeypatch.setattr(metrics, "_FIXED_MALLOC", not metrics._FIXED_MALLOC)
    same(ref, crane_study(n=150))


def test_crane_on_a_dask_cluster_is_bit_identical(cluster):
    _, client = cluster
    ref = crane_study()
    same(ref, crane_study(executor=client))
    same(ref, crane_study(executor=client.get_executor(), chunk=37))


def batch_equal(a, b):
    assert len(a) == len(b)
    for name in ("time", "states", "command", "rope_length", "rope_rate", "target"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.force is None) == (b.force is None)
    if a.force is not None:
        assert np.array_equal(a.force, b.force)
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k]), k
    assert a.substeps == b.substeps
    assert a.cranes == b.cranes


@pytest.mark.parametrize("drive", ["kinematic", "force"])
def test_crane_batch_by_chunks_is_bit_identical(drive, cluster):
    rng = np.random.default_rng(3)
    b = 30 if drive == "kinematic" else 6
    # sorted ropes: every chunk has its own longest and shortest rope, so a chunk left to
    # choose its own length and substeps would step differently from the whole batch
    cranes = [ish.Crane2D(rope_length=r) for r in np.sort(rng.uniform(0.3, 1.2, b))]
    vx = np.outer(rng.uniform(0.5, 1.5, b), MOVE.velocity)
    swing = rng.normal(0.0, 0.01, (b, 2))
    kw = {"fs": FS, "drive": drive, "initial_swing": swing}
    ref = ish.simulate_crane_batch(cranes, vx, **kw)
    alone = ish.simulate_crane_batch(cranes[:3], vx[:3], **{**kw, "initial_swing": swing[:3]})
    assert alone.time.size < ref.time.size  # the chunks' own defaults would differ
    for where in ({"chunk": 2 if drive == "kinematic" else 3}, {"chunk": 7, "workers": 2},
                  {"executor": cluster[1], "chunk": 4}):
        batch_equal(ish.simulate_crane_batch(cranes, vx, **kw, **where), ref)


def test_crane_batch_chunks_share_hoists_and_commands():
    hoist = ish.Hoist(0.5, 1.0, 0.2, 2.0)
    vx = [MOVE.velocity, 0.5 * MOVE.velocity[:-30]]  # rows of two lengths, zero-padded
    ref = ish.simulate_crane_batch(ish.Crane2D(), vx, MOVE.velocity, FS,
                                   rope=[hoist, None], initial_swing=(0.01, 0.0))
    batch_equal(ish.simulate_crane_batch(ish.Crane2D(), vx, MOVE.velocity, FS,
                                         rope=[hoist, None], initial_swing=(0.01, 0.0),
                                         chunk=1), ref)


def test_crane_batch_concatenate_and_its_checks():
    a = ish.simulate_crane_batch(ish.Crane2D(), MOVE.velocity, fs=FS)
    b = ish.simulate_crane_batch(ish.Crane2D(rope_length=0.6), MOVE.velocity, fs=FS,
                                 duration=a.time[-1])
    both = ish.CraneBatchResponse.concatenate([a, b])
    assert len(both) == 2
    assert np.array_equal(both.states[1], b.states[0])
    assert both.response(1).residual_swing_x == b.response(0).residual_swing_x
    with pytest.raises(ish.ParameterError, match="one run"):
        ish.CraneBatchResponse.concatenate(
            [a, ish.simulate_crane_batch(ish.Crane2D(), MOVE.velocity, fs=FS, substeps=2)])
    with pytest.raises(ish.ParameterError, match="non-empty"):
        ish.CraneBatchResponse.concatenate([])
    with pytest.raises(ish.ParameterError, match="disagree"):
        ish.simulate_crane_batch([ish.Crane2D()] * 3, np.tile(MOVE.velocity, (4, 1)), fs=FS,
                                 chunk=2)
    with pytest.raises(ish.ParameterError, match="chunk"):
        ish.simulate_crane_batch(ish.Crane2D(), MOVE.velocity, fs=FS, chunk=0)
    for bad, match in (({"rope": [ish.SampledRope(np.full(10, 0.8), FS)]}, "Hoist"),
                       ({"duration": -1.0}, "duration"), ({"substeps": 0}, "substeps")):
        with pytest.raises(ish.ParameterError, match=match):
            ish.simulate_crane_batch(ish.Crane2D(), MOVE.velocity, fs=FS, chunk=2, **bad)


def test_a_killed_worker_does_not_change_the_numbers(cluster):
    _, client = cluster
    ref = crane_study(n=2400, chunk=100)
    pid = sorted(client.run(os.getpid).items())[0][1]
    killed = []

    def progress(done, total):
        if not killed:
            # SIGKILL mid-study: its nanny starts a new worker and the scheduler reruns the
            # chunks the dead one held
            killed.append(done)
            os.kill(pid, signal.SIGKILL)

    got = crane_study(n=2400, chunk=100, executor=client, progress=progress)
    assert len(killed) == 1
    assert killed[0] < 24       # mid-study: after the first task's chunks
    same(ref, got)
    client.wait_for_workers(2, timeout=60)
    assert pid not in client.run(os.getpid).values()  # it did die, and was replaced


# -- cancellation -------------------------------------------------------------------------

CALLS = []


def _slow_chunk(start, stop):
    CALLS.append(start)
    time.sleep(0.01)
    return start


def test_interrupt_cancels_the_chunks_not_started():
    CALLS.clear()

    def stop_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with cf.ThreadPoolExecutor(1) as pool, pytest.raises(KeyboardInterrupt):
        ish.map_chunks(_slow_chunk, 1000, chunk=10, executor=pool, progress=stop_after_two)
    assert 2 <= len(CALLS) <= 4  # the one running when interrupted finishes; 96 never run


def test_a_failed_chunk_stops_the_map():
    def fn(start, stop):
        raise ZeroDivisionError(start)

    with pytest.raises(ZeroDivisionError):
        ish.map_chunks(fn, 10, chunk=2, executor=cf.ThreadPoolExecutor(1))


def test_an_unpicklable_chunk_raises_instead_of_hanging_the_pool():
    # a process pool whose feeder thread cannot pickle a task may wait forever
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
        map_chunks(divmod, 4, chunk=2, args=(lambda: 0,), workers=1)


def test_portable_carries_a_shaper_bit_for_bit():
    s = ish.convolve(ish.ei(3.0, 0.03), ish.zvd(4.5, 0.05))  # nested read-only mappings
    # the shaper pickles by itself now; the wrapper still carries it the same way
    assert np.array_equal(pickle.loads(pickle.dumps(s)).times, s.times)
    back = pickle.loads(pickle.dumps(portable(s)))
    assert type(back) is type(s)
    assert np.array_equal(back.amplitudes, s.amplitudes)
    assert np.array_equal(back.times, s.times)
    assert back.design.keys() == s.design.keys()
    with pytest.raises(TypeError):
        back.design["frequency"] = 1.0  # still read-only
    assert unwrap(portable(s)) is s
    assert unwrap(s) is s


def test_map_chunks_slices_large_inputs_per_chunk():
    x = np.arange(10.0)
    got = ish.map_chunks(lambda a, b, part: (a, b, part.sum()), 10, chunk=4,
                         args=lambda a, b: (x[a:b],))
    assert got == [(0, 4, 6.0), (4, 8, 22.0), (8, 10, 17.0)]


# -- bad inputs ---------------------------------------------------------------------------


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"n": 0}, "n must be in 1"),
    ({"seed": -1}, "seed must be >= 0"),
    ({"chunk": 0}, "chunk must be in 1"),
    ({"plant": {}}, "plant must be a non-empty"),
    ({"plant": {"mass": ("uniform", 1, 2)}}, "unknown parameter"),
    ({"plant": {"damping": ("uniform", 0, 0.1)}}, "plant needs 'frequency'"),
    ({"plant": {"frequency": ("normal", 4.0, 1.0)}}, r"give the normal bounds"),
    ({"plant": {"frequency": ("uniform", 5, 3)}}, r"frequency\[0\] must be <="),
    ({"plant": {"frequency": ("gamma", 1, 2)}}, "must be \\('uniform'"),
    ({"plant": {"frequency": 4.0, "damping": ("uniform", 0.5, 1.0)}}, r"damping must lie in"),
    ({"plant": {"frequency": [1.0, 2.0]}}, "2 samples given for n = 10"),
    ({"executor": object()}, "executor must be"),
    ({"executor": cf.ThreadPoolExecutor(1), "workers": 2}, "not both"),
    ({"workers": 0}, "workers must be in 1"),
])
def test_mode_inputs_are_checked(kwargs, match):
    kw = {"plant": MODE_PLANT, "n": 10, "seed": 1, **kwargs}
    with pytest.raises(ish.ParameterError, match=match):
        ish.monte_carlo(ish.zv(4.0), **kw)


def test_crane_inputs_are_checked():
    with pytest.raises(ish.ParameterError, match="rope_length must lie in"):
        crane_study(plant={"rope_length": ("normal", 0.8, 0.2)})
    with pytest.raises(ish.ParameterError, match="initial_swing_x must lie in"):
        crane_study(plant={"initial_swing_x": ("uniform", -2.0, 0.0)})
    with pytest.raises(ish.ParameterError, match="crane must be a Crane2D"):
        ish.monte_carlo(MOVE, crane="big", plant=CRANE_PLANT, n=5)
    with pytest.raises(ish.ParameterError, match="shaper_or_move must be a velocity"):
        ish.monte_carlo(np.zeros(1), crane=ish.Crane2D(), plant=CRANE_PLANT, n=5)
    with pytest.raises(ish.ParameterError, match="one chunk"):
        crane_study(chunk=100_000, n=100_000)
    with pytest.raises(TypeError, match="unrecognized keyword"):
        crane_study(colour="red")
    with pytest.raises(ish.ParameterError, match="must be a shaper for a vibration mode"):
        ish.monte_carlo(MOVE, plant={"frequency": 1.0}, n=5)


def test_draw_support_is_checked_before_drawing():
    with pytest.raises(ish.ParameterError, match="mean 9 must lie within"):
        draws.parse("x", ("normal", 9.0, 1.0, 0.0, 1.0), 5, (-math.inf, math.inf, False))


# -- the command --------------------------------------------------------------------------


def write_spec(folder, **changes):
    spec = {"n": 400, "seed": 1, "chunk": 100, "plant": {"rope_length": ["uniform", 0.5, 1.0]},
            "crane": {"payload_mass": 1.5}, "fs": FS,
            "shapers": [{"name": "zv", "design": "zv", "frequency": 0.6},
                        {"name": "none", "design": "none"}],
            "moves": [{"name": "1m", "distance": 1.0, "max_velocity": 0.4,
                       "max_acceleration": 0.5}]}
    spec.update(changes)
    path = Path(folder) / "spec.json"
    path.write_text(json.dumps(spec), encoding="utf-8")
    return path, spec


def test_cli_study_writes_parquet_summary_and_figure(tmp_path, capsys):
    path, spec = write_spec(tmp_path)
    assert main(["study", str(path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "zv|1m: residual_swing median" in out
    files = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert files == ["residual_swing_cdf.png", "results.parquet", "summary.json"]
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    meta = table.schema.metadata
    assert json.loads(meta[b"inputshaping.spec"]) == spec
    assert meta[b"inputshaping.version"].decode() == version("inputshaping")
    rows = table.to_pydict()
    assert rows["shaper"] == ["zv"] * 400 + ["none"] * 400
    # the same plants for every case, and the library's numbers
    assert rows["rope_length"][:400] == rows["rope_length"][400:]
    shaped = ish.shape_velocity(ish.trapezoidal_velocity(1.0, 0.4, 0.5, FS), ish.zv(0.6), FS)
    mc = ish.monte_carlo(shaped, crane=ish.Crane2D(payload_mass=1.5),
                         plant={"rope_length": ("uniform", 0.5, 1.0)}, n=400, seed=1)
    assert rows["residual_swing"][:400] == mc.table["residual_swing"].tolist()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["zv|1m"]["residual_swing"]["95.0"] == mc.percentile("residual_swing", 95)


def test_cli_study_on_a_scheduler_and_workers(tmp_path, cluster):
    lc, _ = cluster
    path, _ = write_spec(tmp_path, shapers=[{"name": "zv", "design": "zv", "frequency": 0.6}])
    assert main(["study", str(path), "--scheduler", lc.scheduler_address, "-o",
                 str(tmp_path / "a")]) == 0
    assert main(["study", str(path), "--workers", "2", "-o", str(tmp_path / "b")]) == 0
    assert main(["study", str(path), "-o", str(tmp_path / "c")]) == 0
    tables = [pq.read_table(tmp_path / d / "results.parquet") for d in "abc"]
    assert tables[0].equals(tables[2])
    assert tables[1].equals(tables[2])


@pytest.mark.parametrize(("changes", "match"), [
    ({"n": "many"}, "n must be an integer"),
    ({"chunk": "big"}, "chunk must be an integer"),
    ({"colour": 1}, "unknown key"),
    ({"plant": {"rope_length": ["uniform", -1, 1]}}, "rope_length"),
    ({"shapers": []}, "shapers must be a non-empty list"),
    ({"shapers": [{"name": "a", "design": "magic"}]}, "design must be one of"),
    ({"shapers": [{"name": "a", "design": "zv"}]}, "frequency required"),
    ({"moves": [{"name": "m", "distance": 1}]}, "needs exactly the keys"),
    ({"crane": {"wheels": 4}}, "crane: unknown field"),
    ({"shapers": [{"name": "f", "file": "missing.json"}]}, "missing.json"),
    # issue 23: tracebacks and silent readings before
    ({"options": {"foo": 1}}, "unknown option 'foo' for a crane study"),
    ({"options": {"executor": 1}}, "unknown option 'executor'"),
    ({"options": {"n": 5}}, "'n' is a key of the study file, not an option"),
    ({"n": "400"}, "n is the string '400'"),
    ({"plant": {"rope_length": ["uniform", "0.5", 1.0]}}, "plant.rope_length[1] is the string"),
    ({"shapers": [{"name": "f", "file": "/dev/zero"}]}, "/dev/zero has more than"),
    ({"fs": 1e-300}, "fewer than 2 times"),
    ({"fs": 1e-300, "shapers": [{"name": "none", "design": "none"}]}, "fewer than 2 times"),
])
def test_cli_study_bad_spec_is_one_line(tmp_path, capsys, changes, match):
    path, _ = write_spec(tmp_path, **changes)
    assert main(["study", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("inputshaping: error:")
    assert match in err[0]
    assert not (tmp_path / "out").exists()


def test_cli_study_bad_files(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    assert main(["study", str(bad), "-o", str(tmp_path / "out")]) == 2
    assert main(["study", str(tmp_path / "nope.json"), "-o", str(tmp_path / "out")]) == 2
    path, _ = write_spec(tmp_path)
    (tmp_path / "file").write_text("x")
    assert main(["study", str(path), "-o", str(tmp_path / "file")]) == 2
    assert main(["study", str(path), "--scheduler", "tcp://127.0.0.1:9", "-o",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4, err
    assert all(e.startswith("inputshaping: error:") for e in err)
    assert "cannot connect" in err[-1]
    assert not (tmp_path / "out").exists()


def test_the_progress_bar_starts_before_the_first_chunk(tmp_path):
    from inputshaping.study import spec

    path, _ = write_spec(tmp_path, n=300, chunk=100)
    calls = []
    spec.run(spec.read(path), None, progress=lambda done, total: calls.append((done, total)))
    assert calls[0] == (0, 6)  # 2 cases x 3 chunks
    assert calls[-1] == (6, 6)


def test_ctrl_c_cancels_and_leaves_nothing(tmp_path):
    # 8000 chunks, minutes of work: exiting within the wait below means they were cancelled
    path, _ = write_spec(tmp_path, n=200_000, chunk=50)
    seen = threading.Event()
    with subprocess.Popen([sys.executable, "-m", "inputshaping.cli", "study", str(path),
                           "--workers", "2", "--progress", "-o", str(tmp_path / "out")],
                          stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                          cwd=tmp_path) as proc:

        def watch():
            buf = b""
            while chunk := proc.stderr.read1(256):
                buf += chunk
                # the bar shows done/total; once a task is done the pool is up (a Ctrl-C
                # while it forks its workers can leave one the pool never stops)
                if re.search(rb"[1-9]\d*/\d+", buf):
                    seen.set()

        reader = threading.Thread(target=watch, daemon=True)
        reader.start()
        assert seen.wait(120), "the study never reported progress"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 130
        reader.join(10)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.json"]


def test_cli_mode_study(tmp_path, capsys):
    spec = {"n": 5000, "seed": 3, "plant": {"frequency": ["uniform", 3, 5],
                                          "damping": ["normal", 0.03, 0.01, 0.0, 0.1]},
            "shapers": [{"name": "ei", "design": "ei", "frequency": 4.0, "damping": 0.03},
                        {"name": "none", "design": "none"}]}
    path = tmp_path / "mode.json"
    path.write_text(json.dumps(spec), encoding="utf-8")
    assert main(["study", str(path), "-o", str(tmp_path / "out")]) == 0
    assert "none: residual_vibration median 1," in capsys.readouterr().out
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pydict()
    mc = ish.monte_carlo(ish.ei(4.0, 0.03), plant={k: tuple(v) for k, v in spec["plant"].items()},
                         n=5000, seed=3)
    assert rows["residual_vibration"][:5000] == mc.table["residual_vibration"].tolist()
    assert rows["move"] == [""] * 10_000
    assert (tmp_path / "out" / "residual_vibration_cdf.png").stat().st_size > 0


@pytest.mark.parametrize(("q", "n"), [(50, 101), (95, 400), (99, 1000)])
def test_percentile_interval_covers_as_often_as_it_claims(q, n):
    # 1000 seeded synthetic studies whose true percentile is known (given exponential
    # samples of rate 1: the q-th percentile is -log(1 - q / 100))
    truth = -math.log(1 - q / 100)
    rng = np.random.default_rng(q)
    hits = 0
    for _ in range(1000):
        # (+1e-300: a frequency must be > 0, and exponential() may return 0.0)
        mc = ish.monte_carlo(ish.zv(4.0), plant={"frequency": rng.exponential(1.0, n) + 1e-300},
                             n=n, seed=0)
        lo, hi = mc.percentile_interval("frequency", q, 0.9)
        hits += lo <= truth <= hi
    # at least 90 % (3 standard errors of 1000 trials below), and not far more (the ranks are
    # integers, so the exact coverage is a little above the claim)
    assert 0.9 - 3 * math.sqrt(0.09 / 1000) <= hits / 1000 <= 0.96


def test_percentile_interval_edges():
    mc = ish.monte_carlo(ish.zv(4.0), plant=MODE_PLANT, n=10, seed=1)
    assert mc.percentile_interval("frequency", 99, 0.95)[1] == math.inf
    lo, hi = mc.percentile_interval("frequency", 50, 0.5)
    assert lo <= mc.percentile("frequency", 50) <= hi
    with pytest.raises(ish.ParameterError, match="confidence"):
        mc.percentile_interval("frequency", 50, 1.0)
    with pytest.raises(ish.ParameterError, match="q / 100"):
        mc.percentile_interval("frequency", 100)


EXTRAS = {"distributed": (["--scheduler", "tcp://127.0.0.1:8786"], "inputshaping[dask]"),
          "pyarrow": ([], "inputshaping[parquet]")}


@pytest.mark.parametrize("module", sorted(EXTRAS))
def test_cli_study_says_how_to_install_an_extra(tmp_path, capsys, monkeypatch, module):
    args, extra = EXTRAS[module]
    path, _ = write_spec(tmp_path)
    monkeypatch.setitem(sys.modules, module, None)  # as if the extra were not installed
    assert main(["study", str(path), *args, "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert f"pip install '{extra}'" in err[0]
    assert not (tmp_path / "out").exists()
