"""Walls and obstacles on the floor: their geometry, the robot's footprint and its bumper.

A world is a route map with two optional top-level keys (metres, world frame)::

    "walls": [{"polyline_m": [[x, y], ...]},                    # an open run of wall
              {"polygon_m": [[x, y], ...], "thickness_m": 0.1}], # a closed outline (a room)
    "obstacles": [{"polygon_m": [[x, y], ...]}]                   # a solid block (a pillar)

A wall is a chain of straight pieces, ``thickness_m`` thick about its line (0 by
default: the line is the wall's face); a polygon wall closes back to its first
point and the robot may be inside it (a room) or outside it. An obstacle is a
solid simple polygon: the robot is never inside one. Map files without the keys
stay valid, and a version of the package that does not know them keeps them as
extra keys and writes them back unchanged.

:class:`Walls` holds both and answers the geometric questions the simulators ask
(:meth:`Walls.clearance_m`: how far a point is from the nearest surface;
:meth:`Walls.free_travel_m`: how far a disc goes along a path before it touches
one). The robot's :class:`Footprint` is the paper's circular platform of radius
W (section 2); a :class:`Bumper` reports contact as ``Frame.readings["bump"]``.
:class:`WallContacts` is what a simulator carries: the three together, the start
check and the bumper's pending reading.

The physics sandbox (:class:`ceilnav.sim.physics.PhysicsSimulator`) puts the walls
into its pymunk space as static segments and the footprint on the robot's body,
so pymunk's contact solver stops the robot or lets it slide; the kinematic
simulator (:class:`ceilnav.sim.KinematicSimulator`) stops the body where its
footprint first touches a wall (a geometric stop: no sliding, no rebound).

References
----------
.. [1] Shih & Ku (2016), section 2 (the circular platform of radius W) and
   section 5.2 (W = 22.746 cm).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..robot import RobotParams
from ..validate import count, in_range, shown

__all__ = ["Wall", "Obstacle", "Walls", "Footprint", "Bumper", "WallContacts", "walls_from_map",
           "bump_ahead", "MAX_WALL_VERTICES", "MAX_WALLS", "MAX_WALL_SEGMENTS",
           "MAX_WALL_THICKNESS_M", "MIN_WALL_EDGE_M"]

#: Most vertices one wall or obstacle may have (a building's outline to centimetres).
MAX_WALL_VERTICES = 1000
#: Most walls, and most obstacles, a world may have.
MAX_WALLS = 1000
#: Most straight pieces (wall pieces plus obstacle edges) in one world: every
#: clearance query looks at each, so the cost of a step near walls grows with them.
MAX_WALL_SEGMENTS = 10_000
#: Thickest wall, metres (a wall thicker than this is better drawn as an obstacle).
MAX_WALL_THICKNESS_M = 1.0
#: Shortest piece of wall or obstacle edge, metres: a shorter one is a repeated point.
MIN_WALL_EDGE_M = 1e-3
#: Largest |x|, |y| of a vertex, metres (one building; the route map's bound too).
_LIMIT_M = 1e4

_WALL_KEYS = ("polyline_m", "polygon_m", "thickness_m")


# -- checked input ---------------------------------------------------------------------
def _kind(value) -> str:
    """What a value from a file is, in the file's words (for messages)."""
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, str):
        return "a string"
    return repr(value) if isinstance(value, (int, float)) or value is None else type(
        value).__name__


def _outline(points, name: str, closed: bool) -> tuple[tuple[float, float], ...]:
    """``points`` as a tuple of finite (x, y) pairs forming a simple chain, else ValueError.

    An open chain needs 2 vertices, a closed one 3 and an area; no piece may be
    shorter than :data:`MIN_WALL_EDGE_M` and no two pieces may cross or touch
    except neighbours at their shared vertex.
    """
    least = 3 if closed else 2
    shape = "[[x, y], ...] in metres"
    if isinstance(points, (str, bytes, dict)) or not hasattr(points, "__len__"):
        raise ValueError(f"{name} must be a list of points {shape}, got {_kind(points)}")
    if len(points) > MAX_WALL_VERTICES:
        raise ValueError(f"{name} has {len(points)} vertices; at most {MAX_WALL_VERTICES} "
                         "are allowed")
    if len(points) < least:
        raise ValueError(f"{name} needs at least {least} points {shape}, got {len(points)}")
    out = []
    for k, p in enumerate(points):
        if isinstance(p, (str, bytes, dict)) or not hasattr(p, "__len__") or len(p) != 2:
            raise ValueError(f"{name}[{k}] must be a point [x, y] in metres, got {shown(p)}")
        out.append(tuple(in_range(f"{name}[{k}][{j}]", v, -_LIMIT_M, _LIMIT_M, unit="m")
                         for j, v in enumerate(p)))
    pts = np.array(out)
    ends = np.roll(pts, -1, axis=0) if closed else pts[1:]
    lengths = np.hypot(*(ends - pts[: len(ends)]).T)
    k = int(np.argmin(lengths))
    if lengths[k] < MIN_WALL_EDGE_M:
        raise ValueError(f"{name}: points {k} and {(k + 1) % len(pts)} are "
                         f"{lengths[k]:.3g} m apart; pieces must be at least "
                         f"{MIN_WALL_EDGE_M:g} m long (a point is repeated)")
    if closed:
        from .floor import polygon_crossing  # the floor's zones (not needed without walls)

        crossing = polygon_crossing(pts)
    else:
        crossing = _chain_crossing(pts)
    if crossing is not None:
        raise ValueError(f"{name}: pieces {crossing[0]} and {crossing[1]} cross or touch; "
                         f"expected a {'simple polygon' if closed else 'polyline'} that does "
                         "not cross itself")
    if closed:
        area = 0.5 * abs(np.dot(pts[:, 0], np.roll(pts[:, 1], -1))
                         - np.dot(pts[:, 1], np.roll(pts[:, 0], -1)))
        if area <= 1e-6:
            raise ValueError(f"{name} must enclose an area")
    return tuple(out)


def _chain_crossing(pts: np.ndarray) -> tuple[int, int] | None:
    """The first pair of non-neighbouring pieces of an open chain that cross or touch.

    Piece ``k`` runs from vertex ``k`` to ``k + 1``. Neighbouring pieces share a
    vertex and may fold back over each other only if they overlap, which counts.
    """
    a, b = pts[:-1], pts[1:]
    n = len(a)
    if n < 2:
        return None
    scale = float(np.abs(pts).max()) or 1.0
    eps = 1e-12 * scale * scale

    def orient(p, q, r):
        return ((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    def on(p, q, r):  # r within the box of p, q (for r on their line)
        tol = 1e-12 * scale
        return ((np.minimum(p[..., 0], q[..., 0]) - tol <= r[..., 0])
                & (r[..., 0] <= np.maximum(p[..., 0], q[..., 0]) + tol)
                & (np.minimum(p[..., 1], q[..., 1]) - tol <= r[..., 1])
                & (r[..., 1] <= np.maximum(p[..., 1], q[..., 1]) + tol))

    k = np.arange(n)[None, :]
    qa, qb = a[None, :], b[None, :]
    for j0 in range(0, n, 128):          # pieces j0.. against every piece, a block at a time
        j = np.arange(j0, min(j0 + 128, n))[:, None]
        pa, pb = a[j], b[j]
        o1, o2 = orient(pa, pb, qa), orient(pa, pb, qb)
        o3, o4 = orient(qa, qb, pa), orient(qa, qb, pb)
        proper = (o1 * o2 < -eps * eps) & (o3 * o4 < -eps * eps)
        touch = (((np.abs(o1) <= eps) & on(pa, pb, qa)) | ((np.abs(o2) <= eps) & on(pa, pb, qb))
                 | ((np.abs(o3) <= eps) & on(qa, qb, pa)) | ((np.abs(o4) <= eps) & on(qa, qb, pb)))
        # neighbours share vertex k = j + 1: only a fold back (collinear, reversing) counts
        fold = (k == j + 1) & (np.abs(o2) <= eps) & (((pb - pa) * (qb - qa)).sum(-1) < 0)
        hit = ((proper | touch) & (k > j + 1)) | fold
        if hit.any():
            r, c = np.argwhere(hit)[0]
            return int(j[r, 0]), int(c)
    return None


@dataclass(frozen=True)
class Wall:
    """A run of wall: straight pieces through ``points_m`` (world frame, metres).

    Parameters
    ----------
    points_m : sequence of (x, y)
        At least 2 points (3 if ``closed``), at most :data:`MAX_WALL_VERTICES`,
        each within 10 km of the origin, pieces at least :data:`MIN_WALL_EDGE_M`
        long and not crossing each other.
    closed : bool
        The last point joins the first (a room's outline, a map's ``polygon_m``).
    thickness_m : float
        The wall's thickness about its line, in [0, :data:`MAX_WALL_THICKNESS_M`];
        0: the line is the wall's face.
    """

    points_m: tuple[tuple[float, float], ...]
    closed: bool = False
    thickness_m: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.closed, bool):
            raise ValueError(f"Wall.closed must be True or False, got {self.closed!r}")
        object.__setattr__(self, "points_m", _outline(self.points_m, "Wall.points_m",
                                                      self.closed))
        object.__setattr__(self, "thickness_m", in_range(
            "Wall.thickness_m", self.thickness_m, 0.0, MAX_WALL_THICKNESS_M, unit="m"))

    def segments_m(self) -> np.ndarray:
        """Its straight pieces, (n, 4): ``x0, y0, x1, y1`` per row."""
        pts = np.array(self.points_m)
        ends = np.roll(pts, -1, axis=0) if self.closed else pts[1:]
        return np.hstack([pts[: len(ends)], ends])

    def to_dict(self) -> dict:
        """The map file's entry (``polyline_m`` or ``polygon_m``, and ``thickness_m`` if > 0)."""
        out: dict = {"polygon_m" if self.closed else "polyline_m": [list(p) for p in self.points_m]}
        if self.thickness_m:
            out["thickness_m"] = self.thickness_m
        return out


@dataclass(frozen=True)
class Obstacle:
    """A solid block on the floor: a simple polygon (world frame, metres) the robot stays out of.

    Parameters
    ----------
    polygon_m : sequence of (x, y)
        3 to :data:`MAX_WALL_VERTICES` points within 10 km of the origin, a simple
        polygon (convex or not) enclosing an area.
    """

    polygon_m: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "polygon_m", _outline(self.polygon_m, "Obstacle.polygon_m", True))

    def segments_m(self) -> np.ndarray:
        """Its edges, (n, 4): ``x0, y0, x1, y1`` per row."""
        pts = np.array(self.polygon_m)
        return np.hstack([pts, np.roll(pts, -1, axis=0)])

    def to_dict(self) -> dict:
        """The map file's entry."""
        return {"polygon_m": [list(p) for p in self.polygon_m]}


def _inside(polygon: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of the points ``xy`` (m, 2) lie inside ``polygon`` (k, 2)."""
    x, y = xy[:, 0:1], xy[:, 1:2]
    x1, y1 = polygon[:, 0], polygon[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    spans = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return (spans & (x < x_cross)).sum(axis=1) % 2 == 1


# -- the world's walls -----------------------------------------------------------------
@dataclass(frozen=True)
class Walls:
    """The walls and obstacles of a world, and the geometry the simulators ask of them.

    Parameters
    ----------
    walls : sequence of Wall
    obstacles : sequence of Obstacle
        At most :data:`MAX_WALLS` of each, :data:`MAX_WALL_SEGMENTS` pieces in all.

    Examples
    --------
    >>> room = Walls(walls=(Wall(((0, 0), (4, 0), (4, 3), (0, 3)), closed=True),))
    >>> float(room.clearance_m((1.0, 1.0)))
    1.0
    """

    walls: tuple[Wall, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        for name, items, cls in (("walls", self.walls, Wall),
                                 ("obstacles", self.obstacles, Obstacle)):
            items = tuple(items)
            if len(items) > MAX_WALLS:
                raise ValueError(f"Walls.{name}: {len(items)} given, at most {MAX_WALLS}")
            for i, w in enumerate(items):
                if not isinstance(w, cls):
                    raise ValueError(f"Walls.{name}[{i}] must be a {cls.__name__}, got {shown(w)}")
            object.__setattr__(self, name, items)
        parts = [w.segments_m() for w in self.walls] + [o.segments_m() for o in self.obstacles]
        seg = np.vstack(parts) if parts else np.zeros((0, 4))
        if len(seg) > MAX_WALL_SEGMENTS:
            raise ValueError(f"Walls: {len(seg)} pieces of wall and obstacle edge; at most "
                             f"{MAX_WALL_SEGMENTS}")
        half = np.concatenate(
            [np.full(len(w.segments_m()), 0.5 * w.thickness_m) for w in self.walls]
            + [np.zeros(len(o.polygon_m)) for o in self.obstacles]) if parts else np.zeros(0)
        d = seg[:, 2:] - seg[:, :2]
        l2 = (d * d).sum(axis=1)
        object.__setattr__(self, "_seg", seg)
        object.__setattr__(self, "_half", half)
        object.__setattr__(self, "_d", d)
        object.__setattr__(self, "_l2", l2)
        object.__setattr__(self, "_polys", [np.array(o.polygon_m) for o in self.obstacles])
        # the same as columns, for one point at a time (the kinematic stop's inner loop)
        object.__setattr__(self, "_cols", (seg[:, 0].copy(), seg[:, 1].copy(), d[:, 0].copy(),
                                           d[:, 1].copy(), l2, half))

    def __bool__(self) -> bool:
        return bool(self.walls or self.obstacles)

    @property
    def segments_m(self) -> np.ndarray:
        """Every straight piece (walls, then obstacle edges), (n, 4): ``x0, y0, x1, y1``."""
        return self._seg.copy()

    @property
    def half_thickness_m(self) -> np.ndarray:
        """Half of each piece's thickness (0 for obstacle edges), (n,)."""
        return self._half.copy()

    def _nearest(self, xy: np.ndarray):
        """Points (m, 2): distance to each piece's face (m, n), nearest centreline points."""
        rel = xy[:, None, :] - self._seg[None, :, :2]
        t = np.clip((rel * self._d).sum(axis=-1) / self._l2, 0.0, 1.0)
        off = rel - t[..., None] * self._d
        dist = np.hypot(off[..., 0], off[..., 1]) - self._half
        return dist, xy[:, None, :] - off

    def clearance_m(self, xy_world):
        """Signed distance from world point(s) to the nearest wall face or obstacle edge, metres.

        Negative inside a wall's thickness or inside an obstacle; ``inf`` in a
        world without walls.

        Parameters
        ----------
        xy_world : array_like, (2,) or (m, 2)

        Returns
        -------
        float or numpy.ndarray (m,)
        """
        xy = np.asarray(xy_world, dtype=float)
        one = xy.ndim == 1
        xy = xy.reshape(-1, 2)
        if not len(self._seg):
            c = np.full(len(xy), np.inf)
        else:
            c = self._nearest(xy)[0].min(axis=1)
            inside = self.inside_obstacle(xy)
            c = np.where(inside, -np.abs(c), c)
        return float(c[0]) if one else c

    def inside_obstacle(self, xy_world):
        """Whether world point(s) lie inside an obstacle: bool, or a bool array (m,)."""
        xy = np.asarray(xy_world, dtype=float)
        one = xy.ndim == 1
        xy = xy.reshape(-1, 2)
        out = np.zeros(len(xy), dtype=bool)
        for poly in self._polys:
            out |= _inside(poly, xy)
        return bool(out[0]) if one else out

    def nearest_point_m(self, xy_world) -> np.ndarray:
        """The point of the nearest wall or obstacle edge's line to a world point, (2,)."""
        if not len(self._seg):
            raise ValueError("a world without walls has no nearest wall")
        xy = np.asarray(xy_world, dtype=float).reshape(1, 2)
        dist, points = self._nearest(xy)
        return points[0, int(np.argmin(dist[0]))]

    def _face_distance(self, x: float, y: float) -> float:
        """Distance from one point to the nearest face (obstacles' insides not told apart)."""
        ax, ay, dx, dy, l2, half = self._cols
        rx, ry = x - ax, y - ay
        t = (rx * dx + ry * dy) / l2
        np.clip(t, 0.0, 1.0, out=t)
        ox, oy = rx - t * dx, ry - t * dy
        return float((np.sqrt(ox * ox + oy * oy) - half).min())

    def free_travel_m(self, point_at: Callable[[float], tuple[float, float]], length_m: float,
                      radius_m: float, *, min_step_m: float = 5e-3, tol_m: float = 1e-7) -> float:
        """How far a disc travels along a path before it touches a wall or obstacle, metres.

        The disc's centre is at ``point_at(s)`` after ``s`` metres of path, for
        ``0 <= s <= length_m``, and clear of every wall at ``s = 0``. The path is
        stepped by the clearance left (no wall can be nearer than that), at
        least ``min(min_step_m, radius_m)``; the first step that would put the disc into a wall
        is narrowed to the contact by regula falsi (Illinois), to ``tol_m`` of
        path or of clearance. A wall is never tunnelled through: between two
        steps the disc can only graze a corner, by at most ``min_step_m**2 / (8 r)``
        (12 um for the paper's robot).

        Returns
        -------
        float
            ``length_m`` if the path is free, else the last clear ``s`` (where
            the disc's clearance is in ``[0, tol_m]`` or the next ``tol_m`` of path
            is blocked).
        """
        if not len(self._seg) or length_m <= 0.0:
            return max(length_m, 0.0)

        def gap(s_m: float) -> float:
            return self._face_distance(*point_at(s_m)) - radius_m

        least = min(min_step_m, radius_m)   # closer samples than the disc is wide: no tunnel
        s, c = 0.0, gap(0.0)
        while s < length_m:
            s_next = min(s + max(c, least), length_m)
            c_next = gap(s_next)
            if c_next < 0.0:
                return _contact(gap, s, max(c, 0.0), s_next, c_next, tol_m)
            s, c = s_next, c_next
        return length_m

    def in_frame(self, frame_pose_world) -> Walls:
        """The same walls and obstacles with every vertex expressed in another frame.

        ``frame_pose_world`` is that frame's pose ``(x, y, theta)`` in the walls'
        frame; each vertex ``p`` becomes ``world_to_robot(p, frame_pose_world)``
        (eq. 1 inverted), so the outlines keep their shape, thickness and order.
        ``ceilnav mission --world`` uses it to put a world's walls in the frame of
        a surveyed map (its first card's landmark frame).

        References
        ----------
        Shih & Ku (2016), eq. (1).
        """
        from ..frames import world_to_robot

        def moved(points):
            return tuple(map(tuple, world_to_robot(np.array(points), frame_pose_world).tolist()))

        return Walls(tuple(Wall(moved(w.points_m), w.closed, w.thickness_m) for w in self.walls),
                     tuple(Obstacle(moved(o.polygon_m)) for o in self.obstacles))

    # -- the map file --------------------------------------------------------------
    @classmethod
    def from_dict(cls, walls=None, obstacles=None, where: str = "") -> Walls:
        """From a map file's ``"walls"`` and ``"obstacles"`` values (see the module docstring).

        Raises
        ------
        ValueError
            Naming the entry and key at fault: ``walls[2].polygon_m[5][0] must be ...``.
        """
        pre = f"{where}: " if where else ""
        pieces = 0

        def built(make, names: dict, value, closed: bool):
            """``make()``, its messages naming the file's keys; pieces counted before."""
            nonlocal pieces
            n = len(value) if hasattr(value, "__len__") else 0
            pieces += n if closed else max(n - 1, 0)
            if pieces > MAX_WALL_SEGMENTS:
                raise ValueError(f"{pre}more than {MAX_WALL_SEGMENTS} pieces of wall and "
                                 "obstacle edge in all; at most that many are allowed")
            try:
                return make()
            except ValueError as exc:
                msg = str(exc)
                for old, new in names.items():
                    if msg.startswith(old):
                        msg = new + msg[len(old):]
                raise ValueError(f"{pre}{msg}") from None

        out_walls = []
        for i, entry in enumerate(_entries(walls, "walls", pre)):
            w = f"walls[{i}]"
            if not isinstance(entry, dict):
                raise ValueError(f"{pre}{w} must be an object {{\"polyline_m\": [[x, y], ...]}} "
                                 f"or {{\"polygon_m\": ...}}, got {_kind(entry)}")
            unknown = sorted(set(entry) - set(_WALL_KEYS))
            shapes = [k for k in ("polyline_m", "polygon_m") if k in entry]
            if unknown or len(shapes) != 1:
                what = (f"unknown keys {unknown}" if unknown
                        else "both 'polyline_m' and 'polygon_m'" if shapes
                        else "neither 'polyline_m' nor 'polygon_m'")
                raise ValueError(f"{pre}{w}: {what}; expected one of 'polyline_m' (an open "
                                 "wall) or 'polygon_m' (a closed one), and 'thickness_m' "
                                 "(optional)")
            key = shapes[0]
            closed = key == "polygon_m"
            out_walls.append(built(
                lambda e=entry, k=key, c=closed: Wall(e[k], c, e.get("thickness_m", 0.0)),
                {"Wall.points_m": f"{w}.{key}", "Wall.thickness_m": f"{w}.thickness_m"},
                entry[key], closed))
        out_obstacles = []
        for i, entry in enumerate(_entries(obstacles, "obstacles", pre)):
            w = f"obstacles[{i}]"
            if not isinstance(entry, dict) or set(entry) != {"polygon_m"}:
                got = sorted(entry) if isinstance(entry, dict) else _kind(entry)
                raise ValueError(f"{pre}{w} must be an object with exactly the key 'polygon_m' "
                                 f"(a solid simple polygon [[x, y], ...]), got {got}")
            out_obstacles.append(built(lambda e=entry: Obstacle(e["polygon_m"]),
                                       {"Obstacle.polygon_m": f"{w}.polygon_m"},
                                       entry["polygon_m"], True))
        try:
            return cls(tuple(out_walls), tuple(out_obstacles))
        except ValueError as exc:
            raise ValueError(f"{pre}{exc}") from None

    def to_dict(self) -> dict:
        """The map file's keys, ``{"walls": [...], "obstacles": [...]}`` (empty ones left out)."""
        out = {}
        if self.walls:
            out["walls"] = [w.to_dict() for w in self.walls]
        if self.obstacles:
            out["obstacles"] = [o.to_dict() for o in self.obstacles]
        return out


def _contact(gap, lo: float, g_lo: float, hi: float, g_hi: float, tol_m: float) -> float:
    """The last clear ``s`` in ``[lo, hi]`` where ``gap(lo) >= 0 > gap(hi)``: regula falsi.

    The Illinois variant (the end that stays has its value halved), so a curved
    gap converges as fast as a straight one; a disc against a flat wall on a
    straight path needs one or two evaluations.
    """
    side = 0
    for _ in range(100):
        if hi - lo <= tol_m or g_lo <= tol_m:
            break
        mid = lo + (hi - lo) * g_lo / (g_lo - g_hi)
        mid = min(max(mid, lo + 0.01 * (hi - lo)), hi - 0.01 * (hi - lo))
        g = gap(mid)
        if g < 0.0:
            hi, g_hi = mid, g
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            lo, g_lo = mid, g
            if side == 1:
                g_hi *= 0.5
            side = 1
    return lo


def _entries(value, key: str, pre: str) -> list:
    if value is None:
        return []
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{pre}{key} must be a list of objects, got {_kind(value)}")
    if len(value) > MAX_WALLS:
        raise ValueError(f"{pre}{key}: {len(value)} given, at most {MAX_WALLS}")
    return list(value)


def walls_from_map(route_map) -> Walls | None:
    """The walls and obstacles of a route map's ``"walls"`` / ``"obstacles"`` keys, or None.

    ``functools.partial(PhysicsSimulator, walls=walls_from_map(world))`` drives
    the robot in that world.

    Raises
    ------
    ValueError
        If a key is present but malformed (the message names the map file).
    """
    extras = getattr(route_map, "extras", None) or {}
    if "walls" not in extras and "obstacles" not in extras:
        return None
    return Walls.from_dict(extras.get("walls"), extras.get("obstacles"),
                           where=getattr(route_map, "source", "<route map>"))


# -- the robot against the walls -------------------------------------------------------
@dataclass(frozen=True)
class Footprint:
    """The robot's outline on the floor: a disc about the robot frame's origin.

    Parameters
    ----------
    radius_m : float or None
        None: the paper's platform, a disc of radius W
        (``RobotParams.body_radius_m``, 22.746 cm; section 2: "its body platform
        is circular with radius W"). Otherwise in (0, 2] m.
    wall_friction : float
        Friction coefficient between the platform's rim and a wall, in [0, 2]
        (default 0.3: an estimate for an aluminium or rubber rim on painted
        plaster, not a measurement). The physics sandbox only.

    References
    ----------
    Shih & Ku (2016), sections 2 and 5.2.
    """

    radius_m: float | None = None
    wall_friction: float = 0.3

    def __post_init__(self) -> None:
        if self.radius_m is not None:
            object.__setattr__(self, "radius_m", in_range(
                "Footprint.radius_m", self.radius_m, 0.0, 2.0, low_open=True, unit="m"))
        object.__setattr__(self, "wall_friction",
                           in_range("Footprint.wall_friction", self.wall_friction, 0.0, 2.0))

    def radius_for(self, params: RobotParams) -> float:
        """The disc's radius for a robot (``radius_m``, or the platform's W)."""
        return float(params.body_radius_m if self.radius_m is None else self.radius_m)


@dataclass(frozen=True)
class Bumper:
    """A bumper ring around the footprint, cut into ``sectors`` switches.

    Every frame carries ``readings["bump"]``: a bool array of shape
    ``(sectors,)``, True for each sector that touched a wall or obstacle since
    the previous frame. Sector ``k`` is centred on the robot-frame direction
    ``2 pi k / sectors`` (k = 0 on +x_r) and spans ``2 pi / sectors``.

    Parameters
    ----------
    sectors : int
        1 to 36 (1: one switch, contact anywhere).
    """

    sectors: int = 4

    def __post_init__(self) -> None:
        object.__setattr__(self, "sectors", count("Bumper.sectors", self.sectors, 1, 36,
                                                  text=False))

    def sector(self, angle_robot_rad: float) -> int:
        """The sector that a contact in a robot-frame direction presses."""
        width = 2.0 * math.pi / self.sectors
        return int(((angle_robot_rad + 0.5 * width) % (2.0 * math.pi)) // width) % self.sectors


def bump_ahead(bump, direction_robot_rad: float) -> bool:
    """Whether a bumper reading reports a contact ahead of a robot-frame travel direction.

    ``bump`` is a ``Frame.readings["bump"]`` array (:class:`Bumper`: sector ``k``
    of ``n`` centred on the robot-frame direction ``2 pi k / n``), or None (no
    bumper: False). A pressed sector counts when its centre lies less than
    90 deg from ``direction_robot_rad``: the robot is pushing into what it
    touches. A contact beside or behind (a wall the robot slides along or moves
    away from) does not count; a one-sector bumper counts any contact.

    Parameters
    ----------
    bump : array_like of bool, (sectors,), or None
    direction_robot_rad : float
        The direction of travel in the robot frame (0 on +x_r).
    """
    if bump is None:
        return False
    pressed = np.flatnonzero(np.asarray(bump, dtype=bool).reshape(-1))
    n = int(np.size(bump))
    if n == 1 or not len(pressed):
        return bool(len(pressed))
    off = (2.0 * np.pi * pressed / n - float(direction_robot_rad) + np.pi) % (2.0 * np.pi) - np.pi
    return bool(np.any(np.abs(off) < 0.5 * np.pi - 1e-9))


class WallContacts:
    """What a simulator carries about walls: the world's walls, the footprint, the bumper.

    Parameters
    ----------
    walls : Walls or None
    footprint : Footprint or None
        The paper's platform by default.
    bumper : Bumper or None
        With one, :meth:`reading` gives ``{"bump": ...}`` every frame.
    params : RobotParams
    """

    def __init__(self, walls: Walls | None, footprint: Footprint | None, bumper: Bumper | None,
                 params: RobotParams) -> None:
        for name, value, cls in (("walls", walls, Walls), ("footprint", footprint, Footprint),
                                 ("bumper", bumper, Bumper)):
            if value is not None and not isinstance(value, cls):
                raise ValueError(f"{name} must be a {cls.__name__} or None, got {value!r}")
        self.walls = walls if walls else None
        self.footprint = footprint or Footprint()
        self.bumper = bumper
        self.radius_m = self.footprint.radius_for(params)
        self._pressed: set[int] = set()
        self._clear: tuple[float, float, float] | None = None   # (x, y, gap) last measured

    def free_travel_m(self, point_at: Callable[[float], tuple[float, float]],
                      length_m: float) -> float:
        """:meth:`Walls.free_travel_m` of the footprint, skipping paths known to be clear.

        The last point whose gap (clearance less the radius) was measured is
        remembered: a path starting ``delta`` from it is clear if ``delta +
        length_m`` is under that gap, so far from walls a frame costs a distance
        and a comparison.
        """
        x, y = point_at(0.0)
        if self._clear is not None:
            cx, cy, gap = self._clear
            if math.hypot(x - cx, y - cy) + length_m < gap:
                return length_m
        gap = self.walls._face_distance(x, y) - self.radius_m    # the path starts clear
        self._clear = (x, y, gap)
        if length_m < gap:
            return length_m
        return self.walls.free_travel_m(point_at, length_m, self.radius_m)

    def check_start(self, pose_world) -> None:
        """Refuse a start pose whose footprint overlaps a wall or lies in an obstacle.

        Raises
        ------
        ValueError
            Saying where the robot is, how far from the nearest wall and how far it must be.
        """
        if self.walls is None:
            return
        x, y = float(pose_world[0]), float(pose_world[1])
        c = self.walls.clearance_m((x, y))
        if c < self.radius_m:
            where = "inside an obstacle" if self.walls.inside_obstacle((x, y)) else (
                f"{c:.3f} m from the nearest wall")
            raise ValueError(
                f"start pose ({x:g}, {y:g}) puts the robot {where}; its footprint of radius "
                f"{self.radius_m:.3f} m needs its centre at least that far from every wall "
                "and outside every obstacle")

    def touch(self, direction_world_rad: float, heading_rad: float) -> None:
        """Note a contact in a world direction from the robot's centre (for the bumper)."""
        if self.bumper is not None:
            self._pressed.add(self.bumper.sector(direction_world_rad - heading_rad))

    def touch_nearest(self, pose_world) -> None:
        """Note a contact with the wall nearest to the robot's centre (a geometric stop)."""
        if self.bumper is not None and self.walls is not None:
            x, y, th = (float(v) for v in pose_world)
            px, py = self.walls.nearest_point_m((x, y))
            self.touch(math.atan2(py - y, px - x), th)

    def reading(self) -> dict:
        """``{"bump": bool array (sectors,)}`` since the last call (``{}`` without a bumper)."""
        if self.bumper is None:
            return {}
        out = np.zeros(self.bumper.sectors, dtype=bool)
        out[list(self._pressed)] = True
        self._pressed.clear()
        return {"bump": out}
