"""The animation of a mission: the top view and the camera's view at each frame (a GIF).

:func:`animate_mission` is also importable from :mod:`ceilnav.figures.guidance`
(and used by ``python -m ceilnav mission --animate``).

References
----------
.. [1] Shih & Ku (2016), section 5.3 and Figure 13.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .. import fileio
from ..frames import robot_to_world
from ..robot import RobotParams
from .mission_map import _map_of, _truth_index, plot_route_map

__all__ = ["animate_mission"]


def animate_mission(result, path, step: int = 2, fps: float = 10.0, route_map=None,
                    params: RobotParams | None = None, progress=None) -> Path:
    """Write a GIF of a mission: the top view and the camera's view at each frame.

    The top view keeps one box holding every card, the whole path and the camera's
    view around it; the path is drawn up to the current frame.

    The camera views are re-rendered from the logged true poses with a
    :class:`ceilnav.camera.CeilingCamera` of the map's landmarks (this is a
    picture of what the robot saw, not part of the guidance).

    Parameters
    ----------
    result : ceilnav.mission.MissionResult
    path : path
        Output ``.gif``.
    step : int
        Use every ``step``-th camera frame.
    fps : float
        Frames per second of the GIF.
    route_map : RouteMap, optional
        The map drawn under the path; by default as :func:`plot_mission_path`.
    params : RobotParams, optional
        Camera; the paper's by default.
    progress : callable, optional
        ``progress(frames_done, frames_total)``, called after each GIF frame is drawn.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ceilnav.fileio.InputFileError
        If the GIF cannot be written. The GIF is written whole or not at all: it goes
        to a temporary file renamed over ``path`` at the end, so an interrupted run
        (Ctrl-C) leaves an earlier ``path`` as it was (:func:`ceilnav.fileio.atomic_path`).
    """
    from matplotlib.animation import PillowWriter
    from matplotlib.patches import Circle

    from ..camera import CeilingCamera

    p = params if params is not None else RobotParams()
    cam = CeilingCamera(result.landmarks, p)
    t_log = result.guidance.log.t_s[:: max(int(step), 1)]
    poses = result.truth_pose_world
    idx = _truth_index(result, t_log)
    fig, (ax_map, ax_cam) = plt.subplots(1, 2, figsize=(11, 5.0),
                                         gridspec_kw={"width_ratios": [1.0, 1.25]})
    rm = _map_of(result, route_map)
    plot_route_map(rm, ax=ax_map, view_at=None, arrow_m=0.3, params=p)
    # the path so far, drawn frame by frame (not the whole path from the first frame)
    (path_line,) = ax_map.plot([], [], color="tab:red", lw=1.2, zorder=6)
    ax_map.set_title(f"{result.start} -> {result.target}")
    body = Circle((0.0, 0.0), p.body_radius_m, fill=False, color="0.2", lw=1.2, zorder=7)
    ax_map.add_patch(body)
    (heading,) = ax_map.plot([], [], color="0.2", lw=1, zorder=7)
    (fov_line,) = ax_map.plot([], [], color="tab:green", lw=0.8, zorder=7)
    w, h = p.field_of_view_m
    fov = np.array([[-w, -h], [w, -h], [w, h], [-w, h], [-w, -h]]) / 2
    # a fixed view box holding every card, the whole path and the camera view around it
    pts = np.vstack([poses[:, :2], *[np.asarray(lm.corners_world()) for lm in rm.landmarks]])
    pad = 0.5 * math.hypot(w, h) + 0.1
    ax_map.set_xlim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
    ax_map.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
    ax_map.set_aspect("equal", adjustable="box")
    ax_map.set_autoscale_on(False)
    im = ax_cam.imshow(cam.capture(poses[idx[0]])[::2, ::2, ::-1])
    ax_cam.set_axis_off()
    title = ax_cam.set_title("")

    def draw(j):
        x, y, th = poses[idx[j]]
        c, s = math.cos(th), math.sin(th)
        path_line.set_data(poses[:idx[j] + 1, 0], poses[:idx[j] + 1, 1])
        body.set_center((x, y))
        heading.set_data([x, x + p.body_radius_m * c], [y, y + p.body_radius_m * s])
        pts = robot_to_world(fov, (x, y, th))  # eq. (1)
        fov_line.set_data(pts[:, 0], pts[:, 1])
        im.set_data(cam.capture(poses[idx[j]])[::2, ::2, ::-1])
        title.set_text(f"camera view, t = {t_log[j]:.1f} s")
        return [path_line, body, heading, fov_line, im, title]

    out = Path(path)
    writer = PillowWriter(fps=fps)
    try:
        # frame by frame through the writer (not Animation.save, whose writer writes the
        # frames it has on any exception: a Ctrl-C left a truncated GIF, or none at all)
        # and, as Animation.save, with savefig.bbox unset: "tight" would resize the frames
        with fileio.atomic_path(out) as tmp, plt.rc_context({"savefig.bbox": None}):
            writer.setup(fig, tmp)
            for j in range(len(t_log)):
                draw(j)
                writer.grab_frame()
                if progress is not None:
                    progress(j + 1, len(t_log))
            writer.finish()
    finally:
        plt.close(fig)
    return out
