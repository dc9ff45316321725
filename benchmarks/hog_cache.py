"""HOG detections of the shared real sequences, computed once and cached (benchmark helper).

``detections(folder, source, cache)`` returns ``{frame: (xywh (N, 4), scores (N,))}`` of
``PeopleDetector`` at the default ``HOGParams`` on every frame, read from ``cache`` when it holds
them (the cache key names the HOG parameters, so a change of defaults recomputes).
``CachedDetector`` stands in for ``PeopleDetector`` in a pipeline run: it looks each image up by
the hash of its pixels, so threads and frame order do not matter.

    PYTHONPATH=. python benchmarks/hog_cache.py [--shared ../shared] [--cache /tmp/lead/hog]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import numpy as np

from groupleader.core.types import Detections
from groupleader.detect.params import HOGParams
from groupleader.detect.people import PeopleDetector
from groupleader.io.sources import open_source

SEQUENCES = {
    "pets09-s3mf1": "img",
    "pets09-s2l1": "img1",
    "tud-campus": "img1",
    "tud-stadtmitte": "TUD-Stadtmitte.mp4",
}


def _key(params: HOGParams) -> str:
    return hashlib.sha1(repr(params).encode()).hexdigest()[:10]


def image_hash(image: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(image).data).hexdigest()


def detections(folder: Path, source: str, cache: Path, *, params: HOGParams = HOGParams()):
    """{frame: (xywh, scores)} and {image hash: frame} of HOG on every frame (cached)."""
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{folder.name}-{_key(params)}.npz"
    if path.is_file():
        data = np.load(path, allow_pickle=False)
        frames = data["frames"]
        out, hashes = {}, {}
        for k, f in enumerate(frames):
            sel = data["owner"] == k
            out[int(f)] = (data["xywh"][sel], data["scores"][sel])
            hashes[str(data["hashes"][k])] = int(f)
        return out, hashes
    detector = PeopleDetector(params=params)
    out, hashes = {}, {}
    for frame in open_source(folder / source):
        d = detector.detect(frame.image)
        out[frame.index] = (d.xywh.copy(), d.scores.copy())
        hashes[image_hash(frame.image)] = frame.index
    frames = np.array(sorted(out), int)
    owner = np.concatenate([np.full(len(out[f][1]), k) for k, f in enumerate(frames)])
    xywh = np.concatenate([out[f][0] for f in frames]).reshape(-1, 4)
    scores = np.concatenate([out[f][1] for f in frames])
    by_frame = {f: h for h, f in hashes.items()}
    np.savez(path, frames=frames, owner=owner, xywh=xywh, scores=scores,
             hashes=np.array([by_frame[int(f)] for f in frames]))
    return out, hashes


class CachedDetector:
    """Drop-in for PeopleDetector.detect over cached frames (unknown images: real HOG)."""

    def __init__(self, table, hashes, *, params: HOGParams = HOGParams()):
        self.table, self.hashes = table, hashes
        self._real = PeopleDetector(params=params)

    def detect(self, image: np.ndarray) -> Detections:
        frame = self.hashes.get(image_hash(image))
        if frame is None:
            return self._real.detect(image)
        xywh, scores = self.table[frame]
        return Detections(xywh.copy(), scores.copy())

    def detect_regions(self, image, regions):
        return self.detect(image)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shared", default=str(Path(__file__).resolve().parents[1].parent / "shared"))
    ap.add_argument("--cache", default="/tmp/lead/hog")
    args = ap.parse_args(argv)
    for name, source in SEQUENCES.items():
        table, _ = detections(Path(args.shared) / "datasets" / name, source, Path(args.cache))
        print(name, len(table), "frames", sum(len(v[1]) for v in table.values()), "boxes", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
