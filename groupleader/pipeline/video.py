"""The only place that knows the order of the stages (paper Fig. 1).

source -> motion (4.1) -> people (3.2; or SSD, ``detector.kind``: groupleader.detect.detectors)
-> matching (3.2) -> activeness filter + roles (4.2, 6.6) -> leader tracker and heading (5)
-> FrameResult -> writers.

Speed options (``PipelineParams``; ours, not in the paper): the detection strategy
(``groupleader.detect.strategy``) runs HOG on every frame, or on every k-th frame with Lucas-Kanade
propagation between, or interpolation between two detections, for which the frames between wait
for the next detection (``groupleader.detect.propagate``); HOG restricted to the motion box, HOG on
worker threads over frames in flight, and a decode thread (``groupleader.pipeline.schedule``).

From a moving camera (``motion.compensate``; ours) the motion stage estimates the camera's
frame-to-frame motion; the role logic then reads every box in the first frame's coordinates (the
camera's motion undone), the leader's heading has the camera's flow taken out, and the outputs
stay in each frame's own pixels.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.boxes import map_xywh
from groupleader.core.errors import GroupleaderError
from groupleader.core.params import to_dict
from groupleader.core.progress import progress_bar
from groupleader.core.types import LEADER, Frame, FrameResult, MotionBox
from groupleader.detect import detectors
from groupleader.detect.motion import MotionDetector, box_motion, effective_compensate, to_gray
from groupleader.detect.noise import effective_denoise
from groupleader.detect.people import PeopleDetector
from groupleader.detect.resolution import reduce_frames, to_input_pixels
from groupleader.detect.strategy import make_strategy
from groupleader.io.outputs import RunWriter
from groupleader.io.sources import Source, open_source
from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.schedule import prefetch
from groupleader.roles.common import ActivenessFilter
from groupleader.roles.params import RoleParams
from groupleader.track.tracking import make_tracker, tracker_kind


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


class _Clock:
    """Adds the wall time of each stage into ``totals[name]`` (seconds), when given."""

    def __init__(self, totals: dict[str, float] | None):
        self.totals = totals

    @contextmanager
    def __call__(self, name: str):
        if self.totals is None:
            yield
            return
        began = time.perf_counter()
        try:
            yield
        finally:
            self.totals[name] = self.totals.get(name, 0.0) + time.perf_counter() - began


def _calibrate(frames: Iterator[Frame], people: PeopleDetector, params: AnalyzeParams, clock: _Clock,
               resolved: dict | None) -> Iterator[Frame]:
    """``hog.denoise`` / ``hog.auto_upscale`` / ``hog.auto_levels``: calibrate on the opening frames
    before anything runs, so every frame uses one blur and one factor and results stay independent
    of thread timing. The noise comes first: the other two detect on the frames HOG will see.
    Returns the frames, the opening ones included."""
    opening = list(itertools.islice(frames, max(1, params.hog.auto_frames)))
    images = [f.image for f in opening]
    with clock("hog"):
        if _denoising(params) and hasattr(people, "calibrate_noise"):
            estimate, blur = people.calibrate_noise(images)
            if resolved is not None:
                resolved["hog.noise"] = estimate
                resolved["hog.denoise_sigma"] = blur
        if params.hog.auto_upscale:
            factor = people.calibrate(images)
            if resolved is not None:
                resolved["hog.upscale"] = round(factor, 4)
        if params.hog.auto_levels:
            level = people.calibrate_levels(images)
            if resolved is not None:
                resolved["hog.min_level"] = level
    return itertools.chain(opening, frames)


def _denoising(params: AnalyzeParams) -> bool:
    """Whether the run measures the noise before HOG (``hog.denoise``; the paper's mode never does)."""
    return effective_denoise(params.hog.denoise, params.roles.mode) == "auto"


def _choose_detector(frames: Iterator[Frame], params: AnalyzeParams, make_hog, clock: _Clock,
                     resolved: dict | None):
    """``detector.kind = auto``: SSD on the opening frames picks the detector for the whole video
    (``groupleader.detect.detectors.choose``), before anything runs. Returns the frames, opening ones
    included, and the detector."""
    from groupleader.detect.ssd import SSDDetector

    opening = list(itertools.islice(frames, max(1, params.detector.auto_frames)))
    with clock("hog"):
        ssd = SSDDetector(params=params.detector)
        kind = detectors.choose(ssd, [f.image for f in opening], params.detector)
        people = detectors.build(kind, params.detector, make_hog, ssd=ssd)
    if resolved is not None:
        resolved["detector.kind"] = kind
    return itertools.chain(opening, frames), people


def run(frames: Iterator[Frame], params: AnalyzeParams = AnalyzeParams(), *,
        stage_times: dict[str, float] | None = None, resolved: dict | None = None) -> Iterator[FrameResult]:
    """Run every stage over ``frames``; yields one FrameResult per frame, in order.

    The motion box of frame t needs frame t+1 (4.1), and the role logic may hold frames back
    while it decides the state (4.2), so results come out a little behind the input; nothing
    but those few frames (plus, with the speed options of :class:`PipelineParams`, at most
    ``hog_threads * detect_every`` frames in flight and ``decode_ahead`` decoded ones) is held.

    Which frames HOG runs on, and where the others' boxes come from, is the detection strategy
    (``groupleader.detect.strategy``); every stateful stage runs here, on frames in order, so
    results do not depend on thread timing.
    ``stage_times``: when given, wall seconds per stage are added into it (``decode``, ``motion``,
    ``hog``, ``propagate``, ``matching``, ``roles``, ``leader``).
    """
    # ``pipeline.opencv_threads`` holds for the whole run: set before the detector is built (its
    # pyramid's threads are sized from OpenCV's count) and before the calibrations' HOG passes,
    # and restored however the run ends.
    threads_before = cv2.getNumThreads()
    if params.pipeline.opencv_threads > 0:
        cv2.setNumThreads(params.pipeline.opencv_threads)
    try:
        yield from _stages(frames, params, stage_times=stage_times, resolved=resolved)
    finally:
        if params.pipeline.opencv_threads > 0:
            cv2.setNumThreads(threads_before)


def _stages(frames: Iterator[Frame], params: AnalyzeParams, *, stage_times: dict[str, float] | None,
            resolved: dict | None) -> Iterator[FrameResult]:
    """:func:`run`'s stages, in order."""
    sched = params.pipeline
    clock = _Clock(stage_times)
    motion = MotionDetector(params=params.motion, compensate=effective_compensate(params.motion, params.roles.mode))
    cameras: dict[int, tuple] = {}  # the camera's motion into each frame in flight (motion.compensate)
    # From a moving camera the role logic reads boxes in the first frame's coordinates (each
    # frame's 3x3 map there, by frame in flight), so the camera's turn is no one's walking.
    steady: dict[int, np.ndarray] = {}
    to_first = np.eye(3)
    # The latest frame's person boxes: the camera's estimate leaves their corners out.
    seen_people: list[np.ndarray | None] = [None]
    def make_hog():
        return PeopleDetector(params=params.hog)

    kind = params.detector.kind
    people = None if kind == "auto" else detectors.build(kind, params.detector, make_hog)
    matcher = make_tracker(matching=params.matching, tracking=params.tracking, role_mode=params.roles.mode)
    activeness = ActivenessFilter(params=params.roles)
    roles = make_role_logic(params.roles)
    leader = None
    if sched.track_leader:
        from groupleader.track.leader import LeaderTracker

        leader = LeaderTracker(dsst=params.dsst, heading=params.heading, check=params.leader,
                               person_tracker=tracker_kind(params.matching, params.roles.mode) == "kalman")
    waiting: dict[int, tuple[Frame, list]] = {}  # frames the role logic has not released yet
    motion_boxes: dict[int, object] = {}
    masks: dict[int, np.ndarray | None] = {}  # motion masks of those frames, for the leader's checks
    grays: dict[int, np.ndarray] = {}  # their grey frames (made once, in the frame loop), for the leader
    scans: dict[int, tuple] = {}  # the crops HOG scanned on keyframes (``detect_regions = people``)

    def consume(released_by_strategy) -> Iterator[FrameResult]:
        """Matching and the role logic on each frame's boxes, in frame order; then the leader."""
        for item, dets in released_by_strategy:
            frame = item.frame
            motion_boxes[frame.index] = item.box
            if item.scan is not None:
                scans[frame.index] = () if item.scan.full else tuple(c[:4] for c in item.scan.crops)
            if leader is not None:
                masks[frame.index] = item.mask
            seen_people[0] = dets.xywh
            with clock("matching"):
                dets.motion = box_motion(item.mask, dets.xywh)
                matched = matcher.update(dets, frame.index, image=frame.image)
            with clock("roles"):
                matched = matched[activeness.keep(matched)]
                waiting[frame.index] = (frame, matcher.missing_boxes(frame.index))
                m = steady.get(frame.index)
                if m is None:
                    released = roles.update(frame.index, matched, item.box)
                else:
                    released = roles.update(frame.index, _mapped(matched, m), _mapped_box(item.box, m))
            yield from finish(released)

    def finish(released) -> Iterator[FrameResult]:
        """Frames the role logic has decided: activeness, the leader tracker, the result."""
        for index, dets in released:
            frame, history = waiting.pop(index)
            m = steady.pop(index, None)
            if m is not None:  # back to the frame's own pixels
                dets = _mapped(dets, np.linalg.inv(m))
            with clock("roles"):
                activeness.observe(dets, index)
            step, moved = cameras.pop(index, (None, False))
            state = None
            if leader is not None:
                with clock("leader"):
                    is_leader = dets.roles == LEADER
                    box = tuple(map(float, dets.xywh[is_leader][0])) if is_leader.any() else None
                    tid = int(dets.track_ids[is_leader][0]) if is_leader.any() else None
                    state = leader.update(frame, box, track_id=tid, detections=dets, mask=masks.get(index),
                                          camera=step.affine if moved else None, gray=grays.get(index))
            masks.pop(index, None)
            grays.pop(index, None)
            camera = None if step is None else (int(moved), step.scale, step.rotation_deg, float(step.affine[0, 2]),
                                                float(step.affine[1, 2]), step.inliers)
            yield to_input_pixels(FrameResult(frame, motion_boxes.pop(index, None), dets, history, state,
                                              camera=camera, regions=scans.pop(index, None)))

    frames = iter(frames)
    if sched.max_side > 0:
        frames = reduce_frames(frames, sched.max_side, resolved)
    if people is None:
        frames, people = _choose_detector(frames, params, make_hog, clock, resolved)
    if (params.hog.auto_upscale or params.hog.auto_levels or _denoising(params)) and hasattr(people, "calibrate"):
        frames = _calibrate(frames, people, params, clock, resolved)
    if sched.detect_regions == "people" and params.roles.mode == "paper":
        sched = dataclasses.replace(sched, detect_regions="frame")  # the paper scans every frame whole
    strategy = make_strategy(sched, people=people, clock=clock)
    source = prefetch(frames, ahead=sched.decode_ahead) if sched.decode_ahead > 0 else frames
    previous: Frame | None = None  # the frame whose motion box needs the next one
    previous_gray: np.ndarray | None = None  # its grey, made once for the motion stage and the strategy
    try:
        try:
            while True:
                with clock("decode"):
                    frame = next(source, None)
                if frame is None:
                    break
                with clock("motion"):
                    gray = to_gray(frame.image)
                    if leader is not None:
                        grays[frame.index] = gray
                    box = motion.update(frame.image, seen_people[0], gray=gray)  # the box of the previous frame
                    if motion.last_step is not None:
                        cameras[frame.index] = (motion.last_step, motion.last_moved)
                        if motion.last_moved:
                            step = np.vstack([motion.last_step.affine, [0.0, 0.0, 1.0]])
                            to_first = to_first @ np.linalg.inv(step)
                    if not np.array_equal(to_first, np.eye(3)):
                        steady[frame.index] = to_first
                if previous is not None:
                    before, previous = previous, None  # never submitted twice, even on failure
                    yield from consume(strategy.submit(before, box, motion.last_mask, previous_gray))
                previous, previous_gray = frame, gray
        except (Exception, KeyboardInterrupt):
            # A source failing part-way (or Ctrl-C): release what was computed, then re-raise, so
            # the writers keep every frame decoded before the failure.
            try:
                if previous is not None:
                    yield from consume(strategy.submit(previous, None, None, previous_gray))
                yield from consume(strategy.flush())
            except Exception:  # the frames in flight failed too: keep what was released
                pass
            yield from finish(roles.flush())
            raise
        if previous is not None:
            yield from consume(strategy.submit(previous, None, None, previous_gray))
        yield from consume(strategy.flush())
        yield from finish(roles.flush())
    finally:
        strategy.close()
        if resolved is not None and strategy.planner is not None:
            resolved["detection_scans"] = strategy.counts.as_dict()
        close = getattr(source, "close", None)
        if close is not None:
            close()


def _mapped(dets, m: np.ndarray):
    """``dets`` with its boxes through the 3x3 similarity ``m``."""
    if not len(dets.xywh):
        return dets
    return dataclasses.replace(dets, xywh=map_xywh(dets.xywh, m))


def _mapped_box(box, m: np.ndarray):
    """A motion box through the 3x3 similarity ``m``, in whole pixels."""
    if box is None:
        return None
    x0, y0, w, h = map_xywh(np.array([box.x, box.y, box.w, box.h], float), m)[0]
    return MotionBox(int(round(x0)), int(round(y0)), max(1, int(round(w))), max(1, int(round(h))))


class Terminated(GroupleaderError):
    """SIGTERM, raised where the work is so outputs close as partial (exit 143)."""

    exit_code = 143


@contextmanager
def sigterm_as_exception():
    """SIGTERM ends the run like Ctrl-C: outputs are closed and marked partial, not lost."""
    def handler(signum, frame):
        raise Terminated("terminated (SIGTERM)")

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _counted(frames: Iterator[Frame], bar) -> Iterator[Frame]:
    """Advance the progress bar as frames are decoded: results come out late (the role logic
    holds its opening frames), and a bar counting them would stand still at the start."""
    for frame in frames:
        bar.update(1)
        yield frame


def source_files(src: Source) -> list[Path]:
    """The files a run reads (outputs must not be any of them)."""
    files = list(src.images or []) if src.kind == "images" else [src.path]
    if src.kind == "images":
        files += [src.path / "seqinfo.ini", src.path.parent / "seqinfo.ini"]
    return files


def analyze(source: str | Path | Source, *, out_dir: Path, params: AnalyzeParams = AnalyzeParams(),
            render_video: bool = False, progress: bool = True, mcap_out: Path | None = None,
            start: int = 1, end: int | None = None, topic: str | None = None, keep: tuple[str, ...] = (),
            lock_wait: float = 0.0) -> Path:
    """Analyse one video into ``out_dir`` (detections.csv, motion.csv, leader.csv, params.json and,
    with ``render_video``, annotated.mp4). Returns ``out_dir``.

    Before anything is written: an output that is an input file is refused, and the run folder
    is locked against a second run (``groupleader.io.runfolder``; ``lock_wait`` seconds are waited
    for a live owner to finish). A failure part-way keeps what was computed: the tables are
    closed with the frames done and ``params.json`` says ``"partial": true`` with the reason; the
    error is then re-raised. The new run replaces an earlier one in ``out_dir`` whole when it
    closes (``keep``: entries of the earlier folder carried over; see
    :class:`~groupleader.io.outputs.RunWriter`).
    """
    from groupleader.io.runfolder import RunLock, check_not_inside, check_outputs

    src = source if isinstance(source, Source) else open_source(source, start=start, end=end, topic=topic)
    out_dir = Path(out_dir)
    names = [f"{t}.csv{x}" for t in RunWriter.TABLES for x in ("", ".partial")] + ["params.json", "params.json.partial"]
    if render_video:
        names += ["annotated.mp4", "annotated.partial.mp4"]
    outputs = [(f"--out {out_dir}", out_dir / name) for name in names]
    if mcap_out is not None:
        mcap_out = Path(mcap_out)
        outputs += [("--mcap-out", mcap_out), ("--mcap-out", mcap_out.with_name(mcap_out.name + ".partial"))]
    check_outputs(source_files(src), outputs)
    check_not_inside(source_files(src), out_dir, keep=keep)
    if params.detector.kind != "hog":  # missing weights: say so before any output is written
        from groupleader.detect import ssd_weights

        ssd_weights.find(params.detector.ssd_weights)
    with RunLock(out_dir, wait=lock_wait):
        return _analyze_locked(src, out_dir, params=params, render_video=render_video, progress=progress,
                               mcap_out=mcap_out, keep=keep)


def _analyze_locked(src: Source, out_dir: Path, *, params: AnalyzeParams, render_video: bool, progress: bool,
                    mcap_out: Path | None, keep: tuple[str, ...]) -> Path:
    from groupleader.io.outputs import WriteError

    meta = {"source": src.describe(), "params": to_dict(params), "total_frames": src.total_frames}
    writer = RunWriter(out_dir, meta=meta, keep=keep)
    renderer = None
    if render_video:
        from groupleader.render.annotate import VideoRenderer, run_caption

        renderer = VideoRenderer(writer.work_dir / "annotated.mp4", src.fps,
                                 caption=run_caption(params.roles.mode, writer.meta.get("params_hash")))
    mcap_writer = None
    if mcap_out is not None:
        from groupleader.io.mcap_write import McapResultWriter

        inside = Path(os.path.abspath(mcap_out)).is_relative_to(os.path.abspath(out_dir))
        # a log asked for inside the run folder is part of the new run, swapped in with it
        target = writer.work_dir / Path(os.path.abspath(mcap_out)).relative_to(os.path.abspath(out_dir)) \
            if inside else mcap_out
        target.parent.mkdir(parents=True, exist_ok=True)
        mcap_writer = McapResultWriter(target)
    bar = progress_bar(total=src.frames_to_read, desc=src.name, disable=not progress)
    error: BaseException | None = None
    resolved: dict = {}  # parameter values chosen at run time (hog.auto_upscale)
    try:
        with sigterm_as_exception():
            for result in run(_counted(iter(src), bar), params, resolved=resolved):
                writer.write(result)
                if renderer is not None:
                    renderer.write(result)
                if mcap_writer is not None:
                    mcap_writer.write(result)
        if writer.frames == 0:
            from groupleader.core.errors import ProcessingError

            what = f"{src.frames_to_read} to read" if src.frames_to_read is not None else "frame count unknown"
            raise ProcessingError(f"{src.path}: no frame was read (from frame {src.start}; {what})")
    except (Exception, KeyboardInterrupt) as exc:
        error = exc
        raise
    finally:
        bar.close()
        late: list[BaseException] = []  # write errors while closing
        if renderer is not None:
            renderer.close()
            if renderer.error and render_video:
                late.append(WriteError(out_dir / "annotated.mp4", renderer.error.split(": ", 1)[-1]))
        if mcap_writer is not None:
            try:
                mcap_writer.close()
            except OSError as exc:
                late.append(WriteError(mcap_out, exc))
        reason = None if error is None else (str(error) or error.__class__.__name__)
        if reason is None and late:
            reason = str(late[0])
        extra = {"annotated_frames": renderer.frames if renderer is not None and renderer.written else
                 (0 if renderer is not None else None), "resolved": resolved}
        if renderer is not None:
            extra["annotated"] = renderer.describe()
        try:
            writer.close(partial=error is not None or bool(late), error=reason, extra=extra)
        except WriteError as exc:
            late.append(exc)
        if error is None and late:
            raise late[0]
    return out_dir
