"""Leader tracker and direction estimator (paper 5): DSST on the leader plus Farnebäck heading,
checked every frame against the evidence the pipeline has.

Paper 5.1: the tracker is initialised from the leader's box on the first frame the leader role is
assigned and then predicts the box on every following frame. A correlation filter alone does not
know when it has left its target: it adapts to whatever its box holds, and its confidence (PSR)
stays high on a textured static background. So every frame the tracked box is checked
(:class:`TrackCheck`, parameters :class:`groupleader.track.params.LeaderCheckParams`) against

- the leader's own person track (the ``track_id`` the matcher gave the leader's box): seen on
  ``elsewhere_frames`` consecutive frames away from the tracked box, the tracker is wrong;
- the frame's person boxes: none covering the tracked box for ``uncovered_frames`` frames, or
  ``still_frames`` frames while the motion mask (paper 4.1) shows no change inside it either
  (a box resting on background);
- the frame itself: more than ``outside_share`` of the box beyond its edge (the leader left the
  view);
- the PSR itself, below ``DSSTParams.psr_threshold`` (for ``psr_disputed_frames`` frames when
  the only leader box to re-acquire from is of an id seen sliding onto a neighbour: a passer-by
  occluding the leader dips the PSR for a frame or two).

Nearest-box matching hands a missed person's id to whoever is nearest, so the leader's track is
evidence only while it stays on the leader: an id whose box jumps (``jump_heights``) or that is
seen away from the tracked box while looking less like the leader did on the first frame than
the tracked box does (``DSSTTracker.similarity``, ``appearance_ratio``) stops counting, and a
tracked box that then sits on that id's new owner is lost (``"other"``). (The jump test is
for nearest-box matching only: the Kalman person tracker's ids jump when it re-identifies the
same person.) A box no person box covers counts against the track only while its own cells look
unlike the leader as first seen (``DSSTTracker.likeness``): a person HOG misses still looks
like one. A person box at the tracked box's shoulder (``beside_heights``) keeps it from
counting as resting on the background, and the leader's own track seen there is not "elsewhere":
a leader HOG misses stands beside the others of his group, and a missed leader's id goes to the
neighbour at his shoulder. The person tracker hands a slid id back when it re-identifies its
owner, so with it an id seen on the tracked box is the leader's again.

Any of these marks the track *lost*: no box and no heading are reported, and the DSST stops.
It is re-acquired from the leader's person box (role ``leader`` on a frame), which re-initialises
the filter (with ``follow_role_box`` off, not when that box's id slid onto someone else; then
the person box near where the track was lost that looks most like the leader did on his first
frame may re-initialise it, ``recover_similarity``). A leader box of another track id
that does not overlap the tracked one (a new leader, or the tracker drifted) re-initialises at
once; one of the same track only after ``DSSTParams.reinit_frames`` frames of disagreement (0,
the default: never, as the paper's 5.1 tracker follows its leader once chosen). When the role
logic has no leader (no box carried the role for ``leader_gap`` frames, or the leader's track is
seen with another role) the tracker stops and the state is ``none``. Every re-initialisation restarts the heading intervals,
and the heading is reported only while a person box covers the leader box.

Each frame's :class:`~groupleader.core.types.LeaderState` says where its box came from (``source``):
``detection`` (the leader's person box, on the frame the filter was (re-)initialised from it),
``tracker`` (the DSST), ``lost`` or ``none`` (no box).
"""

from __future__ import annotations

import numpy as np

from groupleader.core.boxes import iou_matrix
from groupleader.core.types import LEADER, LEADER_SOURCES, Detections, Frame, LeaderState
from groupleader.detect.motion import box_motion, to_gray
from groupleader.track.dsst import DSSTTracker
from groupleader.track.heading import HeadingEstimator
from groupleader.track.params import DSSTParams, HeadingParams, LeaderCheckParams

Box = tuple[float, float, float, float]

#: Values of ``LeaderState.source`` / leader.csv's ``source`` column.
TRACKER, DETECTION, LOST, NONE = LEADER_SOURCES


def box_iou(a: Box, b: Box) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def centre_gaps(boxes: np.ndarray, box) -> np.ndarray:
    """(N,) distances (px) between the centres of ``boxes`` (N, 4) and of ``box`` (4,), all xywh."""
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    box = np.asarray(box, float).reshape(4)
    return np.hypot(*((boxes[:, :2] + boxes[:, 2:] / 2.0) - (box[:2] + box[2:] / 2.0)).T)


def outside(box: Box, frame_shape: tuple[int, int]) -> float:
    """Share of the (x, y, w, h) box's area outside a frame of shape (H, W)."""
    x, y, w, h = box
    iw = max(0.0, min(x + w, frame_shape[1]) - max(x, 0.0))
    ih = max(0.0, min(y + h, frame_shape[0]) - max(y, 0.0))
    return 1.0 - iw * ih / (w * h) if w * h > 0 else 1.0


class TrackCheck:
    """Consecutive-frame counters of disagreement between a tracked box and the evidence.

    Call :meth:`update` once per tracked frame; it returns the reason the track is judged lost
    (``"psr"``, ``"elsewhere"``, ``"other"``, ``"still"``, ``"uncovered"``, ``"outside"``) or None.
    Counters only grow while their disagreement lasts, so the verdict on a frame depends on the
    frames since the last agreement; :meth:`reset` after a (re-)initialisation.
    """

    def __init__(self, *, params: LeaderCheckParams = LeaderCheckParams(), psr_threshold: float = 5.0,
                 person_tracker: bool = False):
        self.params = params
        self.psr_threshold = psr_threshold
        # The person tracker's ids jump only when it re-identifies someone (the same person), so
        # a jump is evidence of a slid id only with the nearest-box matcher.
        self.jump_heights = None if person_tracker else params.jump_heights
        self.person_tracker = person_tracker
        self.reset()

    def reset(self) -> None:
        self.elsewhere = 0  # frames the leader's own track was seen away from the box
        self.uncovered = 0  # frames no person box covered the box
        self.still = 0  # frames uncovered and without change inside the box
        self.since_person = 0  # frames since a person box last covered the box
        self.low_psr = 0  # consecutive frames with the PSR below its threshold
        #: Pixels inside the box have changed since the (re-)initialisation: it held a person once.
        self.moved = False
        self.on_other = 0  # frames on the person a slid leader id now belongs to
        self.own_beside = False  # the own track's box, away from the box, is at its shoulder
        #: The person track the box is checked against: the caller's leader id, or after that id
        #: jumped to someone else, the track of a person box covering the tracked box.
        self.own_id: int | None = None
        self._given: int | None = None  # the caller's leader id the last time it changed
        self._own_box: np.ndarray | None = None  # own track's last box
        #: Track ids seen jumping away (identity switches): not evidence about the leader.
        self.switched: set[int] = set()

    def _follow_own(self, boxes: np.ndarray, track_ids: np.ndarray, ious: np.ndarray,
                    leader_id: int | None) -> np.ndarray | None:
        """Keep ``own_id`` on the leader's person; returns the IoUs of its boxes with the tracked
        box, or None when it is not seen (or no longer trusted)."""
        if leader_id != self._given:
            self._given = leader_id
            if leader_id is not None and leader_id not in self.switched:
                self.own_id, self._own_box = leader_id, None
        own = track_ids == self.own_id if self.own_id is not None else np.zeros(len(boxes), bool)
        if own.any():
            box = boxes[own][0]
            if self._own_box is not None:
                jump = float(centre_gaps(box, self._own_box)[0])
                if self.jump_heights is not None and jump > self.jump_heights * max(float(self._own_box[3]),
                                                                                    float(box[3])):
                    self.switched.add(int(self.own_id))
                    self.own_id, self._own_box, own = None, None, np.zeros(len(boxes), bool)
            if own.any():
                self._own_box = box
        if self.own_id is None and len(ious) and float(ious.max()) >= 0.5:
            k = int(np.argmax(ious))
            if int(track_ids[k]) in self.switched and not self.person_tracker:
                # On the person the leader's id slid onto: the tracker followed them.
                self.on_other += 1
            else:  # adopt the person the tracked box is on (the leader under a new id)
                # The person tracker hands an id back to its owner when it re-identifies him (its
                # appearance model), so an id seen sliding off the leader and then on the tracked
                # box is the leader's again; the nearest-box matcher's ids only slide further.
                self.switched.discard(int(track_ids[k]))
                self.own_id, self._own_box = int(track_ids[k]), boxes[k]
                self.on_other = 0
            return None
        self.on_other = 0
        return ious[own] if own.any() else None

    def update(self, box: Box, psr: float | None, *, boxes: np.ndarray | None = None,
               track_ids: np.ndarray | None = None, leader_id: int | None = None,
               mask: np.ndarray | None = None, motion: float | None = None,
               appearance=None, likeness=None, disputed: bool = False,
               frame_shape: tuple[int, int] | None = None) -> str | None:
        """One frame's verdict. box: the tracked (x, y, w, h); psr: its confidence (None: not
        checked); boxes: (N, 4) person boxes of the frame with track_ids (N,); leader_id: the
        leader's person track; mask: (H, W) motion mask (nonzero = changed), None when unknown,
        or ``motion``, the share of the box's pixels it marks (when already known).
        appearance: a function (x, y, w, h) -> how much that box looks like the target did at
        the start (``DSSTTracker.similarity``); with it, the leader's track seen elsewhere wins
        only if its box looks at least ``appearance_ratio`` as much like the target as the tracked
        box, else its id is taken to have slid onto a neighbour (:attr:`switched`).
        likeness: as ``appearance`` on the box's own cells only (``DSSTTracker.likeness``), for
        the ``uncovered_similarity`` / ``still_similarity`` gates; None: ``appearance`` is used.
        frame_shape: the frame's (H, W), for the ``outside_share`` check (None: not checked).
        disputed: the only box to re-acquire from is of an id seen sliding off the leader, away
        from the tracked box; a low PSR then has to last ``psr_disputed_frames`` frames.
        Evidence that is None is not used (nor counted against the box)."""
        p = self.params
        box_arr = np.asarray(box, float).reshape(1, 4)
        if boxes is not None:
            boxes = np.asarray(boxes, float).reshape(-1, 4)
            ious = iou_matrix(box_arr, boxes)[0] if len(boxes) else np.zeros(0)
            covered = bool((ious >= p.person_iou).any())
            self.since_person = 0 if covered else self.since_person + 1
            looks = None  # the tracked box's likeness to the leader as first seen, when asked
            if motion is None and mask is not None:
                motion = float(box_motion(mask, box_arr)[0])
            self.moved = self.moved or (motion is not None and motion >= p.still_motion)
            like = likeness if likeness is not None else appearance
            # Only a box that ever held something moving: one started on a false positive (a
            # bare wall) looks like itself for ever.
            if not covered and self.moved and like is not None and min(p.uncovered_similarity,
                                                                        p.still_similarity) < 1.0:
                looks = like(tuple(box))
            # A person HOG misses (small, far, standing) still looks like the leader did.
            unlike = looks is None or looks < p.uncovered_similarity
            self.uncovered = 0 if covered or not unlike else self.uncovered + 1
            if track_ids is not None:
                own = self._follow_own(boxes, np.asarray(track_ids), ious, leader_id)
                if own is not None:
                    away = float(own.max()) < p.elsewhere_iou
                    self.elsewhere = self.elsewhere + 1 if away else 0
                    if away and p.beside_heights > 0:
                        # A neighbour shoulder to shoulder with the box is no evidence that the box
                        # left the leader (a missed leader's id goes to the person at his
                        # shoulder); the appearance test below still decides whether the id slid.
                        gap = float(centre_gaps(self._own_box, box_arr[0])[0])
                        self.own_beside = gap <= p.beside_heights * float(box_arr[0, 3])
                    else:
                        self.own_beside = False
                    if self.elsewhere >= p.elsewhere_frames and appearance is not None:
                        if appearance(tuple(self._own_box)) < p.appearance_ratio * appearance(tuple(box)):
                            self.switched.add(int(self.own_id))
                            self.own_id, self._own_box, self.elsewhere = None, None, 0
            still = not covered and motion is not None and motion < p.still_motion
            if still and looks is not None and p.still_similarity < 1.0:
                # A person standing where HOG misses him still looks like the leader did.
                still = looks < p.still_similarity
            if still and p.beside_heights > 0 and len(boxes):
                # Shoulder to shoulder with a person HOG sees: one of a standing group, whom HOG
                # misses beside him, not a box left on the background.
                still = float(centre_gaps(boxes, box_arr[0]).min()) > p.beside_heights * float(box_arr[0, 3])
            self.still = self.still + 1 if still else 0
        if frame_shape is not None and p.outside_share is not None and outside(box, frame_shape) > p.outside_share:
            return "outside"
        if psr is not None:
            self.low_psr = self.low_psr + 1 if psr < self.psr_threshold else 0
            if self.low_psr >= (max(p.psr_frames, p.psr_disputed_frames) if disputed else p.psr_frames):
                return "psr"
        if self.elsewhere >= p.elsewhere_frames and not self.own_beside:
            return "elsewhere"
        if self.on_other >= p.elsewhere_frames:
            return "other"
        if self.still >= p.still_frames:
            return "still"
        if self.uncovered >= p.uncovered_frames or (
                p.uncovered_max_frames is not None and self.since_person >= p.uncovered_max_frames):
            return "uncovered"
        return None


class LeaderTracker:
    """Per-frame leader tracking (paper 5.1) with integrity checks, and heading (paper 5.2)."""

    def __init__(self, *, dsst: DSSTParams = DSSTParams(), heading: HeadingParams = HeadingParams(),
                 check: LeaderCheckParams = LeaderCheckParams(), person_tracker: bool = False):
        """person_tracker: the track ids come from the Kalman person tracker (groupleader.track.tracking),
        not the paper's nearest-box matcher (``jump_heights`` then does not apply)."""
        self.dsst_params = dsst
        self.heading_params = heading
        self.check_params = check
        self._tracker: DSSTTracker | None = None
        self._heading = HeadingEstimator(params=heading)
        self._check = TrackCheck(params=check, psr_threshold=dsst.psr_threshold, person_tracker=person_tracker)
        self._prev_gray: np.ndarray | None = None
        self._track_id: int | None = None  # the leader's person track
        self._has_leader = False  # the role logic has a leader
        self._gap = 0  # consecutive frames without a leader box
        self._disagree = 0
        self._last: DSSTTracker | None = None  # the filter that was lost, and its last box
        self._last_box: Box | None = None
        self._lost_frames = 0
        #: How many times the tracker was (re-)initialised, the first included.
        self.inits = 0
        #: Why the track was last marked lost (a TrackCheck reason), or None.
        self.reason: str | None = None

    def _init(self, image: np.ndarray, box: Box) -> float:
        self._tracker = DSSTTracker(params=self.dsst_params)
        self._tracker.init(image, box)
        self._heading.reset()
        self._check.reset()
        self._disagree = 0
        self.inits += 1
        self.reason = None
        return self._tracker.psr

    def _role_box_wins(self, image: np.ndarray, tracked: Box, leader_box: Box, track_id: int | None) -> bool:
        """Does the role logic's leader box, away from the tracked one, look more like the leader
        (as first seen) than the tracked box? If not, its track id is taken to have slid onto
        someone else and stops counting as the leader's."""
        if self.check_params.follow_role_box:
            return True
        role = self._tracker.similarity(image, leader_box)
        mine = self._tracker.similarity(image, tracked)
        if role >= self.check_params.appearance_ratio * mine:
            return True
        if track_id is not None:
            self._check.switched.add(int(track_id))
            if self._check.own_id == track_id:
                self._check.own_id = None
        self._check.elsewhere = 0
        self._disagree = 0
        return False

    def _stop(self) -> None:
        if self._tracker is not None:
            self._last, self._last_box, self._lost_frames = self._tracker, self._tracker.box, 0
        self._tracker = None
        self._heading.reset()

    def _recover(self, frame: Frame, detections: Detections | None) -> LeaderState | None:
        """Lost, and the role logic's leader box is none or refused: re-initialise from the person
        box near where the track was lost that looks most like the leader did on the first frame,
        if it looks enough like him (``recover_similarity``); None otherwise."""
        p = self.check_params
        self._lost_frames += 1
        if p.recover_similarity is None or self._last is None or detections is None or not len(detections):
            return None
        # A walker moves less than 0.1 heights a frame.
        reach = p.recover_heights * self._last_box[3] * (1.0 + 0.1 * self._lost_frames)
        near = centre_gaps(detections.xywh, self._last_box) <= reach
        best, best_k = p.recover_similarity, None
        for k in np.flatnonzero(near):
            look = self._last.similarity(frame.image, tuple(map(float, detections.xywh[k])))
            if look >= best:
                best, best_k = look, int(k)
        if best_k is None:
            return None
        switched = set(self._check.switched)
        box = tuple(map(float, detections.xywh[best_k]))
        psr = self._init(frame.image, box)
        tid = int(detections.track_ids[best_k])
        # The ids that slid off the leader still did, but the one he is seen under now is his.
        self._check.switched |= switched - {tid}
        return LeaderState(box=box, psr=float(psr), lost=False, source=DETECTION,
                           track_id=tid if tid >= 0 else None)

    def update(self, frame: Frame, leader_box: Box | None, *, track_id: int | None = None,
               detections: Detections | None = None, mask: np.ndarray | None = None,
               camera: np.ndarray | None = None, gray: np.ndarray | None = None) -> LeaderState:
        """Advance one frame.

        leader_box: the (x, y, w, h) of the box the role logic calls leader on this frame, else
        None; track_id: that box's person track (-1 or None: unmatched). detections: all person
        boxes of the frame (detected or propagated) with their track ids and roles; mask: the
        frame's (H, W) motion mask. Without ``detections`` (and ``mask``) only the PSR is checked.
        camera: the camera's motion from the frame before (2x3 affine; None: still), taken out of
        the heading. gray: the frame's (H, W) grey when the caller has it (the pipeline makes one
        per frame), else converted here; it is kept for the next frame's heading, not written to.
        """
        if gray is None:
            gray = to_gray(frame.image)
        prev, self._prev_gray = self._prev_gray, gray
        if leader_box is not None:
            leader_box = tuple(float(v) for v in leader_box)
            if not (leader_box[2] > 0 and leader_box[3] > 0):
                raise ValueError(f"leader box must have positive size, got {leader_box}")
        if track_id is not None and track_id < 0:
            track_id = None
        # Does the role logic have a leader on this frame?
        if leader_box is not None:
            self._gap = 0
            self._has_leader = True
        else:
            self._gap += 1
            demoted = (self._track_id is not None and detections is not None and len(detections)
                       and bool(((detections.track_ids == self._track_id) & (detections.roles != LEADER)).any()))
            if demoted or self._gap >= self.check_params.leader_gap:
                self._has_leader = False
        if not self._has_leader:
            self._stop()
            self._track_id = None
            return LeaderState(box=None, psr=None, lost=False, source=NONE)
        source = TRACKER
        switched = set() if self.check_params.follow_role_box else self._check.switched
        if leader_box is not None and track_id is not None and track_id in switched and (
                self._tracker is None):
            # Lost, and the role logic's leader box belongs to the id that slid onto someone else.
            return self._recover(frame, detections) or LeaderState(box=None, psr=None, lost=True, source=LOST,
                                                                   track_id=None)
        if leader_box is not None and self._tracker is None:
            psr, box, source = self._init(frame.image, leader_box), leader_box, DETECTION
        elif self._tracker is None:  # lost, the leader not seen yet
            return self._recover(frame, detections) or LeaderState(box=None, psr=None, lost=True, source=LOST,
                                                                   track_id=self._track_id)
        else:
            box, psr = self._tracker.update(frame.image)
            if leader_box is not None and track_id is not None and track_id in switched:
                pass  # that id jumped to someone else: its box says nothing about the leader
            elif leader_box is not None:
                if box_iou(box, leader_box) >= self.dsst_params.reinit_iou:
                    self._disagree = 0
                elif track_id is not None and track_id != self._track_id:
                    # A new leader, or the same person under a new id away from the box: the box wins.
                    psr, box, source = self._init(frame.image, leader_box), leader_box, DETECTION
                elif self.dsst_params.reinit_frames > 0:
                    self._disagree += 1
                    if self._disagree >= self.dsst_params.reinit_frames:
                        if self._role_box_wins(frame.image, box, leader_box, track_id):
                            psr, box, source = self._init(frame.image, leader_box), leader_box, DETECTION
        if leader_box is not None and track_id is not None:
            self._track_id = track_id
        boxes = ids = None
        if detections is not None:
            boxes, ids = detections.xywh, detections.track_ids
        if source == TRACKER:
            tracker, image = self._tracker, frame.image
            # The role logic's box of an id the checks saw slide onto a neighbour, away from the
            # tracked box: re-acquiring from it on a one-frame PSR dip (a passer-by occluding the
            # leader) would hand the tracker to that neighbour.
            disputed = (leader_box is not None and track_id is not None and track_id in self._check.switched
                        and box_iou(box, leader_box) < self.dsst_params.reinit_iou)
            reason = self._check.update(box, psr, boxes=boxes, track_ids=ids, leader_id=self._track_id, mask=mask,
                                        appearance=lambda b: tracker.similarity(image, b),
                                        likeness=lambda b: tracker.likeness(image, b), disputed=disputed,
                                        frame_shape=image.shape[:2])
            if reason is not None:
                self._stop()
                self.reason = reason
                if leader_box is not None and track_id not in switched:  # re-acquired from it
                    psr, box, source = self._init(frame.image, leader_box), leader_box, DETECTION
                else:
                    self._lost_frames = -1  # the frame it was lost on: not searched
                    return LeaderState(box=None, psr=None, lost=True, source=LOST, track_id=self._track_id)
        else:
            self._check.update(box, None, boxes=boxes, track_ids=ids, leader_id=self._track_id, mask=mask)
        heading = None
        if prev is not None and prev.shape == gray.shape:
            heading = self._heading.update(prev, gray, box, camera)
        if detections is not None and self._check.since_person >= self.check_params.heading_person_frames:
            heading = None  # flow of a box that is on nobody
        own = self._check.own_id
        if own is None and self._track_id not in self._check.switched:
            own = self._track_id
        if self.check_params.follow_role_box and source == DETECTION:
            own = self._track_id
        return LeaderState(
            box=tuple(float(v) for v in box),
            psr=float(psr),
            lost=False,
            source=source,
            track_id=own,
            heading=None if heading is None else (heading[0], heading[1]),
            magnitude=None if heading is None else heading[2],
        )
