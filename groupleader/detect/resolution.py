"""A working resolution (ours, not in the paper): frames larger than ``pipeline.max_side`` are
reduced once, right after decode, every stage runs on the reduced frame, and every result is
mapped back to input pixels before it leaves the pipeline.

Why: HOG's cost grows with the pixel count, and the paper's people are found at VGA-class sizes
(its test videos); a 4K frame costs ~27x a 640x480 one for no more people found.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from groupleader.core.types import Frame, FrameResult, MotionBox


@dataclass(frozen=True)
class ReducedFrame(Frame):
    """A frame reduced after decode. input_size: (width, height) of the decoded frame (px)."""

    input_size: tuple[int, int] = (0, 0)

    @property
    def scale(self) -> tuple[float, float]:
        """(sx, sy): input pixels per reduced pixel along x and y."""
        return self.input_size[0] / self.image.shape[1], self.input_size[1] / self.image.shape[0]


def reduced_size(width: int, height: int, max_side: int) -> tuple[int, int]:
    """(width, height) with the longer side at most ``max_side`` (0 = unchanged), aspect kept."""
    longer = max(width, height)
    if max_side <= 0 or longer <= max_side:
        return width, height
    factor = max_side / longer
    return max(1, round(width * factor)), max(1, round(height * factor))


def reduce_image(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) -> (size[1], size[0], 3): averaged over whole n x n blocks first (area
    interpolation by an integer factor, which averages rather than aliases and is OpenCV's fast
    path: ~8 ms for a 4K frame, against ~22 ms for area by a fractional factor in one step), then
    area interpolation over the remaining factor, below 2, on the smaller image."""
    height, width = image.shape[:2]
    n = min(width // size[0], height // size[1])
    if n >= 2:
        block = (width // n, height // n)
        image = cv2.resize(image, block, interpolation=cv2.INTER_AREA)
    if (image.shape[1], image.shape[0]) != size:
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return image


def reduce_frames(frames: Iterator[Frame], max_side: int, resolved: dict | None = None) -> Iterator[Frame]:
    """Each frame whose longer side exceeds ``max_side`` as a :class:`ReducedFrame`
    (:func:`reduce_image`); others unchanged. ``resolved`` gets
    ``pipeline.scale`` (input pixels per analysed pixel) on the first frame."""
    for frame in frames:
        height, width = frame.image.shape[:2]
        size = reduced_size(width, height, max_side)
        if resolved is not None and "pipeline.scale" not in resolved:
            resolved["pipeline.scale"] = round(max(width, height) / max(size), 6)
            resolved["pipeline.analysed_size"] = list(size)
        if size == (width, height):
            yield frame
            continue
        yield ReducedFrame(frame.index, frame.time_ns, reduce_image(frame.image, size), input_size=(width, height))


def input_image(frame: Frame) -> np.ndarray:
    """The frame at its input size: (H, W, 3) uint8 BGR (a reduced frame is enlarged back, for
    drawing on or writing beside results in input pixels)."""
    if isinstance(frame, ReducedFrame):
        return cv2.resize(frame.image, frame.input_size, interpolation=cv2.INTER_LINEAR)
    return frame.image


def _box(box, sx: float, sy: float) -> tuple[float, float, float, float]:
    x, y, w, h = box
    return (float(x) * sx, float(y) * sy, float(w) * sx, float(h) * sy)


def to_input_pixels(result: FrameResult) -> FrameResult:
    """``result`` with every box, motion box and heading in input pixels (unchanged for a frame
    that was not reduced). The frame stays the reduced one (see :func:`input_image`)."""
    frame = result.frame
    if not isinstance(frame, ReducedFrame):
        return result
    sx, sy = frame.scale
    dets = dataclasses.replace(result.detections,
                               xywh=result.detections.xywh * np.array([sx, sy, sx, sy]))
    motion = result.motion
    if motion is not None:
        motion = MotionBox(int(round(motion.x * sx)), int(round(motion.y * sy)),
                           int(round(motion.w * sx)), int(round(motion.h * sy)))
    leader = result.leader
    if leader is not None:
        heading, magnitude = leader.heading, leader.magnitude
        if heading is not None:
            heading = (heading[0] * sx, heading[1] * sy)
            magnitude = float(np.hypot(*heading))
        leader = dataclasses.replace(leader, box=None if leader.box is None else _box(leader.box, sx, sy),
                                     heading=heading, magnitude=magnitude)
    history = [_box(box, sx, sy) for box in result.history]
    camera = result.camera
    if camera is not None:  # the same motion in input pixels: only its shift scales
        camera = (camera[0], camera[1], camera[2], camera[3] * sx, camera[4] * sy, camera[5])
    regions = result.regions
    if regions is not None:  # whole input pixels, still covering what was scanned
        regions = tuple((int(np.floor(x0 * sx)), int(np.floor(y0 * sy)), int(np.ceil(x1 * sx)), int(np.ceil(y1 * sy)))
                        for x0, y0, x1, y1 in regions)
    return dataclasses.replace(result, motion=motion, detections=dets, history=history, leader=leader,
                               camera=camera, regions=regions)

