"""Many EKFs at once: :class:`ceilnav.estimation.EkfEstimator`'s equations over N robots in numpy.

A Monte Carlo of EKF-aided legs (:mod:`ceilnav.experiments.ekf_chart`) runs
hundreds of robots in lockstep on :class:`ceilnav.sim.batch.BatchOmni`; one
:class:`EkfEstimator` per robot would cost about 50 us a frame each (filterpy
and Python floats). :class:`BatchEkf` is the same filter term by term on
(N, n) states and (N, n, n) covariances: the predict of eqs. (3) and (5) with
the process noise of :class:`ceilnav.estimation.EkfParams` (wheel travel,
start/stop slip, the gyro's white noise and bias walk), the compass update, the
chi-square-gated F/B update of one named card and the localisation from the
first card, with filterpy's Joseph-form covariance update.
``tests/test_ekf_batch.py`` pins it to :class:`EkfEstimator` on identical
inputs (states and covariances within 1e-9).

What it leaves out: data association (the caller says which card an
observation is of) and the ``UpdateRecord`` log.

References
----------
.. [1] Shih & Ku (2016), eqs. (1), (3), (5)-(7), section 4.1.
"""

from __future__ import annotations

import numpy as np

from ..frames import wrap_angle
from ..kinematics import forward_matrix
from ..measurement import fb_robot_jacobian, pose_from_landmark
from ..robot import RobotParams
from .base import check_sensors_given
from .ekf import EkfParams, chi2_gate

__all__ = ["BatchEkf"]


class _Obs:
    __slots__ = ("F", "B")

    def __init__(self, z) -> None:
        self.F, self.B = z[:2], z[2:]


class BatchEkf:
    """N independent :class:`ceilnav.estimation.EkfEstimator` filters, vectorised.

    Parameters
    ----------
    n : int
        Number of robots (1-100000).
    params : RobotParams, optional
    ekf : EkfParams, optional
    gyro : ceilnav.sim.sensors.Gyro, optional
        With a gyro the heading change comes from its samples and the bias is
        a fourth state (as ``EkfEstimator(gyro=..., estimate_gyro_bias=True)``).
    compass : ceilnav.sim.sensors.Compass, optional

    References
    ----------
    Shih & Ku (2016), eqs. (1), (3), (5)-(7).
    """

    def __init__(self, n: int, params: RobotParams | None = None, ekf: EkfParams | None = None,
                 *, gyro=None, compass=None) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 100_000:
            raise ValueError(f"n must be an integer in [1, 100000], got {n!r}")
        check_sensors_given(gyro, compass)
        self.params = params or RobotParams()
        self.ekf = ekf or EkfParams()
        self.gyro, self.compass = gyro, compass
        self._m = np.asarray(forward_matrix(self.params), dtype=float)
        self._spr = self.params.steps_per_wheel_rad
        self._dim = 4 if gyro is not None else 3
        self._gate4 = chi2_gate(self.ekf.gate_prob, 4)
        self._gate1 = chi2_gate(self.ekf.gate_prob, 1)
        self.x = np.zeros((int(n), self._dim))
        self.P = np.zeros((int(n), self._dim, self._dim))
        if gyro is not None:
            self.P[:, 3, 3] = self.ekf.gyro_bias_sd_rad_s ** 2
        self._ref: np.ndarray | None = None
        self._dw_prev = np.zeros((int(n), 3))
        self.localised = False

    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self.x)

    @property
    def pose(self) -> np.ndarray:
        """(N, 3) estimated poses, theta wrapped."""
        out = self.x[:, :3].copy()
        out[:, 2] = wrap_angle(out[:, 2])
        return out

    # -- localisation ----------------------------------------------------------------
    def localise(self, z_fb, landmarks) -> None:
        """The first card: the pose of :func:`ceilnav.measurement.pose_from_landmark` per robot,
        covariance ``(H^T H)^-1 sigma_fb^2`` (as :class:`EkfEstimator`'s first ``correct``).

        Parameters
        ----------
        z_fb : array_like, (N, 4)
            Observed (x_F, y_F, x_B, y_B) in the robot frame (m).
        landmarks : ceilnav.landmarks.Landmark or sequence of N of them
            The card each robot sees (its map pose).

        References
        ----------
        Shih & Ku (2016), section 4.1 and eqs. (1), (6), (7).
        """
        z = self._z(z_fb)
        lms = [landmarks] * self.n if hasattr(landmarks, "F_world") else list(landmarks)
        if len(lms) != self.n:
            raise ValueError(f"need one landmark or {self.n} of them, got {len(lms)}")
        for i, lm in enumerate(lms):
            pose = pose_from_landmark(_Obs(z[i]), lm)
            h = fb_robot_jacobian(pose, lm)
            self.x[i, :3] = pose
            self.P[i, :3, :] = 0.0
            self.P[i, :, :3] = 0.0
            self.P[i, :3, :3] = np.linalg.inv(h.T @ h) * self.ekf.fb_noise_m ** 2
        self.localised = True

    # -- predict ---------------------------------------------------------------------
    def predict(self, commanded_steps, gyro_rad_s=None, gyro_dt_s=None, compass_rad=None) -> None:
        """One frame: eqs. (3) and (5) from the step increments, gyro and compass where given.

        Parameters
        ----------
        commanded_steps : array_like, (N, 3)
            Cumulative pulses per wheel (the first call only sets the reference).
        gyro_rad_s : array_like, (N, m), optional
            The gyro samples of the frame; ``gyro_dt_s`` (m,) their intervals.
        compass_rad : array_like, (N,), optional
            One compass reading per robot (used once localised).

        References
        ----------
        Shih & Ku (2016), eqs. (3) and (5).
        """
        s = np.asarray(commanded_steps, dtype=float)
        if s.shape != (self.n, 3):
            raise ValueError(f"commanded_steps must have shape ({self.n}, 3), got {s.shape}")
        if self._ref is not None:
            self._propagate((s - self._ref) / self._spr, gyro_rad_s, gyro_dt_s)
        self._ref = s.copy()
        if self.compass is not None and self.localised and compass_rad is not None:
            self._compass_update(np.asarray(compass_rad, dtype=float).reshape(self.n))

    def _propagate(self, dw, gyro_w, gyro_dt) -> None:
        ep = self.ekf
        n, dim = self.n, self._dim
        use_gyro = self.gyro is not None and gyro_w is not None and np.size(gyro_dt) > 0
        prev, self._dw_prev = self._dw_prev, dw
        move = np.ones(n, bool) if use_gyro else np.any(dw != 0.0, axis=1)
        if not move.any():
            return
        ad = np.abs(dw)
        sd = ep.wheel_noise_frac * ad + np.where(dw != 0.0, ep.wheel_noise_floor_rad, 0.0)
        if ep.start_stop_slip_rad:
            jump = np.abs(dw - prev) > 0.25 * np.maximum(ad, np.abs(prev))
            sd = np.where(jump, np.hypot(sd, ep.start_stop_slip_rad), sd)
        xi = dw @ self._m.T                                   # eq. (3), (N, 3)
        x = self.x
        T = 0.0
        if use_gyro:
            dt = np.asarray(gyro_dt, dtype=float)
            T = float(np.sum(dt))
            xi[:, 2] = np.asarray(gyro_w, dtype=float) @ dt - x[:, 3] * T
        a, b, w = xi[:, 0], xi[:, 1], xi[:, 2]
        th = x[:, 2]
        # exp_twist (ceilnav.frames), vectorised
        small = np.abs(w) < 1e-6
        safe = np.where(small, 1.0, w)
        w2 = w * w
        sc = np.where(small, 1.0 - w2 / 6.0, np.sin(w) / safe)
        hh = np.sin(0.5 * w)
        cc = np.where(small, w / 2.0 - w * w2 / 24.0, 2.0 * hh * hh / safe)
        dx, dy = a * sc - b * cc, a * cc + b * sc
        c, s = np.cos(th), np.sin(th)
        new = np.column_stack([x[:, 0] + c * dx - s * dy, x[:, 1] + s * dx + c * dy, th + w])
        # motion_jacobians, vectorised
        f_x = np.tile(np.eye(3), (n, 1, 1))
        f_x[:, 0, 2] = -s * dx - c * dy
        f_x[:, 1, 2] = c * dx - s * dy
        tiny = np.abs(w) < 1e-4
        saf = np.where(tiny, 1.0, w)
        sw, cw = np.sin(w), np.cos(w)
        jsc = np.where(tiny, 1.0 - w2 / 6.0, sw / saf)
        jcc = np.where(tiny, 0.5 * w - w ** 3 / 24.0, (1.0 - cw) / saf)
        dsc = np.where(tiny, -w / 3.0, (w * cw - sw) / (saf * saf))
        dcc = np.where(tiny, 0.5 - w2 / 8.0, (w * sw - (1.0 - cw)) / (saf * saf))
        j = np.zeros((n, 3, 3))
        j[:, 0, 0], j[:, 0, 1], j[:, 0, 2] = jsc, -jcc, a * dsc - b * dcc
        j[:, 1, 0], j[:, 1, 1], j[:, 1, 2] = jcc, jsc, a * dcc + b * dsc
        j[:, 2, 2] = 1.0
        rot = np.zeros((n, 3, 3))
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s, s, c
        rot[:, 2, 2] = 1.0
        f_xi = rot @ j
        rows = 2 if use_gyro else 3
        g = f_xi[:, :, :rows] @ self._m[:rows, :]
        q = np.zeros((n, dim, dim))
        q[:, :3, :3] = g @ (sd[:, :, None] ** 2 * np.swapaxes(g, 1, 2))
        f = np.tile(np.eye(dim), (n, 1, 1))
        f[:, :3, :3] = f_x
        if use_gyro:
            col = f_xi[:, :, 2]
            q[:, :3, :3] += (col[:, :, None] * col[:, None, :]
                             * self.gyro.noise_density_rad_s_rthz ** 2 * T)
            f[:, :3, 3] = -T * col
            q[:, 3, 3] = self.gyro.bias_walk_rad_s_rts ** 2 * T
        p_new = f @ self.P @ np.swapaxes(f, 1, 2) + q
        self.x[move, :3] = new[move]
        self.P[move] = p_new[move]

    # -- updates ---------------------------------------------------------------------
    def _joseph(self, rows, h, k, r) -> None:
        """P = (I - K H) P (I - K H)^T + K R K^T on the robots ``rows`` (filterpy's form)."""
        i_kh = np.eye(self._dim)[None] - k @ h
        p = self.P[rows]
        self.P[rows] = (i_kh @ p @ np.swapaxes(i_kh, 1, 2)
                        + k @ r @ np.swapaxes(k, 1, 2))

    def _compass_update(self, z) -> np.ndarray:
        var = self.compass.noise_rad ** 2
        y = wrap_angle(z - self.x[:, 2])
        s = self.P[:, 2, 2] + var
        ok = y * y / s <= self._gate1
        if ok.any():
            rows = np.flatnonzero(ok)
            k = self.P[rows][:, :, 2:3] / s[rows][:, None, None]      # (m, dim, 1)
            self.x[rows] += k[:, :, 0] * y[rows][:, None]
            h = np.zeros((1, 1, self._dim))
            h[0, 0, 2] = 1.0
            self._joseph(rows, np.broadcast_to(h, (len(rows), 1, self._dim)), k,
                         np.full((len(rows), 1, 1), var))
        return ok

    def update_landmark(self, z_fb, landmark, mask=None) -> tuple[np.ndarray, np.ndarray]:
        """Gated update from the card ``landmark`` seen as ``z_fb`` by the robots in ``mask``.

        :meth:`update_fb` with the card's map F and B.
        """
        fb = np.concatenate([np.asarray(landmark.F_world, float), np.asarray(landmark.B_world,
                                                                               float)])
        return self.update_fb(z_fb, fb, mask)

    def update_fb(self, z_fb, fb_world, mask=None) -> tuple[np.ndarray, np.ndarray]:
        """Gated update from a card whose map F and B are ``fb_world`` ((4,) or (N, 4), m),
        seen as ``z_fb`` by the robots in ``mask``.

        The innovation of :func:`ceilnav.measurement.fb_robot` at the card's map
        pose and its Mahalanobis distance; robots whose distance is inside the
        chi-square gate (4 dof) are updated.

        Returns
        -------
        accepted : numpy.ndarray of bool, (N,)
        nis : numpy.ndarray, (N,)
            The distance squared (NaN outside ``mask``).

        References
        ----------
        Shih & Ku (2016), eqs. (1), (6), (7).
        """
        z = self._z(z_fb)
        mask = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool).reshape(self.n)
        nis = np.full(self.n, np.nan)
        ok = np.zeros(self.n, bool)
        rows = np.flatnonzero(mask)
        if not self.localised or not len(rows):
            return ok, nis
        fb = np.broadcast_to(np.asarray(fb_world, dtype=float), (self.n, 4))[rows]
        x = self.x[rows]
        c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
        ax, ay = fb[:, 0] - x[:, 0], fb[:, 1] - x[:, 1]
        qx, qy = fb[:, 2] - x[:, 0], fb[:, 3] - x[:, 1]
        hz = np.column_stack([c * ax + s * ay, -s * ax + c * ay, c * qx + s * qy,
                              -s * qx + c * qy])
        h = np.zeros((len(rows), 4, self._dim))
        h[:, 0, 0], h[:, 0, 1], h[:, 0, 2] = -c, -s, hz[:, 1]
        h[:, 1, 0], h[:, 1, 1], h[:, 1, 2] = s, -c, -hz[:, 0]
        h[:, 2, 0], h[:, 2, 1], h[:, 2, 2] = -c, -s, hz[:, 3]
        h[:, 3, 0], h[:, 3, 1], h[:, 3, 2] = s, -c, -hz[:, 2]
        y = z[rows] - hz
        p = self.P[rows]
        pht = p @ np.swapaxes(h, 1, 2)
        r = np.eye(4)[None] * self.ekf.fb_noise_m ** 2
        big_s = h @ pht + r
        d2 = np.einsum("ni,ni->n", y, np.linalg.solve(big_s, y[:, :, None])[:, :, 0])
        nis[rows] = d2
        good = d2 <= self._gate4
        ok[rows[good]] = True
        if good.any():
            g_rows = rows[good]
            k = pht[good] @ np.linalg.inv(big_s[good])
            self.x[g_rows] += (k @ y[good][:, :, None])[:, :, 0]
            self._joseph(g_rows, h[good], k, np.broadcast_to(r, (len(g_rows), 4, 4)))
        return ok, nis

    def _z(self, z_fb) -> np.ndarray:
        z = np.asarray(z_fb, dtype=float)
        if z.shape != (self.n, 4) or not np.all(np.isfinite(z)):
            raise ValueError(f"z_fb must be a finite ({self.n}, 4) array of (x_F, y_F, x_B, y_B)")
        return z
