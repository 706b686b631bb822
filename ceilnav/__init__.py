"""ceilnav: image-based mobile robot guidance with artificial ceiling landmarks.

A reproduction and extension of Shih & Ku (2016), *Image-Based Mobile Robot
Guidance System by Using Artificial Ceiling Landmarks*, J. Computer and
Communications 4, 1-14. Modules, one per concern:

- :mod:`ceilnav.robot` -- :class:`RobotParams`, the paper's robot and camera;
- :mod:`ceilnav.frames` -- world, robot, pixel frames, eqs. (1)-(2);
- :mod:`ceilnav.kinematics` -- omni-wheel kinematics, eqs. (3)-(5), (9)-(13);
- :mod:`ceilnav.plotting`, :mod:`ceilnav.figures` -- plots and the figure registry.

Heavy dependencies (OpenCV, pymunk, filterpy, matplotlib) are imported only by
the modules that need them, so ``import ceilnav`` stays light.
"""

from .robot import RobotParams

__all__ = ["RobotParams"]
__version__ = "0.1.0"
