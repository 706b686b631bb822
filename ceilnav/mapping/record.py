"""What a survey records: odometry between key frames, card observations, who each card is.

:class:`Recorder` sits between the robot and whoever drives it (the survey's
own coverage driver, or :class:`ceilnav.guidance.Guidance` on the link legs):

- :attr:`Recorder.robot` is the robot as guidance sees it (the
  :class:`ceilnav.sim.Robot` members); every frame it returns is held until
  the driver observes its image;
- :meth:`Recorder.observe` is the vision (``default_observer``) on one
  frame: it integrates the odometry up to that frame, follows the cards in
  view from frame to frame (:class:`Contact`) and keeps every complete
  observation with the key frame it was taken at;
- :meth:`Recorder.classify` is the classifier (``default_classifier``): a
  card it names gives its symbol to the contact the observation belongs to.
  A contact that is never named stays anonymous and never enters the map: a
  card is identified, never guessed.

Odometry is the filter's motion model (:class:`ceilnav.estimation.models.MotionModel`,
eqs. 3 and 5): between two key frames the relative pose and its covariance
are propagated frame by frame from the commanded steps, ``P <- F P F^T + Q``
with the filter's process noise, so the survey's odometry noise is the
filter's, whatever its numbers are. Three things are added to it: the share
of the wheels' unknown calibration (:func:`calibration_jacobians`, errors
that are the same in every frame and so add up), the gyro's turn and noise
where the robot has one, and, in a frame whose bumper reported a wall, the
frame's whole commanded motion as unknown (the wheels slip there). With a
compass, each key frame keeps its heading reading.

References
----------
.. [1] Shih & Ku (2016), eqs. (1), (3), (5), (6), (11), sections 4.1-4.2.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..estimation.models import EkfParams, MotionInput, MotionModel, motion_jacobians
from ..frames import compose_unwrapped, exp_twist
from ..guidance import observation_centre
from ..kinematics import forward_matrix, wheel_geometry
from ..measurement import observed_fb
from ..robot import RobotParams

__all__ = ["Contact", "KeyFrame", "SurveySighting", "SurveyRecord", "Recorder",
           "calibration_jacobians"]

#: A covariance floor (m^2, m^2, rad^2) added to every odometry factor: the filter's model
#: gives a wheel that does not turn no noise, so a lane along which one wheel stands still
#: would be exact sideways and in heading, and the graph nearly indeterminate; 0.1 mm and
#: 0.1 mrad per key frame keep it determinate (GTSAM's marginals need that).
_COV_FLOOR = np.diag([1e-8, 1e-8, 1e-8])
#: Added to each twist component's sd in a frame whose bumper reported a wall (m, m, rad):
#: the commanded motion may not have happened, and the body may have turned at the wall.
_BUMP_SD = np.array([0.005, 0.005, 0.02])


def calibration_jacobians(params: RobotParams) -> np.ndarray:
    """How eq. (3)'s matrix changes with each wheel's calibration: ``dM/dc``, (6, 3, 3).

    ``c`` is the robot's calibration error: the relative error of each wheel's
    radius (three values, as :class:`ceilnav.sim.physics.BodyParams`'s
    ``wheel_radius_error``) and the rotation of each wheel's drive direction
    about its contact point (three, ``mounting_angle_error_rad``). Row i of
    eq. (4) is ``R_i thetadot_i = d_i . v + (p_i x d_i) thetadot``
    (:func:`ceilnav.kinematics.wheel_geometry`); eq. (3) is its inverse. The
    radius's derivative is exact (column i of M), the mounting's a central
    difference.

    References
    ----------
    Shih & Ku (2016), eqs. (3) and (4).
    """
    m = np.asarray(forward_matrix(params), dtype=float)
    pos, dirs = wheel_geometry(params)
    out = np.zeros((6, 3, 3))
    for i in range(3):
        out[i][:, i] = m[:, i]

    def forward_with(i: int, angle: float) -> np.ndarray:
        d = np.array(dirs, dtype=float)
        c, s = math.cos(angle), math.sin(angle)
        d[i] = (c * d[i, 0] - s * d[i, 1], s * d[i, 0] + c * d[i, 1])
        rows = np.column_stack([d, pos[:, 0] * d[:, 1] - pos[:, 1] * d[:, 0]])
        return np.linalg.inv(rows / params.wheel_radius_m)

    h = 1e-6
    for i in range(3):
        out[3 + i] = (forward_with(i, h) - forward_with(i, -h)) / (2.0 * h)
    return out


@dataclass(frozen=True)
class KeyFrame:
    """A robot pose of the factor graph: a frame at which a card was observed whole.

    Attributes
    ----------
    frame_index : int
    t_s : float
    odom_pose : numpy.ndarray, (3,)
        Dead-reckoned pose in the odometry frame (the start pose's frame).
    rel_pose : numpy.ndarray, (3,)
        Odometry from the previous key frame, in its frame (zero for the first).
    rel_cov : numpy.ndarray, (3, 3)
        Covariance of ``rel_pose`` in the previous key frame's axes (the filter's
        motion noise propagated over the frames between, plus the calibration's
        share, :class:`Recorder`).
    compass_rad : float
        The compass's heading at the key frame (NaN without a compass).
    """

    frame_index: int
    t_s: float
    odom_pose: np.ndarray
    rel_pose: np.ndarray
    rel_cov: np.ndarray
    compass_rad: float = math.nan


@dataclass(frozen=True)
class SurveySighting:
    """A complete card seen at a key frame: its F and B (robot frame), in a contact (named
    apart from the vision's :class:`ceilnav.vision.Observation`, which it is made from).
    """

    keyframe: int
    contact: int
    z_fb: np.ndarray


@dataclass
class Contact:
    """One card followed from frame to frame while it stays in view.

    ``symbol`` is set when the classifier names an observation of the contact;
    ``identified_keyframe`` is the key frame of that naming.
    """

    index: int
    centre_robot: np.ndarray
    first_frame: int
    last_frame: int
    symbol: str | None = None
    identified_keyframe: int | None = None
    complete_seen: bool = False
    observations: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class SurveyRecord:
    """Everything the factor graph needs, as plain data (no images, no simulator).

    With a compass: its white noise, and its disturbance field's standard deviation and
    correlation length (:class:`ceilnav.sim.sensors.Compass`), which the graph's heading
    factors need (readings taken at one place share the field's error there).
    """

    keyframes: tuple[KeyFrame, ...]
    observations: tuple[SurveySighting, ...]
    contacts: tuple[Contact, ...]
    params: RobotParams
    ekf: EkfParams
    compass_noise_rad: float = math.nan
    wall_contacts: int = 0
    compass_field_sd_rad: float = 0.0
    compass_correlation_m: float = 1.0

    def identified(self) -> dict[str, list[int]]:
        """The named contacts by symbol, in the order they were named."""
        out: dict[str, list[int]] = {}
        for c in sorted((c for c in self.contacts if c.symbol is not None),
                        key=lambda c: c.identified_keyframe):
            out.setdefault(c.symbol, []).append(c.index)
        return out


class _RecordingRobot:
    """The robot as the driver sees it; the frames it returns wait for their observation."""

    def __init__(self, robot, recorder: Recorder) -> None:
        self._robot = robot
        self._recorder = recorder

    @property
    def params(self) -> RobotParams:
        return self._robot.params

    @property
    def time_s(self) -> float:
        return self._robot.time_s

    def step_frame(self, wheel_rates_rad_s):
        frame = self._robot.step_frame(wheel_rates_rad_s)
        self._recorder.hold(frame)
        return frame

    def move(self, delta_wheels_rad, profile=None, *, capture: bool = True):
        frames = self._robot.move(delta_wheels_rad, profile, capture=capture)
        for f in frames:
            self._recorder.hold(f)
        return frames


class Recorder:
    """Odometry, contacts and observations of a survey (see the module docstring).

    Parameters
    ----------
    robot : ceilnav.sim.Robot
        The robot driven.
    observe : callable
        ``observe(image) -> observations`` (the guidance's vision).
    classify : callable
        ``classify(observation) -> match or None`` (the guidance's classifier).
    ekf : EkfParams
        The filter's noise model (its motion noise gives the odometry covariance).
    track_gate_m : float
        Largest distance between a card's predicted and observed centre for the
        two to be the same card in consecutive frames (the guidance's gate).
    gyro : ceilnav.sim.sensors.Gyro, optional
        With a gyro, the frames' ``readings["gyro_rad_s"]`` give the turn
        (:class:`ceilnav.estimation.models.MotionModel` with the bias as a
        state: its prior ``Gyro.bias_sd_rad_s`` (the filter's too) and walk enter each
        odometry factor's covariance, the bias re-drawn for each).
    compass : ceilnav.sim.sensors.Compass, optional
        With a compass, each key frame keeps the frame's ``readings["compass_rad"]``.
    calibration_sd : (float, float), optional
        Standard deviations of each wheel's radius error (relative) and
        mounting error (rad) that the odometry does not know. A calibration
        error is the same in every frame, so between two key frames its share
        of the relative pose's error is ``S diag(sd^2) S^T``, with ``S`` the
        relative pose's derivative by the calibration
        (:func:`calibration_jacobians`), propagated frame by frame: errors
        that the filter's per-frame noise would average out add up here.

    References
    ----------
    Shih & Ku (2016), eqs. (3), (5) (odometry), sections 4.1-4.2 (following a card).
    """

    def __init__(self, robot, observe: Callable[[np.ndarray], Sequence[Any]],
                 classify: Callable[[Any], Any], ekf: EkfParams, track_gate_m: float,
                 *, gyro=None, compass=None, calibration_sd=None) -> None:
        self.params: RobotParams = robot.params
        self.ekf = ekf
        self.gyro, self.compass = gyro, compass
        self.motion = MotionModel(self.params, ekf, gyro, bias_state=gyro is not None)
        self._n = self.motion.dim
        if calibration_sd is None:
            self._cal_cov = None
        else:
            r_sd, m_sd = (float(v) for v in calibration_sd)
            self._cal_cov = np.diag([r_sd ** 2] * 3 + [m_sd ** 2] * 3)
            self._dm = calibration_jacobians(self.params)
        self._sens = np.zeros((3, 6))
        self._compass_now = math.nan
        self.wall_contacts = 0
        self.bumped = False  # the last frame's bumper reported a wall
        self.robot = _RecordingRobot(robot, self)
        self._observe = observe
        self._classify = classify
        self._gate = float(track_gate_m)
        self._held: dict[int, Any] = {}
        self._steps = np.zeros(3)
        self._dw_prev = np.zeros(3)
        self.pose_odom = np.zeros(3)  # set by start()
        self._rel = self._rel0()
        self._rel_cov = self._cov0()
        self._moved = True
        self.keyframes: list[KeyFrame] = []
        self.observations: list[SurveySighting] = []
        self.contacts: list[Contact] = []
        self.active: list[Contact] = []
        self._obs_contact: dict[int, Contact] = {}
        self.frame_index = -1
        self.travelled_m = 0.0
        self.last_observations: tuple = ()
        self._t = 0.0

    def start(self, pose_odom, commanded_steps) -> None:
        """The odometry's start: the pose (odometry frame) and the steps sent so far."""
        self.pose_odom = np.asarray(pose_odom, dtype=float).copy()
        self._steps = np.asarray(commanded_steps, dtype=float).copy()

    # -- frames --------------------------------------------------------------------
    def hold(self, frame) -> None:
        """Keep a frame the robot returned until its image is observed."""
        if frame.image is not None:
            self._held[id(frame.image)] = frame
        else:
            self._integrate(frame)

    def observe(self, image) -> tuple:
        """The vision on a held frame's image: odometry to the frame, contacts, observations."""
        frame = self._held.pop(id(image), None)
        obs = tuple(self._observe(image))
        if frame is None:  # not a frame of this robot: nothing to record
            return obs
        # frames held before this one and never observed: their motion is counted, in order
        for f in sorted((f for f in self._held.values() if f.index < frame.index),
                        key=lambda f: f.index):
            del self._held[id(f.image)]
            self._integrate(f)
        prev = self.pose_odom.copy()
        self._integrate(frame)
        self._track(obs, prev)
        self.last_observations = obs
        return obs

    def relocalise(self, pose_odom) -> None:
        """Set the robot's dead-reckoned pose to a fix (the driver's, from a card named before).

        Only the pose the robot is driven by moves; the odometry between key
        frames (the factor graph's) keeps integrating the wheels as before, and
        the contacts followed are carried from the new pose on the next frame.
        """
        self.pose_odom = np.asarray(pose_odom, dtype=float).reshape(3).copy()

    def classify(self, observation):
        """The classifier; a name it gives goes to the observation's contact."""
        match = self._classify(observation)
        contact = self._obs_contact.get(id(observation))
        if match is not None and contact is not None:
            contact.symbol = str(match.symbol)
            contact.identified_keyframe = self._keyframe()
        return match

    def contact_of(self, observation) -> Contact | None:
        """The contact an observation of the latest frame belongs to (None if unknown)."""
        return self._obs_contact.get(id(observation))

    def _integrate(self, frame) -> None:
        """Dead reckoning to ``frame`` with the filter's motion model, eqs. (3) and (5).

        References
        ----------
        Shih & Ku (2016), eqs. (3) and (5).
        """
        steps = np.asarray(frame.commanded_steps, dtype=float)
        dw = (steps - self._steps) / self.params.steps_per_wheel_rad
        self._steps = steps
        prev, self._dw_prev = self._dw_prev, dw
        self.frame_index = int(frame.index)
        self._t = float(frame.time_s)
        readings = getattr(frame, "readings", None) or {}
        if self.compass is not None and "compass_rad" in readings:
            self._compass_now = float(np.asarray(readings["compass_rad"]).reshape(-1)[0])
        bump = readings.get("bump")
        self.bumped = bump is not None and bool(np.any(bump))
        self.wall_contacts += int(self.bumped)
        gyro = (readings.get("gyro_rad_s"), readings.get("gyro_dt_s")) if self.gyro else ()
        u = MotionInput.of(dw, prev, *gyro)
        if not self.motion.moves(u):
            return
        xi = self.motion.twist(self._rel, u)
        f, q = self.motion.jacobians(self._rel, u)
        if self._cal_cov is not None:  # the calibration's share: S <- F S + F_xi dM dw
            _, f_xi = motion_jacobians(self._rel[:3], xi)
            rows = 2 if (self.gyro is not None and u.gyro_turn_rad is not None) else 3
            dxi = np.einsum("kij,j->ik", self._dm, dw)
            dxi[rows:] = 0.0
            self._sens = f[:3, :3] @ self._sens + f_xi @ dxi
        self._rel_cov = f @ self._rel_cov @ f.T + q
        if self.bumped:  # against a wall the wheels slip: the frame's motion is not known
            g = f[:3, :3]
            unknown = np.diag(np.square(np.abs(xi) + _BUMP_SD))
            self._rel_cov[:3, :3] += g @ unknown @ g.T
        self._rel = self.motion.f(self._rel, u)
        new = compose_unwrapped(tuple(self.pose_odom), exp_twist(*xi))
        self.travelled_m += math.hypot(new[0] - self.pose_odom[0], new[1] - self.pose_odom[1])
        self.pose_odom = np.array(new)
        self._moved = True

    def _keyframe(self) -> int:
        """The current frame as a key frame (a new one only if the robot moved since the last)."""
        if self.keyframes and not self._moved:
            return len(self.keyframes) - 1
        first = not self.keyframes
        self.keyframes.append(KeyFrame(
            self.frame_index, self._t, self.pose_odom.copy(),
            np.zeros(3) if first else self._rel[:3].copy(),
            np.zeros((3, 3)) if first else self.covariance_since_keyframe(),
            self._compass_now))
        self._rel = self._rel0()
        self._rel_cov = self._cov0()
        self._sens = np.zeros((3, 6))
        self._moved = False
        return len(self.keyframes) - 1

    def covariance_since_keyframe(self) -> np.ndarray:
        """The covariance (3, 3) of the odometry since the last key frame, as its factor has it.

        The filter's motion noise propagated frame by frame, plus the
        calibration's share ``S diag(sd^2) S^T`` and the floor.
        """
        cov = self._rel_cov[:3, :3] + _COV_FLOOR
        if self._cal_cov is not None:
            cov = cov + self._sens @ self._cal_cov @ self._sens.T
        return 0.5 * (cov + cov.T)

    def _rel0(self) -> np.ndarray:
        return np.zeros(self._n)

    def _cov0(self) -> np.ndarray:
        p = np.zeros((self._n, self._n))
        if self._n == 4:  # the gyro's bias, as the filter's prior has it
            p[3, 3] = self.gyro.bias_sd_rad_s ** 2
        return p

    # -- following cards -------------------------------------------------------------
    def _carried(self, centre_robot, prev_pose) -> np.ndarray:
        """A ceiling point seen at ``centre_robot`` from ``prev_pose``, seen from now (eq. 1)."""
        x0, y0, t0 = prev_pose
        x1, y1, t1 = self.pose_odom
        c0, s0 = math.cos(t0), math.sin(t0)
        wx = x0 + c0 * centre_robot[0] - s0 * centre_robot[1] - x1
        wy = y0 + s0 * centre_robot[0] + c0 * centre_robot[1] - y1
        c1, s1 = math.cos(t1), math.sin(t1)
        return np.array([c1 * wx + s1 * wy, -s1 * wx + c1 * wy])

    def _track(self, obs, prev_pose) -> None:
        """Match the frame's observations to the cards followed (nearest within the gate)."""
        free = list(obs)
        centres = {id(o): observation_centre(o) for o in free}
        kept = []
        self._obs_contact = {}
        for c in self.active:
            predicted = self._carried(c.centre_robot, prev_pose)
            best, best_d = None, self._gate
            for o in free:
                d = float(np.hypot(*(centres[id(o)] - predicted)))
                if d <= best_d:
                    best, best_d = o, d
            if best is None:
                continue  # left the view: the contact ends
            free.remove(best)
            self._attach(c, best, centres[id(best)])
            kept.append(c)
        for o in free:
            c = Contact(len(self.contacts), centres[id(o)], self.frame_index, self.frame_index)
            self.contacts.append(c)
            self._attach(c, o, centres[id(o)])
            kept.append(c)
        self.active = kept

    def _attach(self, contact: Contact, o, centre) -> None:
        contact.centre_robot = centre
        contact.last_frame = self.frame_index
        self._obs_contact[id(o)] = contact
        if bool(getattr(o, "complete", True)):
            contact.complete_seen = True
            k = self._keyframe()
            self.observations.append(SurveySighting(k, contact.index, observed_fb(o)))
            contact.observations.append(len(self.observations) - 1)

    def record(self) -> SurveyRecord:
        """The survey so far as plain data."""
        return SurveyRecord(tuple(self.keyframes), tuple(self.observations),
                            tuple(Contact(**{**c.__dict__, "observations": list(c.observations)})
                                  for c in self.contacts), self.params, self.ekf,
                            float(self.compass.noise_rad) if self.compass is not None
                            else math.nan, self.wall_contacts,
                            float(self.compass.field_sd_rad) if self.compass is not None
                            else 0.0,
                            float(self.compass.field_correlation_m) if self.compass is not None
                            else 1.0)
