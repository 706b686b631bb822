"""Results files: written atomically with their provenance, read back strictly, one per study."""

import concurrent.futures
import json
import os
from pathlib import Path

import matplotlib as mpl
import pytest

from ceilnav import figures, results
from ceilnav.cli import main

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "figures" / "data"


def _small(tmp_path, study="recognition_gain"):
    """A genuine results file of ``study`` in tmp_path (a copy of the committed one)."""
    path = tmp_path / f"{study}.json"
    path.write_bytes((DATA / f"{study}.json").read_bytes())
    return path


def _edited(tmp_path, edit, study="estimation_method_chart"):
    data = json.loads((DATA / f"{study}.json").read_text())
    edit(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return path


def test_every_study_has_its_committed_full_size_file_and_nothing_else():
    assert {p.stem for p in DATA.glob("*.json")} == set(results.study_names())
    for name, st in results.studies().items():
        assert {"full", "ci"} <= set(st.sizes)
        assert set(st.figures) <= set(figures.names())
        res = results.load_study(name)
        assert (res.study, res.size, res.seed) == (name, "full", st.seed)
        assert res.sizes == json.loads(json.dumps(results._json_values(st.sizes["full"])))
        assert res.code_version["package"]
        assert res.wall_time_s is None or res.wall_time_s > 0
        assert res.wall_time_s is not None or "not recorded" in res.note


def test_save_and_load_round_trip_and_leave_no_temporary_file(tmp_path):
    old = results.load_study("recognition_gain")
    path = results.save_results(old, tmp_path / "gain.json")
    assert results.load_results(path, study="recognition_gain") == old
    assert [p.name for p in tmp_path.iterdir()] == ["gain.json"]
    assert json.loads(path.read_text())["format"] == results.FORMAT


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["records"].__setitem__("sweep_trials", "many"), "records.sweep_trials"),
    (lambda d: d["records"].__setitem__("required", [1.5]), "records.required[0]"),
    (lambda d: d["records"].__setitem__("required", None), "records.required"),
    (lambda d: d["records"].pop("chart"), "'chart'"),
    (lambda d: d["records"].__setitem__("extra", 1), "'extra'"),
    (lambda d: d["records"]["chart"]["tile/none/0"]["paper"]["worst"]["rates"][0]
     .__setitem__("n", 2.5), "records.chart.tile/none/0.paper.worst.rates[0].n"),
    (lambda d: d["records"]["chart"]["tile/none/0"]["paper"]["worst"]["fit"]
     .__setitem__("slope_m", 1.0), "records.chart.tile/none/0.paper.worst.fit.slope_m"),
    (lambda d: d.__setitem__("seed", -1), "seed"),
    (lambda d: d.__setitem__("size", "huge"), "size"),
    (lambda d: d.__setitem__("study", "recognition_gain"), "study"),
    (lambda d: d.pop("records"), "'records'"),
])
def test_a_bad_key_is_refused_naming_the_file_and_the_key(tmp_path, edit, key):
    path = _edited(tmp_path, edit)
    with pytest.raises(ValueError) as exc:
        results.load_results(path, study="estimation_method_chart")
    assert str(path) in str(exc.value) and key in str(exc.value)


def test_nan_is_not_json(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text((DATA / "estimation_method_chart.json").read_text().replace(
        '"confidence": 0.95', '"confidence": NaN', 1))
    with pytest.raises(ValueError, match="NaN"):
        results.load_results(path)


@pytest.mark.parametrize("content", [b"[1, 2]", b"{}", b"null", b"\x89PNG\r\n\x1a\n\x00\x00",
                                     b'{"format": "ceilnav-results"'])
def test_what_is_not_a_results_file_is_refused(tmp_path, content):
    path = tmp_path / "x.json"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=str(path)):
        results.load_results(path)


def test_a_fifo_a_folder_and_an_oversized_file_are_refused_without_reading(tmp_path):
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="FIFO"):
        results.load_results(fifo)  # returns at once: a FIFO is never opened
    with pytest.raises(ValueError, match="folder"):
        results.load_results(tmp_path)
    with pytest.raises(ValueError, match="larger"):
        results.load_results(_small(tmp_path), max_bytes=100)


def test_a_refused_save_writes_nothing_and_keeps_the_earlier_file(tmp_path):
    path = _small(tmp_path)
    before = path.read_bytes()
    good = results.load_results(path)
    bad = results.ResultsFile(**{**good.__dict__, "records": {**good.records, "kind": 3}})
    with pytest.raises(ValueError, match="records.kind"):
        results.save_results(bad, path)
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1
    with pytest.raises(ValueError, match="does not exist"):
        results.save_results(good, tmp_path / "missing" / "x.json")


def test_recompute_checks_its_output_before_the_run(tmp_path, monkeypatch):
    import ceilnav.studies

    def no_run(*args, **kwargs):
        raise AssertionError("the study ran before its output was checked")

    monkeypatch.setattr(ceilnav.studies, "run_trials", no_run)
    with pytest.raises(ValueError, match="does not exist"):
        results.recompute("recognition_gain", "smoke", data_dir=tmp_path / "missing")
    with pytest.raises(ValueError, match="size"):
        results.run_study("recognition_gain", "huge")
    with pytest.raises(ValueError, match="workers"):
        results.run_study("recognition_gain", "smoke", workers=0)


def test_recompute_on_any_executor_writes_a_file_the_figure_draws(tmp_path):
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        path = results.recompute("recognition_rejection", "smoke", executor=pool,
                                 data_dir=tmp_path)
    res = results.load_results(path, study="recognition_rejection")
    assert res.size == "smoke" and res.workers == 2 and res.wall_time_s > 0
    assert res.sizes == {"n_per_kind": 2, "symbols": "0O8B7"}
    serial = results.run_study("recognition_rejection", "smoke")
    assert serial.records == res.records  # the executor does not change the results
    fig = figures.make("recognition_rejection", data_dir=tmp_path)
    try:
        assert f"{sum(res.records['damaged']['n'])} damaged cards" in fig.get_axes()[1].get_title()
    finally:
        mpl.pyplot.close(fig)


@pytest.mark.parametrize("name", ["physics_spacing_chart", "estimation_method_chart"])
def test_a_design_chart_at_smoke_size_writes_a_file_its_figure_draws(name, tmp_path):
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        path = results.recompute(name, "smoke", executor=pool, data_dir=tmp_path)
    res = results.load_results(path, study=name)
    assert res.size == "smoke"
    if name == "physics_spacing_chart":
        # the executor does not change the results. Checked end to end on the spacing chart
        # only: the method chart's curves go through the same _run_curves and its legs through
        # run_trials (tests/test_studies.py: the same results on any executor), and its smoke
        # size, re-run serially, would double this test's 2-4 minutes
        assert res.records == results.run_study(name, "smoke").records
    curves = ([e["curve"] for e in res.records["series"]] if name == "physics_spacing_chart"
              else [c for per in res.records["chart"].values() for by_dir in per.values()
                    for c in by_dir.values()])
    directions = ({e["direction"] for e in res.records["series"]}
                  if name == "physics_spacing_chart" else
                  {d for per in res.records["chart"].values() for by_dir in per.values()
                   for d in by_dir})
    assert directions == {"worst", "averaged"}
    for c in curves:
        assert [s["required"] for s in c["spacings"]] == [0.01, 0.001]
        assert all(0.0 <= r["low"] <= r["failed"] / r["n"] <= r["high"] <= 1.0
                   for r in c["rates"])
    fig = figures.make(name, data_dir=tmp_path)
    try:
        axes = fig.get_axes()
        assert any(ax.get_yscale() == "log" for ax in axes)
        assert any("worst travel direction" in ax.get_title() for ax in axes)
        assert any("averaged travel direction" in ax.get_title() for ax in axes)
    finally:
        mpl.pyplot.close(fig)


def test_cli_list_names_figures_and_studies_and_refuses_only(capsys):
    assert main(["figures", "--list"]) == 0
    out = capsys.readouterr().out
    for name in results.study_names():
        assert f"data/{name}.json" in out and f"  {name} " in out.split("studies")[1]
    assert main(["figures", "--list", "--only", "kinematics_wheels"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--list" in err[0] and "--only" in err[0]


@pytest.mark.parametrize("argv, words", [
    (["--recompute", "no_such_study"], ("no_such_study", "recognition_gain")),
    (["--recompute", "recognition_gain", "--size", "ci"], ("--size ci", "--data")),
    (["--workers", "2"], ("--workers", "--recompute")),
    (["--recompute", "recognition_gain", "--workers", "0"], ("--workers",)),
])
def test_cli_recompute_refuses_bad_requests_before_any_work(argv, words, capsys, tmp_path):
    assert main(["figures", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(w in err[0] for w in words), err
    assert not list(tmp_path.iterdir())


def test_cli_recompute_rewrites_the_file_then_the_figure(tmp_path, capsys):
    data, out = tmp_path / "data", tmp_path / "png"
    data.mkdir()
    argv = ["figures", "--recompute", "recognition_gain", "--size", "smoke", "--data", str(data),
            "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.split()
    assert lines == ["recomputed", str(data / "recognition_gain.json"), "new",
                     str(out / "recognition_gain.png")]
    assert results.load_results(data / "recognition_gain.json").size == "smoke"


def test_cli_a_bad_results_file_is_one_clear_error(tmp_path, capsys):
    (tmp_path / "recognition_gain.json").write_text('{"format": "ceilnav-results"}')
    argv = ["figures", "--only", "recognition_gain", "--data", str(tmp_path), "--out",
            str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "recognition_gain.json" in err[0] and "missing key" in err[0]


def test_code_version_names_the_package_and_never_needs_git(monkeypatch, tmp_path):
    from ceilnav import __version__

    v = results.code_version()
    assert v["package"] == __version__ and (v["git"] is None or isinstance(v["git"], str))
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on the PATH: still a version
    assert results.code_version() == {"package": __version__, "git": None}


def test_console_refuses_list_with_only_in_one_line(tmp_path):
    import subprocess
    import sys

    fifo = tmp_path / "recognition_gain.json"
    os.mkfifo(fifo)
    for argv in (["--list", "--only", "x"],
                 ["--only", "recognition_gain", "--data", str(tmp_path), "--out", str(tmp_path)]):
        res = subprocess.run([sys.executable, "-m", "ceilnav", "figures", *argv],
                             capture_output=True, text=True, timeout=120)
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2 and len(lines) == 1, res.stderr
        assert lines[0].startswith("ceilnav figures: error:") and "Traceback" not in res.stderr
    assert "FIFO" in lines[0] and not list(tmp_path.glob("*.png"))


def test_study_size_returns_the_size_and_names_the_choices():
    from ceilnav.validate import study_size

    for name, st in results.studies().items():
        for size, params in st.sizes.items():
            assert study_size(st.sizes, size) is params, name
        with pytest.raises(ValueError, match=r"size must be one of \['ci', .*got 'huge'"):
            study_size(st.sizes, "huge")
    with pytest.raises(ValueError, match="size must be one of"):
        results.run_study(next(iter(results.studies())), "huge")
