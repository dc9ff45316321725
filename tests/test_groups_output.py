"""groups.csv rows, and the group outlines in the annotated frame and the MCAP annotations."""

from __future__ import annotations

import numpy as np

from groupleader.core.types import Detections, Frame, FrameResult
from groupleader.io.outputs import RunWriter
from groupleader.render.annotate import draw
from groupleader.render.group_shapes import group_colour, group_outlines


def _result(group_ids):
    img = np.full((120, 200, 3), 60, np.uint8)
    dets = Detections(np.array([[20, 20, 20, 40], [50, 20, 20, 40], [140, 20, 20, 40]]),
                      track_ids=np.array([5, 3, 9]), roles=np.array(["member", "leader", "non-member"], object),
                      group_ids=np.array(group_ids))
    return FrameResult(Frame(4, 0, img), None, dets)


def test_groups_csv_rows_sorted_by_group_then_track(tmp_path):
    writer = RunWriter(tmp_path, meta={})
    writer.write(_result([2, 2, -1]))
    writer.close()
    assert (tmp_path / "groups.csv").read_text() == "frame,group_id,track_id,role\n4,2,3,leader\n4,2,5,member\n"


def test_outline_hull_and_colour_in_frame():
    (gid, hull), = group_outlines(_result([2, 2, -1]).detections, margin=5)
    assert gid == 2
    # hull of the two grown boxes: x 15..75, y 15..65
    np.testing.assert_allclose([hull[:, 0].min(), hull[:, 0].max(), hull[:, 1].min(), hull[:, 1].max()],
                               [15, 75, 15, 65])
    colour = np.array(group_colour(2))
    with_group = (draw(_result([2, 2, -1]), legend=False) == colour).all(axis=2).sum()
    without = (draw(_result([-1, -1, -1]), legend=False) == colour).all(axis=2).sum()
    assert with_group > 100 and without == 0


def test_mcap_annotations_have_one_outline_per_group(tmp_path):
    from groupleader.io.mcap_write import McapResultWriter

    with McapResultWriter(tmp_path / "a.mcap", write_images=False) as writer:
        none = len(writer.annotations(_result([-1, -1, -1])).points)
        two = len(writer.annotations(_result([1, 1, 4])).points)
    assert two == none + 2


def test_group_colours_are_none_of_the_other_marks():
    from groupleader.render.annotate import (
        HISTORY_COLOUR,
        MOTION_COLOUR,
        ROLE_COLOURS,
        TRACKER_COLOUR,
        UNDECIDED_COLOUR,
    )
    from groupleader.render.group_shapes import GROUP_PALETTE

    others = [*ROLE_COLOURS.values(), UNDECIDED_COLOUR, MOTION_COLOUR, HISTORY_COLOUR, TRACKER_COLOUR]
    for colour in GROUP_PALETTE:
        # at least 80 of 255 apart, channel for channel, from every other mark
        assert min(max(abs(a - b) for a, b in zip(colour, other)) for other in others) >= 80, colour
