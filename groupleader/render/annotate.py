"""Annotated frames in the paper's colours (Figs. 8-14 of "Towards robots reasoning about group
behavior of museum visitors: Leader detection and group tracking"), fit to go into a paper:
blue leader, green members, red non-members, orange potential members, grey undecided, yellow
motion box, purple previous detections, a thin cyan box for the leader tracker and the leader's
heading as a blue arrow from the torso (the paper's Fig. 10).

The paper writes pixel coordinates beside each box; we write the role and the person's id
instead, on a filled label, placed so that no two labels overlap and none leaves the frame, and
explain every colour in a legend drawn in the emptiest corner.

Drawing is a list of layers (:data:`LAYERS`), each a function ``layer(canvas, result)`` that
draws its marks (``canvas.rect`` also tells the legend where the boxes are), queues its text
as ``canvas.labels.append(Label(...))`` so the placer keeps it clear of the other labels, and
declares its legend entries with ``canvas.declare(LegendEntry(...))``; adding a mark to every
annotated frame (group outlines, say) is one more function in that list.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER, POTENTIAL_MEMBER, UNASSIGNED, FrameResult
from groupleader.detect.resolution import input_image
from groupleader.render.group_shapes import group_colour, group_outlines

# BGR.
ROLE_COLOURS = {
    LEADER: (255, 0, 0),
    MEMBER: (0, 200, 0),
    NON_MEMBER: (0, 0, 255),
    POTENTIAL_MEMBER: (0, 165, 255),
}
UNDECIDED_COLOUR = (200, 200, 200)
MOTION_COLOUR = (0, 255, 255)
REGION_COLOUR = (255, 0, 255)  # HOG's regions (debug layer): magenta, no role's colour
HISTORY_COLOUR = (160, 32, 160)
TRACKER_COLOUR = (255, 255, 0)
#: Arrow length in px per px/frame of heading: a 25-frame interval's worth of motion.
ARROW_SCALE = 10.0
#: Role names as a label shows them (short enough to fit over a person).
ROLE_LABELS = {LEADER: "leader", MEMBER: "member", NON_MEMBER: "non-member", POTENTIAL_MEMBER: "potential",
               UNASSIGNED: "unassigned"}
#: The same in the legend, where there is room for the whole name.
LEGEND_NAMES = dict(ROLE_LABELS, **{POTENTIAL_MEMBER: "potential member"})
#: Labels are drawn in this priority: the leader's label is never the one pushed aside.
ROLE_ORDER = (LEADER, MEMBER, POTENTIAL_MEMBER, NON_MEMBER, UNASSIGNED)
FONT = cv2.FONT_HERSHEY_SIMPLEX

Rect = tuple[int, int, int, int]  # x, y, w, h in pixels


@dataclass
class Label:
    """Text to place beside ``anchor`` (x, y, w, h), on a ``colour`` background."""

    text: str
    anchor: tuple[float, float, float, float]
    colour: tuple[int, int, int]
    priority: int = 0


@dataclass(frozen=True)
class LegendEntry:
    """One legend line: a swatch of ``kind`` (``box``, ``thin``, ``arrow``) in ``colour``;
    lines of lower ``rank`` come first (the roles, 0)."""

    text: str
    colour: tuple[int, int, int]
    kind: str = "box"
    rank: int = 1


@dataclass
class Canvas:
    """The frame being drawn, with the labels and legend entries the layers queued on it.

    image: (H, W, 3) uint8 BGR, drawn on in place. ``font_scale`` grows with the frame height so
    text stays legible at full resolution."""

    image: np.ndarray
    labels: list[Label] = field(default_factory=list)
    legend: list[LegendEntry] = field(default_factory=list)
    boxes: list[tuple[float, float, float, float]] = field(default_factory=list)  # what the legend should avoid

    @property
    def font_scale(self) -> float:
        return max(0.38, 0.42 * self.image.shape[0] / 480)

    def declare(self, *entries: LegendEntry) -> None:
        for entry in entries:
            if entry not in self.legend:
                self.legend.append(entry)

    def rect(self, box, colour, thickness=2) -> None:
        x, y, w, h = (int(round(v)) for v in box)
        cv2.rectangle(self.image, (x, y), (x + w, y + h), colour, thickness)
        self.boxes.append(tuple(map(float, box)))


Layer = Callable[[Canvas, FrameResult], None]


# --- layers, drawn in this order ------------------------------------------------------------


def history_layer(canvas: Canvas, result: FrameResult) -> None:
    """The paper's purple "historical record": last boxes of people not detected on this frame."""
    canvas.declare(LegendEntry("previous detection", HISTORY_COLOUR, "thin"))
    for box in result.history:
        canvas.rect(box, HISTORY_COLOUR, 1)


def motion_layer(canvas: Canvas, result: FrameResult) -> None:
    """The yellow box around what moved (three-frame differencing, paper 4.1)."""
    canvas.declare(LegendEntry("motion", MOTION_COLOUR))
    if result.motion is not None:
        canvas.rect(result.motion.as_xywh(), MOTION_COLOUR, 2)


def regions_layer(canvas: Canvas, result: FrameResult) -> None:
    """Debug layer (``pipeline.detect_regions = people``): the crops HOG scanned on the last
    keyframe, thin; nothing drawn when it scanned the whole frame or regions were not used."""
    if result.regions:
        canvas.declare(LegendEntry("HOG region", REGION_COLOUR, "thin"))
        for x0, y0, x1, y1 in result.regions:
            x, y, w, h = x0, y0, x1 - x0 - 1, y1 - y0 - 1
            cv2.rectangle(canvas.image, (x, y), (x + w, y + h), REGION_COLOUR, 1)


def group_layer(canvas: Canvas, result: FrameResult) -> None:
    """One outline around each group's people, its colour fixed by the group id, labelled G<id>."""
    groups = group_outlines(result.detections)
    if groups:
        canvas.declare(LegendEntry("group outline", group_colour(groups[0][0]), "thin"))
    for gid, hull in groups:
        cv2.polylines(canvas.image, [np.round(hull).astype(np.int32)], True, group_colour(gid), 2, cv2.LINE_AA)
        x0, y0 = hull.min(axis=0)
        x1, y1 = hull.max(axis=0)
        # Lowest priority: the people's own labels are placed first.
        canvas.labels.append(Label(f"G{gid}", (float(x0), float(y0), float(x1 - x0), float(y1 - y0)),
                                   group_colour(gid), priority=len(ROLE_ORDER) + 1))


def role_layer(canvas: Canvas, result: FrameResult) -> None:
    """Each person's box in its role's colour, labelled with the role and the person's id."""
    canvas.declare(*(LegendEntry(LEGEND_NAMES[r], ROLE_COLOURS.get(r, UNDECIDED_COLOUR), rank=0) for r in ROLE_ORDER))
    dets = result.detections
    for box, role, tid in zip(dets.xywh, dets.roles, dets.track_ids):
        role = str(role)
        colour = ROLE_COLOURS.get(role, UNDECIDED_COLOUR)
        canvas.rect(box, colour, 2)
        text = ROLE_LABELS.get(role, role) + (f" {int(tid)}" if int(tid) >= 0 else "")
        rank = ROLE_ORDER.index(role) if role in ROLE_ORDER else len(ROLE_ORDER)
        canvas.labels.append(Label(text, tuple(map(float, box)), colour, priority=rank))


def tracker_layer(canvas: Canvas, result: FrameResult) -> None:
    """The leader tracker's own box (DSST, paper 5), thin cyan, while it is not lost."""
    canvas.declare(LegendEntry("leader tracker", TRACKER_COLOUR, "thin"))
    leader = result.leader
    if leader is not None and not leader.lost and leader.box is not None:
        canvas.rect(leader.box, TRACKER_COLOUR, 1)


def heading_layer(canvas: Canvas, result: FrameResult) -> None:
    """The leader's heading (Farneback flow, paper 5) as an arrow from the torso (Fig. 10)."""
    canvas.declare(LegendEntry("leader heading", ROLE_COLOURS[LEADER], "arrow"))
    leader = result.leader
    if leader is None or leader.lost or leader.box is None or leader.heading is None:
        return
    x, y, w, h = leader.box
    torso = (int(round(x + w / 2)), int(round(y + 0.4 * h)))
    tip = (int(round(torso[0] + ARROW_SCALE * leader.heading[0])),
           int(round(torso[1] + ARROW_SCALE * leader.heading[1])))
    cv2.arrowedLine(canvas.image, torso, tip, ROLE_COLOURS[LEADER], 3, cv2.LINE_AA, tipLength=0.25)


#: Every annotated frame is these layers, in order; then the labels, then the legend.
LAYERS: list[Layer] = [regions_layer, history_layer, motion_layer, group_layer, role_layer, tracker_layer, heading_layer]

#: annotated.mp4 leaves the debug layer out (regions change on keyframes only: it would flicker).
VIDEO_LAYERS: list[Layer] = [layer for layer in LAYERS if layer is not regions_layer]


# --- label placement ------------------------------------------------------------------------


def intersects(a: Rect, b: Rect) -> bool:
    """True when two (x, y, w, h) rectangles share interior area."""
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


#: The first this-many candidate spots touch the box (above, inside, below, at either corner).
NEAR_SPOTS = 6


def _candidates(anchor, size: tuple[int, int], frame: tuple[int, int]) -> Iterator[Rect]:
    """Label positions to try, nearest first: above the box's top-left corner, inside it, below
    it, at its right edge, then further up and down; each shifted to lie inside the frame."""
    x, y, w, h = anchor
    lw, lh = size
    width, height = frame
    spots = [(x, y - lh), (x, y), (x, y + h), (x, y + h - lh), (x + w - lw, y - lh), (x + w - lw, y + h)]
    for k in range(1, 6):
        spots += [(x, y - lh - k * lh), (x, y + h + k * lh), (x, y + k * lh)]
    for sx, sy in spots:  # lazily: the first spot is usually free
        yield (int(round(min(max(sx, 0), width - lw))), int(round(min(max(sy, 0), height - lh))), lw, lh)


def _beside(obstacles: list[Rect], anchor, size: tuple[int, int], frame: tuple[int, int]) -> list[Rect]:
    """Fallback spots just outside each obstacle (below, above, right, left of it, level with
    the anchor), nearest to the anchor first, each shifted into the frame."""
    x, y, w, h = anchor
    lw, lh = size
    width, height = frame
    spots = []
    for ox, oy, ow, oh in obstacles:
        spots += [(x, oy + oh), (x, oy - lh), (ox + ow, y), (ox - lw, y), (ox + ow, y - lh), (ox - lw, y - lh)]
    out = [(int(round(min(max(sx, 0), width - lw))), int(round(min(max(sy, 0), height - lh))), lw, lh)
           for sx, sy in spots]
    return sorted(out, key=lambda r: abs(r[0] - x) + abs(r[1] - (y - lh)))


def place_labels(anchors: list[tuple[float, float, float, float]], sizes: list[tuple[int, int]],
                 frame: tuple[int, int], *, avoid: list[Rect] = ()) -> list[Rect | None]:
    """Greedy placement: each label in turn takes the first of its candidate spots that lies in
    the frame and meets no label placed before it (nor a rectangle of ``avoid``), preferring a
    spot touching its box that hides no other anchor box (another person); when all are taken,
    the nearest spot just beside one of those; a label with no free spot is left out (None).
    ``frame`` is (width, height); ``sizes`` (w, h) per label."""
    width, height = frame
    boxes = [tuple(int(round(v)) for v in a) for a in anchors]
    placed: list[Rect] = []
    out: list[Rect | None] = []
    for k, (anchor, (lw, lh)) in enumerate(zip(anchors, sizes)):
        spot = None
        if lw <= width and lh <= height:
            free = lambda cand: not any(intersects(cand, r) for r in placed) and not any(  # noqa: E731
                intersects(cand, r) for r in avoid)
            others = [b for j, b in enumerate(boxes) if j != k]
            clear = lambda cand: free(cand) and not any(intersects(cand, b) for b in others)  # noqa: E731, B023  (called within this iteration)
            near = itertools.islice(_candidates(anchor, (lw, lh), frame), NEAR_SPOTS)
            spot = next((c for c in near if clear(c)), None)
            if spot is None:
                spot = next((c for c in _candidates(anchor, (lw, lh), frame) if free(c)), None)
            if spot is None:
                spot = next((c for c in _beside(placed + list(avoid), anchor, (lw, lh), frame) if free(c)), None)
        if spot is not None:
            placed.append(spot)
        out.append(spot)
    return out


def _text_size(text: str, scale: float) -> tuple[int, int, int]:
    (tw, th), base = cv2.getTextSize(text, FONT, scale, 1)
    return tw, th, base


def _ink(colour) -> tuple[int, int, int]:
    """Black or white text, whichever reads better on ``colour`` (BGR)."""
    b, g, r = colour
    return (0, 0, 0) if 0.114 * b + 0.587 * g + 0.299 * r > 140 else (255, 255, 255)


def draw_labels(canvas: Canvas, *, avoid: list[Rect] = ()) -> list[Rect | None]:
    """Place and draw the queued labels (filled background in the box's colour); a label moved
    away from its box gets a thin line back to it. Returns the rectangles (None: left out)."""
    scale = canvas.font_scale
    pad = max(2, int(round(3 * scale)))
    order = sorted(range(len(canvas.labels)), key=lambda i: canvas.labels[i].priority)
    labels = [canvas.labels[i] for i in order]
    sizes = []
    for lab in labels:
        tw, th, base = _text_size(lab.text, scale)
        sizes.append((tw + 2 * pad, th + base + 2 * pad))
    h, w = canvas.image.shape[:2]
    spots = place_labels([lab.anchor for lab in labels], sizes, (w, h), avoid=list(avoid))
    for lab, spot in zip(labels, spots):
        if spot is None:
            continue
        x, y, lw, lh = spot
        ax, ay, aw, ah = lab.anchor
        if not intersects((x - 2, y - 2, lw + 4, lh + 4), (int(ax), int(ay), max(1, int(aw)), max(1, int(ah)))):
            corner = (int(round(min(max(x + lw / 2, ax), ax + aw))), int(round(ay if y < ay else ay + ah)))
            cv2.line(canvas.image, (int(x + lw / 2), y + (lh if y < ay else 0)), corner, lab.colour, 1, cv2.LINE_AA)
        cv2.rectangle(canvas.image, (x, y), (x + lw - 1, y + lh - 1), lab.colour, -1)
        _, th, base = _text_size(lab.text, scale)
        cv2.putText(canvas.image, lab.text, (x + pad, y + pad + th), FONT, scale, _ink(lab.colour), 1, cv2.LINE_AA)
    result: list[Rect | None] = [None] * len(labels)
    for i, spot in zip(order, spots):
        result[i] = spot
    return result


# --- legend ---------------------------------------------------------------------------------


def _legend_layout(canvas: Canvas, title: str) -> tuple[int, int, int, int, int]:
    """(width, height, columns, row height, column width) of the legend box."""
    scale = canvas.font_scale * 0.9
    _, th, base = _text_size("Ag", scale)
    row = th + base + 4
    swatch = 2 * row
    text_w = max(_text_size(e.text, scale)[0] for e in canvas.legend)
    col_w = swatch + 6 + text_w + 10
    h, w = canvas.image.shape[:2]
    columns = 2 if w >= h and len(canvas.legend) > 5 else 1
    rows = -(-len(canvas.legend) // columns)
    title_h = row if title else 0
    title_w = _text_size(title, scale)[0] + 12 if title else 0
    return max(columns * col_w + 8, title_w), rows * row + title_h + 8, columns, row, col_w


def legend_rect(canvas: Canvas, title: str = "") -> Rect:
    """The legend's rectangle: the corner whose area overlaps the drawn boxes least."""
    lw, lh, *_ = _legend_layout(canvas, title)
    h, w = canvas.image.shape[:2]
    margin = 4
    corners = [(margin, margin), (w - lw - margin, margin), (margin, h - lh - margin), (w - lw - margin, h - lh - margin)]

    def overlap(corner) -> float:
        x, y = corner
        total = 0.0
        for bx, by, bw, bh in canvas.boxes:
            ix = max(0.0, min(x + lw, bx + bw) - max(x, bx))
            iy = max(0.0, min(y + lh, by + bh) - max(y, by))
            total += ix * iy
        return total

    x, y = min(corners, key=overlap)  # ties: the first, top-left
    return (max(0, x), max(0, y), lw, lh)


def draw_legend(canvas: Canvas, rect: Rect, title: str = "") -> None:
    """A dark, slightly transparent box with one swatch and name per legend entry."""
    x, y, lw, lh = rect
    _, _, columns, row, col_w = _legend_layout(canvas, title)
    scale = canvas.font_scale * 0.9
    sub = canvas.image[y:y + lh, x:x + lw]
    cv2.addWeighted(sub, 0.25, np.full_like(sub, 32), 0.75, 0.0, dst=sub)
    cy = y + 4
    if title:
        cv2.putText(canvas.image, title, (x + 6, cy + row - 6), FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)
        cy += row
    rows = -(-len(canvas.legend) // columns)
    for k, entry in enumerate(canvas.legend):
        cx = x + 4 + (k // rows) * col_w
        ry = cy + (k % rows) * row
        sw0, sw1 = (cx + 2, ry + 3), (cx + 2 * row - 2, ry + row - 3)
        if entry.kind == "arrow":
            mid = (sw0[1] + sw1[1]) // 2
            cv2.arrowedLine(canvas.image, (sw0[0], mid), (sw1[0], mid), entry.colour, 2, cv2.LINE_AA, tipLength=0.35)
        else:
            cv2.rectangle(canvas.image, sw0, sw1, entry.colour, 1 if entry.kind == "thin" else 2)
        cv2.putText(canvas.image, entry.text, (cx + 2 * row + 6, ry + row - 6), FONT, scale, (255, 255, 255), 1,
                    cv2.LINE_AA)


def run_caption(mode: str | None, params_hash: str | None) -> str | None:
    """What produced a drawing, as the tables' provenance line says it (role logic, parameter
    hash): a frame shown apart from its run folder still names the settings behind its roles."""
    parts = ([f"role logic {mode}"] if mode else []) + ([f"parameters {params_hash}"] if params_hash else [])
    return " | ".join(parts) or None


def draw(result: FrameResult, *, layers: list[Layer] | None = None, legend: bool = True,
         caption: str | None = None) -> np.ndarray:
    """The annotated (H, W, 3) BGR image of one frame result: the layers, the labels, then the
    legend (titled with the frame number and ``caption``, :func:`run_caption`) in the corner that
    hides the fewest boxes."""
    canvas = Canvas(input_image(result.frame).copy())  # results are in input pixels
    for layer in LAYERS if layers is None else layers:
        layer(canvas, result)
    canvas.legend.sort(key=lambda e: e.rank)
    title = f"frame {result.frame.index}" + (f" | {caption}" if caption else "")
    avoid: list[Rect] = []
    rect = None
    if legend and canvas.legend:
        rect = legend_rect(canvas, title)
        avoid.append(rect)
    draw_labels(canvas, avoid=avoid)
    if rect is not None:
        draw_legend(canvas, rect, title)
    return canvas.image


#: Playback rates annotated.mp4 is written at (frames/s). OpenCV's mp4 writer does not open
#: beyond about 65535 fps (a header saying 100000 fps, MCAP frames nanoseconds apart) nor below
#: 0.5; players stutter far above 120. A source rate outside is clamped, and params.json says so.
PLAYBACK_FPS = (1.0, 120.0)


def playback_rate(fps: float) -> tuple[float, str | None]:
    """(rate to write annotated.mp4 at, a note when it is not ``fps``)."""
    lo, hi = PLAYBACK_FPS
    if not np.isfinite(fps) or fps <= 0:
        return 25.0, f"source rate {fps!r} is unusable; annotated.mp4 plays at 25 fps"
    if fps < lo or fps > hi:
        rate = lo if fps < lo else hi
        return rate, f"source rate {fps:g} fps is outside {lo:g}-{hi:g}; annotated.mp4 plays at {rate:g} fps"
    return float(fps), None


class VideoRenderer:
    """Writes ``annotated.mp4`` frame by frame (mp4v); frames of another size are resized.

    The video goes to ``annotated.partial.mp4`` and is renamed to ``annotated.mp4`` only when the
    writer opened, every frame went in, and the closed file opens again with all its frames (an
    mp4 whose index was never written, on a full disk, does not). Otherwise ``error`` says why
    and no ``annotated.mp4`` is left (an older one would belong to another run).
    """

    def __init__(self, path: Path, fps: float, caption: str | None = None):
        # A failing write (a full disk) makes OpenCV warn once per frame on stderr; the failure is
        # reported as one line of ours instead (as sources.py does for FFmpeg's decode messages).
        if cv2.utils.logging.getLogLevel() > cv2.utils.logging.LOG_LEVEL_ERROR:
            cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
        self.path = Path(path)
        self.caption = caption
        self.tmp = self.path.with_name(self.path.stem + ".partial" + self.path.suffix)
        self.source_fps = fps
        self.fps, self.note = playback_rate(fps)
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self.frames = 0
        self.error: str | None = None
        self.written = False

    def write(self, result: FrameResult) -> None:
        if self.error is not None:
            return
        image = draw(result, caption=self.caption, layers=VIDEO_LAYERS)
        if self._writer is None:
            self._size = (image.shape[1], image.shape[0])
            self._writer = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, self._size)
            if not self._writer.isOpened():
                self.error = (f"{self.path}: the video writer did not open (mp4v, {self._size[0]}x{self._size[1]}, "
                              f"{self.fps:g} fps)")
                self._writer = None
                return
        if (image.shape[1], image.shape[0]) != self._size:
            image = cv2.resize(image, self._size)
        self._writer.write(image)
        self.frames += 1

    def close(self) -> None:
        """Finish the file and put it in place, or set ``error`` (and leave no annotated.mp4)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
            if self.error is None:
                self.error = self._check()
            if self.error is None:
                try:
                    with open(self.tmp, "rb") as fh:
                        os.fsync(fh.fileno())
                    os.replace(self.tmp, self.path)
                    self.written = True
                except OSError as exc:
                    self.error = f"{self.path}: cannot write ({exc.strerror or exc})"
        if not self.written:
            self.tmp.unlink(missing_ok=True)
            self.path.unlink(missing_ok=True)

    def _check(self) -> str | None:
        if not self.tmp.is_file() or self.tmp.stat().st_size == 0:
            return f"{self.path}: the video writer wrote nothing"
        cap = cv2.VideoCapture(str(self.tmp))
        try:
            count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0
        finally:
            cap.release()
        if count != self.frames:
            return (f"{self.path}: the written video does not read back ({count} of {self.frames} frames; "
                    "its index is missing, e.g. the disk is full)")
        return None

    def describe(self) -> dict:
        """What params.json says about annotated.mp4."""
        out = {"written": self.written, "frames": self.frames if self.written else 0, "playback_fps": self.fps,
               "source_fps": self.source_fps}
        if self.note:
            out["note"] = self.note
        if self.error:
            out["error"] = self.error
        return out
