"""Frame sources: video files, image folders, MOT sequence folders and MCAP robot logs.

Every source yields :class:`~groupleader.core.types.Frame` numbered from 1 (as MOT ``gt.txt``), in
order, one at a time, so nothing holds the whole video.
"""

from __future__ import annotations

import configparser
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.errors import InputError, ProcessingError
from groupleader.core.types import Frame

# FFmpeg prints its own decode complaints to stderr ("moov atom not found", "No JPEG data"); we
# report each failure as one line of ours instead. Read lazily by OpenCV, so setting it here works.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm"}
VIDEO_SUFFIXES = {".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv", ".flv"}
DEFAULT_FPS = 25.0
#: Frame rates accepted from a user (``--fps``) or a MOT ``seqinfo.ini``: one frame in 1000 s to a
#: million a second; outside that, frame times (ns) overflow or collapse onto one another.
MIN_FPS, MAX_FPS = 1e-3, 1e6


def check_fps(value: object, where: object, what: str = "--fps") -> float:
    """``value`` as a frame rate, or an InputError naming ``where`` and ``what``."""
    try:
        fps = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(where, f"{what} must be a number of frames per second, got {value!r}") from None
    if not (MIN_FPS <= fps <= MAX_FPS):  # also false for NaN
        raise InputError(where, f"{what} must be between {MIN_FPS:g} and {MAX_FPS:g} frames per second, "
                                f"got {value!r}")
    return fps


@dataclass
class Source:
    """A frame source. ``total_frames`` is None when unknown before reading (MCAP counts it)."""

    path: Path
    kind: str  # "video" | "images" | "mcap"
    fps: float
    total_frames: int | None
    start: int = 1
    end: int | None = None
    topic: str | None = None
    images: list[Path] | None = None
    #: Where ``fps`` comes from: "container", "seqinfo.ini", "--fps", "log times", or "assumed"
    #: (nothing says; DEFAULT_FPS is used and frame times are only as right as that guess).
    fps_source: str = "container"
    #: What choosing the images of a folder left out or noticed (ignored files, number gaps).
    notes: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """A short name for run folders: the file stem, or the sequence folder's name."""
        if self.kind == "images" and self.path.name.lower() in {"img", "img1", "images", "frames"}:
            return self.path.parent.name
        return self.path.stem if self.path.is_file() else self.path.name

    @property
    def frames_to_read(self) -> int | None:
        """How many frames iterating will yield, when known."""
        if self.total_frames is None:
            return None
        last = self.total_frames if self.end is None else min(self.end, self.total_frames)
        return max(0, last - self.start + 1)

    def describe(self) -> dict:
        # "resolved": the absolute path too, so `render` finds the frames of a run analysed from
        # another working directory (the path as given is relative to that directory).
        out = {"path": str(self.path), "resolved": str(self.path.resolve()), "kind": self.kind, "fps": self.fps,
               "total_frames": self.total_frames, "start": self.start, "end": self.end,
               "topic": self.topic, "fps_source": self.fps_source}
        if self.fps_source == "assumed":
            out["fps_note"] = (f"the frame rate of {self.path.name} is unknown; {self.fps:g} fps assumed "
                               "(pass --fps to set it)")
        if self.notes:
            out["notes"] = list(self.notes)
        return out

    def __iter__(self) -> Iterator[Frame]:
        if self.kind == "video":
            return _iter_video(self)
        if self.kind == "images":
            return _iter_images(self)
        from groupleader.io.mcap_io import iter_mcap_frames

        return iter_mcap_frames(self.path, topic=self.topic, start=self.start, end=self.end)


def _number_key(path: Path) -> tuple:
    """Sort key: the last number in the file name (``frame_0012`` < ``frame_0100``), then name."""
    numbers = re.findall(r"\d+", path.stem)
    return (int(numbers[-1]) if numbers else -1, path.name)


def list_images(folder: Path) -> list[Path]:
    """Image files of ``folder`` sorted by the number in their name."""
    return sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                  key=_number_key)


def _pattern(path: Path) -> tuple[str, str] | None:
    """The numbering pattern of an image name (``frame_0012.jpg`` -> ("frame_#", ".jpg")); None
    for a name without a number (``cover.jpg``)."""
    found = list(re.finditer(r"\d+", path.stem))
    if not found:
        return None
    last = found[-1]
    return path.stem[:last.start()] + "#" + path.stem[last.end():], path.suffix.lower()


def _names(paths: list[Path], limit: int = 3) -> str:
    shown = ", ".join(p.name for p in paths[:limit])
    return shown + (f" and {len(paths) - limit} more" if len(paths) > limit else "")


def frame_images(folder: Path) -> tuple[list[Path], tuple[str, ...]]:
    """The images of ``folder`` that are its frames, in frame order, and notes on what was left out.

    Frames are the images numbered in one pattern (``000001.jpg`` ...): an image without a
    number (``cover.jpg``) beside them is left out (and noted), never made frame 1. Two numbering
    patterns (``0004.jpg`` and ``0004.png``, ``a_01.jpg`` and ``b_01.jpg``) or one number twice
    (``7.jpg`` and ``007.jpg``) would shift frames against ground truth, so they are an
    InputError naming the files. A folder of unnumbered images is taken in name order.
    """
    images = list_images(folder)
    numbered = [p for p in images if _pattern(p) is not None]
    if not numbered:
        return images, ()
    patterns: dict[tuple[str, str], list[Path]] = {}
    for p in numbered:
        patterns.setdefault(_pattern(p), []).append(p)  # type: ignore[arg-type]
    if len(patterns) > 1:
        groups = sorted(patterns.values(), key=lambda g: (-len(g), g[0].name))
        raise InputError(folder, "images are numbered in " + str(len(groups)) + " patterns ("
                         + "; ".join(_names(g, 2) for g in groups[:3])
                         + "), so which is frame 1 is ambiguous; keep one kind of image in the folder")
    frames = numbered
    numbers = [_number_key(p)[0] for p in frames]
    twice = [p for p, q, n, m in zip(frames, frames[1:], numbers, numbers[1:]) if n == m]
    if twice:
        k = frames.index(twice[0])
        raise InputError(folder, f"{frames[k].name} and {frames[k + 1].name} both have number {numbers[k]}, "
                                 "so frames would shift; keep one of them")
    notes = []
    left_out = [p for p in images if _pattern(p) is None]
    if left_out:
        notes.append(f"{len(left_out)} image(s) without a frame number left out: {_names(left_out)}")
    gaps = [(n, m) for n, m in zip(numbers, numbers[1:]) if m != n + 1]
    if gaps:
        n, m = gaps[0]
        notes.append(f"image numbers skip {len(gaps)} time(s) (first after {frames[numbers.index(n)].name}, "
                     f"next {m}); frames are counted in order, so the numbers in names and frame numbers part there")
    return frames, tuple(notes)


def _read_seqinfo(folder: Path) -> configparser.SectionProxy | None:
    ini = folder / "seqinfo.ini"
    if not ini.is_file():
        return None
    parser = configparser.ConfigParser()
    try:
        parser.read(ini)
        return parser["Sequence"]
    except (configparser.Error, KeyError) as exc:
        raise InputError(ini, f"not a MOT seqinfo.ini ({exc.__class__.__name__})") from None


def open_source(path: str | Path, *, start: int = 1, end: int | None = None,
                topic: str | None = None, fps: float | None = None) -> Source:
    """Open a video file, an image folder, a MOT sequence folder or an MCAP file.

    ``start``/``end`` are 1-based inclusive frame numbers. Raises :class:`InputError` with a
    one-line reason for anything that is not a readable source.
    """
    path = Path(path)
    if fps is not None:
        fps = check_fps(fps, path)
    if start < 1:
        raise InputError(path, f"--start must be >= 1, got {start}")
    if end is not None and end < start:
        raise InputError(path, f"--end ({end}) is before --start ({start})")
    if not path.exists():
        raise InputError(path, "no such file or folder")
    if path.is_dir():
        return _open_folder(path, start=start, end=end, fps=fps)
    if path.stat().st_size == 0:
        raise InputError(path, "file is empty (0 bytes)")
    suffix = path.suffix.lower()
    if suffix == ".mcap":
        return _open_mcap(path, start=start, end=end, topic=topic, fps=fps)
    if suffix in IMAGE_SUFFIXES:
        raise InputError(path, "a single image is not a video; pass the folder that holds the frames")
    return _open_video(path, start=start, end=end, fps=fps)


def _open_folder(path: Path, *, start: int, end: int | None, fps: float | None) -> Source:
    info = _read_seqinfo(path)
    folder_fps = fps
    fps_source = "--fps" if fps else "assumed"
    if info is not None:
        if fps is None and info.get("frameRate") is not None:
            folder_fps = check_fps(info.get("frameRate"), path / "seqinfo.ini", "frameRate")
            fps_source = "seqinfo.ini"
        image_dir = path / info.get("imDir", "img1")
        if image_dir.is_dir():
            path = image_dir
        else:
            # Some MOT copies ship the sequence as a video beside seqinfo.ini instead of img1/.
            videos = sorted(p for p in path.iterdir() if p.suffix.lower() in VIDEO_SUFFIXES)
            if len(videos) == 1:
                return _open_video(videos[0], start=start, end=end, fps=folder_fps,
                                   fps_source=fps_source if folder_fps else None)
            raise InputError(path, f"seqinfo.ini names image folder {image_dir.name!r}, which is missing")
    images = list_images(path)
    if not images:
        for sub in ("img1", "img", "images"):
            if (path / sub).is_dir():
                inner = _open_folder(path / sub, start=start, end=end, fps=folder_fps)
                if fps_source == "seqinfo.ini":
                    inner.fps_source = fps_source
                return inner
        # A folder holding one recording (a log and its README, say) is a common thing to pass:
        # name the file rather than guess, since a second one may be added later.
        recordings = sorted(p.name for p in path.iterdir()
                            if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES | {".mcap"})
        if recordings:
            shown = ", ".join(recordings[:3]) + (f" and {len(recordings) - 3} more" if len(recordings) > 3 else "")
            raise InputError(path, f"folder holds no images but holds {shown}; pass the file itself "
                                   f"(groupleader analyze {path / recordings[0]})")
        raise InputError(path, "folder holds no images (.jpg, .png, ...) and no seqinfo.ini")
    images, notes = frame_images(path)
    _check_start(path, start, len(images), "images")
    return Source(path, "images", folder_fps or DEFAULT_FPS, len(images), start, end, images=images,
                  fps_source=fps_source, notes=notes)


def _check_start(path: Path, start: int, count: int | None, what: str) -> None:
    """``--start`` past the last frame of a source whose count is exact (images, a log's messages):
    an input error before any run folder is made, not an empty partial run."""
    if count is not None and start > count:
        raise InputError(path, f"--start {start} is after the last frame: the source has {count} {what}")


def _open_mcap(path: Path, *, start: int, end: int | None, topic: str | None, fps: float | None) -> Source:
    """An MCAP log: the image topic is chosen now, so a wrong --topic fails before any work."""
    from groupleader.io.mcap_read import _resolve_topic, list_topics, mcap_info

    chosen = _resolve_topic(path, list_topics(path), topic)
    info = mcap_info(path)
    fps_source = "--fps" if fps else "assumed"
    _check_start(path, start, chosen.count, f"messages on {chosen.topic}")
    if fps is None and chosen.count > 1 and info["duration_s"]:
        fps = round((chosen.count - 1) / info["duration_s"], 6)
        fps_source = "log times"
    return Source(path, "mcap", fps or DEFAULT_FPS, chosen.count, start, end, chosen.topic,
                  fps_source=fps_source)


def _looks_like_text(path: Path) -> bool:
    """True for a file whose first KiB is printable UTF-8 (ffmpeg would render it as a 'tty' video)."""
    head = path.open("rb").read(1024)
    if b"\0" in head:
        return False
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


def _open_video(path: Path, *, start: int, end: int | None, fps: float | None,
                fps_source: str | None = None) -> Source:
    if _looks_like_text(path):
        raise InputError(path, "not a video OpenCV can read (the file is text)")
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise InputError(path, "not a video OpenCV can read (unknown format, or cut short before its index)")
        ok, _ = cap.read()
        if not ok:
            raise InputError(path, "not a video OpenCV can read (no frame decodes)")
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        video_fps = float(cap.get(cv2.CAP_PROP_FPS))
    finally:
        cap.release()
    if fps:
        source = fps_source or "--fps"
    elif math.isfinite(video_fps) and MIN_FPS <= video_fps <= MAX_FPS:
        fps, source = video_fps, "container"
    else:
        fps, source = DEFAULT_FPS, "assumed"
    return Source(path, "video", fps, count if count > 0 else None, start, end, fps_source=source)


def count_frames(path: Path) -> int:
    """Frames of a video that really decode (a truncated file's header still claims them all)."""
    cap = cv2.VideoCapture(str(path))
    try:
        count = 0
        while cap.grab():
            count += 1
        return count
    finally:
        cap.release()


def _in_range(index: int, source: Source) -> bool:
    return index >= source.start and (source.end is None or index <= source.end)


def _time_ns(index: int, fps: float) -> int:
    return int(round((index - 1) * 1e9 / fps))


def _iter_video(source: Source) -> Iterator[Frame]:
    """Frames with each frame's own time (its presentation time in the container), so a
    variable-frame-rate video keeps its true times; with ``--fps`` times are ``(frame - 1) / fps``."""
    cap = cv2.VideoCapture(str(source.path))
    try:
        index, last_ns, last_ms = 0, None, 0.0
        step = 1e9 / source.fps
        while source.end is None or index < source.end:
            ok, image = cap.read()
            if not ok:
                break
            index += 1
            if source.fps_source == "container":
                last_ms = float(cap.get(cv2.CAP_PROP_POS_MSEC))
                t = int(round(last_ms * 1e6)) if math.isfinite(last_ms) and last_ms >= 0 else None
                if t is None or (last_ns is not None and t <= last_ns):  # no usable time: one step on
                    t = 0 if last_ns is None else last_ns + int(round(step))
            else:
                t = _time_ns(index, source.fps)
            last_ns = t
            if index >= source.start:
                yield Frame(index, t, image)
        if _stopped_early(source, index, last_ms):
            raise ProcessingError(f"{source.path}: decoding stopped at frame {index} of {source.total_frames}")
    finally:
        cap.release()


def _stopped_early(source: Source, decoded: int, last_ms: float) -> bool:
    """True when decoding ended before the video did.

    A container's frame count is an estimate (duration x nominal rate): a variable-frame-rate
    file has fewer frames than it says. So a shortfall only counts when the last frame decoded
    is also well before the container's end: more than two mean frame intervals of what was
    read (a file cut in half ends at half its duration, a VFR file near its end).
    """
    expected = source.frames_to_read
    read = max(0, decoded - source.start + 1)
    # Containers often over-count by a frame or two; only a clear shortfall can be a decode failure.
    if expected is None or read >= expected - 2 or source.end is not None and decoded >= source.end:
        return False
    if source.fps_source != "container" or decoded < 2 or not source.total_frames:
        return True
    duration_ms = source.total_frames / source.fps * 1000.0
    mean_ms = last_ms / (decoded - 1)
    return last_ms + 2.0 * max(mean_ms, 1000.0 / source.fps) < duration_ms


def _read_image(file: Path) -> np.ndarray:
    """One image as cv2.imread gives it; a truncated JPEG (libjpeg fills the missing part with grey
    and only prints a warning) or an image that does not decode is a ProcessingError."""
    data = np.fromfile(str(file), dtype=np.uint8)
    if file.suffix.lower() in (".jpg", ".jpeg") and len(data) >= 2:
        tail = data[-64:].tobytes().rstrip(b"\0\n\r ")
        if not tail.endswith(b"\xff\xd9"):
            raise ProcessingError(f"{file}: JPEG is truncated (no end-of-image marker); "
                                  "the frames before it are kept")
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if len(data) else None
    if image is None:
        raise ProcessingError(f"{file}: image does not decode")
    return image


def _iter_images(source: Source) -> Iterator[Frame]:
    assert source.images is not None
    for index, file in enumerate(source.images, start=1):
        if not _in_range(index, source):
            if source.end is not None and index > source.end:
                break
            continue
        image = _read_image(file)
        if image.dtype != np.uint8:
            image = cv2.convertScaleAbs(image, alpha=255.0 / max(1.0, float(image.max())))
        yield Frame(index, _time_ns(index, source.fps), image)
