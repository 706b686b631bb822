"""Route maps: landmark poses, their links, and the paper's next-hop table (section 4).

A robot road map (paper, Figure 5 and Table 2) is a deterministic table that
tells the robot, standing under landmark ``current`` and heading for
``target``, which neighbouring landmark to drive to next and in which world
direction theta_g (eq. 9). :class:`RouteMap` holds the landmarks (as
:class:`ceilnav.landmarks.Landmark`, whose ``(x_m, y_m)`` is the landmark
frame's origin), the links between neighbours, and the table; it computes the
table from the links when a file gives none (shortest paths by distance) and
rejects maps it cannot drive.

File format (JSON)
------------------
::

    {
      "landmarks": [{"symbol": "1", "x_m": 0.0, "y_m": 0.0, "phi_deg": 207}, ...],
      "links": [["1", "2"], ["1", "6"], ...],
      "routes": [{"current": "1", "targets": ["6", "7"], "next": "6",
                  "theta_g_deg": 65}, ...]
    }

- ``landmarks`` (required): one object per card with exactly the keys
  ``symbol`` (one of 0-9, A-Z), ``x_m``, ``y_m`` (world position of the
  landmark origin, metres) and ``phi_deg`` (world angle of F -> B, Table 2(b)).
- ``links`` (optional): pairs of neighbouring landmarks the robot may drive
  between in a straight line. With ``links`` and no ``routes``, the table is
  computed: shortest paths by distance (networkx), theta_g from the positions.
- ``routes`` (optional): the rows of Table 2(a); ``theta_g_deg`` may be omitted
  (then computed from the positions). With ``routes`` and no ``links``, the
  links are the (current, next) pairs of the rows.
- ``accept_marginal_legs`` (optional, true/false): drive legs the open-loop
  model calls marginal without a :class:`MapWarning`.
- Any other top-level key (``notes``, ``floor_regions``, ...) is kept as it is
  and written back by :meth:`RouteMap.save`.

Unknown keys *inside* a landmark or a route are rejected (a misspelt
``theta_g_deg`` must not silently become a computed direction). Every error is
a :class:`MapError` naming the file, the line and the landmark at fault. Files
are read up to :data:`MAX_MAP_BYTES`, nesting is bounded (:data:`MAX_NESTING`),
positions are bounded (:data:`MAX_COORDINATE_M`), angles are reduced modulo 360
deg before conversion, and the geometry is checked against the open-loop model
(``RouteMap._check_geometry``: leg lengths, links passing under another card,
theta_g against the positions). Line numbers come from a small scan of the text
beside the public ``json.loads``, not from ``json``'s private scanner.

References
----------
.. [1] Shih & Ku (2016), section 4, Figures 5-6 and Table 2.
"""

from __future__ import annotations

import codecs
import functools
import json
import math
import os
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import networkx as nx
import numpy as np

from . import validate
from .landmarks import SYMBOLS, Landmark

__all__ = [
    "MapError",
    "MapWarning",
    "NoRouteError",
    "MAX_MAP_BYTES",
    "MAX_COORDINATE_M",
    "RouteRow",
    "RouteMap",
    "positions_from_directions",
    "data_path",
    "paper_map_path",
    "load_paper_map",
    "shipped_map_path",
    "SHIPPED_MAPS",
]

#: Two landmarks closer than this (metres) are rejected as "at the same place".
_MIN_SEPARATION_M = 1e-3
#: Largest |x_m|, |y_m| (metres). One map is one building's ceiling and its legs are
#: a few metres (open-loop limit, see :meth:`RouteMap.check_legs`); 10 km is far past
#: any building and still leaves float64 a resolution of 2e-12 m, so a larger value
#: is a typing error (1e300 made the simulated robot drive for ever).
MAX_COORDINATE_M = 1e4

_LANDMARK_KEYS = ("symbol", "x_m", "y_m", "phi_deg")
_ROUTE_KEYS = ("current", "targets", "next", "theta_g_deg")


class MapError(ValueError):
    """A route map that cannot be used: malformed, inconsistent or incomplete."""


class NoRouteError(MapError):
    """The route map has no row for a (current, target) pair."""


class MapWarning(UserWarning):
    """A route map that can be driven, but only marginally (a leg short or long for the
    open-loop model); silenced by the map key ``"accept_marginal_legs": true``.
    """


# -- JSON with line numbers ------------------------------------------------------------
#: Largest map file read (bytes). A hand-written map of 36 landmarks is < 10 kB;
#: the cap keeps ``--map /dev/zero`` (or a wrong, huge file) from being read forever.
MAX_MAP_BYTES = 1 << 20
#: Deepest nesting of JSON arrays and objects accepted (the format needs 3; notes
#: may nest a little). Checked by a linear scan before parsing, so no recursion limit.
MAX_NESTING = 32


class _LDict(dict):
    """A JSON object that remembers the line it started on."""

    line: int | None = None


class _LList(list):
    """A JSON array that remembers the line it started on."""

    line: int | None = None


def _scan_containers(text: str, source: str) -> tuple[list[int], list[int]]:
    """Lines of every ``{``/``[`` in the order they open and of every ``{`` in the order it closes.

    A linear scan that skips strings (with their escapes); it also bounds the
    nesting depth (:data:`MAX_NESTING`). Malformed text is left to ``json``,
    which reports line and column.
    """
    opened: list[int] = []
    closed_objects: list[int] = []
    stack: list[tuple[str, int]] = []
    line = 1
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        elif ch == '"':
            i += 1
            while i < n and text[i] != '"':
                if text[i] == "\\":
                    i += 1
                elif text[i] == "\n":
                    line += 1
                i += 1
        elif ch in "{[":
            if len(stack) >= MAX_NESTING:
                raise MapError(
                    f"{source}, line {line}: JSON nested more than {MAX_NESTING} levels deep; "
                    f"a route map needs 3"
                )
            stack.append((ch, line))
            opened.append(line)
        elif ch in "}]" and stack:
            kind, start = stack.pop()
            if kind == "{":
                closed_objects.append(start)
        i += 1
    return opened, closed_objects


def _parse_int(digits: str):
    """JSON integers; one too long for a float becomes inf (refused as not finite later)."""
    return int(digits) if len(digits) <= 20 else float(digits)


def _parse_json(text: str, source: str):
    """Parse JSON text into :class:`_LDict`/:class:`_LList` that carry their line numbers.

    Uses only the public ``json.loads`` (with ``object_pairs_hook``, which also
    refuses duplicate keys); the lines come from :func:`_scan_containers`:
    ``json`` builds objects in the order they close, and a pre-order walk of the
    result meets containers in the order they open.
    """
    opened, closed_objects = _scan_containers(text, source)
    closing = iter(closed_objects)

    def pairs_hook(pairs):
        line = next(closing, None)
        out = _LDict()
        for key, value in pairs:
            if key in out:
                raise MapError(f"{source}, line {line}: key {key!r} appears twice in one object")
            out[key] = value
        return out

    try:
        data = json.loads(text, object_pairs_hook=pairs_hook, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise MapError(
            f"{source}, line {exc.lineno}, column {exc.colno}: malformed JSON: {exc.msg}"
        ) from None
    except (ValueError, RecursionError) as exc:  # e.g. a float literal out of range
        raise MapError(f"{source}: malformed JSON: {exc}") from None
    starts = iter(opened)

    def tag(value):
        if isinstance(value, dict):
            out = _LDict(value) if not isinstance(value, _LDict) else value
            out.line = next(starts, None)
            for k, v in list(out.items()):
                out[k] = tag(v)
            return out
        if isinstance(value, list):
            out = _LList(value)
            out.line = next(starts, None)
            out[:] = [tag(v) for v in out]
            return out
        return value

    return tag(data)


# -- helpers ---------------------------------------------------------------------------
def _json_kind(value) -> str:
    """What a parsed value is, in JSON's words (for messages)."""
    if isinstance(value, dict):
        return "a JSON object"
    if isinstance(value, (list, tuple)):
        return "a JSON array"
    if isinstance(value, str):
        return "a JSON string"
    if isinstance(value, bool):
        return f"JSON {str(value).lower()}"
    if value is None:
        return "JSON null"
    if isinstance(value, (int, float)):
        return f"the JSON number {value!r}"
    return type(value).__name__
def _at(source: str, obj, what: str) -> str:
    line = getattr(obj, "line", None)
    return f"{source}, line {line} ({what})" if line is not None else f"{source} ({what})"


def _number(value, where: str, key: str, limit: float | None = None, unit: str = "") -> float:
    """A finite number from a map file (``|value| <= limit`` if given), else MapError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise MapError(f"{where}: {key!r} must be a number, got {_short(value)}")
    try:
        if limit is None:
            return validate.finite(repr(key), value)
        return validate.in_range(repr(key), value, -limit, limit, unit=unit)
    except ValueError as exc:
        raise MapError(f"{where}: {exc}") from None


def _short(value, n: int = 60) -> str:
    """``repr(value)`` cut to ``n`` characters (a 400-digit number must not flood a message)."""
    text = repr(value)
    return text if len(text) <= n else text[: n - 3] + "..."


def _deg_to_rad(angle_deg: float) -> float:
    """Degrees to radians, reduced modulo 360 first (exactly: ``math.fmod``), so that
    3.6e18 deg is 0 rad, not the rounding error of a huge radian value.
    """
    return math.radians(math.fmod(angle_deg, 360.0))


def _symbol(value, where: str, key: str) -> str:
    if not isinstance(value, str):
        raise MapError(f"{where}: {key!r} must be a landmark symbol (a string), got {value!r}")
    if len(value) != 1 or value not in SYMBOLS:
        raise MapError(
            f"{where}: unknown symbol {value!r} in {key!r}; symbols are one character "
            f"of {SYMBOLS!r}"
        )
    return value


def _deg(angle_rad: float) -> float:
    """Degrees in [0, 360), rounded to 1e-9 so that file values round-trip."""
    d = round(math.degrees(angle_rad) % 360.0, 9)
    return 0.0 if d == 360.0 else d


def _fmt_deg(angle_deg: float) -> str:
    r = round(angle_deg)
    return f"{r:d}" if abs(angle_deg - r) < 1e-6 else f"{angle_deg:.1f}"


def _symbol_order(symbol: str) -> int:
    return SYMBOLS.index(symbol)


@dataclass(frozen=True)
class RouteRow:
    """One row of the paper's Table 2(a).

    Attributes
    ----------
    current : str
        Landmark the robot is under.
    targets : tuple of str
        Target landmarks this row serves.
    next : str
        Neighbouring landmark to drive to.
    theta_g_rad : float
        World motion direction theta_g of eq. (9), in [0, 2 pi).
    line : int or None
        Line of the row in its source file (None if computed).
    """

    current: str
    targets: tuple[str, ...]
    next: str
    theta_g_rad: float
    line: int | None = None

    @property
    def theta_g_deg(self) -> float:
        """theta_g in degrees, [0, 360)."""
        return _deg(self.theta_g_rad)

    def to_dict(self) -> dict:
        """The row as the file format's ``routes`` entry."""
        return {
            "current": self.current,
            "targets": list(self.targets),
            "next": self.next,
            "theta_g_deg": self.theta_g_deg,
        }


class RouteMap:
    """Landmarks, links and the next-hop table of a route map (Table 2).

    Parameters
    ----------
    landmarks : iterable of Landmark
        The cards on the ceiling, each symbol once.
    links : iterable of (str, str), optional
        Neighbouring landmarks (undirected). Derived from ``routes`` if omitted.
    routes : iterable of RouteRow, optional
        The table; computed from ``links`` (shortest paths by distance) if omitted.
    extras : mapping, optional
        Further top-level keys of the file, kept and written back unchanged.
    source : str
        Name used in error messages (the file name when loaded).

    Raises
    ------
    MapError
        For a duplicated landmark or link, an unknown symbol, a link or route to
        an unknown landmark, a route whose next landmark is not a neighbour, a
        target listed twice for one landmark, or a table that loops forever or
        leads to a landmark without a route for the target.

    Examples
    --------
    >>> m = load_paper_map()
    >>> nxt, theta = m.next_hop("2", "7")
    >>> nxt, round(math.degrees(theta))
    ('1', 349)
    >>> m.path("2", "7")
    ['2', '1', '6', '7']

    References
    ----------
    Shih & Ku (2016), section 4, Figure 5 and Table 2.
    """

    def __init__(
        self,
        landmarks: Iterable[Landmark],
        links: Iterable[tuple[str, str]] | None = None,
        routes: Iterable[RouteRow] | None = None,
        extras: Mapping | None = None,
        *,
        source: str = "<route map>",
        _lines: Mapping | None = None,
    ) -> None:
        self._source = source
        lines = dict(_lines or {})
        self._landmarks: dict[str, Landmark] = {}
        for i, lm in enumerate(landmarks):
            if not isinstance(lm, Landmark):
                raise MapError(f"{source}: landmarks[{i}] must be a Landmark, got {lm!r}")
            if lm.symbol in self._landmarks:
                here = lines.get(("landmark", i))
                first = lines.get(("landmark_symbol", lm.symbol))
                at = f", line {here}" if here else ""
                also = f" (first defined at line {first})" if first else ""
                raise MapError(f"{source}{at}: duplicated landmark {lm.symbol!r}{also}")
            self._landmarks[lm.symbol] = lm
            lines.setdefault(("landmark_symbol", lm.symbol), lines.get(("landmark", i)))
        if not self._landmarks:
            raise MapError(f"{source}: a route map needs at least one landmark")
        self._check_separation(lines)
        self._routes_given = routes is not None
        route_list = list(routes) if routes is not None else None
        if links is None:
            if route_list is None:
                raise MapError(f"{source}: a route map needs 'links' or 'routes' (or both)")
            links = [(r.current, r.next) for r in route_list]
            derived = True
        else:
            derived = False
        self._links = self._check_links(links, lines, derived)
        self._graph = nx.Graph()
        self._graph.add_nodes_from(self._landmarks)
        for a, b in self._links:
            self._graph.add_edge(a, b, weight=self.distance_m(a, b))
        self._marginal = self._check_geometry(lines)
        if route_list is None:
            route_list = self._compute_routes()
        self._routes = self._check_routes(route_list)
        self._table = {(r.current, t): r for r in self._routes for t in r.targets}
        self._check_chains()
        self._extras = dict(extras or {})
        for key in ("landmarks", "links", "routes"):
            self._extras.pop(key, None)
        accept = self._extras.get("accept_marginal_legs", False)
        if not isinstance(accept, bool):
            raise MapError(f"{source}: 'accept_marginal_legs' must be true or false, "
                           f"got {_short(accept)}")
        if self._marginal and not accept:
            for msg in self._marginal:
                warnings.warn(MapWarning(msg), stacklevel=3)

    # -- construction --------------------------------------------------------------
    @classmethod
    def from_links(
        cls,
        landmarks: Iterable[Landmark],
        links: Iterable[tuple[str, str]],
        extras: Mapping | None = None,
        *,
        source: str = "<route map>",
    ) -> RouteMap:
        """A map whose table is computed from its links (shortest paths by distance).

        For every target, the next hop of each landmark is its predecessor on
        the shortest-path tree rooted at the target (Dijkstra over the links,
        weighted by the straight distance between landmark origins), so the
        table is consistent by construction; theta_g is the direction from the
        current landmark's origin to the next one's.

        References
        ----------
        Shih & Ku (2016), section 4 and Table 2.
        """
        return cls(landmarks, links, None, extras, source=source)

    @classmethod
    def from_dict(cls, data, source: str = "<route map>") -> RouteMap:
        """A map from the parsed file format (see the module docstring).

        Raises
        ------
        MapError
            Naming the line (when known), key and landmark at fault.
        """
        if not isinstance(data, dict):
            raise MapError(
                f"{_at(source, data, 'top level')}: a route map is a JSON object with "
                f"'landmarks' and 'links' and/or 'routes', got {_json_kind(data)}"
            )
        if "landmarks" not in data:
            raise MapError(f"{_at(source, data, 'top level')}: missing key 'landmarks'")
        raw_lms = data["landmarks"]
        if not isinstance(raw_lms, (list, tuple)) or not raw_lms:
            raise MapError(
                f"{_at(source, raw_lms, 'landmarks')}: 'landmarks' must be a non-empty list "
                f"of objects {{'symbol', 'x_m', 'y_m', 'phi_deg'}}"
            )
        lines: dict = {}
        landmarks = []
        for i, entry in enumerate(raw_lms):
            where = _at(source, entry, f"landmarks[{i}]")
            if not isinstance(entry, dict):
                raise MapError(
                    f"{where}: a landmark must be an object with keys {list(_LANDMARK_KEYS)}, "
                    f"got {entry!r}"
                )
            sym = entry.get("symbol")
            if isinstance(sym, str):
                where = _at(source, entry, f"landmarks[{i}], landmark {sym!r}")
            for key in _LANDMARK_KEYS:
                if key not in entry:
                    raise MapError(f"{where}: missing key {key!r}")
            unknown = [k for k in entry if k not in _LANDMARK_KEYS]
            if unknown:
                raise MapError(
                    f"{where}: unknown key(s) {unknown} in a landmark; expected exactly "
                    f"{list(_LANDMARK_KEYS)}"
                )
            sym = _symbol(entry["symbol"], where, "symbol")
            x = _number(entry["x_m"], where, "x_m", MAX_COORDINATE_M, "m")
            y = _number(entry["y_m"], where, "y_m", MAX_COORDINATE_M, "m")
            phi = _number(entry["phi_deg"], where, "phi_deg")
            lines[("landmark", i)] = getattr(entry, "line", None)
            landmarks.append(Landmark(sym, x, y, _deg_to_rad(phi)))
        links = None
        if "links" in data:
            raw = data["links"]
            if not isinstance(raw, (list, tuple)):
                raise MapError(
                    f"{_at(source, raw, 'links')}: 'links' must be a list of "
                    f"[symbol, symbol] pairs, got {raw!r}"
                )
            links = []
            for i, pair in enumerate(raw):
                where = _at(source, pair, f"links[{i}]")
                if not isinstance(pair, (list, tuple)) or len(pair) != 2:
                    raise MapError(f"{where}: a link must be a pair [symbol, symbol], got {pair!r}")
                a = _symbol(pair[0], where, "links")
                b = _symbol(pair[1], where, "links")
                lines[("link", i)] = getattr(pair, "line", None)
                links.append((a, b))
        routes = None
        if "routes" in data:
            raw = data["routes"]
            if not isinstance(raw, (list, tuple)):
                raise MapError(
                    f"{_at(source, raw, 'routes')}: 'routes' must be a list of objects "
                    f"{{'current', 'targets', 'next', 'theta_g_deg'}}, got {raw!r}"
                )
            routes = []
            for i, entry in enumerate(raw):
                where = _at(source, entry, f"routes[{i}]")
                if not isinstance(entry, dict):
                    raise MapError(
                        f"{where}: a route must be an object with keys {list(_ROUTE_KEYS)}, "
                        f"got {entry!r}"
                    )
                for key in ("current", "targets", "next"):
                    if key not in entry:
                        raise MapError(f"{where}: missing key {key!r}")
                unknown = [k for k in entry if k not in _ROUTE_KEYS]
                if unknown:
                    raise MapError(
                        f"{where}: unknown key(s) {unknown} in a route; expected "
                        f"{list(_ROUTE_KEYS)} (theta_g_deg optional)"
                    )
                cur = _symbol(entry["current"], where, "current")
                nxt = _symbol(entry["next"], where, "next")
                tg = entry["targets"]
                if not isinstance(tg, (list, tuple)) or not tg:
                    raise MapError(
                        f"{where}: 'targets' must be a non-empty list of symbols, got {tg!r}"
                    )
                targets = tuple(_symbol(t, where, "targets") for t in tg)
                theta = entry.get("theta_g_deg")
                theta_rad = (
                    math.nan
                    if theta is None
                    else _deg_to_rad(_number(theta, where, "theta_g_deg") % 360.0)
                )
                routes.append(RouteRow(cur, targets, nxt, theta_rad, getattr(entry, "line", None)))
        extras = {k: v for k, v in data.items() if k not in ("landmarks", "links", "routes")}
        return cls(landmarks, links, routes, _plain(extras), source=source, _lines=lines)

    @classmethod
    def loads(cls, text: str, source: str = "<string>") -> RouteMap:
        """A map from JSON text (see the module docstring for the format)."""
        if not isinstance(text, str):
            raise MapError(f"{source}: route map text must be a str, got {type(text).__name__}")
        if len(text) > MAX_MAP_BYTES:
            raise MapError(f"{source}: route map text is longer than {MAX_MAP_BYTES} characters")
        text = text.removeprefix("\ufeff")  # a byte-order mark decoded as text
        return cls.from_dict(_parse_json(text, source), source)

    @classmethod
    def load(cls, path) -> RouteMap:
        """Load a route map file.

        Parameters
        ----------
        path : str or os.PathLike
            A JSON file in the format of the module docstring, UTF-8 (a
            byte-order mark is allowed), at most :data:`MAX_MAP_BYTES` long.

        Raises
        ------
        MapError
            If ``path`` is not a path, the file cannot be read or is too large,
            is not valid JSON (line and column given) or describes a map that
            cannot be driven (line and landmark given).
        """
        if isinstance(path, (bytes, bytearray)) or not isinstance(path, (str, os.PathLike)):
            raise MapError(
                f"RouteMap.load expects a path to a JSON file (str or os.PathLike), got "
                f"{type(path).__name__} {_short(path)}; for JSON text use RouteMap.loads"
            )
        if isinstance(path, str) and not path.strip():
            raise MapError("RouteMap.load: the map path is empty; expected a JSON file name")
        p = Path(path)
        try:
            with open(p, "rb") as fh:
                raw = fh.read(MAX_MAP_BYTES + 1)
        except OSError as exc:
            raise MapError(f"{p}: cannot read route map: {exc.strerror or exc}") from None
        if len(raw) > MAX_MAP_BYTES:
            raise MapError(
                f"{p}: route map file is larger than {MAX_MAP_BYTES // 1024} KiB; a map of all "
                f"36 landmarks is a few kB (is this the right file?)"
            )
        if raw.startswith(codecs.BOM_UTF8):
            raw = raw[len(codecs.BOM_UTF8):]  # UTF-8 with a byte-order mark (Windows editors)
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise MapError(f"{p}: route map is not UTF-8 text: {exc.reason}") from None
        return cls.loads(text, source=str(p))

    # -- validation ----------------------------------------------------------------
    def _check_separation(self, lines) -> None:
        syms = list(self._landmarks)
        xy = np.array([[self._landmarks[s].x_m, self._landmarks[s].y_m] for s in syms])
        for i in range(len(syms)):
            d = np.hypot(*(xy[i + 1 :] - xy[i]).T) if i + 1 < len(syms) else np.zeros(0)
            close = np.flatnonzero(d < _MIN_SEPARATION_M)
            if close.size:
                j = i + 1 + int(close[0])
                line = lines.get(("landmark_symbol", syms[j]))
                at = f", line {line}" if line else ""
                raise MapError(
                    f"{self._source}{at}: landmarks {syms[i]!r} and {syms[j]!r} are at the "
                    f"same place ({xy[j, 0]:g}, {xy[j, 1]:g}); landmarks need distinct positions"
                )

    def _check_links(self, links, lines, derived: bool) -> tuple[tuple[str, str], ...]:
        out: list[tuple[str, str]] = []
        seen: dict[frozenset, int] = {}
        for i, pair in enumerate(links):
            line = lines.get(("link", i))
            at = f"{self._source}, line {line}" if line else self._source
            what = "route" if derived else f"links[{i}]"
            try:
                a, b = pair
            except (TypeError, ValueError):
                raise MapError(f"{at}: {what} must be a pair of symbols, got {pair!r}") from None
            for s in (a, b):
                if s not in self._landmarks:
                    raise MapError(
                        f"{at}: {what} {a!r}-{b!r} names unknown landmark {s!r}; the map's "
                        f"landmarks are {sorted(self._landmarks, key=_symbol_order)}"
                    )
            if a == b:
                raise MapError(f"{at}: {what} links landmark {a!r} to itself")
            key = frozenset((a, b))
            if key in seen:
                if derived:
                    continue
                first = lines.get(("link", seen[key]))
                also = f" (first at line {first})" if first else ""
                raise MapError(f"{at}: duplicated link {a!r}-{b!r}{also}")
            seen[key] = i
            out.append((a, b))
        return tuple(out)

    def _theta(self, a: str, b: str) -> float:
        """Motion direction theta_g of eq. (9) from ``a``'s origin to ``b``'s, in [0, 2 pi)."""
        la, lb = self._landmarks[a], self._landmarks[b]
        return math.atan2(lb.y_m - la.y_m, lb.x_m - la.x_m) % (2.0 * math.pi)

    def _compute_routes(self) -> list[RouteRow]:
        rows = []
        nxt: dict[str, dict[str, str]] = {s: {} for s in self._landmarks}
        for target in self._landmarks:
            paths = nx.single_source_dijkstra_path(self._graph, target, weight="weight")
            for cur, path in paths.items():
                if cur != target:
                    nxt[cur][target] = path[-2]
        for cur in sorted(self._landmarks, key=_symbol_order):
            by_next: dict[str, list[str]] = {}
            for target, hop in nxt[cur].items():
                by_next.setdefault(hop, []).append(target)
            for hop in sorted(by_next, key=_symbol_order):
                targets = tuple(sorted(by_next[hop], key=_symbol_order))
                rows.append(RouteRow(cur, targets, hop, self._theta(cur, hop)))
        return rows

    def _check_routes(self, routes) -> tuple[RouteRow, ...]:
        out = []
        claimed: dict[tuple[str, str], RouteRow] = {}
        for i, r in enumerate(routes):
            if not isinstance(r, RouteRow):
                raise MapError(f"{self._source}: routes[{i}] must be a RouteRow, got {r!r}")
            at = f"{self._source}, line {r.line}" if r.line else self._source
            at += f" (routes[{i}], current landmark {r.current!r})"
            for s, key in [(r.current, "current"), (r.next, "next")] + [
                (t, "targets") for t in r.targets
            ]:
                if s not in self._landmarks:
                    raise MapError(
                        f"{at}: {key} names unknown landmark {s!r}; the map's landmarks are "
                        f"{sorted(self._landmarks, key=_symbol_order)}"
                    )
            if r.next == r.current:
                raise MapError(f"{at}: next landmark is the current landmark {r.current!r}")
            if not self._graph.has_edge(r.current, r.next):
                raise MapError(
                    f"{at}: next landmark {r.next!r} is not a neighbour of {r.current!r} "
                    f"(no link {r.current!r}-{r.next!r}); neighbours are "
                    f"{sorted(self._graph.neighbors(r.current), key=_symbol_order)}"
                )
            for t in r.targets:
                if t == r.current:
                    raise MapError(f"{at}: target {t!r} is the current landmark itself")
                if (r.current, t) in claimed:
                    first = claimed[(r.current, t)]
                    also = f" (also at line {first.line})" if first.line else ""
                    raise MapError(
                        f"{at}: target {t!r} has two routes from landmark {r.current!r}{also}"
                    )
                claimed[(r.current, t)] = r
            theta = r.theta_g_rad
            if not math.isfinite(theta):
                theta = self._theta(r.current, r.next)
            else:
                self._check_theta(r, at)
            out.append(
                RouteRow(r.current, tuple(r.targets), r.next, theta % (2.0 * math.pi), r.line)
            )
        return tuple(out)

    def _link_line(self, lines, a: str, b: str) -> str:
        for i, pair in enumerate(self._links):
            if frozenset(pair) == frozenset((a, b)) and lines.get(("link", i)):
                return f"{self._source}, line {lines[('link', i)]}"
        return self._source

    def _check_geometry(self, lines) -> tuple[str, ...]:
        """Refuse links the open-loop model cannot drive; return messages for marginal ones.

        For every link A-B of length L (the paper's camera, ``RobotParams()``,
        and the default card design; :mod:`ceilnav.openloop`):

        - refused if ``L < 2 r`` (r = :func:`~ceilnav.openloop.card_radius_m`,
          0.146 m: the two cards would overlap on the ceiling), or if
          ``L > max_leg_length_m(0.5 deg)`` (16.8 m: even the vision's own
          heading accuracy would miss the next card);
        - marginal (a :class:`MapWarning`) if ``L < min_leg_length_m()`` (1.43 m:
          the current card may still be in view when the next one enters, the
          paper's leave-then-arrive order of sections 4.1-4.2 is not kept) or
          ``L > max_leg_length_m(2 deg)`` (4.23 m: the open-loop heading budget
          of 2 deg would miss the card);
        - refused if another landmark C lies within ``W/2 - r`` (0.344 m) of the
          segment A-B: for some start heading the robot would see C whole while
          driving A -> B and re-localise there.

        For every route row with an explicit theta_g: refused if it differs from
        the direction to its next landmark by more than
        ``min(5 deg, max_heading_error_rad(L))`` (the error with which the leg's
        card still comes whole into view; 3.5 deg for a 2.4 m leg).
        """
        lim = _leg_limits()
        marginal = []
        syms = list(self._landmarks)
        xy = {s: np.array([self._landmarks[s].x_m, self._landmarks[s].y_m]) for s in syms}
        for a, b in self._links:
            at = self._link_line(lines, a, b)
            length = self.distance_m(a, b)
            if length < lim["overlap_m"]:
                raise MapError(
                    f"{at}: link {a!r}-{b!r} is {length:.3f} m long; cards closer than "
                    f"{lim['overlap_m']:.3f} m (two card radii) overlap on the ceiling"
                )
            if length > lim["refuse_long_m"]:
                raise MapError(
                    f"{at}: link {a!r}-{b!r} is {length:.3f} m long; an open-loop leg longer "
                    f"than {lim['refuse_long_m']:.2f} m misses its card even with the vision's "
                    f"0.5 deg heading accuracy (ceilnav.openloop.max_leg_length_m); add a "
                    f"landmark between them"
                )
            if length < lim["short_m"]:
                marginal.append(
                    f"{at}: link {a!r}-{b!r} is {length:.3f} m long, shorter than "
                    f"{lim['short_m']:.2f} m: card {a!r} may still be in view when {b!r} "
                    f"enters (ceilnav.openloop.min_leg_length_m)"
                )
            elif length > lim["long_m"]:
                marginal.append(
                    f"{at}: link {a!r}-{b!r} is {length:.3f} m long, longer than "
                    f"{lim['long_m']:.2f} m: a 2 deg heading error misses card {b!r} "
                    f"(ceilnav.openloop.max_leg_length_m)"
                )
            d_ab = xy[b] - xy[a]
            for c in syms:
                if c in (a, b):
                    continue
                t = float(np.clip(np.dot(xy[c] - xy[a], d_ab) / (length * length), 0.0, 1.0))
                dist = float(np.hypot(*(xy[a] + t * d_ab - xy[c])))
                if dist < lim["pass_under_m"]:
                    raise MapError(
                        f"{at}: link {a!r}-{b!r} passes {dist:.3f} m from landmark {c!r} "
                        f"(less than {lim['pass_under_m']:.3f} m, half the view's width less "
                        f"a card radius): the robot would see {c!r} whole on the way; link "
                        f"{a!r}-{c!r} and {c!r}-{b!r} instead"
                    )
        return tuple(marginal)

    def _check_theta(self, r: RouteRow, at: str) -> None:
        """An explicit theta_g must point at the row's next landmark (see ``_check_geometry``)."""
        lim = _leg_limits()
        bearing = self._theta(r.current, r.next)
        off = abs(math.remainder(r.theta_g_rad - bearing, 2.0 * math.pi))
        tol = min(math.radians(5.0), lim["heading"](self.distance_m(r.current, r.next)))
        if off > tol:
            raise MapError(
                f"{at}: theta_g_deg {_fmt_deg(r.theta_g_deg)} points {math.degrees(off):.1f} deg "
                f"away from next landmark {r.next!r}, which lies at "
                f"{_fmt_deg(_deg(bearing))} deg; allowed {math.degrees(tol):.1f} deg"
            )

    @property
    def marginal_legs(self) -> tuple[str, ...]:
        """Messages about legs the open-loop model drives only marginally (empty if none)."""
        return self._marginal

    def _check_chains(self) -> None:
        """Following next hops toward a target must reach it: no loops, no dead ends."""
        for (cur, target), row in self._table.items():
            chain = [cur]
            here = cur
            while here != target:
                r = self._table.get((here, target))
                if r is None:
                    at = f"{self._source}, line {row.line}" if row.line else self._source
                    raise MapError(
                        f"{at}: the route from {cur!r} to {target!r} leads via "
                        f"{' -> '.join(chain)} to landmark {here!r}, which has no route to "
                        f"{target!r}"
                    )
                here = r.next
                if here in chain:
                    loop = chain[chain.index(here) :] + [here]
                    lines = sorted(
                        {self._table[(s, target)].line for s in loop[:-1]} - {None}
                    )
                    at = f", lines {lines}" if lines else ""
                    raise MapError(
                        f"{self._source}{at}: the routing table loops forever toward target "
                        f"{target!r}: {' -> '.join(loop)} (starting from {cur!r})"
                    )
                chain.append(here)

    # -- queries -------------------------------------------------------------------
    @property
    def source(self) -> str:
        """Where the map came from (file name), for messages."""
        return self._source

    @property
    def landmarks(self) -> tuple[Landmark, ...]:
        """The landmarks, in file order."""
        return tuple(self._landmarks.values())

    @property
    def symbols(self) -> tuple[str, ...]:
        """The landmark symbols, in file order."""
        return tuple(self._landmarks)

    @property
    def links(self) -> tuple[tuple[str, str], ...]:
        """The links between neighbouring landmarks."""
        return self._links

    @property
    def routes(self) -> tuple[RouteRow, ...]:
        """The rows of Table 2(a), in file order (or computed order)."""
        return self._routes

    @property
    def routes_given(self) -> bool:
        """True if the table came from the file, False if computed from the links."""
        return self._routes_given

    @property
    def extras(self) -> dict:
        """Further top-level keys of the file (a copy)."""
        return json.loads(json.dumps(self._extras))

    def __contains__(self, symbol) -> bool:
        return symbol in self._landmarks

    def __len__(self) -> int:
        return len(self._landmarks)

    def landmark(self, symbol: str) -> Landmark:
        """The landmark with a symbol.

        Raises
        ------
        MapError
            If the map has no such landmark.
        """
        try:
            return self._landmarks[symbol]
        except (KeyError, TypeError):
            raise MapError(
                f"{self._source}: no landmark {symbol!r} on this map; it has "
                f"{sorted(self._landmarks, key=_symbol_order)}"
            ) from None

    def pose_world(self, symbol: str) -> np.ndarray:
        """World pose (x, y, phi) of a landmark's frame: origin and orientation, metres/rad."""
        lm = self.landmark(symbol)
        return np.array([lm.x_m, lm.y_m, lm.phi_rad])

    def neighbours(self, symbol: str) -> tuple[str, ...]:
        """Landmarks linked to ``symbol``."""
        self.landmark(symbol)
        return tuple(sorted(self._graph.neighbors(symbol), key=_symbol_order))

    def distance_m(self, a: str, b: str) -> float:
        """Straight distance between two landmark origins."""
        la, lb = self.landmark(a), self.landmark(b)
        return math.hypot(lb.x_m - la.x_m, lb.y_m - la.y_m)

    def graph(self) -> nx.Graph:
        """The links as a networkx graph (a copy), edges weighted by distance."""
        return self._graph.copy()

    def next_hop(self, current: str, target: str) -> tuple[str, float]:
        """Next landmark and motion direction theta_g from ``current`` toward ``target``.

        Parameters
        ----------
        current, target : str
            Landmark symbols.

        Returns
        -------
        next_symbol : str
        theta_g_rad : float
            World direction of eq. (9), in [0, 2 pi).

        Raises
        ------
        NoRouteError
            If the table has no row from ``current`` for ``target`` (including
            ``current == target``, where there is nothing to drive).
        MapError
            If either symbol is not on the map.

        References
        ----------
        Shih & Ku (2016), section 4, Table 2(a) and eq. (9).
        """
        self.landmark(current)
        self.landmark(target)
        if current == target:
            raise NoRouteError(
                f"{self._source}: already at target landmark {target!r}; no next hop"
            )
        row = self._table.get((current, target))
        if row is None:
            raise NoRouteError(
                f"{self._source}: no route from landmark {current!r} to target {target!r} "
                f"(the table has no row with current {current!r} listing target {target!r})"
            )
        return row.next, row.theta_g_rad

    def path(self, current: str, target: str) -> list[str]:
        """Landmarks visited from ``current`` to ``target`` following the table, both included."""
        out = [current]
        while out[-1] != target:
            out.append(self.next_hop(out[-1], target)[0])
        return out

    def with_computed_routes(self) -> RouteMap:
        """The same landmarks and links, with the table recomputed from the links."""
        return RouteMap.from_links(
            self.landmarks, self._links, self._extras, source=self._source
        )

    # -- Table 2 -------------------------------------------------------------------
    def table_rows(self) -> list[dict]:
        """Table 2(a) as dicts with the paper's columns (for DataFrames and notebooks)."""
        return [
            {
                "Table index": i,
                "Current landmark": r.current,
                "Target landmarks": ", ".join(r.targets),
                "Next landmark": r.next,
                "Motion direction theta_g (deg)": r.theta_g_deg,
            }
            for i, r in enumerate(self._routes, start=1)
        ]

    def format_table(self) -> str:
        """Table 2 in the paper's layout: (a) the route map, (b) the orientations.

        References
        ----------
        Shih & Ku (2016), Table 2.
        """
        head = ["Table index", "Current landmark", "Target landmarks", "Next landmark",
                "Motion direction theta_g"]
        body = [
            [str(i), r.current, ", ".join(r.targets), r.next, _fmt_deg(r.theta_g_deg) + " deg"]
            for i, r in enumerate(self._routes, start=1)
        ]
        widths = [max(len(head[c]), *(len(row[c]) for row in body)) if body else len(head[c])
                  for c in range(len(head))]
        lines = ["(a) Robot route map"]
        lines.append("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip())
        for row in body:
            lines.append("  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)).rstrip())
        syms = list(self._landmarks)
        orients = [_fmt_deg(_deg(self._landmarks[s].phi_rad)) + " deg" for s in syms]
        cw = [max(len(a), len(b)) for a, b in zip(syms, orients, strict=True)]
        lines.append("")
        lines.append("(b) Route map landmark orientation")
        lines.append(
            "Landmark        " + "  ".join(s.rjust(w) for s, w in zip(syms, cw, strict=True))
        )
        lines.append(
            "Orientation phi " + "  ".join(o.rjust(w) for o, w in zip(orients, cw, strict=True))
        )
        return "\n".join(lines)

    def print_table(self, file=None) -> str:
        """Print :meth:`format_table` (to ``file``, default stdout) and return the text."""
        text = self.format_table()
        print(text, file=file)
        return text

    # -- output --------------------------------------------------------------------
    def to_dict(self, include_routes: bool | None = None) -> dict:
        """The map in the file format.

        Parameters
        ----------
        include_routes : bool, optional
            Write the ``routes`` table; by default only if the source gave one.
        """
        out: dict = {
            "landmarks": [
                {
                    "symbol": lm.symbol,
                    "x_m": lm.x_m,
                    "y_m": lm.y_m,
                    "phi_deg": _deg(lm.phi_rad),
                }
                for lm in self._landmarks.values()
            ],
            "links": [list(pair) for pair in self._links],
        }
        if include_routes if include_routes is not None else self._routes_given:
            out["routes"] = [r.to_dict() for r in self._routes]
        out.update(self.extras)
        return out

    def to_json(self, include_routes: bool | None = None, indent: int = 2) -> str:
        """The map as JSON text (the file format)."""
        return json.dumps(self.to_dict(include_routes), indent=indent) + "\n"

    def save(self, path, include_routes: bool | None = None) -> Path:
        """Write the map to a JSON file and return its path."""
        p = Path(path)
        p.write_text(self.to_json(include_routes), encoding="utf-8")
        return p

    def __repr__(self) -> str:
        return (
            f"RouteMap({len(self._landmarks)} landmarks {''.join(self._landmarks)}, "
            f"{len(self._links)} links, {len(self._routes)} routes, source={self._source!r})"
        )


@functools.cache
def _leg_limits() -> dict:
    """The open-loop model's leg limits for the paper's camera and the default cards."""
    from . import openloop

    r = openloop.card_radius_m()
    width_m, _ = openloop.RobotParams().field_of_view_m
    return {
        "overlap_m": 2.0 * r,
        "short_m": openloop.min_leg_length_m(card_radius=r),
        "long_m": float(openloop.max_leg_length_m(math.radians(2.0), card_radius=r)),
        "refuse_long_m": float(openloop.max_leg_length_m(math.radians(0.5), card_radius=r)),
        "pass_under_m": width_m / 2.0 - r,
        "heading": lambda leg_m: float(openloop.max_heading_error_rad(leg_m, card_radius=r)),
    }


def _plain(value):
    """Copy parsed JSON into plain dicts and lists (dropping line bookkeeping)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def positions_from_directions(
    directions_deg: Mapping[tuple[str, str], float],
    lengths_m: Mapping[tuple[str, str], float],
    anchor: str,
    anchor_xy=(0.0, 0.0),
) -> tuple[dict[str, np.ndarray], dict[tuple[str, str], float]]:
    """Landmark positions that best fit measured directions and chosen leg lengths.

    Every directed measurement ``(a, b) -> theta`` with the leg length
    ``L_ab`` (looked up as ``(a, b)`` or ``(b, a)``) asks for
    ``p_b - p_a = L_ab (cos theta, sin theta)``; the positions solve these
    equations in the least-squares sense with ``p_anchor = anchor_xy``. This
    is how the paper's map was placed from its Table 2(a): with both
    directions of a leg given, inconsistent ones are averaged.

    Parameters
    ----------
    directions_deg : mapping (str, str) -> float
        Motion directions theta_g in degrees (Table 2(a)).
    lengths_m : mapping (str, str) -> float
        Leg lengths, one per undirected leg.
    anchor : str
        Landmark placed at ``anchor_xy``.

    Returns
    -------
    positions : dict str -> numpy.ndarray (2,)
    residuals_deg : dict (str, str) -> float
        For each measurement, fitted minus given direction, degrees.

    Raises
    ------
    MapError
        If a leg has no length, a length is not positive, or the legs do not
        connect every landmark to the anchor.

    References
    ----------
    Shih & Ku (2016), Table 2(a).
    """
    syms: list[str] = [anchor]
    for a, b in directions_deg:
        for s in (a, b):
            if s not in syms:
                syms.append(s)
    g = nx.Graph()
    g.add_nodes_from(syms)
    rows, rhs = [], []
    idx = {s: i for i, s in enumerate(syms[1:])}
    for (a, b), theta in directions_deg.items():
        length = lengths_m.get((a, b), lengths_m.get((b, a)))
        if length is None:
            raise MapError(f"no leg length given for {a!r}-{b!r}")
        if not (math.isfinite(length) and length > 0):
            raise MapError(f"leg length {a!r}-{b!r} must be > 0 m, got {length!r}")
        g.add_edge(a, b)
        t = math.radians(theta)
        for axis, comp in ((0, math.cos(t)), (1, math.sin(t))):
            row = np.zeros(2 * len(idx))
            target = length * comp
            if b in idx:
                row[2 * idx[b] + axis] += 1.0
            else:
                target -= anchor_xy[axis]
            if a in idx:
                row[2 * idx[a] + axis] -= 1.0
            else:
                target += anchor_xy[axis]
            rows.append(row)
            rhs.append(target)
    if not nx.is_connected(g):
        missing = sorted(set(syms) - nx.node_connected_component(g, anchor))
        raise MapError(f"legs do not connect landmarks {missing} to anchor {anchor!r}")
    sol = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    pos = {anchor: np.asarray(anchor_xy, dtype=float)}
    for s, i in idx.items():
        pos[s] = sol[2 * i : 2 * i + 2]
    res = {}
    for (a, b), theta in directions_deg.items():
        d = pos[b] - pos[a]
        fit = math.degrees(math.atan2(d[1], d[0]))
        res[(a, b)] = (fit - theta + 180.0) % 360.0 - 180.0
    return pos, res


def data_path(name: str) -> Path:
    """Path of a file shipped in ``ceilnav/data`` (e.g. ``"paper_map.json"``)."""
    p = Path(str(resources.files("ceilnav") / "data" / name))
    if not p.is_file():
        raise MapError(f"no packaged data file {name!r} (looked for {p})")
    return p


def paper_map_path() -> Path:
    """Path of the paper's route map (Figure 5, Table 2), ``ceilnav/data/paper_map.json``."""
    return data_path("paper_map.json")


#: Short names of the maps shipped in ``ceilnav/data`` (``--map corridor``).
SHIPPED_MAPS = {"paper": "paper_map.json", "corridor": "corridor_map.json"}


def shipped_map_path(name: str) -> Path:
    """Path of a shipped map by its short name (:data:`SHIPPED_MAPS`: ``paper``, ``corridor``)."""
    if name not in SHIPPED_MAPS:
        raise MapError(f"no shipped map {name!r}; shipped maps are {sorted(SHIPPED_MAPS)}")
    return data_path(SHIPPED_MAPS[name])


def load_paper_map() -> RouteMap:
    """The paper's route map: landmarks 1, 2, 6, 7, 9 and the table of Table 2.

    References
    ----------
    Shih & Ku (2016), Figure 5 and Table 2.
    """
    return RouteMap.load(paper_map_path())
