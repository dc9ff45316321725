"""Render the committed synthetic set: every scenario with seed 0 into ``<scenario>/``.

    python datasets/synthetic/make.py [--check]

``--check`` renders into a temporary folder and compares with the committed files (``gt.csv``
and ``scene.json`` byte for byte, ``video.mp4`` decoded frame by frame), exit 1 on a difference.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from groupleader.synth.render import render_scenario  # noqa: E402
from groupleader.synth.scenarios import SCENARIOS  # noqa: E402


def _same_video(a: Path, b: Path) -> bool:
    ca, cb = cv2.VideoCapture(str(a)), cv2.VideoCapture(str(b))
    try:
        while True:
            oa, fa = ca.read()
            ob, fb = cb.read()
            if oa != ob:
                return False
            if not oa:
                return True
            if not np.array_equal(fa, fb):
                return False
    finally:
        ca.release()
        cb.release()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="compare a fresh render with the committed set")
    args = ap.parse_args()
    if not args.check:
        total = 0
        for name in SCENARIOS:
            out = render_scenario(name, HERE / name, seed=0)
            size = sum(p.stat().st_size for p in out.iterdir())
            total += size
            print(f"{name}: {size / 1e6:.2f} MB")
        print(f"total {total / 1e6:.2f} MB")
        return 0
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in SCENARIOS:
            fresh = render_scenario(name, Path(tmp) / name, seed=0)
            for f in ("gt.csv", "scene.json"):
                if not filecmp.cmp(fresh / f, HERE / name / f, shallow=False):
                    print(f"{name}/{f} differs")
                    bad += 1
            if not _same_video(fresh / "video.mp4", HERE / name / "video.mp4"):
                print(f"{name}/video.mp4 decodes to different frames")
                bad += 1
    print("ok" if not bad else f"{bad} difference(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
