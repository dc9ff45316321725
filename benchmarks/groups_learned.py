"""A pair classifier learned on other sequences (``tracks.groups=learned``), leave one sequence out.

For BIWI ETH, BIWI Hotel and UCY Zara01 (OpenTraj ``obsmat.txt``, ``groups.txt``; ETH's
overlapping lines merged), the features of :mod:`groupleader.roles.pair_features` of every
candidate pair, labelled 1 when groups.txt puts both in one group. For each sequence in turn a
logistic regression (:func:`groupleader.roles.pair_model.fit`) is fitted on the other two only,
its L2 penalty chosen on those two as well (of ``L2S``, fit on one and score the other, both
ways) and its link threshold tau (of ``TAUS``, the best worst of group F1 at 2/3 and pairwise
F1 over them, as ``groups.py --grid`` picks settings); the held-out sequence is then scored
once, as ``groups.py`` scores (one partition over the whole sequence: components of the links,
everyone else alone). The model fitted on all three is reported too (not unseen); ``--write``
stores it as the shipped model.

Usage::

    PYTHONPATH=. python benchmarks/groups_learned.py                 # the held-out table, ~40 s
    PYTHONPATH=. python benchmarks/groups_learned.py --write         # + refit groupleader/roles/pair_model.json
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "benchmarks"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from groups import DATA, FPS, SEQUENCES, partition_scores

from groupleader.evaluation.groups import read_true_groups
from groupleader.pipeline.tracks import interpolate, read_trajectories
from groupleader.roles.pair_evidence import PairLink
from groupleader.roles.pair_features import FEATURES, pair_features, settings
from groupleader.roles.pair_model import SHIPPED, fit
from groupleader.roles.params import TracksParams

#: Thresholds tried on the training sequences.
TAUS = tuple(np.round(np.arange(0.1, 0.91, 0.05), 2).tolist())
#: The L2 penalties tried (on the standardised weights, beside the summed log loss; 1 is
#: scikit-learn's LogisticRegression default, C = 1). Which one is used is decided on the
#: training sequences only (:func:`choose_l2`).
L2S = (0.1, 1.0, 10.0, 100.0, 1000.0)


@dataclasses.dataclass
class Sequence:
    name: str
    pairs: np.ndarray
    x: np.ndarray
    y: np.ndarray
    people: list
    truth: object


def load(name: str, params: TracksParams) -> Sequence:
    folder = DATA / SEQUENCES[name]
    traj = interpolate(read_trajectories(folder / "obsmat.txt", params=params), max_gap=params.max_gap)
    truth = read_true_groups(folder / "groups.txt")
    feats = pair_features(traj.frame, traj.ids, traj.xywh, fps=FPS[name], params=params)
    group = {t: k for k, g in enumerate(truth.groups) for t in g}
    y = np.array([group.get(a, -1 - a) == group.get(b, -2 - b) for a, b in feats.pairs.tolist()], int)
    return Sequence(name, feats.pairs, feats.x, y, sorted(set(traj.ids.tolist())), truth)


def scores(seq: Sequence, prob: np.ndarray, tau: float) -> tuple[float, float]:
    """(group F1 at 2/3, pairwise F1) of the components of the pairs with ``prob`` >= ``tau``."""
    links = [PairLink(int(a), int(b), 0.0, 0.0, 0.0, linked=True) for (a, b), q in zip(seq.pairs.tolist(), prob)
             if q >= tau]
    return partition_scores(links, seq.people, seq.truth, seq.name)


def _key(scored: list[tuple[float, float]]) -> tuple[float, float]:
    # the goals ask both F1s of every sequence: the worst of them, ties to the higher sum
    return min(min(v) for v in scored), sum(sum(v) for v in scored)


def train(seqs: list[Sequence], l2: float, params: TracksParams, provenance: dict):
    """The model fitted on ``seqs`` and its tau chosen on them; returns (model, tau -> scores)."""
    x = np.concatenate([s.x for s in seqs])
    y = np.concatenate([s.y for s in seqs])
    model = fit(x, y, l2=l2, tau=0.5, settings=settings(params), provenance=provenance)
    by_tau = {t: {s.name: scores(s, model.probability(s.x), t) for s in seqs} for t in TAUS}
    tau = max(TAUS, key=lambda t: _key(list(by_tau[t].values())))
    return dataclasses.replace(model, tau=tau), by_tau


def choose_l2(seqs: list[Sequence], params: TracksParams) -> tuple[float, dict]:
    """The L2 of :data:`L2S` whose models, each fitted (and its tau chosen) on all of ``seqs``
    but one and scored on that one, have the best worst F1; returns (L2, L2 -> those scores)."""
    inner = {}
    for l2 in L2S:
        got = []
        for s in seqs:
            model, _ = train([o for o in seqs if o is not s], l2, params, {})
            got.append(scores(s, model.probability(s.x), model.tau))
        inner[l2] = got
    return max(L2S, key=lambda k: _key(inner[k])), inner


def held_out(seqs: dict, params: TracksParams, l2: float | None) -> list[str]:
    """Table rows: each sequence scored by the model fitted on the others (``l2`` None: the L2
    chosen by :func:`choose_l2` on the others)."""
    rows = []
    for name, seq in seqs.items():
        rest = [s for n, s in seqs.items() if n != name]
        chosen = choose_l2(rest, params)[0] if l2 is None else l2
        model, by_tau = train(rest, chosen, params, {})
        prob = model.probability(seq.x)
        g, pw = scores(seq, prob, model.tau)
        near = [scores(seq, prob, t) for t in (model.tau - 0.05, model.tau + 0.05)]
        others = []
        for k in L2S:
            if k != chosen and abs(np.log10(k / chosen)) <= 1.01:  # one step of L2S either side
                other = train(rest, k, params, {})[0]
                others.append(scores(seq, other.probability(seq.x), other.tau))
        tr = ", ".join(f"{n} {v[0]:.3f} / {v[1]:.3f}" for n, v in by_tau[model.tau].items())
        rows.append(f"| {name} | {' + '.join(s.name for s in rest)} | {chosen:g} | {model.tau:.2f} "
                    f"| {g:.3f} / {pw:.3f} | {tr} | " + ", ".join(f"{a:.3f} / {b:.3f}" for a, b in near) + " | "
                    + ", ".join(f"{a:.3f} / {b:.3f}" for a, b in others) + " |")
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--l2", type=float, default=None, help="A fixed L2 instead of choosing it on the training "
                                                           "sequences.")
    ap.add_argument("--write", action="store_true", help=f"Write the all-three model to {SHIPPED}.")
    ap.add_argument("--drop", nargs="*", default=[], help="Features left out (their column zeroed).")
    args = ap.parse_args(argv)
    params = TracksParams()
    began = time.perf_counter()
    seqs = {}
    for name in SEQUENCES:
        seqs[name] = s = load(name, params)
        for f in args.drop:
            s.x[:, FEATURES.index(f)] = 0.0
        print(f"- {name}: {len(s.y)} candidate pairs, {int(s.y.sum())} in one labelled group")
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}; "
          f"features {time.perf_counter() - began:.1f} s; L2 {args.l2 or 'chosen on the training sequences'}; "
          f"dropped {args.drop or 'none'}\n")
    print("| held out | trained on | L2 | tau | held out: group F1@2/3 / pairwise F1 | "
          "training: group F1@2/3 / pairwise F1 | held out at tau -0.05, +0.05 | held out at L2 / 10, x 10 |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(held_out(seqs, params, args.l2)))
    every = list(seqs.values())
    l2, inner = (args.l2, None) if args.l2 else choose_l2(every, params)
    provenance = {"trained_on": list(SEQUENCES), "data": "OpenTraj obsmat.txt and groups.txt (ETH's overlapping "
                  "lines merged) at commit 97ec1d5e1b579f26febeaa9083705952deac338a",
                  "command": "PYTHONPATH=. python benchmarks/groups_learned.py --write",
                  "l2": "of L2S, the best worst F1 of models fitted on two sequences and scored on the third",
                  "tau": "best worst of group F1 at 2/3 and pairwise F1 over the training sequences"}
    model, by_tau = train(every, l2, params, provenance)
    if inner:
        print("\nL2 on all three, each scored by the model of the other two: " + "; ".join(
            f"{k:g}: " + ", ".join(f"{a:.3f} / {b:.3f}" for a, b in v) for k, v in inner.items()))
    print(f"\nall three (not unseen): L2 {l2:g}, tau {model.tau:.2f}: "
          + ", ".join(f"{n} {v[0]:.3f} / {v[1]:.3f}" for n, v in by_tau[model.tau].items()))
    print("\n| feature | weight (standardised) |\n|---|---|")
    for f, w in zip(FEATURES, model.weights):
        print(f"| {f} | {w:+.3f} |")
    print(f"| bias | {model.bias:+.3f} |")
    if args.write:
        model.save(SHIPPED)
        print(f"\nwrote {SHIPPED}")


if __name__ == "__main__":
    main()
