"""Package-level checks: lint, light imports, clean notebooks, the CLI (figures: test_figures)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ceilnav import figures
from ceilnav.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_lint_passes():
    ruff = shutil.which("ruff")
    cmd = [ruff] if ruff else [sys.executable, "-m", "ruff"]
    res = subprocess.run([*cmd, "check", "ceilnav", "tests"], cwd=ROOT, capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_library_modules_do_not_import_matplotlib():
    mods = ["camera", "experiments", "features", "guidance", "landmarks", "mission", "motors",
            "openloop", "recognition", "routemap", "sim", "studies", "vision"]
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}: importlib.import_module('ceilnav.' + m)\n"
        "heavy = [m for m in ('matplotlib', 'pymunk', 'filterpy') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_import_is_light():
    code = (
        "import sys, ceilnav, ceilnav.frames, ceilnav.kinematics, ceilnav.motors\n"
        "import ceilnav.measurement, ceilnav.estimation, ceilnav.studies\n"
        "heavy = [m for m in ('cv2', 'matplotlib', 'pymunk', 'filterpy') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_notebooks_are_committed_without_outputs():
    books = sorted((ROOT / "notebooks").glob("*.ipynb"))
    assert books, "no notebooks found"
    for book in books:
        nb = json.loads(book.read_text())
        ids = [cell.get("id") for cell in nb["cells"]]
        # nbformat 4.5 wants a unique id on every cell (a missing one is a warning today)
        assert None not in ids and len(set(ids)) == len(ids), f"{book.name} cell ids"
        for cell in nb["cells"]:
            if cell["cell_type"] == "code":
                assert not cell.get("outputs"), f"{book.name} has outputs"
                assert cell.get("execution_count") is None, f"{book.name} has execution counts"


def test_notebooks_are_numbered_and_open_with_the_style_call():
    for book in sorted((ROOT / "notebooks").glob("*.ipynb")):
        assert book.name[:2].isdigit() and book.name[2] == "_", book.name
        nb = json.loads(book.read_text())
        first_code = next(c for c in nb["cells"] if c["cell_type"] == "code")
        assert "set_style()" in "".join(first_code["source"]), book.name


def test_cli_figures_only_and_list(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--only", "kinematics_wheels"]) == 0
    assert (tmp_path / "kinematics_wheels.png").exists()
    assert capsys.readouterr().out.split() == ["new", str(tmp_path / "kinematics_wheels.png")]
    assert main(["figures", "--out", str(tmp_path), "--only", "kinematics_wheels"]) == 0
    assert capsys.readouterr().out.split()[0] == "unchanged"
    assert main(["figures", "--list"]) == 0
    assert "kinematics_frames" in capsys.readouterr().out


def test_cli_unknown_figure_is_one_clear_error(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--only", "no_such_figure"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_figure" in err[0] and "kinematics_frames" in err[0]


def test_cli_help_lists_commands():
    res = subprocess.run([sys.executable, "-m", "ceilnav", "--help"], capture_output=True,
                         text=True, check=True)
    for command in ("figures", "mission", "recognize", "print-landmarks", "bench", "route-table"):
        assert command in res.stdout


def test_cli_mission_json(capsys):
    assert main(["mission", "--from", "2", "--to", "7", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["visited"] == ["2", "1", "6", "7"] and out["reached"] is True
    assert out["final_position_error_m"] < 0.005
    for key in ("reason", "time_s", "final_heading_error_deg", "path_length_m"):
        assert key in out


def test_cli_mission_unknown_landmark_is_one_line(capsys):
    assert main(["mission", "--to", "Q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'Q'" in err[0]


def test_cli_route_table_and_a_malformed_map(tmp_path, capsys):
    assert main(["route-table"]) == 0
    assert "349" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text('{"landmarks": [\n')
    assert main(["route-table", "--map", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 2" in err[0]


def test_cli_print_landmarks(tmp_path, capsys):
    out = tmp_path / "cards.pdf"
    assert main(["print-landmarks", str(out), "--symbols", "12"]) == 0
    assert out.read_bytes().startswith(b"%PDF")
    assert main(["print-landmarks", str(tmp_path / "x.pdf"), "--symbols", "1a"]) == 2
    err = capsys.readouterr().err
    assert "--symbols 1a" in err and "SYMBOLS" not in err  # the flag, not a constant


def test_cli_recognize_quick(capsys):
    assert main(["recognize", "--quick"]) == 0
    assert "100.0 %" in capsys.readouterr().out


def test_figure_registry_rejects_bad_names():
    with pytest.raises(ValueError):
        figures.register("bad name/with slash")


def test_cli_lives_in_the_cli_package():
    # argument parsing, *_main functions and terminal formatting live in ceilnav/cli only
    import ceilnav.mission as mission
    import ceilnav.routemap as routemap

    pyproject = (ROOT / "pyproject.toml").read_text()
    assert '[project.scripts]\nceilnav = "ceilnav.cli:main"\n' in pyproject
    for module in (mission, routemap):
        assert not [n for n in vars(module) if n.endswith("_main") or n == "ProgressBar"]
    for path in (ROOT / "ceilnav").rglob("*.py"):
        if "cli" not in path.relative_to(ROOT / "ceilnav").parts:
            assert "import argparse" not in path.read_text(), path


def test_a_value_in_an_error_message_is_cut_short():
    # a 400-digit number or a long list names itself in a few dozen characters, not thousands
    import numpy as np

    from ceilnav import validate
    from ceilnav.sim.walls import Wall, Walls

    for call in (lambda: validate.count("n_views", 10**400, 1, 1000),
                 lambda: validate.finite("gain", [0.5] * 1000),
                 lambda: validate.in_range("gain", 10**400, 0.0, 10.0)):
        with pytest.raises(ValueError) as err:
            call()
        assert len(str(err.value)) < 140 and str(err.value).endswith("..."), str(err.value)
    with pytest.raises(ValueError, match=r"\.\.\.$"):
        Wall(((0.0, 0.0), (1.0, 0.0), [1.0] * 500))
    with pytest.raises(ValueError, match=r"must be a Wall, got 'xxx.*\.\.\.$"):
        Walls(walls=("x" * 500,))
    assert validate.shown(np.arange(3)) == "array([0, 1, 2])"
    with pytest.raises(ValueError, match="n must be an int >= 4"):
        validate.shown(1, 3)
