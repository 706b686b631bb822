"""Validation of a route map: links, routes, chains and the legs' measured failure rates.

A mixin of :class:`ceilnav.routemap.RouteMap` (see its docstring for what is refused).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._base import _MIN_SEPARATION_M, MapError, RouteRow, _deg, _fmt_deg, _symbol_order

#: The worst travel direction's failure rate of an open-loop leg against its length,
#: ``(leg_m, failure)`` rows, as :func:`ceilnav.experiments.legs.leg_failure_table` computes
#: them (the analytic acquisition model with the sandbox's start yaw, which agrees with the
#: batched legs; a test recomputes it). Written out so that loading a map runs no model and
#: imports no simulator; below its first length (3 m) a leg's failure is negligible (< 1e-8).
LEG_FAILURE_TABLE = (
    (3, 1.225e-09), (3.5, 1.404e-07), (4, 3.379e-06), (4.5, 3.242e-05), (5, 0.0001712),
    (5.5, 0.0006095), (6, 0.001646), (6.5, 0.00364), (7, 0.006957), (7.5, 0.01184), (8, 0.01848),
    (8.5, 0.0269), (9, 0.0371), (9.5, 0.04887), (10, 0.06229), (10.5, 0.07689), (11, 0.09257),
    (11.5, 0.1092), (12, 0.1264), (12.5, 0.1441), (13, 0.1623), (13.5, 0.1807), (14, 0.1992),
    (14.5, 0.2177), (15, 0.2361), (15.5, 0.2545), (16, 0.2726), (16.5, 0.2904), (17, 0.3079),
    (17.5, 0.3251), (18, 0.3419), (18.5, 0.3586), (19, 0.3748), (19.5, 0.3907), (20, 0.4061),
)

#: Missions driven on hand-written office maps with short links (384 chains of three links
#: of 0.35-1.5 m with turns of 60-120 deg, the kinematic and the physics simulator,
#: ``ceilnav.mission.run_mission``: :func:`ceilnav.experiments.legs.short_link_missions` as
#: :data:`~ceilnav.experiments.legs.SHORT_LINK_STUDY` says, about 10 min of one core), by how
#: close the two nearest cards that are *not linked* come: ``(closer_than_m, failed,
#: missions)``. A link's own length did not matter (every
#: two-card leg of 0.4-1.0 m and every chain of 0.8-1.5 m links reached its target); two
#: unlinked cards close together did: one is in view while the robot stands under or
#: arrives at the other (within about ``W/2 + r``, 0.64 m), and the guidance takes its
#: feature points for the next card's (section 4.2).
CLOSE_CARD_MISSIONS = ((0.7, 18, 128), (math.inf, 0, 256))


@dataclass(frozen=True)
class LegLimits:
    """When the map check warns about a link and when it refuses it, by its failure rate.

    Parameters
    ----------
    warn_failure : float
        A link whose legs fail at least this often (the worst travel direction's
        rate, or the rate measured with two unlinked cards as close) is marginal: a
        :class:`MapWarning` saying the risk (default 0.1 %).
    refuse_failure : float
        A link whose legs fail at least this often is refused (default 10 %).
    """

    warn_failure: float = 1e-3
    refuse_failure: float = 0.1

    def __post_init__(self) -> None:
        for name in ("warn_failure", "refuse_failure"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= 1.0:
                raise ValueError(f"LegLimits.{name} must be a rate in (0, 1], got {v!r}")
        if self.warn_failure > self.refuse_failure:
            raise ValueError(f"LegLimits.warn_failure ({self.warn_failure:g}) must not exceed "
                             f"refuse_failure ({self.refuse_failure:g})")


def leg_failure_rate(leg_m: float) -> float:
    """The worst travel direction's failure rate of an open-loop leg of ``leg_m`` (0 to 1).

    Log-linear between the rows of :data:`LEG_FAILURE_TABLE` (see
    :func:`ceilnav.experiments.legs.leg_failure_table`), 0 below its first length
    and its last rate (a lower bound) beyond its last.

    References
    ----------
    Shih & Ku (2016), sections 4.1-4.2.
    """
    legs, rates = np.array(LEG_FAILURE_TABLE).T
    if leg_m < legs[0]:
        return 0.0
    return float(np.exp(np.interp(leg_m, legs, np.log(np.maximum(rates, 1e-300)))))


def _close_card_rate(dist_m: float) -> tuple[float, int, int]:
    """The measured failure rate of missions with two unlinked cards ``dist_m`` apart."""
    for closer_than, failed, n in CLOSE_CARD_MISSIONS:
        if dist_m < closer_than:
            return failed / n, failed, n
    return 0.0, 0, 0


def _pct(rate: float) -> str:
    """A rate as a percentage with two significant figures ("0.42 %", "12 %")."""
    return f"{100.0 * rate:.2g} %"


@functools.cache
def _leg_limits() -> dict:
    """The geometric limits of the map check for the paper's camera and the default cards."""
    from ..openloop import model as openloop  # the analytic model only, not the leg studies
    from ..robot import RobotParams

    r = openloop.card_radius_m()
    width_m, _ = RobotParams().field_of_view_m
    return {
        "overlap_m": 2.0 * r,
        "pass_under_m": width_m / 2.0 - r,
        "heading": lambda leg_m: float(openloop.max_heading_error_rad(leg_m, card_radius=r)),
    }


class _MapChecks:
    """The checks run by ``RouteMap.__init__`` (on ``_landmarks``, ``_links``, ``_adj``)."""

    #: The failure rates at which the geometry check warns and refuses (a subclass may
    #: set other ones).
    leg_limits: LegLimits = LegLimits()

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
        """Refuse links the guidance fails on badly; return messages for marginal ones.

        For every link A-B of length L (the paper's camera, ``RobotParams()``, the
        default card design), with the rates of :attr:`leg_limits`
        (:class:`LegLimits`: warn from 0.1 %, refuse from 10 % by default):

        - refused if ``L < 2 r`` (r = :func:`~ceilnav.openloop.card_radius_m`,
          0.146 m: the two cards would overlap on the ceiling);
        - by the failure rate of its open-loop leg in the worst travel direction
          (:func:`leg_failure_rate`, :data:`LEG_FAILURE_TABLE`: the acquisition model with the
          sandbox's start yaw, heading error N(0, 0.5 deg); 0.1 % at about 5.7 m,
          1 % at 7.3 m, 10 % at 11.2 m): marginal from ``warn_failure``, refused
          from ``refuse_failure``. Short legs are not limited by their length
          (above the overlap): the guidance tracks the current card until it
          leaves (:data:`CLOSE_CARD_MISSIONS`);
        - refused if another landmark C lies within ``W/2 - r`` (0.336 m) of the
          segment A-B (the robot would see C whole on the way and re-localise
          there).

        For every two landmarks that are not linked: by the failure rate measured
        in missions with unlinked cards that close (:data:`CLOSE_CARD_MISSIONS`:
        18 of 128 closer than 0.7 m, refused by default; none of 256 farther).

        For every route row with an explicit theta_g: refused if it differs from
        the direction to its next landmark by more than
        ``min(5 deg, max_heading_error_rad(L))`` (the error with which the leg's
        card still comes whole into view; 3.5 deg for a 2.4 m leg).
        """
        lim = _leg_limits()
        rates = self.leg_limits
        refuse = (f"; a map is refused where a leg fails {_pct(rates.refuse_failure)} of the "
                  f"time or more (ceilnav.routemap.LegLimits.refuse_failure)")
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
            fail = leg_failure_rate(length)
            how = "at least" if length > LEG_FAILURE_TABLE[-1][0] else "about"
            risk = (f"link {a!r}-{b!r} is {length:.3f} m long: an open-loop leg that long "
                    f"misses its card {how} {_pct(fail)} of the time in its worst travel "
                    f"direction (heading error N(0, 0.5 deg) from the start card; "
                    f"ceilnav.routemap.leg_failure_rate)")
            if fail >= rates.refuse_failure:
                raise MapError(f"{at}: {risk}{refuse}: add a landmark between them")
            if fail >= rates.warn_failure:
                marginal.append(f"{at}: {risk}")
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
        linked = {frozenset(pair) for pair in self._links}
        for i, c in enumerate(syms):
            for d in syms[i + 1:]:
                dist = float(np.hypot(*(xy[c] - xy[d])))
                rate, failed, n = _close_card_rate(dist)
                if frozenset((c, d)) in linked or rate < rates.warn_failure:
                    continue
                risk = (f"landmarks {c!r} and {d!r} are {dist:.3f} m apart and not linked: "
                        f"one is in view at the other and its feature points can be taken for "
                        f"the next card's; missions on maps with unlinked cards closer than "
                        f"{CLOSE_CARD_MISSIONS[0][0]:g} m failed {failed} times in {n} "
                        f"({_pct(rate)}; ceilnav.routemap.CLOSE_CARD_MISSIONS)")
                where = lines.get(("landmark_symbol", d))
                at = f"{self._source}, line {where}" if where else self._source
                if rate >= rates.refuse_failure:
                    raise MapError(f"{at}: {risk}{refuse}: link them or move them apart")
                marginal.append(f"{at}: {risk}")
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
        """Messages about legs that fail often enough to warn about, with their failure rates
        (empty if none; see ``_check_geometry``).
        """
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
