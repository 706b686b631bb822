"""ceilnav.studies.run_trials: order, determinism on any executor, errors, progress, batching."""

import functools
import io
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from ceilnav import experiments as ex
from ceilnav.recognition import TemplateTable
from ceilnav.studies import TrialError, process_pool, run_trials

TRIAL_FIELDS = ("truth", "predicted", "distance_m", "detected", "level", "orientation_rad",
                "n_spurious", "complete", "true_distance_m")


def same_trials(a, b):
    """Two Trials logs hold the same values in every field (NaN equal to NaN)."""
    return all(np.array_equal(getattr(a, f), getattr(b, f),
                              equal_nan=getattr(a, f).dtype.kind == "f") for f in TRIAL_FIELDS)


def draw(config, rng):
    """A trial whose record depends on its config and on its generator's stream."""
    return (config, float(rng.normal()), int(rng.integers(1 << 30)))


def scaled(config, rng, *, gain):
    return (config, gain * float(rng.uniform()))


def fails_on_three(config, rng):
    if config == 3:
        raise ValueError("three is not allowed here")
    return config


def test_records_follow_the_configs_and_the_per_config_seed_sequence():
    configs = ["a", "b", "c", "d", "e"]
    records = run_trials(draw, configs, seed=11, progress=False)
    assert [r[0] for r in records] == configs
    children = np.random.SeedSequence(11).spawn(len(configs))
    for record, child in zip(records, children, strict=True):
        rng = np.random.default_rng(child)
        assert record[1:] == (float(rng.normal()), int(rng.integers(1 << 30)))
    assert run_trials(draw, configs, seed=12, progress=False) != records
    used = np.random.SeedSequence(11)
    used.spawn(3)  # a SeedSequence stands for its entropy and key, not for its spawn count
    assert run_trials(draw, configs, seed=used, progress=False) == records
    study = np.random.SeedSequence(11).spawn(2)[1]  # one study of several
    children = study.spawn(len(configs))
    assert [r[1] for r in run_trials(draw, configs, seed=study, progress=False)] == [
        float(np.random.default_rng(c).normal()) for c in children]
    assert run_trials(draw, [], seed=11, progress=False) == []


def test_same_records_serial_process_pool_and_threads():
    configs = list(range(23))
    serial = run_trials(draw, configs, seed=5, progress=False)
    pool = run_trials(draw, configs, seed=5, workers=2, progress=False)
    with ThreadPoolExecutor(max_workers=3) as threads:
        threaded = run_trials(draw, configs, seed=5, executor=threads, progress=False)
        chunked = run_trials(draw, configs, seed=5, executor=threads, chunk_size=4,
                             max_pending=2, progress=False)
    with process_pool(2) as processes:
        reused = [run_trials(draw, configs, seed=5, executor=processes, progress=False)
                  for _ in range(2)]
    assert pool == serial and threaded == serial and chunked == serial
    assert reused == [serial, serial]


def test_a_partial_of_a_module_level_function_is_a_trial():
    trial = functools.partial(scaled, gain=10.0)
    serial = run_trials(trial, range(6), seed=2, progress=False)
    assert run_trials(trial, range(6), seed=2, workers=2, progress=False) == serial
    assert all(0 <= r[1] <= 10.0 for r in serial)
    assert run_trials(functools.partial(scaled, gain=1.0), range(6), seed=2,
                      progress=False) != serial


@pytest.mark.parametrize("where", ["serial", "threads", "processes"])
def test_an_error_in_a_trial_names_the_failing_config(where):
    kwargs = {"serial": {}, "processes": {"workers": 2}}.get(where, {})
    with ThreadPoolExecutor(max_workers=2) as threads:
        if where == "threads":
            kwargs = {"executor": threads}
        with pytest.raises(TrialError) as info:
            run_trials(fails_on_three, range(8), seed=0, progress=False, chunk_size=2,
                       **kwargs)
    message = str(info.value)
    assert "configs[3] = 3" in message and "fails_on_three" in message
    assert "ValueError: three is not allowed here" in message
    assert info.value.index == 3 and info.value.config == 3


def test_progress_goes_to_stderr_and_can_be_silenced(capsys, monkeypatch):
    import ceilnav.studies

    monkeypatch.setattr(ceilnav.studies, "PROGRESS_DELAY_S", 0.0)  # shown at once, not after 2 s
    run_trials(draw, range(7), seed=1, progress=True)
    captured = capsys.readouterr()
    assert "7/7" in captured.err and captured.out == ""
    run_trials(draw, range(7), seed=1, progress=False)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


class CountingExecutor(ThreadPoolExecutor):
    """One worker thread; records how many submitted tasks had not finished at each submit."""

    def __init__(self):
        super().__init__(max_workers=1)
        self.futures = []
        self.most_unfinished = 0

    def submit(self, fn, *args, **kwargs):
        unfinished = sum(not f.done() for f in self.futures)
        self.most_unfinished = max(self.most_unfinished, unfinished + 1)
        future = super().submit(fn, *args, **kwargs)
        self.futures.append(future)
        return future


def test_batches_are_bounded_for_many_small_trials():
    n = 6000
    with CountingExecutor() as executor:
        records = run_trials(draw, range(n), seed=3, executor=executor, chunk_size=50,
                             max_pending=3, progress=False)
    assert records == run_trials(draw, range(n), seed=3, progress=False)
    assert len(executor.futures) == n // 50  # chunks of 50 trials
    assert executor.most_unfinished <= 3  # never more than 3 chunks in flight
    with CountingExecutor() as executor:
        run_trials(draw, range(n), seed=3, executor=executor, progress=False)
    # default: chunks of at most 64 trials, two chunks in flight per worker
    assert len(executor.futures) == -(-n // 64) and executor.most_unfinished <= 2


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="either executor or workers"):
        with ThreadPoolExecutor(1) as threads:
            run_trials(draw, [1], seed=0, executor=threads, workers=2)
    with pytest.raises(ValueError, match="seed must be"):
        run_trials(draw, [1], seed=np.random.default_rng(0))
    with pytest.raises(ValueError, match="workers must be"):
        run_trials(draw, [1], seed=0, workers=0)
    with pytest.raises(ValueError, match="trial must be callable"):
        run_trials("draw", [1], seed=0)
    with pytest.raises(ValueError, match="workers must be"):
        process_pool(0)


def test_studies_import_neither_opencv_nor_tqdm():
    code = ("import sys, ceilnav.studies\n"
            "heavy = [m for m in ('cv2', 'tqdm', 'concurrent.futures.process', 'matplotlib')"
            " if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_process_workers_use_one_opencv_thread():
    threads = run_trials(opencv_threads, range(4), seed=0, workers=2, progress=False)
    assert threads == [1, 1, 1, 1]


def opencv_threads(config, rng):
    import cv2

    return cv2.getNumThreads()


def test_paper_experiment_is_the_same_on_two_workers():
    kw = dict(n_orientations=2, symbols="7KQ")
    serial = ex.paper_experiment(rng=np.random.default_rng(8), **kw)
    pool = ex.paper_experiment(rng=np.random.default_rng(8), workers=2, **kw)
    assert same_trials(serial.trials, pool.trials)
    assert np.array_equal(serial.theta_error_rad, pool.theta_error_rad, equal_nan=True)
    assert serial.accuracy == 1.0


def test_a_dask_cluster_gives_the_serial_records():
    import distributed

    scenes = dict(n_orientations=1, symbols="08X")
    serial = ex.degradation_sweep("noise", (0.0, 30.0), rng=np.random.default_rng(4), **scenes)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None, silence_logs=40) as cluster, \
            distributed.Client(cluster, timeout="60s") as client:
        client.wait_for_workers(2, timeout=60)
        executor = client.get_executor()
        records = run_trials(draw, range(12), seed=9, executor=executor, progress=False)
        on_dask = ex.degradation_sweep("noise", (0.0, 30.0), rng=np.random.default_rng(4),
                                       executor=executor, **scenes)
    assert records == run_trials(draw, range(12), seed=9, progress=False)
    assert same_trials(serial.trials, on_dask.trials)


def test_recognize_main_on_two_workers_prints_the_serial_report():
    def report(**kw):
        buf = io.StringIO()
        assert ex.recognize_main(stream=buf, seed=3, quick=True, **kw) == 0
        return [line for line in buf.getvalue().splitlines() if not line.startswith("done in")]

    assert report(workers=2) == report()


def test_rejection_and_leave_one_out_tables_are_the_same_on_threads():
    base = ex.default_table()

    def uniform(templates):  # a local function: the tables are made here, not in the workers
        return TemplateTable(templates, threshold_m=base.threshold_m)

    kw = dict(n_per_symbol=1, symbols="FPGO", base_table=base, make_table=uniform)
    serial = ex.unknown_landmark_experiment(np.random.default_rng(0), **kw)
    with ThreadPoolExecutor(max_workers=2) as threads:
        threaded = ex.unknown_landmark_experiment(np.random.default_rng(0), executor=threads,
                                                  **kw)
        rej_kw = dict(n_per_kind=1, damage_levels=(0.5,), symbols="7K")
        rej = ex.rejection_experiment(np.random.default_rng(4), executor=threads, **rej_kw)
    assert same_trials(serial, threaded) and serial.rejected.all()
    rej_serial = ex.rejection_experiment(np.random.default_rng(4), **rej_kw)
    assert same_trials(rej.non_landmarks, rej_serial.non_landmarks)
    assert same_trials(rej.damaged, rej_serial.damaged)


FORK_AFTER_MISSION = """
import concurrent.futures, multiprocessing, threading
from ceilnav.mission import run_mission
from ceilnav.studies import run_trials

def trial(config, rng):
    import cv2
    return (config, cv2.getNumThreads(), float(rng.random()))

if __name__ == "__main__":
    result = run_mission(None, "2", "7", seed=5)   # starts OpenCV's thread pool
    assert result.reached
    fork = multiprocessing.get_context("fork")     # Linux's default start method
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=fork) as pool:
        records = run_trials(trial, range(6), seed=123, executor=pool, progress=False)
    serial = run_trials(trial, range(6), seed=123, progress=False)
    assert [r[::2] for r in records] == [r[::2] for r in serial], (records, serial)
    assert {r[1] for r in records} == {1}, records   # one OpenCV thread in each worker
    print("ok")
"""


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="no fork on this platform")
def test_a_study_on_a_forking_executor_after_a_mission_does_not_hang(tmp_path):
    # the forked workers used to wait forever in OpenCV's pthread_cond_destroy (the
    # parent's pool threads were asleep on it when the process was forked): a timeout
    # makes a regression fail instead of hanging the suite
    script = tmp_path / "fork_after_mission.py"
    script.write_text(FORK_AFTER_MISSION)
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=240)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
