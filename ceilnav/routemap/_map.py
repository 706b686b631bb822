"""The :class:`RouteMap` (see :mod:`ceilnav.routemap` for the file format)."""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import fileio, validate
from ..landmarks import Landmark
from ._base import (
    _LANDMARK_KEYS,
    _ROUTE_KEYS,
    MAX_COORDINATE_M,
    MapError,
    MapWarning,
    NoRouteError,
    RouteRow,
    _at,
    _deg,
    _deg_to_rad,
    _fmt_deg,
    _json_kind,
    _number,
    _symbol,
    _symbol_order,
)
from ._checks import _MapChecks
from ._jsonlines import MAX_MAP_BYTES, _parse_json, _plain

if TYPE_CHECKING:
    import networkx as nx


class RouteMap(_MapChecks):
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
        # the links as an adjacency dict, {symbol: {neighbour: distance}}, in the order
        # networkx's Graph would keep them (graph() builds that Graph on demand)
        self._adj: dict[str, dict[str, float]] = {s: {} for s in self._landmarks}
        for a, b in self._links:
            self._adj[a][b] = self._adj[b][a] = self.distance_m(a, b)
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
                           f"got {validate.shown(accept)}")
        if "floor" in self._extras:   # the physics sandbox's floor and magnetic zones
            # checked once, here; a parsed file's floor still carries its lines
            _check_floor(lines.get("floor", self._extras["floor"]), source)
        if "walls" in self._extras or "obstacles" in self._extras:   # a world's walls
            _check_walls({k: lines.get(k, self._extras.get(k)) for k in _WALL_KEYS}, source)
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
        for key in ("floor", *_WALL_KEYS):  # with their lines, for the messages of the checks
            if key in extras:
                lines[key] = extras[key]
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
                f"{type(path).__name__} {validate.shown(path)}; for JSON text use RouteMap.loads"
            )
        if isinstance(path, str) and not path.strip():
            raise MapError("RouteMap.load: the map path is empty; expected a JSON file name")
        p = Path(path)
        try:  # a regular file only (a FIFO would block), capped, UTF-8 with or without a BOM
            text = fileio.read_text(p, max_bytes=MAX_MAP_BYTES, what="a route map (JSON)")
        except fileio.InputFileError as exc:
            raise MapError(str(exc)) from None
        return cls.loads(text, source=str(p))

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
        return tuple(sorted(self._adj[symbol], key=_symbol_order))

    def distance_m(self, a: str, b: str) -> float:
        """Straight distance between two landmark origins."""
        la, lb = self.landmark(a), self.landmark(b)
        return math.hypot(lb.x_m - la.x_m, lb.y_m - la.y_m)

    def graph(self) -> nx.Graph:
        """The links as a networkx graph (a new one), edges weighted by distance."""
        import networkx as nx  # only here: networkx costs ~0.15 s to import

        g = nx.Graph()
        g.add_nodes_from(self._landmarks)
        g.add_edges_from((a, b, {"weight": self._adj[a][b]}) for a, b in self._links)
        return g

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
        """The same landmarks and links, with the table recomputed from the links.

        The links are this map's, so their marginal legs were warned about when it
        was made; they are not warned about again (``marginal_legs`` still lists them).
        """
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MapWarning)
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
        """Write the map to a JSON file and return its path.

        The file is written whole or not at all (:func:`ceilnav.fileio.atomic_write`).

        Raises
        ------
        ceilnav.fileio.InputFileError
            If ``path`` cannot be written (a folder, a read-only place, a full disk).
        """
        p = fileio.check_writable(path, what="a route map (JSON)")
        with fileio.atomic_write(p, "w") as fh:
            fh.write(self.to_json(include_routes))
        return p

    def __repr__(self) -> str:
        return (
            f"RouteMap({len(self._landmarks)} landmarks {''.join(self._landmarks)}, "
            f"{len(self._links)} links, {len(self._routes)} routes, source={self._source!r})"
        )


_FLOOR_PATH = re.compile(r"floor(?:\.\w+|\[\d+\])*")
#: The top-level keys of a world's walls (:mod:`ceilnav.sim.walls`).
_WALL_KEYS = ("walls", "obstacles")
_WALL_PATH = re.compile(r"(?:walls|obstacles)(?:\.\w+|\[\d+\])*")


def _located(msg: str, root, pattern: re.Pattern, source: str) -> str:
    """``<source>, line <n>: <msg>``, the line that of the innermost object or list named at
    the start of ``msg`` (``floor.zones[2].surface``, ``walls[1].polygon_m[4]``) as far as
    ``root`` (a mapping of top-level keys to parsed values that still carry their lines)
    leads; just ``<source>: <msg>`` when no line is known.
    """
    m = pattern.match(msg)
    line, obj = None, root
    for step in re.findall(r"^(\w+)|\.(\w+)|\[(\d+)\]", m.group() if m else ""):
        first, key, index = step
        try:
            obj = obj[first or key] if (first or key) else obj[int(index)]
        except (KeyError, IndexError, TypeError):
            break
        line = getattr(obj, "line", line)
    at = f"{source}, line {line}" if line is not None else source
    return f"{at}: {msg}"


def _check_floor(value, source: str) -> None:
    """Check a map's ``"floor"`` value (:meth:`ceilnav.sim.floor.Floor.from_dict`).

    Raises
    ------
    MapError
        ``<source>, line <n>: floor.zones[2].surface: ...``: the file, the line of the
        innermost object or list at fault (when the value still carries its lines) and
        the key, each once.
    """
    from ..sim.floor import Floor

    try:
        Floor.from_dict(value, where="floor")
    except ValueError as exc:
        msg = " ".join(str(exc).split())  # "floor.zones[0].surface: ...", each key once
        raise MapError(_located(msg, {"floor": value}, _FLOOR_PATH, source)) from None


def _check_walls(values: dict, source: str) -> None:
    """Check a world's ``"walls"`` and ``"obstacles"`` (:meth:`ceilnav.sim.walls.Walls.from_dict`).

    Raises
    ------
    MapError
        ``<source>, line <n>: walls[1].polygon_m[4][0] must be ...``: the file, the line
        of the innermost object or list at fault and the entry's path.
    """
    from ..sim.walls import Walls

    try:
        Walls.from_dict(values.get("walls"), values.get("obstacles"))
    except ValueError as exc:
        raise MapError(_located(" ".join(str(exc).split()), values, _WALL_PATH, source)) from None
