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
