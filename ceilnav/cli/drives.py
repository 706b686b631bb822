"""``--drive``: the motors behind the wheels of the physics sandbox, for every command that
chooses the sandbox on its command line (``mission`` and ``survey``, with ``--sim physics``).

``servo`` is the sandbox's default drive, :class:`ceilnav.sim.physics_params.DriveParams`
(:meth:`~ceilnav.sim.physics_params.DriveParams.datasheet_servo`), the paper's kind of drive
(section 5.2: servo motors under pulse-type position control) built from a datasheet;
``synchronous`` is :meth:`~ceilnav.sim.physics_params.DriveParams.synchronous`, the idealised
synchronous drive the sandbox had before, for comparisons.
"""

from __future__ import annotations

from ._common import UserError

__all__ = ["DRIVE_CHOICES", "DRIVE_HELP", "add_drive_argument", "drive_params"]

#: ``--drive``'s choices (``mission`` and ``survey``, with ``--sim physics``): the motors
#: behind the wheels (:func:`drive_params`).
DRIVE_CHOICES = ("servo", "synchronous")
DRIVE_HELP = (
    "the motors behind the wheels (with --sim physics): servo (default), the paper's kind of "
    "drive from a datasheet: a Faulhaber 3564 K 024 B brushless DC servomotor (0.371 N m "
    "stall, 11 300 rpm no-load, 34 g cm^2 rotor) behind the 246:1 gears, a 15 N m "
    "planetary gearhead, a position loop (63 1/s) around a 40 Hz velocity loop; it trips "
    "past 1500 steps of following error (DriveParams()); synchronous, the idealised "
    "synchronous drive the sandbox had before (torque peaks at one step of lag, past two "
    "it loses 4 steps; 2 g cm^2 rotor, 0.6 N m, not a real part: DriveParams.synchronous())")


def drive_params(name: str | None):
    """The :class:`ceilnav.sim.physics_params.DriveParams` of a ``--drive`` choice (None for
    no choice: the sandbox's default, the servo drive).
    """
    if name is None:
        return None
    if name not in DRIVE_CHOICES:
        raise UserError(f"--drive must be one of {', '.join(DRIVE_CHOICES)}, got {name!r}")
    from ..sim.physics_params import DriveParams

    return DriveParams.datasheet_servo() if name == "servo" else DriveParams.synchronous()


def add_drive_argument(parser) -> None:
    """Add ``--drive {servo,synchronous}`` (default: None, the servo drive) to a parser or an
    argument group.
    """
    parser.add_argument("--drive", choices=DRIVE_CHOICES, default=None, help=DRIVE_HELP)
