"""The shipped default template table: ``ceilnav/data/default_table.json``.

:func:`ceilnav.recognition.default_table` builds the table of the package's 36
cards by the paper's procedure (section 3: each card rendered with the robot
under it, aligned with the world x-axis, and observed), which takes most of a
second. For the paper's camera that table is computed once and stored here, with
a digest of everything it was made from: the card design, the camera geometry
(:class:`~ceilnav.robot.RobotParams`), the scene colours, the vision thresholds
and the stroke font. A table is loaded only when the digest of the requested
inputs equals the stored one; any other inputs are computed afresh.
``tests/test_recognition.py`` checks that the stored table equals the recomputed
one; ``python -m ceilnav.cli.template_table`` writes it again after a change to
the cards, the camera or the vision.

References
----------
.. [1] Shih & Ku (2016), section 3 (the landmark feature template table).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from .robot import RobotParams

__all__ = ["DEFAULT_TABLE_PATH", "aligned_frames", "table_digest", "load_templates",
           "dump_templates"]

#: Where the shipped table lives.
DEFAULT_TABLE_PATH = Path(__file__).resolve().parent / "data" / "default_table.json"
_FORMAT = 1


def aligned_frames(params: RobotParams) -> dict[str, np.ndarray]:
    """The template frames of the default cards by the paper's procedure (section 3).

    One frame per symbol, the robot at the world origin directly under the card
    and aligned with it (both at heading 0).
    """
    from .camera import CeilingCamera
    from .landmarks import DEFAULT_DESIGN, Landmark

    return {s: CeilingCamera([Landmark(s, 0.0, 0.0, 0.0, design=DEFAULT_DESIGN)], params
                             ).capture(np.zeros(3)) for s in DEFAULT_DESIGN.symbols}


def table_digest(params: RobotParams) -> str | None:
    """SHA-256 (hex) of the inputs of the default table for camera ``params``.

    The inputs are the default card design and stroke font (their digest,
    :func:`ceilnav.landmarks._raster.design_digest`), ``params``, the default
    scene colours and vision thresholds and the format version. None if the
    default design draws its glyphs with a custom function (then nothing can
    be shipped for it).
    """
    from .camera import SceneColours
    from .landmarks import DEFAULT_DESIGN, design_digest
    from .vision import VisionParams

    cards = design_digest(DEFAULT_DESIGN)
    if cards is None:
        return None
    inputs = {
        "format": _FORMAT,
        "cards": cards,
        "robot": dataclasses.asdict(params),
        "colours": dataclasses.asdict(SceneColours()),
        "vision": dataclasses.asdict(VisionParams()),
    }
    text = json.dumps(inputs, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def load_templates(params: RobotParams, path: Path | str = DEFAULT_TABLE_PATH
                   ) -> list[dict] | None:
    """The stored templates for camera ``params``, or None if none are stored for them.

    Returns
    -------
    list of dict or None
        One dict per template with the fields of :class:`ceilnav.recognition.Template`
        (``points`` a (4, 2) and ``mass_fractions`` a (4,) float array, or None);
        None when the file is missing or was made for other inputs.
    """
    path = Path(path)
    digest = table_digest(params)
    if digest is None or not path.is_file():
        return None
    data = json.loads(path.read_text())
    if data.get("format") != _FORMAT or data.get("digest") != digest:
        return None
    out = []
    for t in data["templates"]:
        masses = t["mass_fractions"]
        out.append({
            "symbol": t["symbol"],
            "points": np.array(t["points"], dtype=float).reshape(4, 2),
            "phi_rad": float(t["phi_rad"]),
            "fb_m": float(t["fb_m"]),
            "mass_fractions": None if masses is None else np.array(masses, dtype=float),
        })
    return out


def dump_templates(templates, params: RobotParams, path: Path | str = DEFAULT_TABLE_PATH
                   ) -> Path:
    """Write templates (objects with the fields of ``Template``) for camera ``params``.

    Floats are written with Python's shortest round-trip repr, so loading gives
    back the same numbers exactly.

    Raises
    ------
    ValueError
        If no table can be shipped for these inputs (see :func:`table_digest`).
    """
    digest = table_digest(params)
    if digest is None:
        raise ValueError("the default design has a custom glyph_mask: no table can be shipped")
    path = Path(path)
    rows = [
        {
            "symbol": t.symbol,
            "points": np.asarray(t.points, dtype=float).reshape(8).tolist(),
            "phi_rad": float(t.phi_rad),
            "fb_m": float(t.fb_m),
            "mass_fractions": None if t.mass_fractions is None
            else np.asarray(t.mass_fractions, dtype=float).tolist(),
        }
        for t in templates
    ]
    data = {"format": _FORMAT, "digest": digest,
            "made_for": {"robot": dataclasses.asdict(params)}, "templates": rows}
    head = json.dumps({k: v for k, v in data.items() if k != "templates"}, indent=1)[:-2]
    body = ",\n".join("  " + json.dumps(r) for r in rows)  # one template a line
    path.write_text(f'{head},\n "templates": [\n{body}\n ]\n}}\n')
    return path
