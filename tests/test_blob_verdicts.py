"""Blob analysis's verdicts: the reasons the pipeline figure writes beside each blob."""

import numpy as np
import pytest

from ceilnav.camera import CeilingCamera, Disc, Stripe
from ceilnav.experiments.invariance import demo_frame
from ceilnav.landmarks import Landmark
from ceilnav.vision import BlobVerdict, blob_verdicts, observe, stages

YELLOW = (40.0, 200.0, 230.0)
BLUE = (170.0, 90.0, 30.0)


def test_verdicts_of_the_demo_frame_match_observe():
    frame = demo_frame(seed=0)
    verdicts = blob_verdicts(frame)
    cards = [v for v in verdicts if not v.rejected]
    obs = observe(frame)
    # the same card candidates as observe, with the same boxes and completeness
    assert sorted(v.box_px for v in cards) == sorted(tuple(o.box_px) for o in obs)
    assert sorted(v.verdict == "card" for v in cards) == sorted(o.complete for o in obs)
    # the poster, the lamp and the cable are rejected, each with a reason
    rejected = [v for v in verdicts if v.rejected]
    assert len(rejected) == 3
    assert {v.verdict for v in rejected} <= {"area", "one colour", "blue fraction", "blue on rim"}


def test_each_reason_is_given_for_its_blob():
    cam = CeilingCamera(
        [Landmark("4", 0.0, 0.0, 0.5)],
        distractors=[Disc(0.3, 0.15, 0.05, YELLOW), Stripe(-0.4, -0.2, -0.1, -0.2, 0.01, BLUE)],
    )
    verdicts = blob_verdicts(cam.capture((0.0, 0.0, 0.0)))
    by_reason = {v.verdict for v in verdicts}
    assert "card" in by_reason and "one colour" in by_reason
    for v in verdicts:
        c0, r0, c1, r1 = v.box_px
        assert 0 <= c0 < c1 <= 800 and 0 <= r0 < r1 <= 480
        assert isinstance(v, BlobVerdict) and v.rejected == (v.verdict not in ("card",
                                                                               "incomplete"))


def test_stages_can_leave_captions_to_the_figure():
    frame = demo_frame(seed=0)
    with_text, without = stages(frame)["blobs"], stages(frame, captions=False)["blobs"]
    # the boxes are drawn either way; only the text differs
    diff = np.any(with_text != without, axis=2)
    assert diff.any()
    rows = np.nonzero(diff.any(axis=1))[0]
    rejected = [v for v in blob_verdicts(frame) if v.rejected]
    # every differing pixel lies in the caption strip just above a rejected box
    assert all(any(v.box_px[1] - 20 <= r <= v.box_px[1] for v in rejected) or r <= 16
               for r in rows)


def test_verdicts_reject_a_bad_frame():
    with pytest.raises(ValueError):
        blob_verdicts(np.zeros((10, 10, 3), np.uint8))
