"""CI runs exactly the README's commands: the install line and the test line of its Quick start."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _quick_start() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Quick start\s+```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no Quick start bash block"
    return [line.strip() for line in block.group(1).splitlines() if line.strip()]


def test_ci_runs_the_readme_install_and_test_commands():
    install, _main_job, tests = _quick_start()
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    assert install == "pip install -r environment.txt"
    assert "python -m pip install --quiet -r environment.txt" in ci
    assert tests.startswith("python -m pytest ") and tests in ci
    # the two processes the command asks for come from a package the install line installs
    if " -n " in f" {tests} ":
        reqs = (ROOT / "environment.txt").read_text(encoding="utf-8")
        assert re.search(r"^pytest-xdist>=", reqs, re.M)


def test_every_notebook_gives_its_cells_time_for_a_slow_machine():
    """nbmake's default of 300 s a cell is less than notebook 06's re-run takes on a loaded
    2-core machine (a cell timed out there at 300 s): each notebook sets its own limit."""
    import json

    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        meta = json.loads(path.read_text(encoding="utf-8"))["metadata"]
        assert meta.get("execution", {}).get("timeout", 0) >= 1200, path.name
