"""Per-person evidence for ``--roles ours``: velocity, motion onset, early speed, gesticulation.

Everything is measured per tracked box (paper 6.4: one global motion rectangle cannot tell who
moved first when everyone moves), in units of the person's own box height so that near and far
people compare (Hall's proxemics scaled by body height). Memory per person is a ring buffer of
``ours_history`` samples plus a few scalars, so it is bounded in the length of the video.
"""

from __future__ import annotations

import statistics
from collections import deque

import numpy as np

from groupleader.roles.params import RoleParams


def slope(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares slope of ``y`` (K, D) against ``t`` (K,): (D,) per unit of t."""
    t = t - t.mean()
    den = float((t * t).sum())
    return (t[:, None] * (y - y.mean(axis=0))).sum(axis=0) / den if den > 0 else np.zeros(y.shape[1])


class TrackEvidence:
    """What one tracked person has shown so far; :meth:`add` once per frame the person is seen.

    Buffer rows: ``frame, cx, cy, foot_x, foot_y, h, share, gesture share counted`` (box centre, bottom-centre, height,
    changed-pixel share of the box). ``velocity``: (2,) px/frame, least-squares over the samples
    of the last ``ours_velocity_frames`` frames (None until there are 3 spanning half of them).
    ``onset``: the frame the person started walking: once the box has moved ``ours_onset_move``
    heights from where it stood, the last sighting still within ``ours_onset_rest`` heights of
    it (the paper's Video 1 failure, 6.4: frames missed at the start do not delay the onset).
    ``censored``: the person was already walking when first seen (no onset can be measured).
    ``early_speed``: speed in heights/frame over the ``ours_velocity_frames`` frames after onset.
    ``gesture``: summed motion share on frames the person stood still
    and no other box overlapped it (paper 3.1: leaders "gesticulate the most", motion inside the
    box without displacement), decayed by ``1 - 1/ours_history`` per frame.
    """

    def __init__(self, tid: int, *, params: RoleParams = RoleParams()):
        self.tid = tid
        self.p = params
        self.buf: deque[tuple] = deque(maxlen=max(8, params.ours_history))
        self._height: float | None = None  # cached median of the buffer's heights
        self.first_seen: int | None = None
        self.last_seen: int | None = None
        self.anchor: np.ndarray | None = None
        self.velocity: np.ndarray | None = None
        self.onset: float | None = None
        self.censored = False
        self.early_speed: float | None = None
        self.gesture = 0.0
        self.moving_frames = 0.0
        self.front_wins = 0.0
        self.front_chances = 0.0
        self._decay_frame: int | None = None
        self._had_velocity = False
        self.early_velocity: np.ndarray | None = None  # (2,) px/frame over the early window

    # -- derived ---------------------------------------------------------------------------

    @property
    def height(self) -> float:
        """Median box height over the buffer (px); kept until the next box, as the role logic
        asks for it many times a frame (pairs, groups, fronts)."""
        if self._height is None:
            # statistics.median: the same value as np.median, at a fifth of its cost on 150 numbers
            self._height = float(statistics.median([r[5] for r in self.buf])) if self.buf else 1.0
        return self._height

    @property
    def foot(self) -> np.ndarray:
        r = self.buf[-1]
        return np.array([r[3], r[4]])

    def speed(self) -> float | None:
        """Current speed in heights/frame (None while unknown)."""
        return None if self.velocity is None else float(np.hypot(*self.velocity)) / self.height

    def moving(self) -> bool:
        s = self.speed()
        return s is not None and s > self.p.ours_min_speed

    # -- update ----------------------------------------------------------------------------

    def decay(self, frame: int) -> None:
        """Age the accumulated scores to ``frame`` (bounded horizon of ``ours_history`` frames)."""
        if self._decay_frame is not None and frame > self._decay_frame:
            k = (1.0 - 1.0 / max(2, self.p.ours_history)) ** (frame - self._decay_frame)
            self.gesture *= k
            self.moving_frames *= k
            self.front_wins *= k
            self.front_chances *= k
        self._decay_frame = frame

    def add(self, frame: int, box: np.ndarray, share: float, overlapped: bool) -> None:
        """Record the box (4,) xywh and its motion share seen on ``frame``."""
        x, y, w, h = (float(v) for v in box)
        self.decay(frame)
        self.buf.append([frame, x + w / 2, y + h / 2, x + w / 2, y + h, h, float(share), 0.0])
        self._height = None
        if self.first_seen is None:
            self.first_seen = frame
            self.anchor = np.array([x + w / 2, y + h / 2])
        self.last_seen = frame
        self._velocity(frame)
        self._onset(frame)
        self._early_speed(frame)
        moving = self.moving()
        if moving:
            self.moving_frames += 1.0
        elif self.velocity is not None and not overlapped:
            # Three-frame differencing already thresholds noise away (paper 4.1): every changed
            # pixel of a still person's box counts (a waving forearm is 0.2-3 % of it).
            self.gesture += share
            self.buf[-1][7] = share

    def _rows(self, since: float) -> np.ndarray:
        rows = []
        for r in reversed(self.buf):  # only the newest rows are wanted: stop at the first older one
            if r[0] < since:
                break
            rows.append(r)
        return np.array(rows[::-1], float).reshape(-1, 8)

    def _velocity(self, frame: int) -> None:
        k = max(2, self.p.ours_velocity_frames)
        rows = self._rows(frame - k + 1)
        if len(rows) >= 3 and rows[-1, 0] - rows[0, 0] >= k / 2:
            self.velocity = slope(rows[:, 0], rows[:, 1:3])
        else:
            self.velocity = None

    def _onset(self, frame: int) -> None:
        if self.onset is not None or self.velocity is None:
            return
        h = self.height
        first_estimate, self._had_velocity = not self._had_velocity, True
        if first_estimate and self.moving():
            # Walking at the first velocity estimate: entered the view (or the detector) in motion.
            self.onset, self.censored = float(self.first_seen), True
            return
        if len(self.buf) == 3 and self.buf[0][0] == self.first_seen:
            # Where the person stood: the median of the first three sightings (HOG jitter).
            self.anchor = np.median(np.array([r[1:3] for r in self.buf]), axis=0)
        rows = np.array([r[:3] for r in self.buf], float).reshape(-1, 3)
        disp = np.hypot(*(rows[:, 1:3] - self.anchor).T)
        if disp[-1] > self.p.ours_onset_move * h and self.moving():
            # Onset = the last sighting still at rest (within ours_onset_rest heights), so frames
            # the detector missed while the person set off do not delay it.
            # Then back from the first sighting beyond it along the current speed.
            rest = np.flatnonzero(disp <= self.p.ours_onset_rest * h)
            if len(rest) == 0:
                self.onset = float(self.first_seen)
            else:
                k = min(rest[-1] + 1, len(rows) - 1)
                back = rows[k, 0] - disp[k] / max(float(np.hypot(*self.velocity)), 1e-9)
                self.onset = float(np.clip(back, self.first_seen, rows[k, 0]))
            # The box motion of the first steps was walking, not gesticulation.
            self.gesture -= sum(r[7] for r in self.buf if r[0] >= self.onset)
            self.gesture = max(0.0, self.gesture)
            self.early_velocity = None

    def _early_speed(self, frame: int) -> None:
        if self.onset is None or self.early_speed is not None:
            return
        end = self.onset + self.p.ours_velocity_frames
        if frame < end:
            return
        rows = self._rows(self.onset)
        rows = rows[rows[:, 0] <= end]
        if len(rows) >= 3:
            v = slope(rows[:, 0], rows[:, 1:3])
            self.early_speed = float(np.hypot(*v)) / self.height
            self.early_velocity = v
