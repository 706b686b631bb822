"""Floor zones: the even-odd rule, the vertex cap, and a lookup that does not grow with it."""

import math

import numpy as np
import pytest

from ceilnav.sim.floor import MAX_ZONE_VERTICES, SURFACES, Floor, FloorZone
from ceilnav.sim.physics import PhysicsSimulator


def _even_odd(polygon, x, y):
    """The textbook crossing test over every edge."""
    inside = False
    for (x1, y1), (x2, y2) in zip(polygon, polygon[1:] + polygon[:1], strict=True):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _circle(n, r=1.0):
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return tuple(zip((r * np.cos(a)).tolist(), (r * np.sin(a)).tolist(), strict=True))


def test_contains_is_the_even_odd_rule():
    rng = np.random.default_rng(4)
    tested = 0
    for _ in range(150):
        # random star-shaped (simple, often concave) outlines, with repeated x and y on a
        # coarse grid; a zone that crosses itself is refused, so rounding may lose a few
        n = int(rng.integers(3, 30))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = rng.uniform(0.2, 1.0, n)
        pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]).round(
            int(rng.integers(1, 3)))
        try:
            zone = FloorZone(tuple(map(tuple, pts)), SURFACES["wet"])
        except ValueError:
            continue
        for x, y in np.vstack([rng.uniform(-1.2, 1.2, (100, 2)).round(2), pts]):
            assert zone.contains(x, y) == _even_odd(zone.polygon_m, x, y)
            tested += 1
    assert tested > 5000


def test_a_zone_that_crosses_itself_is_refused_however_it_is_built():
    bow_tie = ((0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0))
    with pytest.raises(ValueError, match="edges 0 and 2 cross or touch"):
        FloorZone(bow_tie, SURFACES["wet"])
    with pytest.raises(ValueError, match=r"^floor\.zones\[0\]\.polygon_m: edges 0 and 2"):
        Floor.from_dict({"zones": [{"polygon_m": [list(p) for p in bow_tie]}]})
    with pytest.raises(ValueError, match=r"^floor\.zones\[0\]\.surface: unknown surface"):
        Floor.from_dict({"zones": [{"polygon_m": [[0, 0], [1, 0], [0, 1]], "surface": "lava"}]})


def test_the_vertex_count_is_capped_with_a_clear_error():
    FloorZone(_circle(MAX_ZONE_VERTICES), SURFACES["wet"])
    with pytest.raises(ValueError, match=f"70000 vertices; at most {MAX_ZONE_VERTICES}"):
        FloorZone(_circle(70_000), SURFACES["wet"])
    with pytest.raises(ValueError, match=r"floor.zones\[0\].*at most 1000"):
        Floor.from_dict({"zones": [{"polygon_m": [list(p) for p in _circle(1001)],
                                    "surface": "wet"}]})


def test_a_lookup_tests_only_the_edges_near_its_point():
    # the lookup's work (edges tested) for a 1000-vertex outline: that of a square
    big = FloorZone(_circle(MAX_ZONE_VERTICES), SURFACES["wet"])
    ys, slabs = big._slabs
    assert len(ys) - 1 == len(slabs) and max(len(s) for s in slabs) == 2
    assert big.contains(0.3, 0.2) and not big.contains(0.99, 0.99)
    assert big.bbox == pytest.approx((-1.0, -1.0, 1.0, 1.0), abs=1e-5)


def test_the_sandbox_drives_over_a_thousand_vertex_zone():
    wet_disc = FloorZone(_circle(MAX_ZONE_VERTICES, 0.6), SURFACES["wet"])
    sim = PhysicsSimulator(None, floor=Floor(zones=(wet_disc,)))
    ref = PhysicsSimulator(None, floor=Floor.preset("wet"))
    for s in (sim, ref):
        s.drive([1.0, -1.0, 0.0], 1.0, capture=False)     # well inside the disc
    np.testing.assert_array_equal(sim.pose_world, ref.pose_world)
