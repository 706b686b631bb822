"""The shipped maps' notes quote the leg limits the map check uses, not older ones."""

from __future__ import annotations

import json
import math
import re
from importlib import resources

import pytest

from ceilnav import openloop


def _notes(name: str) -> str:
    text = resources.files("ceilnav").joinpath("data", f"{name}.json").read_text()
    return json.dumps(json.loads(text).get("notes"))


@pytest.mark.parametrize("name", ["paper_map", "corridor_map"])
def test_the_notes_quote_the_limits_route_map_warns_at(name):
    short = f"{openloop.min_leg_length_m():.2f}"
    long_ = f"{openloop.max_leg_length_m(math.radians(2.0)):.2f}"
    notes = _notes(name)
    assert short in notes and long_ in notes, (name, short, long_)
    # every "a-b m" range the notes give is the check's own range
    for lo, hi in re.findall(r"(\d\.\d+)-(\d\.\d+) m that RouteMap", notes):
        assert (lo, hi) == (short, long_)
