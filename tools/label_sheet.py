"""Render labelling contact sheets for a shared MOT sequence (for hand-labelling roles).

Draws the ground-truth boxes (MOT ``gt.txt``: frame,id,x,y,w,h,...; frames from 1) with their ids
on every ``--step``-th frame, tiles ``--per-sheet`` frames per PNG (downscaled), and writes
``sheet_###.png`` plus ``trajectories.png`` (each id's foot-point path, start/end frame) into
``/tmp/labelsheets/<seq>/``.  Output goes to /tmp on purpose: rendered images of the shared data
must not end up in the repository.

Usage::

    python tools/label_sheet.py pets09-s3mf1 --step 5
    python tools/label_sheet.py tud-stadtmitte --step 5 --first 76 --last 131 \
        --crop 380,60,640,330 --scale 1.2 --cols 4 --per-sheet 12 --tag look3a   # a zoomed second look
    python tools/label_sheet.py pets09-s2l1 --pairs   # world-distance check per pair of ids

Sources: an image folder (frame k = k-th file in sorted order) or a video (frame k = k-th decoded
frame, counting from 1), exactly as GT frame k.
"""

from __future__ import annotations

import argparse
import colorsys
from pathlib import Path

import cv2
import numpy as np

SHARED = Path(__file__).resolve().parents[2] / "shared" / "datasets"

# (frames source relative to the sequence folder, last frame that has an image)
SEQUENCES = {
    "pets09-s3mf1": ("img", 107),
    "tud-campus": ("img1", 71),
    "tud-stadtmitte": ("TUD-Stadtmitte.mp4", 179),
    "pets09-s2l1": ("img1", 300),
}


def read_gt(path: Path) -> np.ndarray:
    """MOT gt.txt -> float array (N, 6): frame, id, x, y, w, h."""
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    return rows[:, :6]


def pair_stats(path: Path, *, last: int, unit: float = 1.0) -> list[str]:
    """Per pair of ids seen together: median and min ground-plane distance, frames within 1.5 m,
    and mean cosine between their 7-frame displacements.  A check on what the sheets show
    (MOT15 world_x/world_y columns, metres), never a labelling rule on its own."""
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    rows = rows[rows[:, 0] <= last]
    if rows.shape[1] < 9:
        return ["no world coordinates in this gt.txt"]
    out = []
    ids = np.unique(rows[:, 1]).astype(int)
    frames = np.arange(1, last + 1)
    pos = {}
    for tid in ids:
        d = rows[rows[:, 1] == tid]
        p = np.full((last, 2), np.nan)
        p[d[:, 0].astype(int) - 1] = d[:, 7:9] / unit
        pos[tid] = p
    for i, a in enumerate(ids):
        for b in ids[i + 1 :]:
            both = ~np.isnan(pos[a][:, 0]) & ~np.isnan(pos[b][:, 0])
            if both.sum() < 10:
                continue
            dist = np.hypot(*(pos[a][both] - pos[b][both]).T)
            va, vb = pos[a][7:] - pos[a][:-7], pos[b][7:] - pos[b][:-7]
            ok = both[7:] & both[:-7]
            na, nb = np.linalg.norm(va[ok], axis=1), np.linalg.norm(vb[ok], axis=1)
            cos = float(np.mean((va[ok] * vb[ok]).sum(1) / (na * nb + 1e-9))) if ok.any() else float("nan")
            near = frames[both][dist < 1.5]
            span = f"{near.min()}..{near.max()}" if len(near) else "-"
            out.append(f"{a}-{b}: {both.sum()} common frames, dist median {np.median(dist):.2f} "
                       f"min {dist.min():.2f}, {len(near)} frames < 1.5 m [{span}], heading cos {cos:.2f}")
    return out


def id_colour(track_id: int) -> tuple[int, int, int]:
    """A stable, well-separated BGR colour per id (golden-ratio hue steps)."""
    h = (track_id * 0.618033988749895) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.9, 1.0)
    return int(b * 255), int(g * 255), int(r * 255)


def iter_frames(source: Path, last: int):
    """Yield (k, BGR image) for k = 1..last from an image folder or a video file."""
    from groupleader.io.sources import open_source

    for frame in open_source(source, end=last):
        yield frame.index, frame.image


def draw(img: np.ndarray, k: int, boxes: np.ndarray) -> np.ndarray:
    out = img.copy()
    for _, tid, x, y, w, h in boxes:
        c = id_colour(int(tid))
        p0, p1 = (int(x), int(y)), (int(x + w), int(y + h))
        cv2.rectangle(out, p0, p1, c, 2)
        label = str(int(tid))
        (tw, th), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.8, 2)
        cv2.rectangle(out, (p0[0], p0[1] - th - 6), (p0[0] + tw + 4, p0[1]), c, -1)
        cv2.putText(out, label, (p0[0] + 2, p0[1] - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 0), 2)
    cv2.putText(out, f"frame {k}", (8, 30), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (255, 255, 255), 4)
    cv2.putText(out, f"frame {k}", (8, 30), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (0, 0, 0), 2)
    return out


def tile(images: list[np.ndarray], *, cols: int, scale: float) -> np.ndarray:
    small = [cv2.resize(im, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) for im in images]
    h, w = small[0].shape[:2]
    while len(small) % cols:
        small.append(np.zeros((h, w, 3), np.uint8))
    rows = [np.hstack(small[i : i + cols]) for i in range(0, len(small), cols)]
    return np.vstack(rows)


def trajectories(gt: np.ndarray, out: Path, *, last: int, size: tuple[int, int]) -> None:
    """One line per id: foot point (x + w/2, y + h) over time, start/end frame annotated."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(12, 9))
    for tid in np.unique(gt[:, 1]).astype(int):
        d = gt[(gt[:, 1] == tid) & (gt[:, 0] <= last)]
        if not len(d):
            continue
        d = d[np.argsort(d[:, 0])]
        fx, fy = d[:, 2] + d[:, 4] / 2, d[:, 3] + d[:, 5]
        b, g, r = id_colour(tid)
        col = (r / 255, g / 255, b / 255)
        ax.plot(fx, fy, "-", color=col, lw=2, label=f"id {tid}: {int(d[0, 0])}-{int(d[-1, 0])}")
        ax.plot(fx[0], fy[0], "o", color=col)
        ax.plot(fx[-1], fy[-1], "s", color=col)
        ax.annotate(f"{tid}@{int(d[0, 0])}", (fx[0], fy[0]), fontsize=9)
        ax.annotate(f"{tid}@{int(d[-1, 0])}", (fx[-1], fy[-1]), fontsize=9)
        for j in range(0, len(d), 10):  # small frame ticks along the path show relative speed/order
            ax.annotate(str(int(d[j, 0])), (fx[j], fy[j]), fontsize=6, color=col)
    ax.set_xlim(0, size[0])
    ax.set_ylim(size[1], 0)
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="best")
    ax.set_title("foot-point paths (o start, s end; id@frame)")
    fig.savefig(out, dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seq", choices=sorted(SEQUENCES))
    ap.add_argument("--step", type=int, default=5, help="every step-th frame (from --first)")
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--last", type=int, default=None)
    ap.add_argument("--per-sheet", type=int, default=4)
    ap.add_argument("--cols", type=int, default=2)
    ap.add_argument("--scale", type=float, default=0.75)
    ap.add_argument("--out", type=Path, default=Path("/tmp/labelsheets"))
    ap.add_argument("--tag", default="sheet", help="file name prefix (e.g. 'look2' for a second look)")
    ap.add_argument("--pairs", action="store_true", help="print pairwise world-distance stats and exit")
    ap.add_argument("--crop", default=None, help="x0,y0,x1,y1 in frame pixels: zoom into a region")
    a = ap.parse_args(argv)

    src_name, imaged = SEQUENCES[a.seq]
    seq_dir = SHARED / a.seq
    last = min(a.last or imaged, imaged)
    if a.pairs:
        print("\n".join(pair_stats(seq_dir / "gt" / "gt.txt", last=last)))
        return
    gt = read_gt(seq_dir / "gt" / "gt.txt")
    out = a.out / a.seq
    out.mkdir(parents=True, exist_ok=True)

    wanted = set(range(a.first, last + 1, a.step))
    batch, n_sheet, size = [], 0, None
    for k, img in iter_frames(seq_dir / src_name, last):
        size = (img.shape[1], img.shape[0])
        if k not in wanted:
            continue
        drawn = draw(img, k, gt[gt[:, 0] == k])
        if a.crop:
            x0, y0, x1, y1 = (int(v) for v in a.crop.split(","))
            drawn = drawn[y0:y1, x0:x1].copy()
            cv2.putText(drawn, f"{k}", (4, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 255), 2)
        batch.append(drawn)
        if len(batch) == a.per_sheet:
            n_sheet += 1
            cv2.imwrite(str(out / f"{a.tag}_{n_sheet:03d}.png"), tile(batch, cols=a.cols, scale=a.scale))
            batch = []
    if batch:
        n_sheet += 1
        cv2.imwrite(str(out / f"{a.tag}_{n_sheet:03d}.png"), tile(batch, cols=a.cols, scale=a.scale))
    if size is not None:
        trajectories(gt, out / "trajectories.png", last=last, size=size)
    print(f"{n_sheet} sheets -> {out}")


if __name__ == "__main__":
    main()
