"""The card design is pinned: the same rasters and feature points with every OpenCV.

The glyphs come from ``ceilnav/data/stroke_font.json`` and the package's own
rasteriser (numpy only); .ci/run runs this module under the lowest OpenCV that
environment.txt allows as well as the installed one. Fast, no camera.
"""

import hashlib
import json
import re
from dataclasses import replace

import numpy as np
import pytest

from ceilnav.landmarks import DEFAULT_DESIGN, LABEL_BLUE, SYMBOLS, CardDesign, design_separation
from ceilnav.landmarks import _raster as landmark_raster
from ceilnav.landmarks import design as landmark_design
from ceilnav.strokefont import (
    FONT_PATH,
    STROKE_FONTS,
    FontError,
    load_stroke_font,
    stroke_mask,
)

#: sha256 of the 0.25 mm label rasters of the 36 default cards (symbol, shape, bytes).
FINE_DIGEST = "8a761b1a20304a2b8caba8281ffc0ec286ec251a203e8099f88712b8c1b8e756"

#: Feature points F1, B1, F2, B2 (u, v in the landmark frame, mm) of the default design.
FEATURES_MM = {
    "0": (17.46, 9.49, 51.92, 9.83, -40.02, -4.65, -37.27, -18.63),
    "1": (16.34, 35.09, 54.62, 8.06, -42.33, -16.40, -35.38, -15.35),
    "2": (23.42, 21.66, 54.63, 9.34, -49.41, -13.33, -35.07, -16.07),
    "3": (22.32, 25.82, 54.65, 9.33, -42.66, -16.00, -39.28, -14.45),
    "4": (18.64, 19.65, 52.63, 10.10, -33.55, -7.34, -40.21, -18.08),
    "5": (17.14, 23.94, 48.79, 6.00, -31.68, -7.98, -39.18, -12.01),
    "6": (16.34, 20.09, 55.30, 9.34, -37.31, -5.87, -37.43, -19.41),
    "7": (15.66, 16.92, 46.71, 0.25, -27.00, -9.91, -38.36, -0.36),
    "8": (19.34, 22.76, 51.41, 8.80, -36.08, -8.47, -38.91, -17.38),
    "9": (17.66, 11.90, 47.79, 3.32, -31.71, -5.88, -37.62, -5.43),
    "A": (15.03, 24.65, 53.92, 9.26, -36.04, -8.88, -38.45, -17.98),
    "B": (18.67, 20.71, 50.23, 6.76, -38.36, -7.31, -36.54, -15.17),
    "C": (24.97, 22.33, 49.66, 6.47, -39.23, -8.44, -35.39, -13.15),
    "D": (18.21, 7.91, 50.81, 7.00, -44.94, -4.02, -32.70, -14.54),
    "E": (23.60, 30.54, 49.57, 4.10, -39.74, -8.67, -32.32, -9.98),
    "F": (17.00, 21.84, 50.39, -0.69, -35.83, -6.38, -29.68, 1.40),
    "G": (12.36, 5.66, 51.77, 9.34, -33.33, -1.97, -38.57, -18.58),
    "H": (23.89, -4.14, 49.73, 10.12, -34.95, 1.44, -39.09, -19.87),
    "I": (19.78, 38.36, 51.25, 7.01, -42.96, -23.44, -36.29, -12.11),
    "J": (32.64, 10.03, 56.30, 8.56, -50.77, -6.60, -39.51, -12.67),
    "K": (26.48, 19.88, 48.75, 5.36, -34.43, -4.01, -35.88, -13.12),
    "L": (10.41, 56.48, 55.35, 5.50, -40.35, -10.05, -31.30, -15.53),
    "M": (22.10, -7.84, 49.92, 10.92, -35.54, 2.76, -39.56, -22.35),
    "N": (25.85, -3.46, 49.77, 10.68, -33.02, 0.89, -41.16, -23.04),
    "O": (14.71, 1.02, 51.58, 10.02, -37.32, -0.53, -37.66, -17.85),
    "P": (17.51, 10.10, 49.60, 0.07, -37.42, -4.44, -31.53, -0.12),
    "Q": (15.43, 5.92, 53.55, 11.17, -35.34, -2.62, -39.72, -19.67),
    "R": (18.02, 17.54, 48.95, 3.58, -35.34, -6.10, -35.53, -7.48),
    "S": (24.21, 34.89, 50.88, 7.45, -35.92, -9.27, -37.77, -16.49),
    "T": (17.43, 36.63, 46.18, -0.99, -19.57, -7.25, -38.58, 1.57),
    "U": (24.99, 5.99, 53.15, 10.60, -41.91, -2.49, -36.34, -20.11),
    "V": (26.87, 4.95, 48.07, 7.97, -32.31, -1.60, -39.02, -15.00),
    "W": (17.85, 4.33, 49.29, 8.96, -30.98, -1.31, -41.56, -18.46),
    "X": (26.20, 15.08, 49.89, 9.15, -32.21, -4.03, -40.02, -18.27),
    "Y": (22.77, 15.97, 46.69, 1.62, -27.33, -5.39, -37.10, -2.62),
    "Z": (24.52, 29.98, 51.67, 7.33, -50.04, -19.63, -34.08, -12.86),
}


def _digest(design):
    h = hashlib.sha256()
    for s in SYMBOLS:
        lab = design.render_labels(s, 4000.0)
        h.update(s.encode())
        h.update(np.asarray(lab.shape, np.int64).tobytes())
        h.update(np.ascontiguousarray(lab).tobytes())
    return h.hexdigest()


def test_fine_rasters_pinned():
    assert _digest(DEFAULT_DESIGN) == FINE_DIGEST


def test_feature_points_pinned():
    assert set(FEATURES_MM) == set(SYMBOLS)
    for s in SYMBOLS:
        got = DEFAULT_DESIGN.feature_points(s).ravel() * 1000
        np.testing.assert_allclose(got, FEATURES_MM[s], atol=0.0051, rtol=0, err_msg=s)


class _NoCv2:
    def __getattr__(self, name):
        raise AssertionError(f"the card design called cv2.{name}")


def test_design_does_not_use_opencv(monkeypatch):
    # a design not yet in the caches, with cv2 taken away from the module
    design = replace(DEFAULT_DESIGN, stroke_m=DEFAULT_DESIGN.stroke_m + 1e-4)
    for module in (landmark_design, landmark_raster):  # every module of the package using cv2
        monkeypatch.setattr(module, "cv2", _NoCv2())
    lab = design.render_labels("Q", 4000.0)
    assert (lab == LABEL_BLUE).sum() > 0
    design.centres("Q")
    design.feature_points("Q")
    sep = design_separation(design, symbols="08BQ")
    assert sep["min_nn_m"] > 0
    assert len(design.glyph_polylines("Q")) == 2


def test_stroke_font_file():
    font = load_stroke_font()
    assert set(font.glyphs) == set(SYMBOLS)
    assert font.cap_height == 100 and font.decimals == 2
    header = json.loads(FONT_PATH.read_text())
    assert header["format"] == "ceilnav-stroke-font"
    assert "designed for the ceilnav" in header["description"]
    for s, lines in font.glyphs.items():
        pts = np.concatenate(lines)
        assert pts[:, 1].max() == pytest.approx(font.cap_height, abs=0.5), s  # caps are caps
        assert font.advance[s] > 0
    assert {"sans", "sans_condensed", "sans_wide"} <= set(STROKE_FONTS)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not a JSON font file"),
        ('{"format": "other"}', "format"),
        ('{"format": "ceilnav-stroke-font", "version": 1, "name": "x", "cap_height": 0,'
         ' "decimals": 2, "glyphs": {}}', "cap_height"),
        ('{"format": "ceilnav-stroke-font", "version": 1, "name": "x", "cap_height": 100,'
         ' "decimals": 2, "glyphs": {"A": {"advance": 5, "paths": []}}}', "glyph 'A' paths"),
        ('{"format": "ceilnav-stroke-font", "version": 1, "name": "x", "cap_height": 100,'
         ' "decimals": 2, "glyphs": {"A": {"advance": 5, "paths": [[[1, 2, 3]]]}}}',
         "glyph 'A' path 0 point 0"),
        ('{"format": "ceilnav-stroke-font", "version": 1, "name": "x", "cap_height": 100,'
         ' "decimals": 1, "glyphs": {"A": {"advance": 5, "paths": [[[1.25, 2]]]}}}',
         "<= 1 decimals"),
    ],
)
def test_font_loader_says_what_is_wrong(tmp_path, text, message):
    path = tmp_path / "font.json"
    path.write_text(text)
    with pytest.raises(FontError, match=re.escape(message)):
        load_stroke_font(path)
    with pytest.raises(FontError, match="cannot read"):
        load_stroke_font(tmp_path / "missing.json")


def test_capsule_raster_is_exact_and_symmetric():
    # one horizontal capsule: radius 10 px, 40 px long, centred in a 60 x 100 raster
    m = stroke_mask([[(30.0, 30.0), (70.0, 30.0)]], 10.0, (60, 100))
    area = np.pi * 100 + 2 * 10 * 40
    assert abs(m.sum() - area) < 0.02 * area
    np.testing.assert_array_equal(m, m[::-1])      # symmetric about its axis
    np.testing.assert_array_equal(m, m[:, ::-1])   # and about its middle
    assert m[30, 20] and m[30, 79] and not m[30, 19] and not m[30, 80]  # caps end at r
    # a one-point polyline is a dot; an empty or non-finite path is an error
    assert stroke_mask([[(5.0, 5.0)]], 2.0, (10, 10)).sum() == 12
    with pytest.raises(ValueError, match="finite"):
        stroke_mask([[(np.nan, 1.0), (2.0, 2.0)]], 1.0, (5, 5))
    with pytest.raises(ValueError, match="radius_px"):
        stroke_mask([[(1.0, 1.0)]], 0.0, (5, 5))


def test_unknown_font_is_refused():
    with pytest.raises(ValueError, match="sans"):
        CardDesign(font="plain")
