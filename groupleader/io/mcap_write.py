"""Write a run's results as an MCAP file that opens in Foxglove over the camera images.

Encoding: protobuf (``foxglove.ImageAnnotations`` and ``foxglove.CompressedImage``). The
foxglove ``.proto`` files are not shipped by mcap-protobuf-support, so :func:`foxglove_message_class`
builds their ``FileDescriptorProto``s here with ``descriptor_pb2`` (field numbers as in the
foxglove/schemas repository) and the MCAP schema record carries the ``FileDescriptorSet``, which
is all Foxglove needs to decode them.

What is drawn (paper Figs. 8-10): one closed polygon (``LINE_LOOP``) per person box, coloured by
role (leader blue, member green, non-member red, undecided grey) with a text label "role id"; the
motion box in yellow (paper 4.1); the leader's heading as a blue arrow (``LINE_LIST``) from the
centroid of the leader box ("torso", paper 5, option c) whose length is the averaged Farnebäck
flow magnitude times ``heading_scale``.
"""

from __future__ import annotations

import os
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, timestamp_pb2
from google.protobuf.message_factory import GetMessageClass
from mcap_protobuf.writer import Writer as ProtobufWriter

from groupleader.core.errors import InputError
from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, FrameResult
from groupleader.detect.resolution import input_image
from groupleader.render.group_shapes import group_colour, group_outlines

_FD = descriptor_pb2.FieldDescriptorProto
_DOUBLE, _FIXED32, _STRING, _BYTES = _FD.TYPE_DOUBLE, _FD.TYPE_FIXED32, _FD.TYPE_STRING, _FD.TYPE_BYTES
_TIME = ".google.protobuf.Timestamp"
_TIMESTAMP_FILE = "google/protobuf/timestamp.proto"

#: file -> (imports, {message: [(field, number, type or ".type.Name", repeated)]}); numbers follow
#: foxglove/schemas so files written here decode like Foxglove's own.
_FOXGLOVE_FILES: dict[str, tuple[list[str], dict[str, list[tuple[str, int, Any, bool]]]]] = {
    "foxglove/Color.proto": ([], {"Color": [("r", 1, _DOUBLE, False), ("g", 2, _DOUBLE, False),
                                            ("b", 3, _DOUBLE, False), ("a", 4, _DOUBLE, False)]}),
    "foxglove/Point2.proto": ([], {"Point2": [("x", 1, _DOUBLE, False), ("y", 2, _DOUBLE, False)]}),
    "foxglove/RawImage.proto": ([_TIMESTAMP_FILE], {"RawImage": [
        ("timestamp", 1, _TIME, False), ("frame_id", 7, _STRING, False), ("width", 2, _FIXED32, False),
        ("height", 3, _FIXED32, False), ("encoding", 4, _STRING, False), ("step", 5, _FIXED32, False),
        ("data", 6, _BYTES, False)]}),
    "foxglove/CompressedImage.proto": ([_TIMESTAMP_FILE], {"CompressedImage": [
        ("timestamp", 1, _TIME, False), ("frame_id", 4, _STRING, False), ("data", 2, _BYTES, False),
        ("format", 3, _STRING, False)]}),
    "foxglove/CircleAnnotation.proto": (
        ["foxglove/Color.proto", "foxglove/Point2.proto", _TIMESTAMP_FILE], {"CircleAnnotation": [
            ("timestamp", 1, _TIME, False), ("position", 2, ".foxglove.Point2", False),
            ("diameter", 3, _DOUBLE, False), ("thickness", 4, _DOUBLE, False),
            ("fill_color", 5, ".foxglove.Color", False), ("outline_color", 6, ".foxglove.Color", False)]}),
    "foxglove/PointsAnnotation.proto": (
        ["foxglove/Color.proto", "foxglove/Point2.proto", _TIMESTAMP_FILE], {"PointsAnnotation": [
            ("timestamp", 1, _TIME, False), ("type", 2, ".foxglove.PointsAnnotation.Type", False),
            ("points", 3, ".foxglove.Point2", True), ("outline_color", 4, ".foxglove.Color", False),
            ("outline_colors", 5, ".foxglove.Color", True), ("fill_color", 6, ".foxglove.Color", False),
            ("thickness", 7, _DOUBLE, False)]}),
    "foxglove/TextAnnotation.proto": (
        ["foxglove/Color.proto", "foxglove/Point2.proto", _TIMESTAMP_FILE], {"TextAnnotation": [
            ("timestamp", 1, _TIME, False), ("position", 2, ".foxglove.Point2", False),
            ("text", 3, _STRING, False), ("font_size", 4, _DOUBLE, False),
            ("text_color", 5, ".foxglove.Color", False), ("background_color", 6, ".foxglove.Color", False)]}),
    "foxglove/ImageAnnotations.proto": (
        ["foxglove/CircleAnnotation.proto", "foxglove/PointsAnnotation.proto", "foxglove/TextAnnotation.proto"],
        {"ImageAnnotations": [("circles", 1, ".foxglove.CircleAnnotation", True),
                              ("points", 2, ".foxglove.PointsAnnotation", True),
                              ("texts", 3, ".foxglove.TextAnnotation", True)]}),
}
#: PointsAnnotation.Type values (foxglove/schemas).
POINTS, LINE_LOOP, LINE_STRIP, LINE_LIST = 1, 2, 3, 4


def _file_proto(name: str) -> descriptor_pb2.FileDescriptorProto:
    imports, messages = _FOXGLOVE_FILES[name]
    fd = descriptor_pb2.FileDescriptorProto(name=name, package="foxglove", syntax="proto3", dependency=imports)
    for message_name, fields in messages.items():
        message = fd.message_type.add(name=message_name)
        for field_name, number, kind, repeated in fields:
            label = _FD.LABEL_REPEATED if repeated else _FD.LABEL_OPTIONAL
            if isinstance(kind, str):
                is_enum = kind.endswith(".Type")
                message.field.add(name=field_name, number=number, label=label, type_name=kind,
                                  type=_FD.TYPE_ENUM if is_enum else _FD.TYPE_MESSAGE)
            else:
                message.field.add(name=field_name, number=number, label=label, type=kind)
        if message_name == "PointsAnnotation":
            enum = message.enum_type.add(name="Type")
            for value_name, value in (("UNKNOWN", 0), ("POINTS", POINTS), ("LINE_LOOP", LINE_LOOP),
                                      ("LINE_STRIP", LINE_STRIP), ("LINE_LIST", LINE_LIST)):
                enum.value.add(name=value_name, number=value)
    return fd


@lru_cache(maxsize=1)
def _pool() -> descriptor_pool.DescriptorPool:
    # A private pool: the default one may already hold other foxglove definitions (e.g. from the
    # foxglove-schemas-protobuf package), which would clash.
    pool = descriptor_pool.DescriptorPool()
    timestamp = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(timestamp)
    pool.Add(timestamp)
    for name in _FOXGLOVE_FILES:  # listed in dependency order
        pool.Add(_file_proto(name))
    return pool


@cache
def foxglove_message_class(full_name: str) -> type:
    """Protobuf message class for a foxglove schema, e.g. ``"foxglove.ImageAnnotations"``.

    Known: foxglove.Color, Point2, RawImage, CompressedImage, CircleAnnotation, PointsAnnotation,
    TextAnnotation, ImageAnnotations. ``mcap_protobuf.writer.Writer`` writes instances of these
    with their ``FileDescriptorSet`` as the schema.
    """
    return GetMessageClass(_pool().FindMessageTypeByName(full_name))


#: Role colours as RGBA in 0..1 (paper Figs. 8, 9, 11: leader blue, member green, non-member red).
ROLE_COLORS = {LEADER: (0.0, 0.0, 1.0, 1.0), MEMBER: (0.0, 0.8, 0.0, 1.0), NON_MEMBER: (1.0, 0.0, 0.0, 1.0)}
UNDECIDED_COLOR = (0.6, 0.6, 0.6, 1.0)
MOTION_COLOR = (1.0, 1.0, 0.0, 1.0)  # paper 4.1: "a yellow rectangle"
HEADING_COLOR = (0.0, 0.0, 1.0, 1.0)  # paper Fig. 10: "a blue arrow with the leader's torso as origin"
LABEL_BACKGROUND = (0.0, 0.0, 0.0, 0.6)


class McapResultWriter:
    """Streams :class:`FrameResult` s into an MCAP file for Foxglove.

    Channels: ``annotations_topic`` (``foxglove.ImageAnnotations``, one message per frame) and,
    with ``write_images``, ``image_topic`` (``foxglove.CompressedImage`` JPEG of the frame). Both
    are stamped (log time, publish time and ``timestamp``) with ``frame.time_ns``; for MCAP input
    that is the source message's log time, so ``write_images=False`` gives an annotations-only file
    to open in Foxglove beside the original log. The file is written as ``<path>.partial`` and
    renamed on :meth:`close`; leaving a ``with`` block by an exception removes it instead.
    """

    def __init__(self, path: str | os.PathLike, *, image_topic: str = "/camera/image",
                 annotations_topic: str = "/groupleader/annotations", write_images: bool = True,
                 frame_id: str = "camera", jpeg_quality: int = 90, heading_scale: float = 10.0,
                 line_thickness: float = 2.0, font_size: float = 14.0):
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(self.path, "--mcap-out names a folder; give a file name ending in .mcap")
        self.image_topic = image_topic
        self.annotations_topic = annotations_topic
        self.write_images = write_images
        self.frame_id = frame_id
        self.jpeg_quality = jpeg_quality
        self.heading_scale = heading_scale
        self.line_thickness = line_thickness
        self.font_size = font_size
        self.frames_written = 0
        self._tmp = self.path.with_name(self.path.name + ".partial")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self._tmp, "wb")
        except OSError as exc:
            raise InputError(self.path, f"cannot write ({exc.strerror})") from None
        self._writer = ProtobufWriter(self._file)
        self._closed = False
        self._annotations = foxglove_message_class("foxglove.ImageAnnotations")
        self._image = foxglove_message_class("foxglove.CompressedImage")

    def write(self, result: FrameResult) -> None:
        """Add one frame's annotations (and its JPEG image when ``write_images``)."""
        if self._closed:
            raise ValueError("McapResultWriter is closed")
        t = int(result.frame.time_ns)
        stamp = divmod(t, 1_000_000_000)
        if self.write_images:
            ok, jpeg = cv2.imencode(".jpg", input_image(result.frame), [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if not ok:
                raise ValueError(f"frame {result.frame.index}: JPEG encoding failed")
            image = self._image(frame_id=self.frame_id, data=jpeg.tobytes(), format="jpeg")
            _set_time(image.timestamp, stamp)
            self._writer.write_message(self.image_topic, image, log_time=t, publish_time=t)
        message = self.annotations(result, stamp)
        self._writer.write_message(self.annotations_topic, message, log_time=t, publish_time=t)
        self.frames_written += 1

    def annotations(self, result: FrameResult, stamp: tuple[int, int] | None = None) -> Any:
        """The ``foxglove.ImageAnnotations`` message for one frame (see the module docstring);
        ``stamp`` is (seconds, nanoseconds), by default from ``frame.time_ns``."""
        if stamp is None:
            stamp = divmod(int(result.frame.time_ns), 1_000_000_000)
        message = self._annotations()
        det = result.detections
        for (x, y, w, h), role, track_id in zip(det.xywh, det.roles, det.track_ids):
            color = ROLE_COLORS.get(role, UNDECIDED_COLOR)
            self._polygon(message, stamp, _corners(x, y, w, h), LINE_LOOP, color)
            label = message.texts.add(text=f"{role} {track_id}" if track_id >= 0 else str(role),
                                      font_size=self.font_size)
            _set_time(label.timestamp, stamp)
            label.position.x, label.position.y = float(x), float(max(0.0, y - self.font_size - 2.0))
            _set_color(label.text_color, color)
            _set_color(label.background_color, LABEL_BACKGROUND)
        for gid, hull in group_outlines(det):
            b, g, r = group_colour(gid)
            self._polygon(message, stamp, hull, LINE_LOOP, (r / 255.0, g / 255.0, b / 255.0, 1.0))
        if result.motion is not None:
            m = result.motion
            self._polygon(message, stamp, _corners(m.x, m.y, m.w, m.h), LINE_LOOP, MOTION_COLOR)
        leader = result.leader
        if leader is not None and leader.box is not None and leader.heading is not None:
            x, y, w, h = leader.box
            self._polygon(message, stamp, _arrow((x + w / 2.0, y + h / 2.0), leader.heading, self.heading_scale),
                          LINE_LIST, HEADING_COLOR)
        return message

    def _polygon(self, message: Any, stamp: Any, points: np.ndarray, kind: int, color: tuple) -> None:
        annotation = message.points.add(type=kind, thickness=self.line_thickness)
        _set_time(annotation.timestamp, stamp)
        for px, py in points:
            annotation.points.add(x=float(px), y=float(py))
        _set_color(annotation.outline_color, color)

    def close(self) -> None:
        """Write the MCAP index and footer, then rename ``<path>.partial`` to ``path``."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())  # renamed only once its bytes are on disk
        except OSError:
            try:
                self._file.close()
            except OSError:
                pass
            self._tmp.unlink(missing_ok=True)
            raise
        self._file.close()
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Drop the partial file."""
        if self._closed:
            return
        self._closed = True
        self._file.close()
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> McapResultWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _set_time(target: Any, stamp: tuple[int, int]) -> None:
    # Field by field: the Timestamp class of this private pool is not timestamp_pb2's.
    target.seconds, target.nanos = stamp


def _set_color(target: Any, rgba: tuple) -> None:
    target.r, target.g, target.b, target.a = rgba


def _corners(x: float, y: float, w: float, h: float) -> np.ndarray:
    """(4, 2) box corners clockwise from the top-left, in pixels."""
    return np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], dtype=float)


def _arrow(origin: tuple[float, float], heading: tuple[float, float], scale: float) -> np.ndarray:
    """(6, 2) LINE_LIST points: the shaft origin -> origin + scale*heading and two head strokes.

    heading is the averaged flow (dx, dy) in px/frame, so the length is magnitude * scale (paper
    Fig. 10: "the length of the arrow reflects the magnitude of the averaged optical flow").
    """
    ox, oy = origin
    dx, dy = heading[0] * scale, heading[1] * scale
    tip = np.array([ox + dx, oy + dy])
    length = float(np.hypot(dx, dy))
    points = [[ox, oy], tip.tolist()]
    if length > 0:
        back = -np.array([dx, dy]) / length * min(10.0, 0.3 * length)
        for angle in (np.pi / 6, -np.pi / 6):
            c, s = np.cos(angle), np.sin(angle)
            head = tip + np.array([c * back[0] - s * back[1], s * back[0] + c * back[1]])
            points += [tip.tolist(), head.tolist()]
    return np.asarray(points, dtype=float)
