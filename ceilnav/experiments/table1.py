"""The paper's Table 1: each landmark's nearest neighbour among the templates.

References
----------
.. [1] Shih & Ku (2016), Table 1 and the distance delta of section 4.2.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..landmarks import SYMBOLS
from ..recognition import default_table

__all__ = ["PAPER_TABLE1", "Table1", "table1", "format_table1"]

#: The paper's Table 1: landmark -> (nearest neighbour, 1-norm distance). The paper does
#: not state the unit of its distances (most likely camera pixels of its own cards).
PAPER_TABLE1 = MappingProxyType(
    {
        sym: (nn, dist)
        for sym, nn, dist in zip(
            SYMBOLS,
            "ISQ5EGUCEEBJ" "7V4R526BSC9S" "XO2SKU6DDO9E",
            (207, 175, 74, 198, 60, 152, 95, 107, 107, 61, 173, 63,
             107, 64, 60, 89, 152, 85, 182, 63, 60, 110, 72, 63,
             67, 106, 74, 66, 60, 240, 95, 64, 129, 67, 158, 92),
            strict=True,
        )
    }
)


def _template_matrix(table) -> tuple[str, np.ndarray]:
    """Symbols and template feature points (n, 4, 2) of a template table."""
    syms = "".join(table.symbols)
    return syms, np.stack([np.asarray(t.points, dtype=float) for t in table.templates])


@dataclass(frozen=True, eq=False)
class Table1:
    """The paper's Table 1 for a template table: each landmark's nearest neighbour.

    Attributes
    ----------
    symbols : str
        The landmarks, in table order.
    nearest : tuple of str
        Nearest neighbour of each landmark among the others.
    distance_m : numpy.ndarray, shape (n,)
        The paper's distance delta to it (section 4.2): the sum of the 1-norms of
        the differences of F1, B1, F2 and B2, metres.
    distances_m : numpy.ndarray, shape (n, n)
        All pairwise distances (diagonal 0).
    """

    symbols: str
    nearest: tuple[str, ...]
    distance_m: np.ndarray
    distances_m: np.ndarray

    @property
    def min_distance_m(self) -> float:
        """Smallest nearest-neighbour distance: the table's recognition margin."""
        return float(self.distance_m.min())

    @property
    def closest_pair(self) -> tuple[str, str]:
        """The two landmarks closest to each other."""
        i = int(np.argmin(self.distance_m))
        return self.symbols[i], self.nearest[i]


def table1(table=None) -> Table1:
    """Nearest neighbour and 1-norm distance of every template (the paper's Table 1).

    Parameters
    ----------
    table : ceilnav.recognition.TemplateTable, optional
        The templates; :func:`default_table` if None.

    Returns
    -------
    Table1

    Raises
    ------
    ValueError
        If the table holds fewer than two templates.

    References
    ----------
    Shih & Ku (2016), Table 1 and the distance delta of section 4.2.
    """
    table = default_table() if table is None else table
    syms, feats = _template_matrix(table)
    if len(syms) < 2:
        raise ValueError(f"Table 1 needs at least two templates, got {len(syms)}")
    flat = feats.reshape(len(syms), 8)
    d = np.abs(flat[:, None, :] - flat[None, :, :]).sum(axis=2)
    masked = d + np.diag(np.full(len(syms), np.inf))
    j = np.argmin(masked, axis=1)
    dist = masked[np.arange(len(syms)), j]
    dist.setflags(write=False)
    d.setflags(write=False)
    return Table1(syms, tuple(syms[k] for k in j), dist, d)


def format_table1(result, per_row: int = 12, scale: float = 1000.0,
                  fmt: str = "{:.1f}") -> str:
    """Table 1 as text in the paper's layout: rows of ``per_row`` landmarks.

    Parameters
    ----------
    result : Table1 or mapping of str to (str, float)
        A :class:`Table1`, or ``{landmark: (nearest, distance)}`` such as
        :data:`PAPER_TABLE1` (then use ``scale=1``).
    per_row : int
        Landmarks per row block (the paper: 12).
    scale : float
        Multiplies the distances (1000: millimetres).
    fmt : str
        Format of one distance.

    Returns
    -------
    str
        Blocks of three lines ``Landmark`` / ``NN`` / ``Distance``.
    """
    if per_row < 1:
        raise ValueError(f"per_row must be >= 1, got {per_row!r}")
    if isinstance(result, Mapping):
        syms = "".join(result)
        result = Table1(syms, tuple(v[0] for v in result.values()),
                        np.array([float(v[1]) for v in result.values()]),
                        np.full((len(syms), len(syms)), np.nan))
    lines = []
    for a in range(0, len(result.symbols), per_row):
        idx = range(a, min(a + per_row, len(result.symbols)))
        cells = [[result.symbols[i], result.nearest[i], fmt.format(result.distance_m[i] * scale)]
                 for i in idx]
        w = max(max(len(c) for c in row) for row in cells)
        for k, head in enumerate(("Landmark", "NN", "Distance")):
            lines.append(f"{head:<9}" + "".join(f" {row[k]:>{w}}" for row in cells))
        lines.append("")
    return "\n".join(lines).rstrip("\n")


