"""EkfEstimator's predict in plain floats against the matrix form of the same step."""

import math

import numpy as np
import pytest

from ceilnav.estimation import EkfEstimator, EkfParams, motion_jacobians, motion_model
from ceilnav.kinematics import forward_matrix
from ceilnav.robot import RobotParams
from ceilnav.sim.sensors import Gyro


class _Frame:
    def __init__(self, steps, readings=None):
        self.time_s = 0.0
        self.commanded_steps = np.asarray(steps, dtype=float)
        self.readings = readings or {}


def _matrix_step(x, p, dw, prev, gyro, bias_state, readings, ep, params):
    """The covariance step written as matrices: F P F^T + G diag(sd^2) G^T (+ gyro terms)."""
    n = len(x)
    m = forward_matrix(params)
    xi = m @ dw
    sd = np.array([ep.wheel_noise_frac * abs(d) + (ep.wheel_noise_floor_rad if d else 0.0)
                   for d in dw])
    for i in range(3):
        if abs(dw[i] - prev[i]) > 0.25 * max(abs(dw[i]), abs(prev[i])):
            sd[i] = math.hypot(sd[i], ep.start_stop_slip_rad)
    use_gyro = gyro is not None and len(readings.get("gyro_rad_s", ())) > 0
    t = 0.0
    if use_gyro:
        t = float(np.sum(readings["gyro_dt_s"]))
        b = x[3] if bias_state else 0.0
        xi[2] = float(np.sum(readings["gyro_rad_s"] * readings["gyro_dt_s"])) - b * t
    f_x, f_xi = motion_jacobians(x[:3], xi)
    rows = 2 if use_gyro else 3
    g = f_xi[:, :rows] @ m[:rows, :]
    q = np.zeros((n, n))
    q[:3, :3] = g @ np.diag(sd ** 2) @ g.T
    f = np.eye(n)
    f[:3, :3] = f_x
    if use_gyro:
        col = f_xi[:, 2]
        q[:3, :3] += np.outer(col, col) * gyro.noise_density_rad_s_rthz ** 2 * t
        if bias_state:
            f[:3, 3] = -t * col
            q[3, 3] = gyro.bias_walk_rad_s_rts ** 2 * t
    x_new = np.array(x, dtype=float)
    x_new[:3] = motion_model(x[:3], xi)
    return x_new, f @ p @ f.T + q


@pytest.mark.parametrize("gyro, bias_state, samples", [
    (None, False, 0), (Gyro(), True, 14), (Gyro(), True, 0), (Gyro(), False, 14),
    (Gyro(), True, 1)])
@pytest.mark.parametrize("turn", [0.0, 1e-6, 0.3])
def test_predict_matches_the_matrix_form(gyro, bias_state, samples, turn):
    """The closed-form covariance step equals F P F^T + G diag(sd^2) G^T (+ gyro) to 1e-12."""
    params, ep = RobotParams(), EkfParams()
    rng = np.random.default_rng(7)
    est = EkfEstimator(params, ep, gyro=gyro, estimate_gyro_bias=bias_state)
    n = est.state.shape[0]
    steps = np.array([100.0, -40.0, 250.0])
    est.predict(_Frame(steps))
    dw_prev = np.zeros(3)
    for k in range(6):
        a = rng.standard_normal((n, n))
        p = a @ a.T * 1e-4                                  # any covariance
        x = np.concatenate([rng.uniform(-2, 2, 2), [rng.uniform(-7, 7)], [1e-3] * (n - 3)])
        est._kf.x, est._kf.P = x.copy(), p.copy()
        inc = rng.integers(-300, 300, 3).astype(float)
        if k == 3:
            inc[:] = 0.0                                    # a frame without motion
        elif gyro is None and turn == 0.0:
            inc[2] = -inc[0] - inc[1]                       # no turn: the series branch
        elif gyro is None and turn == 0.3:
            inc[:] = inc[0]                                 # a pure turn
        steps = steps + inc
        # with a gyro the turn is (rate - bias) T = turn T: 0, 1.4e-7 rad (the series) or 0.04
        readings = {} if gyro is None else {
            "gyro_rad_s": np.full(samples, turn + 1e-3), "gyro_dt_s": np.full(samples, 0.01)}
        est.predict(_Frame(steps, readings))
        dw = inc / params.steps_per_wheel_rad
        if k == 3 and not (gyro is not None and samples):
            want_x, want_p = x, p                           # nothing moved: no step
        else:
            want_x, want_p = _matrix_step(x, p, dw, dw_prev, gyro, bias_state, readings, ep,
                                          params)
        dw_prev = dw
        assert np.max(np.abs(est.state - want_x)) <= 1e-12
        assert np.max(np.abs(est.state_covariance - want_p)) <= 1e-12 * np.max(np.abs(want_p))
        assert np.array_equal(est.state_covariance, est.state_covariance.T)
