"""Many robots of the physics sandbox at once: the same substep, vectorised in numpy.

:class:`ceilnav.sim.physics.PhysicsSimulator` integrates one robot in plain
floats around a pymunk body (about 5 us a substep). A Monte Carlo of
thousands of legs needs the same physics for many independent robots:
:class:`BatchOmni` runs N of them in lockstep, each substep a few dozen numpy
operations on (N, 3) arrays, and integrates the bodies exactly as pymunk does
(Chipmunk's step about the centre of mass: positions from the velocities,
then velocities from the forces). The substep equations are
those of :meth:`ceilnav.sim.physics.OmniBody.step`
(:class:`ceilnav.sim.substep.OmniSubstep`), term by term; the
contacts come from the same :func:`ceilnav.sim.physics_params.contact_model`,
and ``tests/test_batch.py`` pins the two engines together on the same commands.

What the batch does not do: floor zones (each robot has one surface), frames
with images, and command sequences other than wheel rates held for a duration
(what an open-loop leg is, section 4.1).

References
----------
.. [1] Shih & Ku (2016), eqs. (3)-(5), (10), section 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..motors import input_clock_hz
from ..robot import RobotParams
from .drive import FrameClock
from .floor import Surface
from .physics_params import G_M_S2, BodyParams, DriveParams, contact_model

__all__ = ["BatchOmni"]

_EYE3 = np.eye(3)


class BatchOmni:
    """N independent omni-wheel robots on the sandbox's physics, integrated together.

    Parameters
    ----------
    params : RobotParams
    poses_world : array_like, (N, 3)
        Start poses (x_m, y_m, theta_rad) of the robot frames.
    bodies : sequence of BodyParams, length N
    surfaces : sequence of Surface, length N
        The floor under each robot (uniform).
    drive : DriveParams, optional
        The motors, shared.
    substep_cycles : int
        Substep in motor-clock cycles (31 = 508 Hz, the sandbox's default); a
        substep is cut short at every camera frame, as in the sandbox.
    """

    def __init__(self, params: RobotParams, poses_world, bodies: Sequence[BodyParams],
                 surfaces: Sequence[Surface], drive: DriveParams | None = None,
                 substep_cycles: int = 31) -> None:
        poses = np.asarray(poses_world, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError("poses_world must be an (N, 3) array of finite poses")
        n = len(poses)
        if not (1 <= n <= 100_000) or len(bodies) != n or len(surfaces) != n:
            raise ValueError(f"need 1-100000 robots with one body and one surface each, got "
                             f"{n} poses, {len(bodies)} bodies, {len(surfaces)} surfaces")
        self.params = params
        self.drive = drive = drive or DriveParams()
        self.f_in_hz = input_clock_hz(params)
        if not (isinstance(substep_cycles, int) and
                1 <= substep_cycles <= self.f_in_hz / 500.0):
            raise ValueError("substep_cycles must be an integer giving a substep rate >= 500 Hz, "
                             f"got {substep_cycles!r}")
        self._ticks = substep_cycles
        self._clock = FrameClock(params.frame_rate_hz, self.f_in_hz)   # the seam's frame clock
        models = [contact_model(params, b) for b in bodies]
        st = np.stack
        self._d = st([m.directions for m in models])          # (N, 3, 2)
        self._n = st([m.normals for m in models])
        self._k = st([m.k for m in models])                   # (N, 3)
        self._kn = st([m.kn for m in models])
        self._rad = st([m.radius_m for m in models])
        self._com = st([m.com_robot for m in models])         # (N, 2)
        self._m = np.array([m.mass_kg for m in models])
        self._i = np.array([m.inertia_kg_m2 for m in models])
        self._loads0 = st([m.static_loads_n for m in models])
        self._load_inv = st([m.load_matrix_inv for m in models])
        self._h = np.array([b.com_height_m for b in bodies])
        d, k = self._d, self._k
        self._b = (np.einsum("nia,nja->nij", d, d) / self._m[:, None, None]
                   + k[:, :, None] * k[:, None, :] / self._i[:, None, None])
        self._mu = np.array([s.mu for s in surfaces])[:, None]
        self._roller = np.array([s.roller_mu for s in surfaces])[:, None]
        self._drift = np.array([s.drift for s in surfaces])[:, None]
        self._drift_dir = np.array([s.drift_direction_rad for s in surfaces])[:, None]
        self._j = drive.wheel_inertia_total_kg_m2(params)
        self._s = params.steps_per_wheel_rad
        # state: centre of mass (world), angle, velocities, wheels, commands
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        cx, cy = self._com[:, 0], self._com[:, 1]
        self._p = np.column_stack([poses[:, 0] + c * cx - s * cy, poses[:, 1] + s * cx + c * cy])
        self._th = poses[:, 2].copy()
        self._v = np.zeros((n, 2))
        self._om = np.zeros(n)
        self._q = np.zeros((n, 3))
        self._w = np.zeros((n, 3))
        self._lost = np.zeros((n, 3))
        self._slip = np.zeros((n, 3))
        self._cmd = np.zeros((n, 3))
        self._acc = np.zeros((n, 2))
        self.cycle = 0
        self._next_frame = 1
        self.frame_times_s: list[float] = []
        self.frame_poses: list[np.ndarray] = []

    # -- truth ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self._th)

    @property
    def time_s(self) -> float:
        """Simulated time."""
        return self.cycle / self.f_in_hz

    @property
    def pose_world(self) -> np.ndarray:
        """(N, 3) poses (x_m, y_m, theta_rad) of the robot frames (theta unwrapped)."""
        c, s = np.cos(self._th), np.sin(self._th)
        cx, cy = self._com[:, 0], self._com[:, 1]
        return np.column_stack([self._p[:, 0] - c * cx + s * cy,
                                self._p[:, 1] - s * cx - c * cy, self._th])

    @property
    def slip_m(self) -> np.ndarray:
        """(N, 3) rim travel that did not become motion."""
        return self._slip.copy()

    @property
    def lost_steps(self) -> np.ndarray:
        """(N, 3) steps lost per wheel."""
        return self._lost.astype(np.int64)

    def frames(self) -> np.ndarray:
        """(frames, N, 3) poses at the camera frames so far (frame k at k / frame rate)."""
        if not self.frame_poses:
            return np.zeros((0, self.n, 3))
        return np.stack(self.frame_poses)

    # -- commands ---------------------------------------------------------------------
    def drive_rates(self, wheel_rates_rad_s, duration_s: float, *, steady: bool = False) -> None:
        """Hold per-robot wheel rates (N, 3) for ``duration_s`` (rounded to motor cycles).

        Parameters
        ----------
        wheel_rates_rad_s : array_like, (N, 3)
        duration_s : float
            0-3600 s.
        steady : bool
            Allow the steady-state shortcut: once every robot's velocities (robot
            frame) and wheel rates have stopped changing (by less than 1e-9 m/s and
            1e-8 rad/s a substep, for 20 substeps), the rest of the segment is the
            exact solution of the same equations at their fixed point -- a constant
            twist, i.e. a circular arc, with slip accruing at its last rate -- and is
            evaluated in closed form at the frame times. A drifting floor's push
            turns with a turning robot, so such a batch rarely settles and is then
            integrated in full. Results agree with full integration to a small
            fraction of a millimetre (``tests/test_batch.py``).
        """
        rates = np.asarray(wheel_rates_rad_s, dtype=float)
        if rates.shape != (self.n, 3) or not np.all(np.isfinite(rates)):
            raise ValueError(f"wheel_rates_rad_s must be finite, shape ({self.n}, 3)")
        if np.abs(rates).max(initial=0.0) > self.params.max_wheel_rate_rad_s * (1 + 1e-9):
            raise ValueError("a wheel rate exceeds the motors' limit f_max")
        if not (math.isfinite(duration_s) and 0.0 <= duration_s <= 3600.0):
            raise ValueError(f"duration_s must be in [0, 3600] s, got {duration_s!r}")
        end = self.cycle + int(round(duration_s * self.f_in_hz))
        steps_per_cycle = rates * self._s / self.f_in_hz
        shortcut = steady
        quiet, prev = 0, None
        while self.cycle < end:
            frame_cycle = self._clock.cycle_of(self._next_frame)
            stop = min((self.cycle // self._ticks + 1) * self._ticks, end, frame_cycle)
            cmd = self._cmd + steps_per_cycle * (stop - self.cycle)
            slip0 = self._slip.copy() if shortcut else None
            self._step(cmd, (stop - self.cycle) / self.f_in_hz)
            dt = (stop - self.cycle) / self.f_in_hz
            self.cycle = stop
            if stop == frame_cycle:
                self.frame_times_s.append(stop / self.f_in_hz)
                self.frame_poses.append(self.pose_world)
                self._next_frame += 1
            if shortcut:
                now = np.column_stack([self._velocity_robot(), self._w])
                if prev is not None and (np.abs(now[:, :3] - prev[:, :3]).max() < 1e-9
                                         and np.abs(now[:, 3:] - prev[:, 3:]).max() < 1e-8):
                    quiet += 1
                else:
                    quiet = 0
                prev = now
                if quiet >= 20 and self.cycle < end:
                    self._coast(end, steps_per_cycle, (self._slip - slip0) / dt)
                    return

    def _velocity_robot(self) -> np.ndarray:
        """(N, 3): the centre of mass's velocity in the robot frame and the turn rate."""
        c, s = np.cos(self._th), np.sin(self._th)
        vx, vy = self._v[:, 0], self._v[:, 1]
        return np.column_stack([c * vx + s * vy, -s * vx + c * vy, self._om])

    def _coast(self, end: int, steps_per_cycle: np.ndarray, slip_rate: np.ndarray) -> None:
        """The rest of a steady segment in closed form: every body on its constant-twist arc."""
        f_in = self.f_in_hz
        t0 = self.cycle / f_in
        u = self._velocity_robot()
        p0, th0 = self._p.copy(), self._th.copy()

        def com_at(t):
            """COM positions and angles after t seconds on the arc (t scalar)."""
            a = self._om * t
            small = np.abs(a) < 1e-6
            safe = np.where(small, 1.0, self._om)
            sa = np.where(small, t * (1 - a * a / 6), np.sin(a) / safe)
            ca = np.where(small, t * a / 2, (1 - np.cos(a)) / safe)
            dx = sa * u[:, 0] - ca * u[:, 1]              # in the start's robot frame
            dy = ca * u[:, 0] + sa * u[:, 1]
            c, s = np.cos(th0), np.sin(th0)
            return p0 + np.column_stack([c * dx - s * dy, s * dx + c * dy]), th0 + a

        while (fc := self._clock.cycle_of(self._next_frame)) <= end:
            self._p, self._th = com_at(fc / f_in - t0)
            self.frame_times_s.append(fc / f_in)
            self.frame_poses.append(self.pose_world)
            self._next_frame += 1
        t = end / f_in - t0
        self._p, self._th = com_at(t)
        c, s = np.cos(self._th), np.sin(self._th)
        self._v = np.column_stack([c * u[:, 0] - s * u[:, 1], s * u[:, 0] + c * u[:, 1]])
        self._q = self._q + self._w * t
        self._cmd = self._cmd + steps_per_cycle * (end - self.cycle)
        self._slip = self._slip + slip_rate * t
        self.cycle = end

    # -- the substep (OmniBody.step, vectorised) -----------------------------------------
    def _step(self, pos_new: np.ndarray, dt: float) -> None:
        drive = self.drive
        th = self._th
        c, s = np.cos(th), np.sin(th)
        vwx, vwy = self._v[:, 0], self._v[:, 1]
        om = self._om
        vx, vy = c * vwx + s * vwy, -s * vwx + c * vwy
        m, inertia, j, steps = self._m, self._i, self._j, self._s
        loads = self._loads0
        if np.any(self._h > 0):
            ax, ay = self._acc[:, 0], self._acc[:, 1]
            rhs = np.column_stack([m * G_M_S2, m * (G_M_S2 * self._com[:, 0] - self._h * ax),
                                   m * (G_M_S2 * self._com[:, 1] - self._h * ay)])
            moved = np.maximum(np.einsum("nij,nj->ni", self._load_inv, rhs), 0.0)
            loads = np.where((self._h > 0)[:, None], moved, loads)
        visc_j = dt * drive.gearbox_viscous_n_m_s / j
        if drive.powered:
            rate = (pos_new - self._cmd) / dt / drive.corner_rate_hz
            t_po = (drive.gear_efficiency * self.params.gear_ratio * drive.holding_torque_n_m
                    / np.sqrt(1.0 + rate * rate))
            k1 = t_po * (math.pi / 2)
            lag = pos_new - self._lost - self._q * steps
            w1 = (self._w + dt / j * k1 * lag) / (1.0 + dt * dt * steps * k1 / j + visc_j)
            torque = k1 * (lag - steps * w1 * dt)
            sat = np.abs(torque) > t_po
            w_sat = (self._w + dt / j * np.copysign(t_po, torque)) / (1.0 + visc_j)
            w1 = np.where(sat, w_sat, w1)
            jeff = np.where(sat, j, j + dt * dt * steps * k1)
        else:
            w1 = self._w / (1.0 + visc_j)
            jeff = np.full_like(w1, j)
        dw = drive.gearbox_coulomb_n_m * dt / jeff
        w1 = np.where(np.abs(w1) <= dw, 0.0, w1 - np.copysign(dw, w1))
        g = self._drift * np.abs(self._rad * w1)
        gx = g * np.cos(self._drift_dir - th[:, None])
        gy = g * np.sin(self._drift_dir - th[:, None])
        nx, ny = self._n[:, :, 0], self._n[:, :, 1]
        lat = np.clip((nx * (vx[:, None] - gx) + ny * (vy[:, None] - gy)
                       + om[:, None] * self._kn) * 1e3, -1.0, 1.0)
        f_lat = -self._roller * loads * lat
        fx = (nx * f_lat).sum(axis=1)
        fy = (ny * f_lat).sum(axis=1)
        tq = (self._kn * f_lat).sum(axis=1)
        vxs, vys, oms = vx + fx * dt / m, vy + fy * dt / m, om + tq * dt / inertia
        dx, dy = self._d[:, :, 0], self._d[:, :, 1]
        sigma = self._rad * w1 - (dx * (vxs[:, None] - gx) + dy * (vys[:, None] - gy)
                                  + self._k * oms[:, None])
        a = self._b + (self._rad ** 2 / jeff)[:, :, None] * _EYE3
        lam = np.linalg.solve(a, sigma[:, :, None])[:, :, 0]
        limit = self._mu * loads * dt
        if np.any(np.abs(lam) > limit):
            lam = _clamped_impulses(sigma, limit, lam, a)
        fx = fx + (dx * lam).sum(axis=1) / dt
        fy = fy + (dy * lam).sum(axis=1) / dt
        tq = tq + (self._k * lam).sum(axis=1) / dt
        w = w1 - self._rad * lam / jeff
        self._w = w
        self._q = self._q + w * dt
        self._slip += np.abs(sigma - np.einsum("nij,nj->ni", a, lam)) * dt
        if drive.powered:
            lag = pos_new - self._lost - self._q * steps
            up = lag > 2.0
            down = lag < -2.0
            self._lost = (self._lost + 4 * np.ceil((lag - 2.0) / 4.0) * up
                          - 4 * np.ceil((-lag - 2.0) / 4.0) * down)
        else:
            self._lost = np.round(pos_new) - np.round(self._q * steps)
        self._cmd = pos_new
        self._acc = np.column_stack([fx / m, fy / m])
        # Chipmunk's step about the centre of mass: positions from the old velocities, then
        # velocities from the forces (cpSpaceStep: cpBodyUpdatePosition, cpBodyUpdateVelocity)
        self._p = self._p + self._v * dt
        self._th = th + om * dt
        self._v = self._v + np.column_stack([c * fx - s * fy, s * fx + c * fy]) * (dt / m)[:, None]
        self._om = om + tq * dt / inertia


def _clamped_impulses(sigma, limit, lam, a):
    """Vectorised active set of :func:`ceilnav.sim.physics_params.clamped_impulses`.

    Per robot: clamp the wheels over their limit, solve the free ones exactly
    (clamped rows replaced by identity rows), at most 3 rounds, then clip.
    """
    out = lam.copy()
    clamped = np.zeros(lam.shape, bool)
    for _ in range(3):
        over = (np.abs(out) > limit) & ~clamped
        rows = over.any(axis=1)
        if not rows.any():
            break
        clamped |= over
        cl = clamped[rows]
        fixed = np.clip(out[rows], -limit[rows], limit[rows])
        ar = a[rows]
        rhs = sigma[rows] - np.einsum("nij,nj->ni", ar, np.where(cl, fixed, 0.0))
        m = np.where(cl[:, None, :], 0.0, ar)                  # clamped columns move right
        m = np.where(cl[:, :, None], _EYE3, m)                 # clamped rows: identity
        rhs = np.where(cl, fixed, rhs)
        out[rows] = np.linalg.solve(m, rhs[:, :, None])[:, :, 0]
    return np.clip(out, -limit, limit)
