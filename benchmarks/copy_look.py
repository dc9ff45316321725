"""Look at a perturbation copy: one frame of the original and of the copy, each with its ground
truth boxes drawn (id labels), side by side in one PNG. This checks the transform of pixels,
boxes and frame numbers, not the pipeline: the boxes must sit on the same people in both panels.

Usage::

    PYTHONPATH=. python benchmarks/copy_look.py --cache /tmp/me/cache --copy drop-5th --sequence tud-campus --frame 40 --out x.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks import robustness


def old_frame(new: int, copy: robustness.Copy) -> int:
    """The original's frame shown as the copy's frame ``new`` (inverse of the renumbering)."""
    if copy.drop:
        return new + (new - 1) // (copy.drop - 1)
    return 1 + copy.step * (new - 1)


def panel(source: str | Path, gt: Path, frame: int, colour: tuple[int, int, int]) -> np.ndarray:
    import cv2

    from groupleader.io.sources import open_source

    image = next(iter(open_source(source, start=frame, end=frame))).image.copy()
    rows = np.loadtxt(gt, delimiter=",", ndmin=2)
    for r in rows[rows[:, 0] == frame]:
        x, y, w, h = (int(round(v)) for v in r[2:6])
        cv2.rectangle(image, (x, y), (x + w, y + h), colour, 2)
        cv2.putText(image, str(int(r[1])), (x, max(12, y - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1)
    cv2.putText(image, f"frame {frame}", (5, image.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 255), 2)
    return image


def main(argv: list[str] | None = None) -> int:
    import cv2

    from groupleader.evaluation.manifest import read_manifest

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manifest", type=Path, default=ROOT / "datasets" / "real.toml")
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--copy", required=True, choices=[c.name for c in robustness.ALL_COPIES if c.name != "original"])
    ap.add_argument("--sequence", required=True)
    ap.add_argument("--frame", type=int, default=40, help="the copy's frame number")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    copy = robustness.BY_NAME[args.copy]
    video = next(v for v in read_manifest(args.manifest).videos if v.name == args.sequence)
    where = robustness.copy_dir(args.cache, copy, video.name)
    left = panel(video.source, video.gt, old_frame(args.frame, copy), (0, 255, 0))
    right = panel(where, where / "gt" / "gt.txt", args.frame, (255, 0, 255))
    height = max(left.shape[0], right.shape[0])
    pad = [np.pad(p, ((0, height - p.shape[0]), (0, 10), (0, 0))) for p in (left, right)]
    cv2.imwrite(str(args.out), np.hstack(pad))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
