"""Claims of the README's Recognition section that a mission (not a single frame) must keep."""

import json

import pytest

from ceilnav.cli import main


@pytest.mark.parametrize("seed", range(6))
def test_mission_at_noise_48_reaches_its_target(seed, capsys):
    # README: "python -m ceilnav mission --noise 48 --seed N reaches its target for N = 0-5"
    rc = main(["mission", "--noise", "48", "--seed", str(seed), "--json", "--no-progress"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["reached"] and out["visited"] == ["2", "1", "6", "7"], out["reason"]


def _vision_table(text: str) -> list[str]:
    """The rows of the first table whose header starts 'vision, ms per frame'."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| vision, ms per frame"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append(line)
    return rows


def test_the_readmes_speed_table_is_the_performance_pages():
    # README: "a test keeps this table the page's" (docs/performance.md: the bench's output)
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = _vision_table((root / "README.md").read_text(encoding="utf-8"))
    page = _vision_table((root / "docs" / "performance.md").read_text(encoding="utf-8"))
    assert len(readme) == 6 and readme == page
    assert "realistic camera" in readme[0].split("|")[2]  # realistic frames first


@pytest.mark.parametrize("condition", ["noise-free", "realistic", "moderate"])
def test_the_readmes_clutter_table(condition):
    # README: "Cards put so that coloured clutter touches their outline ... 36 views of each"
    from ceilnav.camera import REALISTIC_CAMERA
    from ceilnav.experiments.ceiling_rates import CEILING_DEGRADATION, clutter_rates
    from ceilnav.experiments.legs import wilson_interval

    degradation = {"noise-free": None, "realistic": REALISTIC_CAMERA,
                   "moderate": CEILING_DEGRADATION}[condition]
    r = clutter_rates(n_views=36, n_bare=9, degradation=degradation)
    t = r.total("ours")
    named = {"noise-free": 144, "realistic": 144, "moderate": 143}[condition]
    assert (t.whole, t.named, t.misnamed, t.bare, t.bare_named) == (144, named, 0, 36, 0)
    lo, hi = wilson_interval(t.named, t.whole)
    quoted = {"noise-free": (97.4, 100.0), "realistic": (97.4, 100.0),
              "moderate": (96.2, 99.9)}[condition]
    assert (round(100 * lo, 1), round(100 * hi, 1)) == quoted
    if condition == "moderate":
        ducts = r.ours[r.generators.index("ducts")]
        assert (ducts.named, ducts.whole) == (35, 36)
