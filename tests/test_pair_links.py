"""Pair evidence of ``--roles ours`` against the jitter of HOG's boxes (``roles.ours_links``): a
passer-by walking past someone standing is not linked; a pair drifting together whose boxes
jitter is not linked either (a known limitation, kept as a strict expected failure).

Boxes are 200 px high, 70 px wide. The jitter is what HOG's boxes do on a standing person: an
offset that slides for several frames and back (first-order autoregressive, 0.8 a frame, 6 px
innovations: about 10 px spread), so a 12-frame velocity of a box that does not move reads up to
2 px a frame.
"""

from __future__ import annotations

import numpy as np
import pytest

from groupleader.core.types import Detections
from groupleader.roles.ours import OurRoles
from groupleader.roles.params import RoleParams

H, W = 200.0, 70.0


def scene(people: dict[int, tuple[float, float]], n: int, *, jitter: float, seed: int):
    """Frames 1..n of people (id -> (x on frame 0, px a frame)), feet on one line, boxes jittered."""
    rng = np.random.default_rng(seed)
    off = {i: np.zeros(2) for i in people}
    for f in range(1, n + 1):
        ids, boxes = [], []
        for i, (x0, vx) in people.items():
            off[i] = 0.8 * off[i] + rng.normal(0.0, jitter, 2)
            ids.append(i)
            boxes.append([x0 + vx * f - W / 2 + off[i][0], 440.0 - H + off[i][1], W, H])
        yield f, Detections(np.array(boxes), np.ones(len(ids)), np.array(ids), motion=np.zeros(len(ids)))


def affinity_after(people, n, *, jitter=6.0, seed=0):
    logic = OurRoles(params=RoleParams(mode="ours"))
    for f, dets in scene(people, n, jitter=jitter, seed=seed):
        logic.update(f, dets, None)
    return logic.affinity(1, 2), (1, 2) in logic.linked


@pytest.mark.xfail(strict=True, reason="co-moving is judged on the two 12-frame velocities, which HOG-like "
                   "jitter puts apart; judging it on the pair's offset over time links this pair but also "
                   "strangers side by side at a shop window, and lowered the report split (docs/notebook/"
                   "2026-12-24-multi-group-2.md)")
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_standing_pair_drifting_with_jittering_boxes_is_linked(seed):
    # Two people 60 px (0.3 heights) apart drift left together at 1 px a frame (0.005 heights,
    # above ours_min_speed: both "moving"), their boxes jittering independently. Each box's
    # 12-frame velocity is mostly jitter, their difference often beyond 0.6 of their mean speed
    # (affinity 0.47, 0.12, 0.28 on the three seeds), though their offset stays put.
    aff, linked = affinity_after({1: (300.0, -1.0), 2: (360.0, -1.0)}, 100, seed=seed)
    assert linked and aff > 0.8


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_passer_by_walking_past_a_standing_person_is_not_linked(seed):
    # Someone standing (jittering box) and a passer-by at 4 px a frame (0.02 heights, a slow
    # walk) on the same line, passing through him at frame 40: near (under 0.9 heights) for
    # about 90 frames, but their offset changes steadily by his pace, far beyond its error.
    aff, linked = affinity_after({1: (300.0, 0.0), 2: (140.0, 4.0)}, 80, seed=seed)
    assert not linked and aff < 0.1
