"""Exponential-motion voting (paper 6.6): ``--roles exponential``.

"The exponential analysis is made every 50 frames, where the most targeted role for each
detection becomes its definite categorization. At least until the next 50 frames, since the role
computations reset to zero and start all over again, eliminating the initial hard constraints
and delivering a relatively dynamic role attribution."

Our reading: inside each window a fresh Table 1 logic (:class:`PaperRoles`, the state kept from
the opening frames) runs, and each frame's role for a person is a vote. At the window's end the
role with the most votes becomes that person's role for the whole next window; people without
votes yet show the live Table 1 role. The paper does not say how votes are weighed; the name says
"exponential", so a vote ``age`` frames before the window's end weighs ``exp(-age / tau)``
(``tau = 0`` counts them equally).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from groupleader.core.types import FINAL_ROLES, Detections, MotionBox
from groupleader.roles.paper import PERMANENT, PaperRoles, the_group
from groupleader.roles.params import RoleParams


class ExponentialRoles:
    """Windowed, weighted role voting over the Table 1 logic; same interface as PaperRoles."""

    def __init__(self, *, params: RoleParams = RoleParams()):
        self.params = params
        self._logic = PaperRoles(params=params)
        self._window_start: int | None = None
        self._votes: dict[int, list[tuple[int, str]]] = defaultdict(list)
        self.definitive: dict[int, str] = {}

    def update(self, frame_index: int, detections: Detections, motion: MotionBox | None
               ) -> list[tuple[int, Detections]]:
        if self._logic.state is not None:
            # Close the window before the logic sees its first frame, so that frame is already
            # judged by the reset logic.
            self._advance(frame_index)
        return [self._vote(i, d) for i, d in self._logic.update(frame_index, detections, motion)]

    def flush(self) -> list[tuple[int, Detections]]:
        return [self._vote(i, d) for i, d in self._logic.flush()]

    def _vote(self, frame_index: int, live: Detections) -> tuple[int, Detections]:
        self._advance(frame_index)
        for tid, role in zip(live.track_ids, live.roles):
            self._votes[int(tid)].append((frame_index, str(role)))
        out = live[np.arange(len(live))]
        for j, tid in enumerate(out.track_ids):
            role = self.definitive.get(int(tid))
            if role is not None:
                out.roles[j], out.tags[j] = role, PERMANENT
        out.group_ids = the_group(out.roles)
        return frame_index, out

    def _advance(self, frame_index: int) -> None:
        window = self.params.exponential_window
        if self._window_start is None:
            self._window_start = frame_index
        if frame_index - self._window_start >= window:
            self._close_window(self._window_start + window - 1)
            self._window_start += window * ((frame_index - self._window_start) // window)

    def _close_window(self, last_frame: int) -> None:
        tau = self.params.exponential_tau
        decided = {}
        for tid, votes in self._votes.items():
            score: dict[str, float] = defaultdict(float)
            for frame, role in votes:
                if role in FINAL_ROLES:
                    score[role] += math.exp(-(last_frame - frame) / tau) if tau > 0 else 1.0
            if score:
                # Ties go to the order of FINAL_ROLES so the outcome is deterministic.
                decided[tid] = max(FINAL_ROLES, key=lambda r: (score.get(r, 0.0), -FINAL_ROLES.index(r)))
        self.definitive = decided
        self._votes = defaultdict(list)
        # "the role computations reset to zero": a new Table 1 logic, same state.
        state = self._logic.state
        self._logic = PaperRoles(params=self.params)
        self._logic.state = state
