"""Simulated robots behind one seam: what guidance may use, what scoring may add.

- :mod:`ceilnav.sim.base` -- the protocols :class:`Robot` (commands in, frames
  out: what guidance may use) and :class:`Simulation` (plus the ground truth
  ``pose_world`` and ``log``, for scoring only), the :class:`Frame` guidance
  receives, the truth :class:`SimLog`, and the factory protocol
  :class:`SimulatorFactory` ``(camera, params, pose_world, rng) -> Simulation``;
- :mod:`ceilnav.sim.drive` -- the part every simulator shares: the stepper
  drive (frequency dividers, whole steps, f_max, rectangular and trapezoidal
  moves), the 7 frames/s frame clock, and :class:`SteppedSimulator`, the
  commands over both, so that a simulator only integrates its body;
- :mod:`ceilnav.sim.kinematic` -- :class:`KinematicSimulator`, the exact
  no-slip body of eqs. (3) and (5);
- :mod:`ceilnav.sim.sensors` -- the gyro and compass models any simulator
  carries (``sensors=``), sampling one robot or N;
- the physics sandbox, imported on demand (pymunk): one wheel model
  (:mod:`ceilnav.sim.motor` the steppers, :mod:`ceilnav.sim.contact` loads,
  rollers and Coulomb traction, composed by :mod:`ceilnav.sim.substep`, all
  elementwise over floats or arrays through :mod:`ceilnav.sim.elementwise`; its
  parameters in :mod:`ceilnav.sim.physics_params` and :mod:`ceilnav.sim.floor`)
  and its two integrators, :mod:`ceilnav.sim.physics` (one robot, a pymunk body)
  and :mod:`ceilnav.sim.batch` (N robots in numpy, for the Monte Carlo).

Adding a simulator: subclass :class:`SteppedSimulator`, implement
``_begin_segment``, ``_advance_body`` and ``_body_pose``, take ``(camera,
params, pose_world, rng)`` in the constructor, and append it to
``SIMULATORS`` in ``tests/test_sim_contract.py``.

References
----------
.. [1] Shih & Ku (2016), eqs. (3), (5), (10), (12)-(13), sections 5.1-5.2.
"""

from .base import Frame, Robot, SimLog, Simulation, SimulatorFactory
from .drive import DriveSegment, FrameClock, SteppedSimulator, StepperDrive
from .kinematic import KinematicSimulator, integrate_constant_twist, pose_after_wheel_increments

#: Deprecated name of :class:`Simulation` (what it was before the Robot/Simulation
#: split), kept for one release.
RobotSimulator = Simulation

__all__ = [
    "Frame",
    "SimLog",
    "Robot",
    "Simulation",
    "SimulatorFactory",
    "RobotSimulator",
    "DriveSegment",
    "StepperDrive",
    "FrameClock",
    "SteppedSimulator",
    "KinematicSimulator",
    "integrate_constant_twist",
    "pose_after_wheel_increments",
]
