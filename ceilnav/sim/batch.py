"""Many robots of the physics sandbox at once: the same wheel model, the body integrated in numpy.

:class:`ceilnav.sim.physics.PhysicsSimulator` gives one robot's wheels
(:func:`ceilnav.sim.substep.wheel_forces`, Python floats) to a pymunk body. A
Monte Carlo of thousands of legs needs the same physics for many independent
robots: :class:`BatchOmni` runs N of them in lockstep, giving the same
function numpy arrays of N robots, and integrates the bodies exactly as
pymunk does (Chipmunk's step about the centre of mass: positions from the
velocities, then velocities from the forces). ``tests/test_batch.py`` pins
the two integrators together on the same commands.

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
from typing import NamedTuple

import numpy as np

from .. import kinematics as kin
from ..motors import input_clock_hz
from ..robot import RobotParams
from .drive import FrameClock
from .floor import SURFACES, Surface
from .motor import drive_motor
from .physics_params import BodyParams, DriveParams, contact_model
from .substep import MIN_SUBSTEP_HZ, SUBSTEP_CYCLES, Wheels, wheel_forces

#: The steady-state shortcut's test (:meth:`BatchOmni.drive_rates`): every robot's
#: velocities (robot frame, m/s and rad/s) and wheel rates (rad/s) change by less than
#: these a substep, for :data:`STEADY_SUBSTEPS` substeps. Measured on 12 robots driving
#: 20 s on tile and wet tile with the servo drive (``tests/test_batch.py``): the coast
#: then agrees with full integration to 3 um and 2e-6 rad (at bounds 10x these, 61 um and
#: 2e-5 rad; at 100x smaller, 2 um and 1e-7 rad, with the servo's loop settling after
#: each frame's new command about 1.6x as many integrated substeps in the method study).
STEADY_SPEED_CHANGE = 1e-7
STEADY_RATE_CHANGE = 1e-6
STEADY_SUBSTEPS = 20

__all__ = ["BatchOmni", "CONVERGENCE_TOLERANCE", "ConvergenceRow", "convergence"]

#: The largest relative change of the start yaw and lateral offset to a 4x finer
#: substep at which :func:`convergence` calls a substep converged.
CONVERGENCE_TOLERANCE = 0.02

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
        Substep in motor-clock cycles
        (:data:`ceilnav.sim.substep.SUBSTEP_CYCLES`, the pymunk sandbox's too); a substep
        is cut short at every camera frame, as in the sandbox.
    """

    def __init__(self, params: RobotParams, poses_world, bodies: Sequence[BodyParams],
                 surfaces: Sequence[Surface], drive: DriveParams | None = None,
                 substep_cycles: int = SUBSTEP_CYCLES) -> None:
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
                1 <= substep_cycles <= self.f_in_hz / MIN_SUBSTEP_HZ):
            raise ValueError("substep_cycles must be an integer giving a substep rate >= "
                             f"{MIN_SUBSTEP_HZ:g} Hz, got {substep_cycles!r}")
        self._ticks = substep_cycles
        self._clock = FrameClock(params.frame_rate_hz, self.f_in_hz)   # the seam's frame clock
        models = [contact_model(params, b) for b in bodies]
        # the wheels hold the bodies' constants too: masses, inertias, centres of mass
        self._wheels = Wheels.of_many(models, [b.com_height_m for b in bodies],
                                      drive_motor(drive, params))
        coefficients = np.array([s.coefficients for s in surfaces])  # (N, 5)
        self._surfaces = [tuple(coefficients.T)] * 3                 # the same under all wheels
        self._drifting = bool(np.any(coefficients[:, 2] > 0.0))
        # state: centre of mass (world), angle, velocities (the commands are the wheels')
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        cx, cy = self._wheels.com_robot
        self._p = np.column_stack([poses[:, 0] + c * cx - s * cy, poses[:, 1] + s * cx + c * cy])
        self._th = poses[:, 2].copy()
        self._v = np.zeros((n, 2))
        self._om = np.zeros(n)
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
        cx, cy = self._wheels.com_robot
        return np.column_stack([self._p[:, 0] - c * cx + s * cy,
                                self._p[:, 1] - s * cx - c * cy, self._th])

    @property
    def slip_m(self) -> np.ndarray:
        """(N, 3) rim travel that did not become motion."""
        return np.column_stack(self._wheels.slip_m)

    @property
    def lost_steps(self) -> np.ndarray:
        """(N, 3) steps lost per wheel."""
        return np.column_stack(self._wheels.lost_steps).astype(np.int64)

    @property
    def drive_faults(self) -> np.ndarray:
        """(N, 3) servo drives tripped by their following error.

        Latched; a tripped drive gives no torque. Always False for the synchronous drive.
        """
        return np.column_stack([np.broadcast_to(f, (self.n,))
                                for f in self._wheels.drive_fault]).astype(bool)

    @property
    def following_error_steps(self) -> np.ndarray:
        """(N, 3) each drive's lag now: commanded steps minus lost steps minus the wheel's."""
        w = self._wheels
        return np.column_stack([w.command_steps[i] - w.lost_steps[i]
                                - w.angle_rad[i] * w.motor.steps_per_rad for i in range(3)])

    @property
    def wheel_rate_rad_s(self) -> np.ndarray:
        """(N, 3) wheel rates."""
        return np.column_stack(self._wheels.rate_rad_s)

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
            frame) and wheel rates have stopped changing (by less than
            :data:`STEADY_SPEED_CHANGE` and :data:`STEADY_RATE_CHANGE` a substep, for
            :data:`STEADY_SUBSTEPS` substeps), the rest of the segment is the
            exact solution of the same equations at their fixed point -- a constant
            twist, i.e. a circular arc, with slip accruing at its last rate -- and is
            evaluated in closed form at the frame times. A batch with a robot on a
            drifting floor is integrated in full: the floor's push turns with a turning
            robot, so its motion is not an arc, yet its speeds can change by less than
            the test's bounds (on carpet the coast then missed by 16 mm and 0.4° in
            60 s). Results agree with full integration to a small fraction of a
            millimetre (``tests/test_batch.py``).
        """
        rates = np.asarray(wheel_rates_rad_s, dtype=float)
        if rates.shape != (self.n, 3) or not np.all(np.isfinite(rates)):
            raise ValueError(f"wheel_rates_rad_s must be finite, shape ({self.n}, 3)")
        if np.abs(rates).max(initial=0.0) > self.params.max_wheel_rate_rad_s * (1 + 1e-9):
            raise ValueError("a wheel rate exceeds the motors' limit f_max")
        if not (math.isfinite(duration_s) and 0.0 <= duration_s <= 3600.0):
            raise ValueError(f"duration_s must be in [0, 3600] s, got {duration_s!r}")
        end = self.cycle + int(round(duration_s * self.f_in_hz))
        steps_per_cycle = rates * self.params.steps_per_wheel_rad / self.f_in_hz
        shortcut = steady and not self._drifting
        quiet, prev = 0, None
        while self.cycle < end:
            frame_cycle = self._clock.cycle_of(self._next_frame)
            stop = min((self.cycle // self._ticks + 1) * self._ticks, end, frame_cycle)
            cmd = self._command_steps() + steps_per_cycle * (stop - self.cycle)
            slip0 = self.slip_m if shortcut else None
            dt = (stop - self.cycle) / self.f_in_hz
            self._step(cmd, dt)
            self.cycle = stop
            if stop == frame_cycle:
                self.frame_times_s.append(stop / self.f_in_hz)
                self.frame_poses.append(self.pose_world)
                self._next_frame += 1
            if shortcut:
                now = np.column_stack([self._velocity_robot(), self.wheel_rate_rad_s])
                change = np.abs(now - prev) if prev is not None else None
                if change is not None and (change[:, :3].max() < STEADY_SPEED_CHANGE
                                           and change[:, 3:].max() < STEADY_RATE_CHANGE):
                    quiet += 1
                else:
                    quiet = 0
                prev = now
                if quiet >= STEADY_SUBSTEPS and self.cycle < end:
                    self._coast(end, steps_per_cycle, (self.slip_m - slip0) / dt)
                    return

    def _command_steps(self) -> np.ndarray:
        """(N, 3): where the drive has asked each motor to be (the wheels' last command)."""
        return np.column_stack(self._wheels.command_steps)

    def _velocity_robot(self) -> np.ndarray:
        """(N, 3): the centre of mass's velocity in the robot frame and the turn rate."""
        c, s = np.cos(self._th), np.sin(self._th)
        vx, vy = self._v[:, 0], self._v[:, 1]
        return np.column_stack([c * vx + s * vy, -s * vx + c * vy, self._om])

    def _coast(self, end: int, steps_per_cycle: np.ndarray, slip_rate: np.ndarray) -> None:
        """The rest of a steady segment in closed form: every body on its constant-twist arc.

        References
        ----------
        Shih & Ku (2016), eq. (5) (the arc of a constant robot-frame twist,
        :func:`ceilnav.kinematics.twist_arc`).
        """
        f_in = self.f_in_hz
        t0 = self.cycle / f_in
        u = self._velocity_robot()
        p0, th0 = self._p.copy(), self._th.copy()

        def com_at(t):
            """COM positions and angles after t seconds on the arc (t scalar)."""
            a = self._om * t
            dx, dy = kin.twist_arc(u[:, 0] * t, u[:, 1] * t, a)   # in the start's robot frame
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
        wheels = self._wheels
        cmd = self._command_steps() + steps_per_cycle * (end - self.cycle)
        for i in range(3):
            wheels.angle_rad[i] = wheels.angle_rad[i] + wheels.rate_rad_s[i] * t
            wheels.slip_m[i] = wheels.slip_m[i] + slip_rate[:, i] * t
            wheels.command_steps[i] = cmd[:, i]
        self.cycle = end

    # -- the substep ----------------------------------------------------------------------
    def _step(self, command_steps: np.ndarray, dt_s: float) -> None:
        """One substep of every robot towards ``command_steps`` (N, 3)."""
        th, om, wheels = self._th, self._om, self._wheels
        fx, fy, tq = wheel_forces(wheels, self._surfaces, th, (self._v[:, 0], self._v[:, 1]),
                                  om, list(command_steps.T), dt_s, drifting=self._drifting)
        # Chipmunk's step about the centre of mass, in its order of operations: positions
        # from the old velocities, then velocities from the forces (cpSpaceStep:
        # cpBodyUpdatePosition, then cpBodyUpdateVelocity with no gravity and no damping)
        self._p = self._p + self._v * dt_s
        self._th = th + om * dt_s
        self._v = self._v + np.column_stack([fx, fy]) * (1.0 / wheels.mass_kg)[:, None] * dt_s
        self._om = om + tq * (1.0 / wheels.inertia_kg_m2) * dt_s


class ConvergenceRow(NamedTuple):
    """One substep rate of :func:`convergence`.

    ``cycles`` motor-clock cycles per substep (``substep_hz`` = f_in / cycles);
    ``yaw_rad`` and ``lateral_m`` the largest start yaw and sideways offset over
    the travel directions; ``yaw_change`` and ``lateral_change`` their largest
    relative change (over the directions, against the largest value) to the
    rate 4x finer, where the table has it (else nan).
    """

    cycles: int
    substep_hz: float
    yaw_rad: float
    lateral_m: float
    yaw_change: float
    lateral_change: float


def convergence(cycles=(64, 32, 16, 8, 4, 2, 1), *, surface=None, duration_s: float = 1.0,
                directions: int = 12, params: RobotParams | None = None,
                body=None, drive=None) -> list[ConvergenceRow]:
    """The start yaw and sideways offset of a rectangular start against the substep.

    For each substep of ``cycles`` motor-clock cycles, :class:`BatchOmni`
    starts ``directions`` robots from standstill at full speed (the paper's
    rectangular profile, the stiffest case) in travel directions spread over a
    third of a turn (the wheels' symmetry) and drives ``duration_s``; the start
    yaw is the heading gained, the lateral offset the distance off the
    commanded line. A result has converged at a substep when it changes by
    less than :data:`CONVERGENCE_TOLERANCE` to a 4x finer one.

    Parameters
    ----------
    cycles : sequence of int
        Substeps to compare, in motor-clock cycles (``f_in = 2 f_max``: 15 744 Hz
        for the paper's robot, so 64 cycles = 246 Hz, 2 cycles = 7.9 kHz).
    surface : ceilnav.sim.floor.Surface, optional
        The floor (default tile).
    body, drive : BodyParams, DriveParams, optional

    Returns
    -------
    list of ConvergenceRow
        One per entry of ``cycles``, in that order.

    References
    ----------
    Shih & Ku (2016), eq. (10) (the wheel rates of a translation), section 5.2
    (the rectangular profile).
    """
    params = params or RobotParams()
    surface = surface or SURFACES["tile"]
    body = body or BodyParams()
    f_in = input_clock_hz(params)
    psi = np.linspace(0.0, 2.0 * np.pi / 3.0, directions, endpoint=False)
    rates = np.array([kin.heading_wheel_rates(a, 0.0, params) for a in psi])
    results = {}
    for c in cycles:
        if not (isinstance(c, (int, np.integer)) and 1 <= c <= f_in / MIN_SUBSTEP_HZ):
            raise ValueError(f"cycles must be whole numbers of motor-clock cycles giving "
                             f">= {MIN_SUBSTEP_HZ:g} Hz, got {c!r}")
        batch = BatchOmni(params, np.zeros((directions, 3)), [body] * directions,
                          [surface] * directions, drive, substep_cycles=int(c))
        batch.drive_rates(rates, duration_s)
        pose = batch.pose_world
        lateral = -np.sin(psi) * pose[:, 0] + np.cos(psi) * pose[:, 1]
        results[int(c)] = (pose[:, 2], lateral)
    rows = []
    for c in cycles:
        yaw, lat = results[int(c)]
        finer = results.get(int(c) // 4) if int(c) % 4 == 0 else None
        if finer is None:
            dy = dl = float("nan")
        else:
            dy = float(np.abs(yaw - finer[0]).max() / max(np.abs(finer[0]).max(), 1e-15))
            dl = float(np.abs(lat - finer[1]).max() / max(np.abs(finer[1]).max(), 1e-15))
        rows.append(ConvergenceRow(int(c), f_in / int(c), float(np.abs(yaw).max()),
                                   float(np.abs(lat).max()), dy, dl))
    return rows
