"""Two other forms of evidence for ``tracks.groups=pairs``, measured and not in the code.

Both run on the pair evidence of :func:`groupleader.roles.ours_groups.pair_links` at the defaults,
on BIWI ETH, BIWI Hotel and UCY Zara01, scored as ``benchmarks/groups.py --grid`` scores (one
partition over the whole sequence):

* ``merge``: the wide tier (``tracks.pair_wide_*``) as a plain link, so that a wide link may join
  two groups of the tiers before it (the code only lets people without a link join);
* ``standing``: people who both stand within ``near`` metres on at least 80 % of their common
  time, for ``seconds``, and whose first and last samples are at most 0.4 s apart (arrived and
  left together), linked as well.

Usage::

    PYTHONPATH=. python benchmarks/groups_rejected.py
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "benchmarks"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from groups import DATA, FPS, SEQUENCES, partition_scores

from groupleader.evaluation.groups import read_true_groups
from groupleader.pipeline.tracks import interpolate, read_trajectories
from groupleader.roles.ours_groups import pair_links
from groupleader.roles.pair_evidence import PairLink
from groupleader.roles.params import TracksParams

WIDE = {"pair_wide_near": 1.47, "pair_wide_seconds": 11.0, "pair_wide_share": 0.7}


def standing(tracks: dict, p: TracksParams, fps: float, near: float, seconds: float) -> list[PairLink]:
    """Links of pairs standing together (module docstring); ``near`` in metres."""
    out = []
    people = sorted(tracks)
    for x, a in enumerate(people):
        fa, pa, ha, va = tracks[a]
        for b in people[x + 1:]:
            fb, pb, hb, vb = tracks[b]
            if abs(fa[0] - fb[0]) > 0.4 * fps or abs(fa[-1] - fb[-1]) > 0.4 * fps:
                continue
            _, ia, ib = np.intersect1d(fa, fb, assume_unique=True, return_indices=True)
            if not len(ia):
                continue
            metres = np.hypot(*(pa[ia] - pb[ib]).T) / (0.5 * (ha[ia] + hb[ib])) * p.body_height
            still = (np.hypot(*va[ia].T) <= p.pair_walk) & (np.hypot(*vb[ib].T) <= p.pair_walk)
            n = int((still & (metres <= near)).sum())
            if n / fps >= seconds and n >= 0.8 * len(ia):
                out.append(PairLink(a, b, 0.0, n / fps, 0.0, linked=True))
    return out


def main() -> None:
    base = TracksParams()
    wide = dataclasses.replace(base, **WIDE)
    rows = {}
    for seq, folder in SEQUENCES.items():
        traj = interpolate(read_trajectories(DATA / folder / "obsmat.txt", params=base), max_gap=base.max_gap)
        truth = read_true_groups(DATA / folder / "groups.txt")
        people = sorted(set(traj.ids.tolist()))
        links, tracks = pair_links(traj.frame, traj.ids, traj.xywh, fps=FPS[seq], params=wide)
        off = [dataclasses.replace(k, wide_linked=False) for k in links]
        merged = [dataclasses.replace(k, linked=k.linked or k.wide_linked) for k in links]
        rows.setdefault("defaults (wide tier off)", {})[seq] = partition_scores(off, people, truth)
        rows.setdefault("wide tier, people without a link only (the code)", {})[seq] = partition_scores(links, people,
                                                                                                     truth)
        rows.setdefault("wide tier as a plain link (merge)", {})[seq] = partition_scores(merged, people, truth)
        for near, seconds in ((1.0, 5.0), (1.25, 5.0), (1.25, 8.0)):
            extra = standing(tracks, base, FPS[seq], near, seconds)
            rows.setdefault(f"standing within {near} m for {seconds:g} s, arrived and left together", {})[seq] = \
                partition_scores(off + extra, people, truth)
    print("| rule | " + " | ".join(SEQUENCES) + " |\n|---|" + "---|" * len(SEQUENCES))
    for name, by in rows.items():
        print(f"| {name} | " + " | ".join(f"{by[s][0]:.3f} / {by[s][1]:.3f}" for s in SEQUENCES) + " |")


if __name__ == "__main__":
    main()
