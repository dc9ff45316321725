"""Values passed between pipeline stages.

Contracts (see DESIGN): frames are numbered from 1, as in MOT ``gt.txt``; boxes are
``x, y, w, h`` in pixels with the top-left corner at ``(x, y)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Role names every stage and output uses.
LEADER = "leader"
MEMBER = "member"
NON_MEMBER = "non-member"
POTENTIAL_MEMBER = "potential-member"
UNASSIGNED = "unassigned"
ROLES = (LEADER, MEMBER, NON_MEMBER, POTENTIAL_MEMBER, UNASSIGNED)
#: Where the leader's box came from (``LeaderState.source``, leader.csv's ``source`` column), and
#: the sources that have no box.
LEADER_SOURCES = ("tracker", "detection", "lost", "none")
BOXLESS_SOURCES = ("lost", "none")
#: The roles an evaluation scores (the undecided ones count as non-member predictions there).
FINAL_ROLES = (LEADER, MEMBER, NON_MEMBER)


@dataclass(frozen=True)
class Frame:
    """One decoded frame.

    index: 1-based frame number. time_ns: presentation/log time in nanoseconds.
    image: (H, W, 3) uint8 BGR.
    """

    index: int
    time_ns: int
    image: np.ndarray

    def __post_init__(self) -> None:
        if self.index < 1:
            raise ValueError(f"frame index must be >= 1, got {self.index}")
        if self.image.ndim != 3 or self.image.shape[2] != 3 or self.image.dtype != np.uint8:
            raise ValueError(f"frame image must be (H, W, 3) uint8, got {self.image.shape} {self.image.dtype}")


@dataclass(frozen=True)
class MotionBox:
    """Bounding rectangle of the changed pixels (paper 4.1, the yellow box)."""

    x: int
    y: int
    w: int
    h: int

    def as_xywh(self) -> np.ndarray:
        return np.array([self.x, self.y, self.w, self.h], dtype=float)


def _column(values, n: int, dtype, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=dtype)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


@dataclass
class Detections:
    """People boxes of one frame, struct of arrays.

    xywh: (N, 4) float boxes. scores: (N,) detector scores. track_ids: (N,) int, -1 before
    matching. roles: (N,) str role names from :data:`ROLES`. tags: (N,) str, the paper's tag
    type (``permanent`` / ``transient`` / ``""``). motion: (N,) float, the share of the box's
    pixels the three-frame difference marked as changed on that frame (0 when unknown).
    group_ids: (N,) int, the group the role logic put the person in on that frame (persistent
    across frames), -1 for nobody's group. group_roles: (N,) str, the person's role inside that
    group (``leader`` / ``member``) where it differs from ``roles`` (a second group, whose people
    are non-members of the group the paper's roles are about), else "".
    """

    xywh: np.ndarray
    scores: np.ndarray = None  # type: ignore[assignment]
    track_ids: np.ndarray = None  # type: ignore[assignment]
    roles: np.ndarray = None  # type: ignore[assignment]
    tags: np.ndarray = None  # type: ignore[assignment]
    motion: np.ndarray = None  # type: ignore[assignment]
    group_ids: np.ndarray = None  # type: ignore[assignment]
    group_roles: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        xywh = np.asarray(self.xywh, dtype=float)
        if xywh.size == 0:
            xywh = xywh.reshape(0, 4)
        if xywh.ndim != 2 or xywh.shape[1] != 4:
            raise ValueError(f"xywh must have shape (N, 4), got {xywh.shape}")
        n = len(xywh)
        self.xywh = xywh
        self.scores = _column(np.zeros(n) if self.scores is None else self.scores, n, float, "scores")
        self.track_ids = _column(np.full(n, -1) if self.track_ids is None else self.track_ids, n, int, "track_ids")
        self.roles = _column(np.full(n, UNASSIGNED) if self.roles is None else self.roles, n, object, "roles")
        self.tags = _column(np.full(n, "") if self.tags is None else self.tags, n, object, "tags")
        self.motion = _column(np.zeros(n) if self.motion is None else self.motion, n, float, "motion")
        self.group_ids = _column(np.full(n, -1) if self.group_ids is None else self.group_ids, n, int, "group_ids")
        self.group_roles = _column(np.full(n, "") if self.group_roles is None else self.group_roles, n, object,
                                   "group_roles")
        bad = set(self.roles.tolist()) - set(ROLES)
        if bad:
            raise ValueError(f"unknown roles {sorted(bad)}; expected one of {ROLES}")

    def __len__(self) -> int:
        return len(self.xywh)

    @classmethod
    def empty(cls) -> Detections:
        return cls(np.zeros((0, 4)))

    def __getitem__(self, index) -> Detections:
        """Select rows by integer array, slice or boolean mask."""
        return Detections(self.xywh[index], self.scores[index], self.track_ids[index], self.roles[index],
                          self.tags[index], self.motion[index], self.group_ids[index],
                          self.group_roles[index])

    @property
    def centers(self) -> np.ndarray:
        """(N, 2) box centres."""
        return self.xywh[:, :2] + self.xywh[:, 2:] / 2.0


@dataclass(frozen=True)
class LeaderState:
    """The leader tracker's output on one frame (paper 5).

    source: where the box came from: ``tracker`` (the DSST), ``detection`` (the leader's person
    box, on a frame the tracker was (re-)initialised from it), ``lost`` (the role logic has a
    leader but the track failed its checks: no box) or ``none`` (the role logic has no leader: no
    box). box: (x, y, w, h), None on ``lost`` / ``none``. psr: peak-to-sidelobe ratio of the
    translation response (None without a box). lost: ``source == "lost"``. track_id: the
    leader's person track (None when unknown). heading: (dx, dy) averaged Farnebäck flow in
    px/frame, reported only for a box on a person (None otherwise or before the first
    interval); magnitude its length.
    """

    box: tuple[float, float, float, float] | None
    psr: float | None
    lost: bool
    heading: tuple[float, float] | None = None
    magnitude: float | None = None
    source: str = "tracker"
    track_id: int | None = None

    def __post_init__(self) -> None:
        if self.source not in LEADER_SOURCES:
            raise ValueError(f"unknown leader source {self.source!r}; expected tracker, detection, lost or none")
        if (self.box is None) != (self.source in BOXLESS_SOURCES):
            raise ValueError(f"leader source {self.source!r} with box {self.box}: tracker and detection "
                             "have a box, lost and none have none")


@dataclass
class FrameResult:
    """Everything the pipeline knows about one frame; writers consume these as they come."""

    frame: Frame
    motion: MotionBox | None
    detections: Detections
    history: list[tuple[float, float, float, float]] = field(default_factory=list)
    leader: LeaderState | None = None
    #: The camera's estimated motion from the frame before (``motion.compensate``): (used, scale,
    #: rotation_deg, tx, ty, inliers) with used 1 when it was compensated; None when not estimated.
    camera: tuple[int, float, float, float, float, int] | None = None
    #: The crops HOG scanned on this keyframe (``pipeline.detect_regions = people``): (x0, y0, x1,
    #: y1) pixels, exclusive ends; () on a keyframe scanned whole; None on other frames.
    regions: tuple[tuple[int, int, int, int], ...] | None = None
