"""The only place that knows the order of the stages (paper Fig. 1).

source -> motion (4.1) -> people (3.2) -> matching (3.2) -> activeness filter + roles (4.2, 6.6)
-> leader tracker and heading (5) -> FrameResult -> writers.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tqdm import tqdm

from groupleader.errors import GroupleaderError
from groupleader.matching import Matcher
from groupleader.motion import MotionDetector, box_motion
from groupleader.outputs import RunWriter
from groupleader.params import AnalyzeParams, RoleParams, to_dict
from groupleader.people import PeopleDetector
from groupleader.roles.common import ActivenessFilter
from groupleader.sources import Source, open_source
from groupleader.types import LEADER, Frame, FrameResult


def make_role_logic(params: RoleParams):
    """The role logic named by ``params.mode``."""
    if params.mode == "paper":
        from groupleader.roles.paper import PaperRoles

        return PaperRoles(params=params)
    if params.mode == "exponential":
        from groupleader.roles.exponential import ExponentialRoles

        return ExponentialRoles(params=params)
    if params.mode == "ours":
        from groupleader.roles.ours import OurRoles

        return OurRoles(params=params)
    raise ValueError(f"unknown role logic {params.mode!r}; use paper, exponential or ours")


def run(frames: Iterator[Frame], params: AnalyzeParams = AnalyzeParams()) -> Iterator[FrameResult]:
    """Run every stage over ``frames``; yields one FrameResult per frame, in order.

    The motion box of frame t needs frame t+1 (4.1), and the role logic may hold frames back
    while it decides the state (4.2), so results come out a little behind the input; nothing
    but those few frames is held.
    """
    motion = MotionDetector(params=params.motion)
    people = PeopleDetector(params=params.hog)
    matcher = Matcher(params=params.matching)
    activeness = ActivenessFilter(params=params.roles)
    roles = make_role_logic(params.roles)
    leader = None
    if params.pipeline.track_leader:
        from groupleader.leader import LeaderTracker

        leader = LeaderTracker(dsst=params.dsst, heading=params.heading)
    waiting: dict[int, tuple[Frame, list]] = {}  # frames the role logic has not released yet
    motion_boxes: dict[int, object] = {}
    previous: tuple[Frame, object] | None = None  # the frame whose motion box needs the next one

    def finish(released) -> Iterator[FrameResult]:
        for index, dets in released:
            frame, history = waiting.pop(index)
            activeness.observe(dets, index)
            state = None
            if leader is not None:
                is_leader = dets.roles == LEADER
                box = tuple(map(float, dets.xywh[is_leader][0])) if is_leader.any() else None
                state = leader.update(frame, box)
            yield FrameResult(frame, motion_boxes.pop(index, None), dets, history, state)

    def categorise(frame: Frame, dets, box, mask) -> Iterator[FrameResult]:
        motion_boxes[frame.index] = box
        dets.motion = box_motion(mask, dets.xywh)
        matched = matcher.update(dets, frame.index)
        matched = matched[activeness.keep(matched)]
        waiting[frame.index] = (frame, matcher.missing_boxes(frame.index))
        yield from finish(roles.update(frame.index, matched, box))

    try:
        for frame in frames:
            box = motion.update(frame.image)  # the box of the previous frame
            dets = people.detect(frame.image)
            if previous is not None:
                yield from categorise(previous[0], previous[1], box, motion.last_mask)
            previous = (frame, dets)
    except (Exception, KeyboardInterrupt):
        # A source failing part-way (or Ctrl-C): release what was computed, then re-raise, so
        # the writers keep every frame decoded before the failure.
        if previous is not None:
            yield from categorise(previous[0], previous[1], None, None)
        yield from finish(roles.flush())
        raise
    if previous is not None:
        yield from categorise(previous[0], previous[1], None, None)
    yield from finish(roles.flush())


class _Terminated(GroupleaderError):
    exit_code = 143


@contextmanager
def _sigterm_as_exception():
    """SIGTERM ends the run like Ctrl-C: outputs are closed and marked partial, not lost."""
    def handler(signum, frame):
        raise _Terminated("terminated (SIGTERM)")

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def analyze(source: str | Path | Source, *, out_dir: Path, params: AnalyzeParams = AnalyzeParams(),
            render_video: bool = False, progress: bool = True, mcap_out: Path | None = None,
            start: int = 1, end: int | None = None, topic: str | None = None) -> Path:
    """Analyse one video into ``out_dir`` (detections.csv, motion.csv, leader.csv, params.json and,
    with ``render_video``, annotated.mp4). Returns ``out_dir``.

    A failure part-way keeps what was computed: the tables are closed with the frames done and
    ``params.json`` says ``"partial": true`` with the reason; the error is then re-raised.
    """
    src = source if isinstance(source, Source) else open_source(source, start=start, end=end, topic=topic)
    out_dir = Path(out_dir)
    meta = {"source": src.describe(), "params": to_dict(params), "total_frames": src.total_frames}
    writer = RunWriter(out_dir, meta=meta)
    renderer = None
    if render_video:
        from groupleader.render import VideoRenderer

        renderer = VideoRenderer(out_dir / "annotated.mp4", src.fps)
    mcap_writer = None
    if mcap_out is not None:
        from groupleader.mcap_write import McapResultWriter

        mcap_writer = McapResultWriter(mcap_out)
    bar = tqdm(total=src.frames_to_read, unit="frame", desc=src.name, disable=not progress, leave=False)
    error: BaseException | None = None
    try:
        with _sigterm_as_exception():
            for result in run(iter(src), params):
                writer.write(result)
                if renderer is not None:
                    renderer.write(result)
                if mcap_writer is not None:
                    mcap_writer.write(result)
                bar.update(1)
    except (Exception, KeyboardInterrupt) as exc:
        error = exc
        raise
    finally:
        bar.close()
        if renderer is not None:
            renderer.close()
        if mcap_writer is not None:
            mcap_writer.close()
        reason = None if error is None else (str(error) or error.__class__.__name__)
        writer.close(partial=error is not None, error=reason,
                     extra={"annotated_frames": renderer.frames if renderer is not None else None})
    return out_dir
