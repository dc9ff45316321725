"""Read camera frames from MCAP robot logs (ROS 2 bags, Foxglove recordings).

Supported image messages (schema name, message encoding):

- ``sensor_msgs/msg/Image`` and ``foxglove_msgs/msg/RawImage`` (cdr), ``foxglove.RawImage``
  (protobuf or json): encodings in :data:`RAW_ENCODINGS`; ``step`` (row stride) and
  ``is_bigendian`` are honoured.
- ``sensor_msgs/msg/CompressedImage`` and ``foxglove_msgs/msg/CompressedImage`` (cdr),
  ``foxglove.CompressedImage`` (protobuf or json): jpeg, png or webp; ROS image_transport format
  strings such as ``"rgb8; jpeg compressed bgr8"`` are understood (the codec word decides).

Frames come out as :class:`~groupleader.core.types.Frame` (H, W, 3) uint8 BGR, numbered from 1 in
log-time order of the chosen topic, ``time_ns`` = the message's log time. Mono images are copied
to three channels. Images deeper than 8 bits are mapped to 0..255 with a *fixed* scale, never a
per-frame one, so that three-frame differencing (paper 4.1) sees no brightness change that is not
in the scene:

- ``mono16``: an intensity image over the full 16-bit range, v * 255 / 65535.
- ``16UC1``: depth in millimetres (ROS REP 118), clipped to 0..``depth_max_m`` and scaled to
  0..255 (0 = no return stays black); ``32FC1``: depth in metres, the same scale, NaN/inf -> 0.

A file without summary or footer (a recorder that crashed) is read up to the last complete record
with a warning. Reading never holds the whole log: indexed files go through the chunk index, others
are streamed twice (once to count and order, once to decode).
"""

from __future__ import annotations

import base64
import json
import struct
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap._message_queue import make_message_queue
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, InvalidMagic
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, MessageIndex, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from groupleader.core.errors import InputError, ProcessingError
from groupleader.core.types import Frame

#: Image schema name -> "raw" | "compressed".
IMAGE_SCHEMAS = {
    "sensor_msgs/msg/Image": "raw", "foxglove_msgs/msg/RawImage": "raw", "foxglove.RawImage": "raw",
    "sensor_msgs/msg/CompressedImage": "compressed", "foxglove_msgs/msg/CompressedImage": "compressed",
    "foxglove.CompressedImage": "compressed",
}
#: Schema name -> what a robot's own motion topic carries (``groupleader inspect`` names them; the
#: analysis itself estimates the camera's motion from the images, groupleader.detect.camera).
MOTION_SCHEMAS = {
    "nav_msgs/msg/Odometry": "odometry", "nav_msgs/Odometry": "odometry",
    "tf2_msgs/msg/TFMessage": "tf", "tf2_msgs/TFMessage": "tf", "tf/tfMessage": "tf",
    "foxglove.FrameTransform": "tf", "foxglove.FrameTransforms": "tf",
    "foxglove_msgs/msg/FrameTransform": "tf", "foxglove_msgs/msg/FrameTransforms": "tf",
}
#: Raw encoding -> (channels, numpy dtype). 8UC3/8UC4 are taken as BGR/BGRA (OpenCV's order, as
#: cv_bridge and Foxglove do); yuv422 is ROS's name for UYVY.
RAW_ENCODINGS = {
    "bgr8": (3, "u1"), "rgb8": (3, "u1"), "bgra8": (4, "u1"), "rgba8": (4, "u1"), "8UC3": (3, "u1"),
    "8UC4": (4, "u1"), "mono8": (1, "u1"), "8UC1": (1, "u1"), "mono16": (1, "u2"), "16UC1": (1, "u2"),
    "32FC1": (1, "f4"), "uyvy": (2, "u1"), "yuv422": (2, "u1"), "yuyv": (2, "u1"), "yuv422_yuy2": (2, "u1"),
    "bayer_rggb8": (1, "u1"), "bayer_bggr8": (1, "u1"), "bayer_gbrg8": (1, "u1"), "bayer_grbg8": (1, "u1"),
}
_TO_BGR = {
    "rgb8": cv2.COLOR_RGB2BGR, "bgra8": cv2.COLOR_BGRA2BGR, "8UC4": cv2.COLOR_BGRA2BGR,
    "rgba8": cv2.COLOR_RGBA2BGR, "uyvy": cv2.COLOR_YUV2BGR_UYVY, "yuv422": cv2.COLOR_YUV2BGR_UYVY,
    "yuyv": cv2.COLOR_YUV2BGR_YUY2, "yuv422_yuy2": cv2.COLOR_YUV2BGR_YUY2,
    # OpenCV names a Bayer pattern by its second row's pixels 2 and 3, hence the shift (as cv_bridge).
    "bayer_rggb8": cv2.COLOR_BayerBG2BGR, "bayer_bggr8": cv2.COLOR_BayerRG2BGR,
    "bayer_gbrg8": cv2.COLOR_BayerGR2BGR, "bayer_grbg8": cv2.COLOR_BayerGB2BGR,
}
COMPRESSED_FORMATS = ("jpeg", "png", "webp")


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a log: its schema name, message encoding and message count."""

    topic: str
    schema_name: str
    message_encoding: str
    count: int

    @property
    def is_image(self) -> bool:
        return self.schema_name in IMAGE_SCHEMAS

    @property
    def motion(self) -> str | None:
        """"odometry" or "tf" for a topic of the robot's own motion, else None."""
        return MOTION_SCHEMAS.get(self.schema_name)


@dataclass
class _Scan:
    """What one look at a file tells: channels, schemas, counts, time range, damage."""

    header: Header | None
    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    counts: dict[int, int]
    start_ns: int | None
    end_ns: int | None
    indexed: bool
    truncated: str | None = None
    log_times: dict[int, list[int]] = field(default_factory=dict)  # streamed files only


class _ExactFile:
    """File wrapper whose short reads raise EndOfFile: mcap's ReadDataStream returns a cut record's
    partial bytes as if whole (a truncated message would come out with clipped data)."""

    def __init__(self, f):
        self._f = f

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        if n is not None and n > 0 and len(data) < n:
            raise EndOfFile()
        return data

    def tell(self) -> int:
        return self._f.tell()


def _check_file(path: Path) -> None:
    if not path.exists():
        raise InputError(path, "no such file")
    if not path.is_file():
        raise InputError(path, "not a file")


def _stream(path: Path, damage: list[str]) -> Iterator[Any]:
    """All records in file order; stops quietly at a cut, noting it in ``damage``."""
    with open(path, "rb") as f:
        exact = _ExactFile(f)
        records = StreamReader(exact, validate_crcs=True, record_size_limit=2**32).records  # type: ignore[arg-type]
        first, good = True, 0
        size = path.stat().st_size
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except InvalidMagic:
                if first:
                    raise InputError(path, "not an MCAP file (bad magic bytes)") from None
                damage.append(f"bad closing magic after byte {good} of {size}")
                return
            except EndOfFile:
                if first:
                    raise InputError(path, "not an MCAP file (shorter than its magic bytes)") from None
                damage.append(f"file ends inside a record; the last complete one ends at byte {good} of {size}")
                return
            except Exception as exc:
                damage.append(f"{type(exc).__name__} ({exc}) after byte {good} of {size}")
                return
            first, good = False, exact.tell()
            yield record


def _scan(path: Path) -> _Scan:
    _check_file(path)
    with open(path, "rb") as f:
        try:
            reader = SeekingReader(f)
        except (InvalidMagic, EndOfFile, struct.error):
            raise InputError(path, "not an MCAP file (bad magic bytes)") from None
        try:
            summary = reader.get_summary()
            header = reader.get_header()
        except Exception:
            summary = None
    if summary is not None and summary.statistics is not None and summary.chunk_indexes:
        stats = summary.statistics
        empty = stats.message_count == 0
        return _Scan(header, dict(summary.channels), dict(summary.schemas), dict(stats.channel_message_counts),
                     None if empty else stats.message_start_time, None if empty else stats.message_end_time,
                     indexed=True)
    damage: list[str] = []
    scan = _Scan(None, {}, {}, {}, None, None, indexed=False)
    for record in _stream(path, damage):
        if isinstance(record, Header):
            scan.header = record
        elif isinstance(record, Schema):
            scan.schemas[record.id] = record
        elif isinstance(record, Channel):
            scan.channels[record.id] = record
        elif isinstance(record, Message):
            scan.counts[record.channel_id] = scan.counts.get(record.channel_id, 0) + 1
            t = record.log_time
            scan.start_ns = t if scan.start_ns is None else min(scan.start_ns, t)
            scan.end_ns = t if scan.end_ns is None else max(scan.end_ns, t)
            channel = scan.channels.get(record.channel_id)
            if channel is not None and _schema_name(scan, channel) in IMAGE_SCHEMAS:
                scan.log_times.setdefault(record.channel_id, []).append(t)
        elif isinstance(record, Footer):
            break
    scan.truncated = damage[0] if damage else None
    return scan


def _schema_name(scan: _Scan, channel: Channel) -> str:
    schema = scan.schemas.get(channel.schema_id)
    return schema.name if schema is not None else ""


def _topics(scan: _Scan) -> list[TopicInfo]:
    merged: dict[str, TopicInfo] = {}
    for cid, channel in scan.channels.items():
        count = scan.counts.get(cid, 0)
        known = merged.get(channel.topic)
        if known is not None:
            count += known.count
        merged[channel.topic] = TopicInfo(channel.topic, _schema_name(scan, channel), channel.message_encoding, count)
    return [merged[t] for t in sorted(merged)]


def _warn_truncated(path: Path, scan: _Scan) -> None:
    if scan.truncated:
        n = sum(scan.counts.values())
        warnings.warn(f"{path}: no summary/footer, recording looks truncated ({scan.truncated}); "
                      f"read the {n} complete messages before the cut", RuntimeWarning, stacklevel=3)


def list_topics(path: str | Path) -> list[TopicInfo]:
    """Every topic of the log, sorted by name."""
    path = Path(path)
    scan = _scan(path)
    _warn_truncated(path, scan)
    return _topics(scan)


def image_topics(path: str | Path) -> list[TopicInfo]:
    """The topics whose schema is an image type (:data:`IMAGE_SCHEMAS`)."""
    return [t for t in list_topics(path) if t.is_image]


def mcap_info(path: str | Path) -> dict:
    """What ``groupleader inspect`` prints: profile, library, time range, topics, damage."""
    path = Path(path)
    scan = _scan(path)
    _warn_truncated(path, scan)
    topics = _topics(scan)
    span = None if scan.start_ns is None else (scan.end_ns - scan.start_ns) / 1e9
    return {
        "path": str(path), "size_bytes": path.stat().st_size,
        "profile": scan.header.profile if scan.header else "", "library": scan.header.library if scan.header else "",
        "indexed": scan.indexed, "truncated": scan.truncated,
        "message_count": sum(scan.counts.values()), "start_ns": scan.start_ns, "end_ns": scan.end_ns,
        "duration_s": span,
        "topics": [dict(topic=t.topic, schema_name=t.schema_name, message_encoding=t.message_encoding,
                        count=t.count, image=t.is_image, motion=t.motion) for t in topics],
        "image_topics": [t.topic for t in topics if t.is_image],
        "motion_topics": [t.topic for t in topics if t.motion],
    }


def _resolve_topic(path: Path, topics: list[TopicInfo], topic: str | None) -> TopicInfo:
    images = [t for t in topics if t.is_image]
    listing = ", ".join(f"{t.topic} ({t.schema_name}, {t.count} msgs)" for t in images) or "none"
    if topic is None:
        if len(images) == 1:
            return images[0]
        if not images:
            every = ", ".join(f"{t.topic} ({t.schema_name})" for t in topics) or "none"
            raise InputError(path, f"no image topic in this log (supported types: {', '.join(IMAGE_SCHEMAS)}); "
                                   f"topics: {every}")
        raise InputError(path, f"{len(images)} image topics, choose one with --topic: {listing}")
    by_name = {t.topic: t for t in topics}
    if topic not in by_name:
        # image_transport publishes /x as /x/compressed; people name the base topic.
        compressed = by_name.get(topic.rstrip("/") + "/compressed")
        if compressed is not None and compressed.is_image:
            return compressed
        raise InputError(path, f"no topic {topic!r}; image topics: {listing}")
    chosen = by_name[topic]
    if not chosen.is_image:
        raise InputError(path, f"topic {topic!r} carries {chosen.schema_name or 'schemaless'} messages, "
                               f"not images; image topics: {listing}")
    return chosen


class _Decoders:
    """Message bytes -> decoded object, one decoder per channel (cdr, protobuf, json)."""

    def __init__(self, path: Path):
        self._path = path
        self._factories = (Ros2DecoderFactory(), ProtobufDecoderFactory())
        self._cache: dict[int, Any] = {}

    def decode(self, schema: Schema | None, channel: Channel, data: bytes) -> Any:
        decoder = self._cache.get(channel.id)
        if decoder is None:
            if channel.message_encoding == "json":
                decoder = json.loads
            else:
                for factory in self._factories:
                    decoder = factory.decoder_for(channel.message_encoding, schema)
                    if decoder is not None:
                        break
            if decoder is None:
                encoding = schema.encoding if schema else "none"
                raise InputError(self._path, f"topic {channel.topic!r}: cannot decode message encoding "
                                             f"{channel.message_encoding!r} with schema encoding {encoding!r} "
                                             "(supported: cdr + ros2msg, protobuf, json)")
            self._cache[channel.id] = decoder
        return decoder(data)


def _field(message: Any, name: str, default: Any = None) -> Any:
    if isinstance(message, dict):
        return message.get(name, default)
    return getattr(message, name, default)


def _bytes(value: Any) -> bytes:
    if isinstance(value, str):  # JSON encodes bytes fields as base64 (Foxglove's convention)
        return base64.b64decode(value)
    if isinstance(value, list | tuple):
        return bytes(value)
    return bytes(value) if value is not None else b""


def normalise_16(values: np.ndarray, encoding: str, *, depth_max_m: float = 10.0) -> np.ndarray:
    """uint16 (or float32 depth) (H, W) -> uint8 with the fixed scale of the module docstring."""
    if encoding == "32FC1":
        depth = np.nan_to_num(values.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        return np.rint(np.clip(depth, 0.0, depth_max_m) * (255.0 / depth_max_m)).astype(np.uint8)
    v = values.astype(np.int64)
    top = int(round(depth_max_m * 1000)) if encoding == "16UC1" else 65535
    return ((np.minimum(v, top) * 255 + top // 2) // top).astype(np.uint8)


def raw_to_bgr(data: bytes, *, width: int, height: int, encoding: str, step: int = 0,
               big_endian: bool = False, depth_max_m: float = 10.0) -> np.ndarray:
    """Raw image bytes -> (height, width, 3) uint8 BGR. ``step`` 0 means tightly packed rows."""
    if encoding not in RAW_ENCODINGS:
        raise ValueError(f"unsupported raw image encoding {encoding!r}; supported: {', '.join(RAW_ENCODINGS)}")
    channels, kind = RAW_ENCODINGS[encoding]
    dtype = np.dtype(kind).newbyteorder(">" if big_endian else "<")
    row = width * channels * dtype.itemsize
    step = step or row
    if width <= 0 or height <= 0 or step < row:
        raise ValueError(f"bad image geometry {width}x{height}, step {step} (a row needs {row} bytes)")
    need = (height - 1) * step + row
    if len(data) < need:
        raise ValueError(f"{encoding} {width}x{height} step {step} needs {need} bytes, message has {len(data)}")
    rows = np.ndarray((height, row), dtype=np.uint8, buffer=data, strides=(step, 1))
    pixels = np.ascontiguousarray(rows).view(dtype).reshape(height, width, channels)
    if dtype.itemsize > 1:
        image = normalise_16(pixels[:, :, 0], encoding, depth_max_m=depth_max_m)
    else:
        image = pixels if channels > 1 else pixels[:, :, 0]
    if image.ndim == 2 and encoding not in _TO_BGR:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if encoding in _TO_BGR:
        return cv2.cvtColor(np.ascontiguousarray(image), _TO_BGR[encoding])
    return np.ascontiguousarray(image)


def compressed_to_bgr(data: bytes, format: str, *, depth_max_m: float = 10.0) -> np.ndarray:
    """JPEG/PNG/WebP bytes -> (H, W, 3) uint8 BGR; ``format`` as in the message ("jpeg",
    "rgb8; jpeg compressed bgr8", ...). An empty format is recognised from the magic bytes."""
    text = format.lower()
    codec = next((c for c in COMPRESSED_FORMATS if c in text), None) or ("jpeg" if "jpg" in text else None)
    if "compresseddepth" in text:
        codec = None  # its 12-byte header and inverse-depth coding are not handled
    if codec is None and not text.strip():
        codec = "jpeg" if data[:2] == b"\xff\xd8" else "png" if data[:8] == b"\x89PNG\r\n\x1a\n" else None
    if codec is None:
        raise ValueError(f"unsupported compressed image format {format!r}; supported: {', '.join(COMPRESSED_FORMATS)}")
    buffer = np.frombuffer(data, dtype=np.uint8)
    # JPEG goes through IMREAD_COLOR exactly as cv2.imread does; PNG keeps 16 bits and alpha to map them here.
    image = cv2.imdecode(buffer, cv2.IMREAD_COLOR if codec == "jpeg" else cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError(f"{codec} data ({len(data)} bytes) does not decode")
    if image.dtype == np.uint16:
        source = text.split(";")[0].strip().upper()
        gray = image if image.ndim == 2 else cv2.cvtColor(image[:, :, :3], cv2.COLOR_BGR2GRAY)
        image = normalise_16(gray, "16UC1" if source == "16UC1" else "mono16", depth_max_m=depth_max_m)
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


def message_to_bgr(message: Any, kind: str, *, depth_max_m: float = 10.0) -> np.ndarray:
    """A decoded image message (ROS 2 object, protobuf object or JSON dict) -> BGR uint8."""
    data = _bytes(_field(message, "data"))
    if kind == "compressed":
        return compressed_to_bgr(data, str(_field(message, "format", "") or ""), depth_max_m=depth_max_m)
    return raw_to_bgr(data, width=int(_field(message, "width", 0)), height=int(_field(message, "height", 0)),
                      encoding=str(_field(message, "encoding", "")), step=int(_field(message, "step", 0) or 0),
                      big_endian=bool(_field(message, "is_bigendian", False)), depth_max_m=depth_max_m)


@dataclass(frozen=True)
class _Lost:
    """A message of a damaged chunk: only its log time is known (from the chunk's message index,
    which lies outside the chunk), so frame numbers after it stay those of the intact log."""

    log_time: int
    chunk: str


def _lost_messages(f, chunk_index: ChunkIndex, ids: set[int]) -> list[tuple[int, int]] | None:
    """(log time, channel id) of the topic's messages in a chunk, from its message indexes; None
    when they cannot be read."""
    out = []
    try:
        for cid, offset in chunk_index.message_index_offsets.items():
            if cid not in ids:
                continue
            f.seek(offset + 1 + 8)  # opcode, record length
            out += [(t, cid) for t, _ in MessageIndex.read(ReadDataStream(f)).records]
    except Exception:
        return None
    return sorted(out)


def _indexed_in_log_time_order(path: Path, topic: str) -> Iterator[tuple[Schema | None, Channel, Message | _Lost]]:
    """What ``SeekingReader.iter_messages(topics=[topic])`` yields (same order), with every chunk's
    CRC checked: the messages of a chunk that fails it (or does not decompress) come out as
    :class:`_Lost` markers instead. A damaged chunk without a readable message index ends the
    iteration with a ProcessingError (the frames after it could not be numbered)."""
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
        ids = {cid for cid, ch in summary.channels.items() if ch.topic == topic}
        queue = make_message_queue(log_time_order=True)
        for _n, ci in enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset), start=1):
            if not ci.message_index_offsets or ids & set(ci.message_index_offsets):
                queue.push(ci)
        numbers = {ci.chunk_start_offset: n for n, ci in
                   enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset), start=1)}
        while queue:
            item = queue.pop()
            if not isinstance(item, ChunkIndex):
                yield item[0]
                continue
            try:
                f.seek(item.chunk_start_offset + 1 + 8)
                records = breakup_chunk(Chunk.read(ReadDataStream(f)), validate_crc=True)
            except Exception as exc:
                where = (f"chunk {numbers[item.chunk_start_offset]} of {len(numbers)} (bytes "
                         f"{item.chunk_start_offset}-{item.chunk_start_offset + item.chunk_length})")
                why = "fails its CRC check" if "crc" in str(exc).lower() else f"is damaged ({type(exc).__name__})"
                lost = _lost_messages(f, item, ids)
                if lost is None:
                    raise ProcessingError(f"{path}: {where} {why} and its message index is unreadable; "
                                          "stopped there") from None
                for k, (t, cid) in enumerate(lost):
                    queue.push(((None, summary.channels[cid], _Lost(t, f"{where} {why}")), item.chunk_start_offset, k))
                continue
            for index, record in enumerate(records):
                if isinstance(record, Message) and record.channel_id in ids:
                    channel = summary.channels[record.channel_id]
                    schema = None if channel.schema_id == 0 else summary.schemas[channel.schema_id]
                    queue.push(((schema, channel, record), item.chunk_start_offset, index))


def _in_log_time_order(path: Path, scan: _Scan, topic: str) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """The topic's messages sorted by log time (ties in file order), without holding the log."""
    if scan.indexed:
        yield from _indexed_in_log_time_order(path, topic)
        return
    ids = {cid for cid, ch in scan.channels.items() if ch.topic == topic}
    times = [(t, cid) for cid in ids for t in scan.log_times.get(cid, [])]
    # log_times are per channel; a topic usually has one channel. Re-derive the file order of the
    # topic's messages on the way and release each as soon as every earlier-stamped one is out.
    order = sorted(times)
    pending: dict[int, list[tuple]] = {}
    expected = iter(order)
    want = next(expected, None)
    schemas, channels = {}, {}
    for record in _stream(path, []):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message) and record.channel_id in ids and record.channel_id in channels:
            channel = channels[record.channel_id]
            pending.setdefault(record.log_time, []).append((schemas.get(channel.schema_id), channel, record))
            while want is not None and pending.get(want[0]):
                yield pending[want[0]].pop(0)
                if not pending[want[0]]:
                    del pending[want[0]]
                want = next(expected, None)
        elif isinstance(record, Footer):
            break


def _checked(path: Path, messages: Iterator) -> Iterator:
    """Damage inside an indexed file (a chunk that does not decompress) as an InputError."""
    read = 0
    while True:
        try:
            item = next(messages)
        except StopIteration:
            return
        except ProcessingError:
            raise
        except Exception as exc:
            raise InputError(path, f"damaged after {read} messages of the topic: {type(exc).__name__}: {exc}") from None
        read += 1
        yield item


def iter_mcap_frames(path: str | Path, *, topic: str | None = None, start: int = 1, end: int | None = None,
                     depth_max_m: float = 10.0) -> Iterator[Frame]:
    """Frames of one image topic, numbered from 1 in log-time order; ``start``..``end`` inclusive.

    ``topic`` None takes the only image topic (several -> InputError naming them); a base topic
    ``/x`` whose images are on ``/x/compressed`` (image_transport naming) finds them. Raises
    InputError for a missing/non-image topic, an unknown encoding or a message that does not decode.
    """
    path = Path(path)
    scan = _scan(path)
    chosen = _resolve_topic(path, _topics(scan), topic)
    _warn_truncated(path, scan)
    kind = IMAGE_SCHEMAS[chosen.schema_name]
    decoders = _Decoders(path)
    lost: dict[str, list[int]] = {}  # damaged chunk -> frames of this run it held
    for index, (schema, channel, message) in enumerate(_checked(path, _in_log_time_order(path, scan, chosen.topic)),
                                                       start=1):
        if index < start:
            continue
        if end is not None and index > end:
            break
        if isinstance(message, _Lost):
            lost.setdefault(message.chunk, []).append(index)
            continue
        try:
            image = message_to_bgr(decoders.decode(schema, channel, message.data), kind, depth_max_m=depth_max_m)
        except InputError:
            raise
        except Exception as exc:
            raise InputError(path, f"topic {chosen.topic!r}, message {index} ({chosen.schema_name}): {exc}") from None
        yield Frame(index, int(message.log_time), image)
    if lost:
        # After every intact frame went through: the run keeps them and is marked partial.
        parts = [f"{chunk}: frame{'s' if len(frames) > 1 else ''} {_spans(frames)} lost"
                 for chunk, frames in lost.items()]
        raise ProcessingError(f"{path}: {'; '.join(parts)} (topic {chosen.topic}; the other frames were analysed)")


def _spans(numbers: list[int]) -> str:
    """[3, 4, 5, 9] -> "3-5, 9"."""
    out, first, prev = [], numbers[0], numbers[0]
    for n in numbers[1:] + [None]:  # type: ignore[list-item]
        if n is not None and n == prev + 1:
            prev = n
            continue
        out.append(str(first) if first == prev else f"{first}-{prev}")
        if n is not None:
            first = prev = n
    return ", ".join(out)
