"""ceilnav: image-based mobile robot guidance with artificial ceiling landmarks.

A reproduction and extension of Shih & Ku (2016), *Image-Based Mobile Robot
Guidance System by Using Artificial Ceiling Landmarks*, J. Computer and
Communications 4, 1-14. Modules, one per concern:

- :mod:`ceilnav.robot` -- :class:`RobotParams`, the paper's robot and camera;
- :mod:`ceilnav.frames` -- world, robot, pixel frames, eqs. (1)-(2);
- :mod:`ceilnav.kinematics` -- omni-wheel kinematics, eqs. (3)-(5), (9)-(13);
- :mod:`ceilnav.motors` -- the frequency divider of Figure 10 and step profiles (section 5.2);
- :mod:`ceilnav.landmarks` -- the card design, its renderer, printable cards;
- :mod:`ceilnav.camera` -- the synthetic ceiling camera and its degradations;
- :mod:`ceilnav.vision` -- the image pipeline of Figure 8 (observations of cards);
- :mod:`ceilnav.features` -- the landmark frame and feature points, eqs. (6)-(8);
- :mod:`ceilnav.recognition` -- template table, nearest neighbour, pose from a landmark;
- :mod:`ceilnav.routemap` -- route maps and the next-hop table (Table 2);
- :mod:`ceilnav.sim` -- the simulator seam (``Robot``/``Simulation``, the shared stepper
  drive and frame clock), the kinematic simulator, the pymunk physics sandbox
  (:mod:`ceilnav.sim.physics`) and its vectorised twin (:mod:`ceilnav.sim.batch`);
- :mod:`ceilnav.estimation`, :mod:`ceilnav.measurement` -- where guidance believes it is
  (``PoseEstimator``, ``DeadReckoning``) and the landmark measurement model with its Jacobian;
- :mod:`ceilnav.guidance` -- the state machine of Figure 6;
- :mod:`ceilnav.mission` -- a mission with the camera in the loop (the main job);
- :mod:`ceilnav.openloop` -- how far an open-loop leg may go;
- :mod:`ceilnav.experiments` -- the recognition experiments and the benchmark; the leg
  studies (:mod:`ceilnav.experiments.legs`: how far apart the cards may be, per guidance
  method, Monte Carlo of legs in the sandbox);
- :mod:`ceilnav.studies` -- many independent trials on one core, a process pool or a cluster;
- :mod:`ceilnav.plotting`, :mod:`ceilnav.figures` -- plots and the figure registry;
- :mod:`ceilnav.validate` -- checks of user-supplied values (one place for the messages);
- :mod:`ceilnav.cli` -- the command line, one module per subcommand (terminal I/O only there).

Heavy dependencies (OpenCV, pymunk, filterpy, matplotlib) are imported only by
the modules that need them, so ``import ceilnav`` stays light.
"""

from .robot import RobotParams

__all__ = ["RobotParams"]
__version__ = "0.1.0"
