"""Before/after annotated frames: one frame of a finished run drawn by ``render.draw`` as of an
earlier commit and as now, from the same replayed run tables.

    python benchmarks/annotated_frames.py RUN_DIR --frame 166 --out-prefix /tmp/vocab/stadtmitte \
        [--before 084cf90]

writes ``<prefix>_<frame>_before.png`` and ``<prefix>_<frame>_after.png``; without --frame, the
frame with the most people.
"""

from __future__ import annotations

import argparse
import collections
import csv
import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from groupleader.io.replay import frame_results
from groupleader.render import annotate as render


def old_render(rev: str):
    """The frame renderer as of ``rev`` (``groupleader/render/annotate.py``, ``groupleader/render.py``
    before the layout move), imported as a module of its own."""
    for path in ("groupleader/render/annotate.py", "groupleader/render.py"):
        shown = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{path}"], capture_output=True, text=True)
        if shown.returncode == 0:
            break
    text = shown.stdout
    path = Path(tempfile.mkdtemp()) / "render_before.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("render_before", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--frame", type=int, action="append")
    ap.add_argument("--out-prefix", required=True)
    ap.add_argument("--before", default="084cf90", help="commit whose render.py draws the 'before' frame")
    args = ap.parse_args()
    with (args.run / "detections.csv").open() as fh:
        counts = collections.Counter(int(r["frame"]) for r in csv.DictReader(fh))
    frames = args.frame or [max(counts, key=lambda f: (counts[f], -f))]
    before = old_render(args.before)
    for n, result in zip(frames, frame_results(args.run, frames)):
        for tag, module in (("before", before), ("after", render)):
            path = f"{args.out_prefix}_{n}_{tag}.png"
            cv2.imwrite(path, module.draw(result))
            print(f"frame {n} ({counts[n]} people) {tag}: {path}")


if __name__ == "__main__":
    main()
