import numpy as np
import pytest

from ceilnav import RobotParams
from ceilnav import frames as fr


def test_wrap_angle_range_and_values():
    a = np.linspace(-20, 20, 1001)
    w = fr.wrap_angle(a)
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))
    assert fr.wrap_angle(3 * np.pi) == pytest.approx(-np.pi)
    assert isinstance(fr.wrap_angle(1.0), float)


def test_angle_residual_takes_the_short_way():
    assert fr.angle_residual(np.radians(179), np.radians(-179)) == pytest.approx(np.radians(-2))


def test_eq1_known_values():
    pose = (1.0, 2.0, np.pi / 2)
    assert np.allclose(fr.robot_to_world([1.0, 0.0], pose), [1.0, 3.0])
    assert np.allclose(fr.robot_to_world([0.0, 1.0], pose), [0.0, 2.0])


def test_robot_world_round_trip():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(50, 2))
    pose = np.array([0.3, -1.2, 2.5])
    assert np.allclose(fr.world_to_robot(fr.robot_to_world(pts, pose), pose), pts)


def test_eq2_corners_in_metres():
    p = RobotParams()
    assert np.allclose(fr.pixel_to_robot((400, 240), p), [0, 0])
    assert np.allclose(fr.pixel_to_robot((800, 0), p), [0.49, 0.294])
    assert np.allclose(fr.pixel_to_robot((0, 480), p), [-0.49, -0.294])
    # eq. (2) as printed, in pixels, scaled by 1.225 mm/px
    c, r = 123.5, 377.25
    assert np.allclose(fr.pixel_to_robot((c, r), p) / p.metres_per_pixel, [c - 400, -r + 240])


def test_pixel_robot_round_trip():
    pts = np.array([[0.0, 0.0], [799.5, 479.5], [12.25, 300.0]])
    assert np.allclose(fr.robot_to_pixel(fr.pixel_to_robot(pts)), pts)


def test_pose_algebra():
    rng = np.random.default_rng(2)
    for _ in range(20):
        a = np.r_[rng.normal(size=2), rng.uniform(-np.pi, np.pi)]
        b = np.r_[rng.normal(size=2), rng.uniform(-np.pi, np.pi)]
        ab = fr.compose_poses(a, b)
        # the origin of b, mapped by a, is where compose puts it
        assert np.allclose(ab[:2], fr.robot_to_world(b[:2], a))
        assert np.allclose(fr.compose_poses(a, fr.invert_pose(a)), 0, atol=1e-12)
        rel = fr.relative_pose(a, ab)
        assert np.allclose(rel[:2], b[:2]) and fr.angle_residual(rel[2], b[2]) == pytest.approx(0)


@pytest.mark.parametrize(
    "bad", [None, [1.0], [[1.0, 2.0, 3.0]], np.zeros((2, 2, 2)), [np.nan, 0.0], "ab"]
)
def test_bad_points_raise(bad):
    with pytest.raises(ValueError, match="p_robot"):
        fr.robot_to_world(bad, (0, 0, 0))


@pytest.mark.parametrize("bad", [None, (0, 0), (0, 0, np.inf), np.zeros((3, 1))])
def test_bad_pose_raises(bad):
    with pytest.raises(ValueError, match="pose_world"):
        fr.robot_to_world((0, 0), bad)
