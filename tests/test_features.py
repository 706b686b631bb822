import math

import numpy as np
import pytest

from ceilnav.features import (
    POINT_NAMES,
    FeaturePoints,
    HalfPlaneSums,
    feature_points,
    feature_points_from_masks,
    feature_points_from_points,
    feature_points_from_sums,
    landmark_frame,
    landmark_to_robot,
    robot_to_landmark,
)


def _rot(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s], [s, c]])


def _card_points(rng):
    """A blob-like blue set off-centre inside a yellow set (metres)."""
    yellow = rng.uniform([-0.07, -0.1], [0.07, 0.1], size=(3000, 2))
    blue = rng.normal([-0.01, 0.03], [0.02, 0.015], size=(800, 2))
    return blue, yellow


def test_eq6_eq7_origin_and_alpha():
    origin, alpha = landmark_frame([0.0, 0.0], [1.0, 1.0])
    np.testing.assert_allclose(origin, [0.5, 0.5])
    assert alpha == pytest.approx(math.pi / 4)
    _, alpha = landmark_frame([1.0, 0.0], [0.0, 0.0])
    assert alpha == pytest.approx(math.pi)


def test_eq8_maps_F_and_B_onto_the_u_axis():
    F, B = np.array([0.3, -0.2]), np.array([0.1, 0.4])
    origin, alpha = landmark_frame(F, B)
    uv = robot_to_landmark(np.stack([F, B]), origin, alpha)
    d = np.hypot(*(B - F))
    np.testing.assert_allclose(uv, [[-d / 2, 0.0], [d / 2, 0.0]], atol=1e-12)
    np.testing.assert_allclose(landmark_to_robot(uv, origin, alpha), np.stack([F, B]))


def test_feature_points_shape_names_and_half_planes():
    rng = np.random.default_rng(1)
    blue, yellow = _card_points(rng)
    fp = feature_points_from_points(blue, yellow)
    assert isinstance(fp, FeaturePoints)
    assert np.asarray(fp).shape == (4, 2)
    assert POINT_NAMES == ("F1", "B1", "F2", "B2")
    # F1, B1 lie in u > 0, F2, B2 in u < 0 (the paper's quarters)
    u = np.asarray(fp)[:, 0]
    assert u[0] > 0 and u[1] > 0 and u[2] < 0 and u[3] < 0
    # the half-plane centroids recombine into F and B
    m = fp.masses
    F_uv = (m[0] * fp.points[0] + m[2] * fp.points[2]) / (m[0] + m[2])
    B_uv = (m[1] * fp.points[1] + m[3] * fp.points[3]) / (m[1] + m[3])
    np.testing.assert_allclose(F_uv, [-fp.separation / 2, 0.0], atol=1e-12)
    np.testing.assert_allclose(B_uv, [fp.separation / 2, 0.0], atol=1e-12)
    assert set(fp.as_dict()) == set(POINT_NAMES)


@pytest.mark.parametrize("theta", [0.3, -2.0, math.pi])
def test_invariance_to_rotation_and_translation(theta):
    rng = np.random.default_rng(2)
    blue, yellow = _card_points(rng)
    w_b, w_y = rng.uniform(0.2, 1.0, len(blue)), rng.uniform(0.2, 1.0, len(yellow))
    ref = feature_points_from_points(blue, yellow, w_b, w_y)
    shift = np.array([1.7, -0.4])
    moved = feature_points_from_points(
        blue @ _rot(theta).T + shift, yellow @ _rot(theta).T + shift, w_b, w_y
    )
    np.testing.assert_allclose(np.asarray(moved), np.asarray(ref), atol=1e-12)
    assert math.remainder(moved.alpha_rad - ref.alpha_rad - theta, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-12
    )
    np.testing.assert_allclose(moved.origin, _rot(theta) @ ref.origin + shift, atol=1e-12)


def test_empty_half_plane_gives_the_origin():
    # blue entirely on the F side of the bisector: no blue with u > 0
    yellow = np.array([[x, y] for x in np.linspace(-1, 1, 21) for y in np.linspace(-1, 1, 21)])
    blue = np.array([[-0.9, 0.1], [-0.8, -0.1], [-0.85, 0.0]])
    fp = feature_points_from_points(blue, yellow)
    assert fp.masses[0] == 0.0 and fp.empty[0]
    np.testing.assert_array_equal(fp.points[0], [0.0, 0.0])
    assert not fp.empty[1:].any()
    # the other three are ordinary centroids
    assert fp.points[2][0] < 0 and fp.points[1][0] > 0


def test_prior_mass_moves_a_vanishing_half_continuously_to_the_origin():
    yellow = np.array([[x, y] for x in np.linspace(-1, 1, 21) for y in np.linspace(-1, 1, 21)])
    blue = np.array([[-0.9, 0.1], [-0.8, -0.1], [0.5, 0.5]])
    far = []
    for w in (1.0, 1e-2, 1e-4):
        fp = feature_points_from_points(blue, yellow, [1.0, 1.0, w], prior_mass=0.05)
        far.append(np.hypot(*fp.points[0]))
    assert far[0] > far[1] > far[2]
    assert far[2] < 1e-2
    # with no prior the tiny mass still gives its exact centroid
    fp = feature_points_from_points(blue, yellow, [1.0, 1.0, 1e-4])
    assert fp.masses[0] == pytest.approx(1e-4)


def test_point_on_the_bisector_counts_half():
    # F = 0, B = (2, 0): bisector u = 0 at x = 1 when masses balance
    blue = np.array([[0.0, 0.0]])
    yellow = np.array([[1.0, 1.0], [3.0, -1.0]])
    fp = feature_points_from_points(blue, yellow)
    np.testing.assert_allclose(fp.origin, [1.0, 0.0])
    assert fp.masses[1] == pytest.approx(1.5)  # (1, 1) lies on u = 0: half of it
    assert fp.masses[3] == pytest.approx(0.5)


def test_masks_match_points_and_handedness():
    rng = np.random.default_rng(3)
    yellow = np.zeros((60, 40))
    yellow[5:55, 5:35] = 1.0
    blue = np.zeros_like(yellow)
    blue[10:30, 8:20] = rng.uniform(0.5, 1.0, (20, 12))
    blue[12:16, 20:28] = 1.0
    yellow[blue > 0] = 0.0
    s = 1.225e-3
    fp = feature_points_from_masks(blue, yellow, s)
    rows, cols = np.nonzero(blue)
    b_xy = np.column_stack([cols, -rows]) * s
    rows_y, cols_y = np.nonzero(yellow)
    y_xy = np.column_stack([cols_y, -rows_y]) * s
    ref = feature_points_from_points(b_xy, y_xy, blue[blue > 0], yellow[yellow > 0])
    np.testing.assert_allclose(np.asarray(fp), np.asarray(ref), atol=1e-15)
    # mirroring the card (image rows taken as y without the sign flip) mirrors v
    mirrored = feature_points_from_points(b_xy * [1, -1], y_xy * [1, -1], blue[blue > 0],
                                          yellow[yellow > 0])
    np.testing.assert_allclose(np.asarray(mirrored), np.asarray(ref) * [1, -1], atol=1e-12)


def test_sums_path_agrees_with_points_path():
    rng = np.random.default_rng(4)
    blue, yellow = _card_points(rng)
    fp = feature_points_from_points(blue, yellow)
    d = np.array([math.cos(fp.alpha_rad), math.sin(fp.alpha_rad)])
    bp = (blue - fp.origin) @ d > 0
    yp = (yellow - fp.origin) @ d > 0
    sums = HalfPlaneSums(
        float(len(blue)), float(len(yellow)), blue.sum(0), yellow.sum(0),
        float(bp.sum()), float(yp.sum()), blue[bp].sum(0), yellow[yp].sum(0),
    )
    np.testing.assert_allclose(np.asarray(feature_points_from_sums(sums)), np.asarray(fp),
                               atol=1e-12)
    np.testing.assert_allclose(np.asarray(feature_points(sums)), np.asarray(fp), atol=1e-12)


def test_sums_from_pixel_moments_map_each_pixel_by_eq_2():
    # pixel moments of weighted pixels give the moments of the pixels mapped to the robot
    # frame one by one (eq. 2)
    from ceilnav.frames import pixel_to_robot
    from ceilnav.robot import RobotParams

    rng = np.random.default_rng(7)
    p = RobotParams()
    pix = rng.uniform([300, 150], [500, 330], size=(4, 500, 2))
    w = rng.uniform(0.0, 1.0, size=(4, 500))
    moments = [(wi.sum(), wi @ q[:, 0], wi @ q[:, 1]) for q, wi in zip(pix, w, strict=True)]
    sums = HalfPlaneSums.from_pixel_moments(moments, p)
    robot = [wi @ pixel_to_robot(q, p) for q, wi in zip(pix, w, strict=True)]
    for got, want in zip((sums.blue_first, sums.yellow_first, sums.blue_pos_first,
                          sums.yellow_pos_first), robot, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12)
    assert (sums.blue_mass, sums.yellow_pos_mass) == (moments[0][0], moments[3][0])
    for wrong in (np.zeros((2, 3)), np.zeros(4), np.zeros((4, 2))):
        with pytest.raises(ValueError, match=r"\(4, 3\)"):
            HalfPlaneSums.from_pixel_moments(wrong, p)


def test_errors():
    pts = np.zeros((3, 2)) + [[0, 0], [1, 0], [0, 1]]
    with pytest.raises(ValueError, match="None"):
        feature_points_from_points(None, pts)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        feature_points_from_points(np.zeros((3, 3)), pts)
    with pytest.raises(ValueError, match="blue_w"):
        feature_points_from_points(pts, pts + 5, blue_w=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="no mass"):
        feature_points_from_points(pts, pts + 5, blue_w=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="F != B"):
        feature_points_from_points(pts, pts)
    with pytest.raises(ValueError, match="same shape|one shape"):
        feature_points_from_masks(np.ones((3, 3)), np.ones((3, 4)))
    with pytest.raises(ValueError, match="Observation"):
        feature_points(object())
    with pytest.raises(ValueError, match="prior_mass"):
        feature_points_from_points(pts, pts + 5, prior_mass=-1.0)
