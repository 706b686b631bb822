"""Validation of a route map: links, routes, chains and the open-loop geometry.

A mixin of :class:`ceilnav.routemap.RouteMap` (see its docstring for what is refused).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ._base import _MIN_SEPARATION_M, MapError, RouteRow, _deg, _fmt_deg, _symbol_order


@functools.cache
def _leg_limits() -> dict:
    """The open-loop model's leg limits for the paper's camera and the default cards."""
    from ..openloop import model as openloop  # the analytic model only, not the leg studies
    from ..robot import RobotParams

    r = openloop.card_radius_m()
    width_m, _ = RobotParams().field_of_view_m
    return {
        "overlap_m": 2.0 * r,
        "short_m": openloop.min_leg_length_m(card_radius=r),
        "long_m": float(openloop.max_leg_length_m(math.radians(2.0), card_radius=r)),
        "refuse_long_m": float(openloop.max_leg_length_m(math.radians(0.5), card_radius=r)),
        "pass_under_m": width_m / 2.0 - r,
        "heading": lambda leg_m: float(openloop.max_heading_error_rad(leg_m, card_radius=r)),
    }


class _MapChecks:
    """The checks run by ``RouteMap.__init__`` (on ``_landmarks``, ``_links``, ``_adj``)."""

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
        # networkx only here: a map that ships its route table (the paper's, Table 2) loads
        # without it, and its import is ~0.15 s of a mission's start-up
        import networkx as nx

        graph = self.graph()
        nxt: dict[str, dict[str, str]] = {s: {} for s in self._landmarks}
        for target in self._landmarks:
            paths = nx.single_source_dijkstra_path(graph, target, weight="weight")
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
            if r.next not in self._adj[r.current]:
                raise MapError(
                    f"{at}: next landmark {r.next!r} is not a neighbour of {r.current!r} "
                    f"(no link {r.current!r}-{r.next!r}); neighbours are "
                    f"{sorted(self._adj[r.current], key=_symbol_order)}"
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
