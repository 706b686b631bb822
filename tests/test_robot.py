import math

import pytest

from ceilnav import RobotParams


def test_paper_motor_figures_are_derived():
    p = RobotParams()
    assert p.steps_per_wheel_rev == pytest.approx(24600)
    assert p.steps_per_wheel_deg == pytest.approx(68.33, abs=0.005)
    assert math.degrees(p.max_wheel_rate_rad_s) == pytest.approx(115.2, abs=0.05)
    assert p.max_linear_speed_m_s * 100 == pytest.approx(10.24, abs=0.005)
    assert math.degrees(p.max_turn_rate_rad_s) == pytest.approx(25.8, abs=0.05)


def test_derived_values_follow_the_parameters():
    p = RobotParams(wheel_radius_m=0.1, max_step_rate_hz=3936.0)
    assert p.max_linear_speed_m_s == pytest.approx(0.1 * RobotParams().max_wheel_rate_rad_s / 2)
    assert p.field_of_view_m == pytest.approx((0.98, 0.588))
    assert p.image_shape == (480, 800)
    assert p.frame_period_s == pytest.approx(1 / 7)


def test_params_are_frozen():
    p = RobotParams()
    with pytest.raises(AttributeError):
        p.wheel_radius_m = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "field, value",
    [("wheel_radius_m", 0.0), ("body_radius_m", -1.0), ("metres_per_pixel", float("nan")),
     ("max_step_rate_hz", float("inf")), ("gear_ratio", "246"), ("origin_col_px", float("nan"))],
)
def test_bad_params_raise_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        RobotParams(**{field: value})
