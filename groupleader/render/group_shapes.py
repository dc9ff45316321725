"""Outlines of the groups on one frame, shared by the annotated video and the MCAP annotations.

A group is drawn as the convex hull of its members' box corners, grown by a few pixels so it
clears the boxes, in a colour that depends only on the group id (the same group keeps its colour
across frames and in both outputs).
"""

from __future__ import annotations

import cv2
import numpy as np

from groupleader.core.types import Detections

#: BGR: magenta, teal, pink, olive, brown, azure; apart from every other mark of the annotated
#: frames (role blue, green, red, orange and grey, the cyan tracker box, the yellow motion box
#: and the purple history), so an outline is never read as one of them.
GROUP_PALETTE = ((255, 0, 255), (128, 128, 0), (180, 105, 255), (0, 128, 128), (19, 69, 139), (255, 128, 0))


def group_colour(group_id: int) -> tuple[int, int, int]:
    """BGR colour of a group id (stable across frames)."""
    return GROUP_PALETTE[int(group_id) % len(GROUP_PALETTE)]


def group_outlines(detections: Detections, *, margin: float = 6.0) -> list[tuple[int, np.ndarray]]:
    """``(group_id, (K, 2) float hull points)`` per group present, sorted by group id.

    The hull is that of every member's four box corners pushed ``margin`` px outwards from the
    box centre; a one-box group gives that box's grown rectangle.
    """
    out = []
    for gid in sorted({int(g) for g in detections.group_ids if g >= 0}):
        boxes = detections.xywh[detections.group_ids == gid]
        x, y, w, h = (boxes[:, k] for k in range(4))
        corners = np.concatenate([np.stack([x - margin, y - margin], 1), np.stack([x + w + margin, y - margin], 1),
                                  np.stack([x + w + margin, y + h + margin], 1),
                                  np.stack([x - margin, y + h + margin], 1)])
        hull = cv2.convexHull(corners.astype(np.float32)).reshape(-1, 2).astype(float)
        out.append((gid, hull))
    return out
