"""MCAP robot logs: reading every supported image message type/encoding, truncated recordings,
topic choice, the Foxglove results writer, and ``groupleader inspect``."""

from __future__ import annotations

import base64
import json
import re
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_protobuf.writer import Writer as ProtobufWriter
from mcap_ros2.writer import Writer as Ros2Writer

from groupleader.cli.main import cli
from groupleader.core.errors import InputError
from groupleader.core.types import (
    LEADER,
    MEMBER,
    NON_MEMBER,
    UNASSIGNED,
    Detections,
    Frame,
    FrameResult,
    LeaderState,
    MotionBox,
)
from groupleader.io.mcap_io import (
    McapResultWriter,
    foxglove_message_class,
    image_topics,
    iter_mcap_frames,
    list_topics,
    mcap_info,
    raw_to_bgr,
)
from groupleader.io.mcap_write import HEADING_COLOR, LINE_LIST, LINE_LOOP, MOTION_COLOR, ROLE_COLORS, UNDECIDED_COLOR

TIME_MSG = "builtin_interfaces/Time stamp\nstring frame_id\n"
HEADER_DEFS = ("================================================================================\n"
               "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
               "================================================================================\n"
               "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
ROS_IMAGE = ("std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
             "uint32 step\nuint8[] data\n" + HEADER_DEFS)
ROS_COMPRESSED = "std_msgs/Header header\nstring format\nuint8[] data\n" + HEADER_DEFS
T0 = 1_700_000_000 * 10**9
H, W = 24, 32


def scene(k: int) -> np.ndarray:
    """Deterministic (H, W, 3) BGR noise, different for every k."""
    return np.random.default_rng(k).integers(0, 256, size=(H, W, 3), dtype=np.uint8)


def gray(k: int) -> np.ndarray:
    return scene(k)[:, :, 1].copy()


# --- message bodies: (fields, expected BGR) for one frame k ---------------------------------

def raw_fields(encoding: str, k: int, *, big: bool = False) -> tuple[dict, np.ndarray]:
    """Raw image fields with a padded row stride (step > width * bytes per pixel)."""
    if encoding == "bgr8":
        pix, want = scene(k), scene(k)
    elif encoding == "rgb8":
        pix, want = scene(k)[:, :, ::-1], scene(k)
    elif encoding == "mono8":
        pix, want = gray(k), np.dstack([gray(k)] * 3)
    elif encoding == "mono16":
        # v = 256 g + 128: v * 255/65535 = g - g/257 + 0.498 lies within g +- 0.5, so rounds to g;
        # its two bytes differ (g, 128), so reading with the wrong byte order would fail.
        v = gray(k).astype(np.uint16) * 256 + 128
        pix, want = v.astype(">u2" if big else "<u2"), np.dstack([gray(k)] * 3)
    elif encoding == "16UC1":
        # depth mm = g * 40 (0..10200): 10 m -> 255, so expected = round(min(g*40, 10000) * 255 / 10000).
        mm = gray(k).astype(np.uint16) * 40
        exp = ((np.minimum(mm.astype(np.int64), 10000) * 255 + 5000) // 10000).astype(np.uint8)
        pix, want = mm.astype(">u2" if big else "<u2"), np.dstack([exp] * 3)
    else:
        raise AssertionError(encoding)
    pix = np.ascontiguousarray(pix).reshape(H, -1).view(np.uint8)
    step = pix.shape[1] + 6
    padded = np.zeros((H, step), dtype=np.uint8)
    padded[:, : pix.shape[1]] = pix
    return dict(height=H, width=W, encoding=encoding, is_bigendian=int(big), step=step,
                data=padded.tobytes()), want


def compressed_fields(fmt: str, k: int) -> tuple[dict, np.ndarray]:
    ext = ".png" if "png" in fmt else ".jpg"
    ok, buf = cv2.imencode(ext, scene(k))
    assert ok
    want = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if ext == ".png":
        assert np.array_equal(want, scene(k))  # lossless: the expected frame is the scene itself
    return dict(format=fmt, data=buf.tobytes()), want


def write_ros2(path: Path, topics: dict[str, tuple[str, str]], n: int = 3, *, chunk_size: int = 1 << 20) -> dict:
    """topics: name -> ("raw"|"compressed", encoding/format). Returns name -> list of expected images."""
    expected: dict[str, list] = {}
    with open(path, "wb") as f:
        writer = Ros2Writer(f, chunk_size=chunk_size)
        for topic, (kind, enc) in topics.items():
            schema = writer.register_msgdef(*(("sensor_msgs/msg/Image", ROS_IMAGE) if kind == "raw"
                                              else ("sensor_msgs/msg/CompressedImage", ROS_COMPRESSED)))
            for k in range(n):
                # ROS messages carry is_bigendian: write the 16-bit ones big-endian to prove it is honoured
                fields, want = raw_fields(enc, k, big=True) if kind == "raw" else compressed_fields(enc, k)
                t = T0 + k * 100_000_000
                msg = {"header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "cam"}, **fields}
                writer.write_message(topic, schema, msg, log_time=t, publish_time=t)
                expected.setdefault(topic, []).append(want)
        writer.finish()
    return expected


def foxglove_fields(kind: str, enc: str, k: int) -> tuple[dict, np.ndarray]:
    if kind == "raw":
        fields, want = raw_fields(enc, k)
        fields.pop("is_bigendian")  # foxglove.RawImage has no such field: always little-endian
        return fields, want
    return compressed_fields(enc, k)


def write_protobuf(path: Path, kind: str, enc: str, n: int = 3) -> list:
    cls = foxglove_message_class("foxglove.RawImage" if kind == "raw" else "foxglove.CompressedImage")
    expected = []
    with ProtobufWriter(str(path)) as writer:
        for k in range(n):
            fields, want = foxglove_fields(kind, enc, k)
            t = T0 + k * 100_000_000
            msg = cls(frame_id="cam", **fields)
            msg.timestamp.seconds, msg.timestamp.nanos = t // 10**9, t % 10**9
            writer.write_message("/cam", msg, log_time=t, publish_time=t)
            expected.append(want)
    return expected


def write_json(path: Path, kind: str, enc: str, log_times: list[int], *, chunked: bool = True) -> list:
    """foxglove.RawImage / CompressedImage with the json message encoding; bytes as base64."""
    name = "foxglove.RawImage" if kind == "raw" else "foxglove.CompressedImage"
    expected = []
    with open(path, "wb") as f:
        writer = McapWriter(f, use_chunking=chunked)
        writer.start(profile="", library="test")
        schema = {"type": "object", "title": name, "properties": {"data": {"type": "string", "contentEncoding": "base64"}}}
        sid = writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
        cid = writer.register_channel("/cam", "json", sid)
        for k, t in enumerate(log_times):
            fields, want = foxglove_fields(kind, enc, k)
            fields["data"] = base64.b64encode(fields["data"]).decode()
            body = {"timestamp": {"sec": t // 10**9, "nsec": t % 10**9}, "frame_id": "cam", **fields}
            writer.add_message(cid, log_time=t, data=json.dumps(body).encode(), publish_time=t)
            expected.append(want)
        writer.finish()
    return expected


def frames(path, **kw) -> list[Frame]:
    return list(iter_mcap_frames(path, **kw))


def assert_frames(got: list[Frame], expected: list[np.ndarray], times: list[int] | None = None) -> None:
    assert [f.index for f in got] == list(range(1, len(expected) + 1))
    for f, want in zip(got, expected):
        assert f.image.dtype == np.uint8 and f.image.shape == (H, W, 3)
        assert np.array_equal(f.image, want), f"frame {f.index} differs"
    if times is not None:
        assert [f.time_ns for f in got] == times


# --- the shared real recording -------------------------------------------------------------

def test_pets_mcap_frames_equal_the_jpegs(shared_datasets):
    pets_mcap = shared_datasets / "pets09-s3mf1-mcap" / "pets09_s3mf1_compressed.mcap"
    pets_img = shared_datasets / "pets09-s3mf1" / "img"
    if not pets_mcap.is_file() or not pets_img.is_dir():
        pytest.skip("shared PETS09 S3-MF1 MCAP or its JPEGs not present")
    got = frames(pets_mcap)
    assert len(got) == 107
    period = 10**9 // 7  # make_mcap.py: 7 fps from 1236000000 s
    for f in got[:5] + got[-1:]:
        want = cv2.imread(str(pets_img / f"frame_{f.index:04d}.jpg"))
        assert np.array_equal(f.image, want), f.index
        assert f.time_ns == 1_236_000_000 * 10**9 + (f.index - 1) * period
    # image_transport naming: the base topic finds /compressed; start/end are 1-based inclusive
    part = frames(pets_mcap, topic="/camera/image_raw", start=105, end=106)
    assert [f.index for f in part] == [105, 106]
    assert np.array_equal(part[1].image, got[105].image)
    assert image_topics(pets_mcap)[0].count == 107


# --- round trips, one per message type and encoding ------------------------------------------

@pytest.mark.parametrize("kind,enc", [("raw", "bgr8"), ("raw", "rgb8"), ("raw", "mono8"), ("raw", "mono16"),
                                      ("raw", "16UC1"), ("compressed", "jpeg"), ("compressed", "png"),
                                      ("compressed", "rgb8; jpeg compressed bgr8")])
def test_ros2_round_trip(tmp_path, kind, enc):
    path = tmp_path / "ros2.mcap"
    expected = write_ros2(path, {"/cam": (kind, enc)})["/cam"]
    assert_frames(frames(path), expected, [T0, T0 + 100_000_000, T0 + 200_000_000])
    [info] = list_topics(path)
    assert (info.topic, info.message_encoding, info.count) == ("/cam", "cdr", 3)


@pytest.mark.parametrize("kind,enc", [("raw", "bgr8"), ("raw", "mono16"), ("compressed", "jpeg"), ("compressed", "png")])
def test_foxglove_protobuf_round_trip(tmp_path, kind, enc):
    path = tmp_path / "pb.mcap"
    expected = write_protobuf(path, kind, enc)
    assert_frames(frames(path), expected)
    assert list_topics(path)[0].message_encoding == "protobuf"


@pytest.mark.parametrize("kind,enc", [("raw", "rgb8"), ("raw", "16UC1"), ("compressed", "jpeg"), ("compressed", "png")])
def test_foxglove_json_round_trip(tmp_path, kind, enc):
    path = tmp_path / "json.mcap"
    times = [T0 + 10, T0 + 20, T0 + 30]
    expected = write_json(path, kind, enc, times)
    assert_frames(frames(path), expected, times)


def test_unindexed_file_comes_out_in_log_time_order(tmp_path):
    # Written in file order 3,1,2,5,4 without chunks, so there is no index and the reader streams.
    path = tmp_path / "unordered.mcap"
    times = [T0 + 3, T0 + 1, T0 + 2, T0 + 5, T0 + 4]
    expected = write_json(path, "raw", "bgr8", times, chunked=False)
    got = frames(path)
    order = np.argsort(times)
    assert_frames(got, [expected[i] for i in order], sorted(times))
    assert [f.index for f in frames(path, start=2, end=3)] == [2, 3]


# --- pixel conversions with hand-computed values --------------------------------------------

def test_raw_conversions_by_hand():
    px = np.array([[[10, 20, 30, 40], [50, 60, 70, 80]]], dtype=np.uint8)  # one row, two 4-byte pixels
    assert raw_to_bgr(px.tobytes(), width=2, height=1, encoding="bgra8").tolist() == [[[10, 20, 30], [50, 60, 70]]]
    assert raw_to_bgr(px.tobytes(), width=2, height=1, encoding="rgba8").tolist() == [[[30, 20, 10], [70, 60, 50]]]
    assert raw_to_bgr(bytes([7, 9]), width=2, height=1, encoding="8UC1").tolist() == [[[7, 7, 7], [9, 9, 9]]]
    assert raw_to_bgr(bytes([1, 2, 3]), width=1, height=1, encoding="8UC3").tolist() == [[[1, 2, 3]]]
    # 32FC1 depth in metres, 0..10 m -> 0..255: 2.5 m = 1/4 -> 63.75 -> 64; NaN and inf -> 0; 20 m clips.
    depth = np.array([0.0, 2.5, 10.0, np.nan, 20.0, np.inf], dtype="<f4")
    assert raw_to_bgr(depth.tobytes(), width=6, height=1, encoding="32FC1")[0, :, 0].tolist() == [0, 64, 255, 0, 255, 0]
    # 16UC1 depth in mm: 5000 mm = half of 10 m -> 127.5 -> 128; beyond 10 m clips to 255.
    mm = np.array([0, 5000, 10000, 12000], dtype=">u2")
    got = raw_to_bgr(mm.tobytes(), width=4, height=1, encoding="16UC1", big_endian=True)
    assert got[0, :, 2].tolist() == [0, 128, 255, 255]
    # mono16 uses the full range: 65535 -> 255, 257 -> 1, 32768 -> 127.5 -> 128.
    v = np.array([0, 257, 32768, 65535], dtype="<u2")
    assert raw_to_bgr(v.tobytes(), width=4, height=1, encoding="mono16")[0, :, 0].tolist() == [0, 1, 128, 255]


def test_bayer_and_yuv_flat_colours():
    b, g, r = 10, 120, 200
    mosaic = np.empty((8, 8), dtype=np.uint8)  # RGGB: R G / G B
    mosaic[0::2, 0::2], mosaic[0::2, 1::2], mosaic[1::2, 0::2], mosaic[1::2, 1::2] = r, g, g, b
    got = raw_to_bgr(mosaic.tobytes(), width=8, height=8, encoding="bayer_rggb8")
    assert np.abs(got[2:6, 2:6].astype(int) - [b, g, r]).max() <= 2
    uyvy = np.full((2, 8), 128, dtype=np.uint8)  # Y = U = V = 128 is mid grey
    assert np.abs(raw_to_bgr(uyvy.tobytes(), width=4, height=2, encoding="uyvy").astype(int) - 128).max() <= 2


# --- damaged files, topic choice, bad input -------------------------------------------------

@pytest.mark.parametrize("chunked", [True, False])
def test_truncated_file_reads_a_prefix_with_a_warning(tmp_path, chunked):
    full = tmp_path / "full.mcap"
    if chunked:
        # PNG noise does not compress, so a 4 KB chunk holds about one frame: many chunks.
        expected = write_ros2(full, {"/cam": ("compressed", "png")}, n=20, chunk_size=4096)["/cam"]
    else:
        expected = write_json(full, "raw", "bgr8", [T0 + k for k in range(20)], chunked=False)
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.warns(RuntimeWarning, match="truncated"):
        got = frames(cut)
    assert 5 <= len(got) < 20
    assert_frames(got, expected[: len(got)])
    with pytest.warns(RuntimeWarning):
        assert mcap_info(cut)["truncated"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the whole file gives no warning
        assert len(frames(full)) == 20


def test_several_image_topics_need_a_choice(tmp_path):
    path = tmp_path / "two.mcap"
    expected = write_ros2(path, {"/front/image_raw": ("raw", "bgr8"), "/rear/image_raw/compressed": ("compressed", "png")})
    with pytest.raises(InputError) as err:
        frames(path)
    assert "/front/image_raw" in str(err.value) and "/rear/image_raw/compressed" in str(err.value)
    with pytest.raises(InputError, match="no topic '/side'.*/front/image_raw"):
        frames(path, topic="/side")
    assert_frames(frames(path, topic="/rear/image_raw"), expected["/rear/image_raw/compressed"])
    assert [t.topic for t in image_topics(path)] == ["/front/image_raw", "/rear/image_raw/compressed"]


def test_bad_inputs_are_input_errors(tmp_path):
    path = tmp_path / "odd.mcap"
    write_ros2(path, {"/cam": ("raw", "bgr8")}, n=1)
    with open(path, "wb") as f:  # an encoding nobody supports
        writer = Ros2Writer(f)
        schema = writer.register_msgdef("sensor_msgs/msg/Image", ROS_IMAGE)
        writer.write_message("/cam", schema, {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                                              "height": 1, "width": 1, "encoding": "hsv8", "is_bigendian": 0,
                                              "step": 3, "data": b"abc"}, log_time=1)
        writer.finish()
    with pytest.raises(InputError, match="hsv8"):
        frames(path)
    chatter = tmp_path / "chatter.mcap"
    with open(chatter, "wb") as f:  # a log with no image topic at all
        writer = Ros2Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        writer.write_message("/chatter", schema, {"data": "hi"}, log_time=1)
        writer.finish()
    assert [(t.topic, t.schema_name, t.count, t.is_image) for t in list_topics(chatter)] == [
        ("/chatter", "std_msgs/msg/String", 1, False)]
    with pytest.raises(InputError, match="no image topic.*/chatter"):
        frames(chatter)
    with pytest.raises(InputError, match="'/chatter' carries std_msgs/msg/String messages, not images"):
        frames(chatter, topic="/chatter")
    text = tmp_path / "notes.mcap"
    text.write_text("not a log\n")
    with pytest.raises(InputError, match="not an MCAP"):
        list_topics(text)
    with pytest.raises(InputError, match="no such file"):
        frames(tmp_path / "missing.mcap")


# --- the results writer ----------------------------------------------------------------------

def result(k: int, *, heading=(1.5, -2.0)) -> FrameResult:
    det = Detections(np.array([[2, 3, 8, 16], [14, 4, 6, 12], [22, 2, 5, 10], [1, 1, 2, 2]], float),
                     track_ids=np.array([1, 2, 3, -1]), roles=np.array([LEADER, MEMBER, NON_MEMBER, UNASSIGNED], object))
    leader = LeaderState(box=(2.0, 3.0, 8.0, 16.0), psr=9.0, lost=False, heading=heading, magnitude=2.5)
    return FrameResult(Frame(k, T0 + k * 50_000_000, scene(k)), MotionBox(1, 2, 20, 18), det, leader=leader)


def read_annotations(path: Path) -> tuple[dict, list]:
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoderFactory()])
        summary = reader.get_summary()
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        decoded = [(m.log_time, d) for _, ch, m, d in reader.iter_decoded_messages(topics=["/groupleader/annotations"])]
    return counts, decoded


def rgba(c) -> tuple:
    return (c.r, c.g, c.b, c.a)


def test_results_writer_round_trip(tmp_path):
    out = tmp_path / "run" / "results.mcap"
    with McapResultWriter(out) as writer:
        for k in range(1, 5):
            writer.write(result(k))
    assert not (tmp_path / "run" / "results.mcap.partial").exists()
    counts, decoded = read_annotations(out)
    assert counts == {"/groupleader/annotations": 4, "/camera/image": 4}
    assert [t for t, _ in decoded] == [T0 + k * 50_000_000 for k in range(1, 5)]
    _, msg = decoded[0]
    loops = [p for p in msg.points if p.type == LINE_LOOP]
    assert len(loops) == 5  # four people + the motion box
    assert [rgba(p.outline_color) for p in loops] == [ROLE_COLORS[LEADER], ROLE_COLORS[MEMBER],
                                                      ROLE_COLORS[NON_MEMBER], UNDECIDED_COLOR, MOTION_COLOR]
    assert [(q.x, q.y) for q in loops[1].points] == [(14, 4), (20, 4), (20, 16), (14, 16)]
    assert [t.text for t in msg.texts] == ["leader 1", "member 2", "non-member 3", "unassigned"]
    assert msg.points[0].timestamp.seconds == (T0 + 50_000_000) // 10**9
    assert msg.points[0].timestamp.nanos == 50_000_000
    [arrow] = [p for p in msg.points if p.type == LINE_LIST]
    # from the leader box centroid (2 + 8/2, 3 + 16/2) = (6, 11) to it + 10 * (1.5, -2) = (21, -9)
    assert (arrow.points[0].x, arrow.points[0].y, arrow.points[1].x, arrow.points[1].y) == (6, 11, 21, -9)
    assert len(arrow.points) == 6 and rgba(arrow.outline_color) == HEADING_COLOR
    # the images come back through the reader as the quality-90 JPEGs of the scenes, same stamps
    back = frames(out, topic="/camera/image")
    assert [f.time_ns for f in back] == [T0 + k * 50_000_000 for k in range(1, 5)]
    jpeg = cv2.imencode(".jpg", scene(1), [cv2.IMWRITE_JPEG_QUALITY, 90])[1]
    assert np.array_equal(back[0].image, cv2.imdecode(jpeg, cv2.IMREAD_COLOR))


def test_results_writer_without_images_and_on_error(tmp_path):
    out = tmp_path / "ann.mcap"
    with McapResultWriter(out, write_images=False) as writer:
        writer.write(result(1, heading=None))
    counts, decoded = read_annotations(out)
    assert counts == {"/groupleader/annotations": 1}
    assert not [p for p in decoded[0][1].points if p.type == LINE_LIST]  # no heading yet, no arrow
    failed = tmp_path / "failed.mcap"
    with pytest.raises(RuntimeError):
        with McapResultWriter(failed) as writer:
            writer.write(result(1))
            raise RuntimeError("boom")
    assert not failed.exists() and not (tmp_path / "failed.mcap.partial").exists()


# --- inspect --------------------------------------------------------------------------------

def test_inspect_mcap_video_and_folder(tmp_path):
    runner = CliRunner()
    path = tmp_path / "two.mcap"
    write_ros2(path, {"/front/image_raw": ("raw", "bgr8"), "/rear/image_raw/compressed": ("compressed", "png")}, n=4)
    res = runner.invoke(cli, ["inspect", str(path)])
    assert res.exit_code == 0, res.output
    assert "8 messages" in res.output and "profile ros2" in res.output
    assert "/front/image_raw  sensor_msgs/msg/Image  cdr  4  [image]" in res.output
    assert "/rear/image_raw/compressed  sensor_msgs/msg/CompressedImage  cdr  4  [image]" in res.output
    assert "(0.300 s" in res.output  # 4 frames 0.1 s apart

    video = tmp_path / "clip.avi"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (W, H))
    for k in range(5):
        vw.write(scene(k))
    vw.release()
    res = runner.invoke(cli, ["inspect", str(video)])
    assert res.exit_code == 0, res.output
    assert "5 frames, 32x24, 10.000 fps, duration 0.50 s" in res.output

    folder = tmp_path / "img"
    folder.mkdir()
    for k in range(3):
        cv2.imwrite(str(folder / f"{k:06d}.png"), scene(k))
    res = runner.invoke(cli, ["inspect", str(folder)])
    assert res.exit_code == 0 and "3 images, 32x24" in res.output

    res = runner.invoke(cli, ["inspect", str(tmp_path / "missing.mcap")])
    assert res.exit_code == 2 and "no such file" in res.output


def test_inspect_counts_the_frames_a_cut_file_really_has_and_names_a_mot_sequence(tmp_path):
    rng = np.random.default_rng(0)
    video = tmp_path / "cut.avi"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    for _ in range(20):
        vw.write(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
    vw.release()
    with open(video, "r+b") as fh:
        fh.truncate(video.stat().st_size // 2)
    res = CliRunner().invoke(cli, ["inspect", str(video)])
    assert res.exit_code == 0, res.output
    real = int(re.search(r"video, (\d+) frames", res.output).group(1))
    assert 0 < real < 20 and "(the header says 20; the file is cut short)" in res.output
    assert f"duration {real / 10:.2f} s" in res.output

    seq = tmp_path / "SEQ"
    (seq / "img1").mkdir(parents=True)
    for k in range(1, 4):
        cv2.imwrite(str(seq / "img1" / f"{k:06d}.png"), scene(k))
    (seq / "seqinfo.ini").write_text("[Sequence]\nname=SEQ\nimDir=img1\nframeRate=7\nseqLength=3\n")
    res = CliRunner().invoke(cli, ["inspect", str(seq)])
    assert res.exit_code == 0 and f"{seq}: MOT sequence, images in img1/, 3 images" in res.output
    assert "7.000 fps" in res.output and "image folder" not in res.output
