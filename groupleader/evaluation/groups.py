"""Group metrics: who is with whom, scored against someone else's group labels.

Truth: an OpenTraj ``groups.txt`` (one line per group, its members' ids; blank lines allowed;
lines that share an id are merged into one group, and the reader says so) or a CSV ``id,group``.
Prediction: a run folder's ``groups.csv`` (frame, group_id, track_id, role). Over a span of
frames (the whole sequence, or each window of ``window`` frames) a person's group is the group
they were in on most of the span's frames they were seen on, "no group" being one of the choices
(so two strangers linked for a moment stay alone), and everyone else seen in the span is alone. People are the run's track ids
(``detections.csv``); truth groups are cut to the people seen in the span, and a truth group
left with one person is a singleton.

Three scores, each a pooled fraction over the spans (numerators and denominators summed):

* **pairwise** co-membership precision / recall / F1: pairs of people predicted together that
  are together in truth, and the other way round.
* **group detection** precision / recall / F1 at a tolerance T (groups of two or more only): a
  detected group matches a true one when they share at least T x the larger group's size of
  members. T = 2/3 is the criterion of Setti et al. 2015, "F-formation detection: individuating
  free-standing conversational groups in images" (GCFF); T = 1 is an exact match. For T > 1/2 a
  group matches at most one other, so the counts are one-to-one.
* **G-MITRE** precision / recall (Solera, Calderara, Cucchiara 2016, "Socially constrained
  structural learning for groups detection in crowd", TPAMI): the MITRE link-based score of
  coreference (Vilain et al. 1995, "A model-theoretic coreference scoring scheme"), recall =
  sum over true groups S of (|S| - |p(S)|) / sum of (|S| - 1), p(S) the parts the prediction
  splits S into; precision the same with the roles swapped. MITRE ignores singletons (they have
  no links); G-MITRE gives every person i a fake counterpart i' that joins i in a partition where
  i is alone and is alone itself where i is in a group, so a lone walker predicted alone is one
  correct link and one put in a group a missed one.
"""

from __future__ import annotations

import csv
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from groupleader.core.errors import InputError

Partition = list[frozenset]


@dataclass
class TrueGroups:
    """Groups of a truth file: ``groups`` (each a frozenset of ids, size >= 1), and notes on
    what the reader had to fix (merged lines, repeated ids)."""

    groups: list[frozenset]
    path: str = ""
    notes: list[str] = field(default_factory=list)
    #: The pairs the labels state, each on one line (no pair that only a merge of lines makes);
    #: None when no lines were merged (then they are the pairs of ``groups``).
    stated: set | None = None


def _stated_pairs(lines: list[list[int]], groups: list[frozenset]) -> set | None:
    """Pairs of ids on one line, or None when they are all the pairs of the merged ``groups``."""
    stated = {(a, b) for ids in lines for a in set(ids) for b in set(ids) if a < b}
    return None if stated == _pairs(groups) else stated


def _merge(lines: list[list[int]]) -> tuple[list[frozenset], list[str]]:
    """Union of lines sharing an id (union-find); notes name the merges."""
    parent: dict[int, int] = {}

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    notes = []
    for ids in lines:
        for a in ids:
            parent.setdefault(a, a)
    owner: dict[int, int] = {}
    for k, ids in enumerate(lines):
        if len(set(ids)) != len(ids):
            notes.append(f"line {k + 1} repeats an id ({' '.join(map(str, ids))})")
        for a in ids:
            if a in owner and owner[a] != k:
                notes.append(f"id {a} is on lines {owner[a] + 1} and {k + 1}: merged")
            owner.setdefault(a, k)
            ra, rb = root(a), root(ids[0])
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    comps: dict[int, set] = defaultdict(set)
    for a in parent:
        comps[root(a)].add(a)
    return sorted((frozenset(c) for c in comps.values()), key=lambda g: min(g)), list(dict.fromkeys(notes))


def read_true_groups(path: str | Path) -> TrueGroups:
    """OpenTraj ``groups.txt`` (whitespace-separated ids per line) or CSV ``id,group``."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, f"cannot read group labels ({exc})") from None
    lines = [(k, ln.strip()) for k, ln in enumerate(text.splitlines(), 1) if ln.strip()]
    if not lines:
        raise InputError(path, "no groups")
    if "," in lines[0][1]:
        members: dict[str, list[int]] = defaultdict(list)
        for k, line in ((k, ln.split(",")) for k, ln in lines):
            if len(line) < 2:
                raise InputError(path, "expected id,group", line=k)
            try:
                pid = int(float(line[0]))
            except ValueError:
                if k == lines[0][0]:
                    continue  # header
                raise InputError(path, f"id {line[0]!r} is not a number", line=k) from None
            label = line[1].strip()
            if label:
                members[label].append(pid)
        groups, notes = _merge(list(members.values()))
        return TrueGroups(groups, str(path), notes, _stated_pairs(list(members.values()), groups))
    rows = []
    for k, line in lines:
        try:
            rows.append([int(float(v)) for v in line.split()])
        except ValueError:
            raise InputError(path, f"not a list of ids: {line[:60]!r}", line=k) from None
    groups, notes = _merge(rows)
    return TrueGroups(groups, str(path), notes, _stated_pairs(rows, groups))


@dataclass
class RunGroups:
    """What a run folder says about groups: ``frame`` (N,), ``group`` (N,), ``track`` (N,) rows of
    groups.csv, ``seen`` frame (M,) / ``seen_track`` (M,) rows of detections.csv, and the
    processed ``frames`` (frames.csv; empty when absent)."""

    frame: np.ndarray
    group: np.ndarray
    track: np.ndarray
    seen_frame: np.ndarray
    seen_track: np.ndarray
    #: every frame the run processed (frames.csv), people seen or not: the span scored
    frames: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


def read_run_groups(run_dir: str | Path) -> RunGroups:
    """groups.csv and the people of detections.csv of a run folder."""
    run_dir = Path(run_dir)
    gpath, dpath = run_dir / "groups.csv", run_dir / "detections.csv"
    for p in (gpath, dpath):
        if not p.is_file():
            raise InputError(p, "missing: not a finished run folder with groups (re-run analyze)")

    def columns(p: Path, names: tuple[str, ...]) -> np.ndarray:
        with open(p, newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, [])
            try:
                idx = [header.index(n) for n in names]
            except ValueError:
                raise InputError(p, f"header needs {', '.join(names)}") from None
            try:
                data = [[int(row[i]) for i in idx] for row in reader if row]
            except (ValueError, IndexError):
                raise InputError(p, "rows must hold whole numbers in " + ", ".join(names)) from None
        return np.array(data, dtype=int).reshape(-1, len(names))

    g = columns(gpath, ("frame", "group_id", "track_id"))
    d = columns(dpath, ("frame", "track_id"))
    d = d[d[:, 1] >= 0]
    fpath = run_dir / "frames.csv"
    processed = columns(fpath, ("frame",))[:, 0] if fpath.is_file() else np.zeros(0, int)
    return RunGroups(g[:, 0], g[:, 1], g[:, 2], d[:, 0], d[:, 1], processed)


def majority_partition(run: RunGroups, *, start: int | None = None, stop: int | None = None) -> Partition:
    """The predicted partition of the people seen in frames [start, stop): each person in the
    group they were in on most of the frames they were seen, being in no group counting as one
    more choice (ties: no group first, then the lowest group id)."""
    lo = -np.inf if start is None else start
    hi = np.inf if stop is None else stop
    where: dict[tuple[int, int], int] = {}
    for f, t in zip(run.seen_frame, run.seen_track):
        if lo <= f < hi:
            where.setdefault((int(t), int(f)), -1)
    for f, g, t in zip(run.frame, run.group, run.track):
        if lo <= f < hi:
            key = (int(t), int(f))
            where[key] = min(int(g), where[key]) if where.get(key, -1) >= 0 else int(g)
    votes: dict[int, Counter] = defaultdict(Counter)
    for (t, _), g in where.items():
        votes[t][g] += 1
    members: dict[int, set] = defaultdict(set)
    alone = []
    for t in sorted(votes):
        best = min(votes[t].items(), key=lambda kv: (-kv[1], kv[0]))[0]
        if best >= 0:
            members[best].add(t)
        else:
            alone.append(t)
    parts = [frozenset(m) for m in members.values()] + [frozenset([t]) for t in alone]
    return sorted(parts, key=lambda g: min(g))


def cut(groups: list[frozenset], people: set) -> Partition:
    """Truth groups restricted to ``people``; people in no group become singletons."""
    out, covered = [], set()
    for g in groups:
        inside = g & people
        if inside:
            out.append(frozenset(inside))
            covered |= inside
    out += [frozenset([p]) for p in people - covered]
    return sorted(out, key=lambda g: min(g))


# --- the scores, as (numerator, denominator) counts so that spans pool --------------------------


def _pairs(partition: Partition) -> set:
    return {(a, b) for g in partition for a in g for b in g if a < b}


def pairwise_counts(pred: Partition, true: Partition) -> dict[str, int]:
    """``tp`` pairs together in both, ``pred`` pairs predicted, ``true`` pairs in truth."""
    return _pair_counts(_pairs(pred), _pairs(true))


def _pair_counts(p: set, t: set) -> dict[str, int]:
    return {"tp": len(p & t), "pred": len(p), "true": len(t)}


def group_match_counts(pred: Partition, true: Partition, *, tolerance: Fraction) -> dict[str, int]:
    """Groups of >= 2: ``tp`` detected groups sharing >= tolerance x the larger size with a true
    group, ``pred`` detected groups, ``true`` true groups."""
    pg = [g for g in pred if len(g) >= 2]
    tg = [g for g in true if len(g) >= 2]
    tp = 0
    for g in pg:
        if any(len(g & h) >= tolerance * max(len(g), len(h)) for h in tg):
            tp += 1
    return {"tp": tp, "pred": len(pg), "true": len(tg)}


def with_counterparts(partition: Partition) -> Partition:
    """G-MITRE's fake counterparts: person i gets i' = ("fake", i), with i when i is alone, alone
    otherwise."""
    out = []
    for g in partition:
        if len(g) == 1:
            (i,) = g
            out.append(frozenset([("real", i), ("fake", i)]))
        else:
            out.append(frozenset(("real", i) for i in g))
            out += [frozenset([("fake", i)]) for i in g]
    return out


def mitre_counts(key: Partition, response: Partition) -> tuple[int, int]:
    """MITRE recall of ``response`` against ``key`` as (sum |S| - |p(S)|, sum |S| - 1)."""
    where = {x: k for k, g in enumerate(response) for x in g}
    num = den = 0
    for s in key:
        parts = {where.get(x, ("missing", x)) for x in s}
        num += len(s) - len(parts)
        den += len(s) - 1
    return num, den


def gmitre_counts(pred: Partition, true: Partition) -> dict[str, int]:
    """G-MITRE recall (``r_num/r_den``) and precision (``p_num/p_den``) counts."""
    tp_, pp_ = with_counterparts(true), with_counterparts(pred)
    r = mitre_counts(tp_, pp_)
    p = mitre_counts(pp_, tp_)
    return {"r_num": r[0], "r_den": r[1], "p_num": p[0], "p_den": p[1]}


def frac(num: int, den: int) -> float:
    return float(Fraction(num, den)) if den else float("nan")


def f1(p: float, r: float) -> float:
    if np.isnan(p) or np.isnan(r):
        return float("nan")
    return 0.0 if p + r == 0 else 2 * p * r / (p + r)


@dataclass
class GroupScore:
    """Pooled counts of one sequence; the properties are the fractions (NaN when 0/0)."""

    name: str
    spans: int = 0
    people: int = 0
    counts: dict[str, int] = field(default_factory=lambda: defaultdict(int))

    def add(self, pred: Partition, true: Partition, stated: set | None = None) -> None:
        """Pool one span; ``stated``: the true pairs as the labels state them (see
        :attr:`TrueGroups.stated`), counted apart under ``stated_``."""
        self.spans += 1
        self.people += sum(len(g) for g in true)
        predicted = _pairs(pred)
        if stated is not None:
            for k, v in _pair_counts(predicted, stated).items():
                self.counts["stated_" + k] += v
        for prefix, c in (("pair_", _pair_counts(predicted, _pairs(true))),
                          ("g23_", group_match_counts(pred, true, tolerance=Fraction(2, 3))),
                          ("g1_", group_match_counts(pred, true, tolerance=Fraction(1))),
                          ("gm_", gmitre_counts(pred, true))):
            for k, v in c.items():
                self.counts[prefix + k] += v

    def pr(self, prefix: str) -> tuple[float, float, float]:
        c = self.counts
        if prefix == "gm_":
            p, r = frac(c["gm_p_num"], c["gm_p_den"]), frac(c["gm_r_num"], c["gm_r_den"])
        else:
            p, r = frac(c[prefix + "tp"], c[prefix + "pred"]), frac(c[prefix + "tp"], c[prefix + "true"])
        return p, r, f1(p, r)

    def row(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for prefix, label in (("pair_", "Pairwise"), ("g23_", "Groups@2/3"), ("g1_", "Groups@1"),
                              ("gm_", "G-MITRE")):
            p, r, f = self.pr(prefix)
            out[f"{label} P"], out[f"{label} R"], out[f"{label} F1"] = p, r, f
        out["True groups"], out["Found groups"] = self.counts["g23_true"], self.counts["g23_pred"]
        return out


def score_groups(run: RunGroups, truth: TrueGroups, *, name: str = "", window: int | None = None,
                 id_map: dict[int, int] | None = None,
                 present: tuple[np.ndarray, np.ndarray] | None = None) -> GroupScore:
    """Score a run's groups against truth over the whole sequence or per ``window`` frames.

    ``id_map``: run track id -> truth id (video runs, whose track ids are the matcher's; tracks
    without an entry are kept under a negative id so they still count as people).
    ``present``: (frames, ids) of the ground truth's boxes (video runs). Then the people of a
    span are everyone the ground truth shows on its frames in the span, found or not (one never
    detected is in no predicted group: their true pairs are missed), plus the run's tracks; a
    person the ground truth never shows in the span (the group file covers the whole sequence)
    is neither found nor missed. Without it the people are the run's tracks only."""
    if id_map is not None:
        def mapped(ids: np.ndarray) -> np.ndarray:
            return np.array([id_map.get(int(t), -1 - int(t)) for t in ids], dtype=int)

        run = RunGroups(run.frame, run.group, mapped(run.track), run.seen_frame, mapped(run.seen_track), run.frames)
    score = GroupScore(name)
    frames = np.r_[run.frame, run.seen_frame, run.frames]
    if not len(frames):
        return score
    first, last = int(frames.min()), int(frames.max())
    bounds = [(None, None)] if not window else [(s, s + window) for s in range(first, last + 1, window)]
    for start, stop in bounds:
        pred = majority_partition(run, start=start, stop=stop)
        people = {p for g in pred for p in g}
        if present is not None:
            lo = first if start is None else start
            hi = last + 1 if stop is None else min(stop, last + 1)
            inside = (present[0] >= lo) & (present[0] < hi) & (present[1] >= 0)
            missed = {int(i) for i in present[1][inside]} - people
            pred = sorted(pred + [frozenset([i]) for i in missed], key=lambda g: min(g))
            people |= missed
        if not people:
            continue
        stated = None if truth.stated is None else {(a, b) for a, b in truth.stated if a in people and b in people}
        score.add(pred, cut(truth.groups, people), stated)
    return score


def stated_note(score: GroupScore) -> str | None:
    """One line for the table: the pairwise figures against the pairs the labels state on one
    line, when merging lines made pairs that no line states (None otherwise)."""
    c = score.counts
    if "stated_true" not in c:
        return None
    p, r, f = score.pr("stated_")
    extra = c["pair_true"] - c["stated_true"]
    return (f"{score.name}: merging lines made {extra} true pair(s) that no line states; against the pairs the "
            f"labels state on one line, pairwise P {p:.3f}, R {r:.3f}, F1 {f:.3f}")


def groups_from_roles(gt) -> TrueGroups:
    """The labelled groups of a roles ground truth (``gt``: GroundTruth). With a ``group`` column
    (the multi-group reading) each label is a group of the GT ids that carry it on some frame;
    without, the one group of every GT id ever labelled leader or member (the paper's reading,
    annotations/PROTOCOL.md R5)."""
    if gt.groups is not None:
        by: dict[str, set] = defaultdict(set)
        for i, label in zip(gt.ids, gt.groups):
            if label and i >= 0:
                by[label].add(int(i))
        lines = [sorted(by[label]) for label in sorted(by)]
        groups, notes = _merge(lines)
        return TrueGroups(groups, str(gt.path), [f"{len(by)} groups: the group column of the roles file", *notes],
                          _stated_pairs(lines, groups))
    ids = {int(i) for i, r in zip(gt.ids, gt.roles) if r in ("leader", "member") and i >= 0}
    return TrueGroups([frozenset(ids)] if ids else [], str(gt.path), ["one group: the GT ids labelled leader or member"])


def map_tracks_to_gt(run_dir: str | Path, gt, *, iou: float = 0.5) -> dict[int, int]:
    """Run track id -> the GT id its boxes matched (IoU >= ``iou``, one-to-one per frame) on most
    of the labelled frames. ``gt``: GroundTruth with ids."""
    from groupleader.core.boxes import associate
    from groupleader.evaluation.run import read_detections

    pred = read_detections(run_dir)
    votes: dict[int, Counter] = defaultdict(Counter)
    for f in gt.frames:
        pi = np.flatnonzero(pred.frame == f)
        gi = np.flatnonzero(gt.frame == f)
        if not len(pi) or not len(gi):
            continue
        matches, _, _ = associate(pred.xywh[pi], gt.xywh[gi], iou_threshold=iou)
        for a, b in matches:
            t = int(pred.track_ids[pi[a]])
            if t >= 0:
                votes[t][int(gt.ids[gi[b]])] += 1
    return {t: min(v.items(), key=lambda kv: (-kv[1], kv[0]))[0] for t, v in votes.items()}


def pooled(scores: list[GroupScore], name: str = "Pooled") -> GroupScore:
    """One score of several sequences: their counts summed."""
    total = GroupScore(name)
    for s in scores:
        total.spans += s.spans
        total.people += s.people
        for k, v in s.counts.items():
            total.counts[k] += v
    return total
