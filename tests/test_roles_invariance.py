"""Nothing that changes nobody's role may change a role: a left-right mirror of the scene, or the
order in which a frame's boxes come, gives every box the same role (person tracker + ``ours``).

The boxes are a synthetic scene's ground truth (its first 60 frames) with seeded jitter, so
that ties and thresholds are met as HOG's boxes meet them. Each frame's boxes come sorted by x
(left to right, as a scanning detector lists them), so the mirror also reverses their order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from groupleader.core.types import Detections
from groupleader.pipeline.tracks import Trajectories, motion_shares
from groupleader.roles.ours import OurRoles
from groupleader.roles.params import RoleParams
from groupleader.track.tracking import PersonTracker

SYNTH = Path(__file__).resolve().parents[1] / "datasets" / "synthetic"
WIDTH = 640  # the synthetic scenes' frame width (groupleader.synth)
FRAMES = 60


def scene_boxes(scene: str, *, seed: int = 0) -> pd.DataFrame:
    """frame, id, x, y, w, h, score of the scene's visible people, jittered by ~1-2 px."""
    gt = pd.read_csv(SYNTH / scene / "gt.csv")
    gt = gt[(gt.frame <= FRAMES) & (gt.visibility > 0.3)].reset_index(drop=True)
    rng = np.random.default_rng(seed)
    for col in ("x", "y", "w", "h"):
        gt[col] = gt[col].astype(float) + rng.normal(0.0, 1.5, len(gt))
    gt["score"] = rng.uniform(0.5, 3.0, len(gt))
    return gt[["frame", "id", "x", "y", "w", "h", "score"]]


def mirrored(boxes: pd.DataFrame) -> pd.DataFrame:
    out = boxes.copy()
    out["x"] = WIDTH - out["x"] - out["w"]
    return out


def roles_per_box(boxes: pd.DataFrame, *, order: str = "x", seed: int = 0, mirror: bool = False) -> dict:
    """(frame, rounded box in the original's coordinates) -> role, after tracker and ``ours``.

    order: "x" (each frame's boxes left to right) or "shuffle" (seeded random order)."""
    rng = np.random.default_rng(seed)
    traj = Trajectories(boxes.frame.to_numpy(int), boxes.id.to_numpy(int), boxes[["x", "y", "w", "h"]].to_numpy(float),
                        "mot", "px")
    shares = motion_shares(traj)
    tracker = PersonTracker()
    logic = OurRoles(params=RoleParams(mode="ours"))
    out: dict = {}

    def keep(released) -> None:
        for frame, dets in released:
            for box, role in zip(dets.xywh, dets.roles):
                x = WIDTH - box[0] - box[2] if mirror else box[0]
                out[(frame, round(float(x), 3), round(float(box[1]), 3))] = str(role)

    for frame in range(1, FRAMES + 1):
        rows = np.flatnonzero(traj.frame == frame)
        rows = rows[np.argsort(traj.xywh[rows, 0], kind="stable")] if order == "x" else rng.permutation(rows)
        dets = Detections(traj.xywh[rows], boxes.score.to_numpy(float)[rows], motion=shares[rows])
        tracked = tracker.update(dets, frame)
        keep(logic.update(frame, tracked, None))
    keep(logic.flush())
    return out


def _agree(a: dict, b: dict) -> tuple[int, list]:
    assert a.keys() == b.keys()  # every box reaches the role logic in both
    return len(a), [k for k in a if a[k] != b[k]]


@pytest.mark.parametrize("scene", ["transitory", "stationary-hard", "all-move"])
def test_mirror_gives_the_same_roles(scene):
    boxes = scene_boxes(scene)
    a = roles_per_box(boxes)
    b = roles_per_box(mirrored(boxes), mirror=True)
    n, differ = _agree(a, b)
    assert n > 100
    assert {r for r in a.values()} - {"unassigned"}, "the scene must give roles in 60 frames"
    assert differ == []


def _paired(a: dict, b: dict, tol: float = 12.0) -> tuple[int, list]:
    """Boxes of two runs paired per frame by the nearest corner (Hungarian, within ``tol`` px)."""
    from scipy.optimize import linear_sum_assignment

    fa: dict = {}
    fb: dict = {}
    for (f, x, y), r in a.items():
        fa.setdefault(f, []).append((x, y, r))
    for (f, x, y), r in b.items():
        fb.setdefault(f, []).append((x, y, r))
    n, differ = 0, []
    for f, boxes in fa.items():
        other = fb.get(f, [])
        if not other:
            continue
        cost = np.array([[abs(p[0] - q[0]) + abs(p[1] - q[1]) for q in other] for p in boxes])
        for i, j in zip(*linear_sum_assignment(cost)):
            if cost[i, j] < tol:
                n += 1
                if boxes[i][2] != other[j][2]:
                    differ.append((f, boxes[i][2], other[j][2]))
    return n, differ


@pytest.mark.parametrize("scene", ["all-move", "stationary-soft", "false-positive"])
def test_mirror_with_its_own_box_noise_gives_the_same_roles(scene):
    # HOG on mirrored pixels does not find the mirrored boxes, but boxes a few pixels off (median
    # IoU 0.93 on the real sequences): the mirror here has jitter of its own, not the original's
    # mirrored. (On transitory and stationary-hard one person's role already changes with the
    # jitter's seed alone, mirror or not: docs/notebook/2026-12-24-mirror-2.md.)
    a = roles_per_box(scene_boxes(scene, seed=0))
    b = roles_per_box(mirrored(scene_boxes(scene, seed=1)), mirror=True)
    n, differ = _paired(a, b)
    assert n > 200
    assert differ == []


@pytest.mark.parametrize("scene", ["transitory", "stationary-hard", "all-move"])
def test_box_order_within_a_frame_changes_no_role(scene):
    boxes = scene_boxes(scene, seed=3)
    a = roles_per_box(boxes)
    for seed in (1, 2):
        n, differ = _agree(a, roles_per_box(boxes, order="shuffle", seed=seed))
        assert differ == []


def test_role_logic_alone_ignores_box_order_with_given_ids():
    """``analyze-tracks``' path: ids given, no tracker; a frame's boxes in any order."""
    boxes = scene_boxes("transitory", seed=5)
    traj = Trajectories(boxes.frame.to_numpy(int), boxes.id.to_numpy(int), boxes[["x", "y", "w", "h"]].to_numpy(float),
                        "mot", "px")
    shares = motion_shares(traj)

    def run(seed: int | None) -> dict:
        rng = np.random.default_rng(seed)
        logic = OurRoles(params=RoleParams(mode="ours"))
        out = {}
        released = []
        for frame in range(1, FRAMES + 1):
            rows = np.flatnonzero(traj.frame == frame)
            rows = rows if seed is None else rng.permutation(rows)
            released += logic.update(frame, Detections(traj.xywh[rows], np.ones(len(rows)), traj.ids[rows],
                                                       motion=shares[rows]), None)
        for frame, dets in released + logic.flush():
            out.update({(frame, int(t)): str(r) for t, r in zip(dets.track_ids, dets.roles)})
        return out

    a = run(None)
    assert {"leader", "member"} <= set(a.values())
    for seed in (1, 2, 3):
        b = run(seed)
        assert a == b
