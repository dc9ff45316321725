"""Groups scored on other people's labels: BIWI ETH, BIWI Hotel, UCY Zara01 (OpenTraj).

For every role logic that forms groups, ``analyze-tracks`` runs on the sequence's obsmat.txt
(ground plane, metres; boxes synthesised with ``tracks.body_height``) and its groups.csv is
scored against groups.txt by :mod:`groupleader.evaluation.groups` over the whole sequence
(pairwise, group detection at 2/3 and 1, G-MITRE). Logics:

* ``paper``, ``exponential``: Table 1's one group per video (leader + members).
* ``ours-links``: the ``ours`` logic's own co-movement links (``OurRoles.groups()``, every
  connected component, not only the largest) with group ids carried from frame to frame by the
  largest overlap; it shows what the links can do whatever the role logic does with them.
* ``ours``: whatever ``groupleader.roles.ours`` writes into ``Detections.group_ids``.

``--grid``: a few settings of the link parameters, run on every sequence; each sequence in turn
is the tuning one (best group F1 at 2/3) and the others are reported as unseen. ``--grid pairs``:
the thresholds of ``tracks.groups=pairs`` (what ``analyze-tracks --pedestrians`` runs), each
sequence and each two of them tuning in turn, the rest unseen; ``--grid wide``: the same for
the wide tier (``tracks.pair_wide_*``) on those thresholds' defaults; ``--grid joint``: both.
``--leaders``: the three leadership rules of :mod:`groupleader.evaluation.leadership` on the
detected groups (how often a leader is named, and how stable it is).

Usage::

    PYTHONPATH=. python benchmarks/groups.py --logics paper exponential ours-links --grid --leaders
    PYTHONPATH=. python benchmarks/groups.py --grid pairs --out /tmp/groups2/bench
    PYTHONPATH=. python benchmarks/groups.py --grid wide --around 1.47 11 0.7
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from groupleader.roles.params import RoleParams, TracksParams

DATA = ROOT.parent / "shared" / "datasets" / "opentraj-groups"
SEQUENCES = {"ETH": "biwi_eth", "Hotel": "biwi_hotel", "Zara01": "ucy_zara01"}
OUT = Path("/tmp/groups/bench")
#: The link settings tried by --grid (RoleParams fields of ``ours``; the first is the default):
#: how near two people walk or stand (``ours_near``, heights) and how often they must be linked
#: (``ours_affinity``).
GRID = [{}, {"ours_near": 0.7}, {"ours_affinity": 0.6}, {"ours_near": 0.7, "ours_affinity": 0.6},
        {"ours_near": 0.55}]
GRID_KEYS = ("ours_near", "ours_affinity")
#: ``--grid pedestrians``: the ``ours`` logic itself (not the links wrapper) at the walking link
#: of the links grid's best worst case (near 0.7), with standing side by side as no
#: evidence (``ours_standing_links``), no id stitching (``ours_stitch_gap`` 0) and the evidence
#: a pair needs (``ours_min_common`` frames); params.PEDESTRIANS is the setting chosen here.
_WALK = {"ours_near": 0.7}
PEDESTRIAN_GRID = [dict(_WALK, **s) for s in (
    {}, {"ours_standing_links": False}, {"ours_stitch_gap": 0}, {"ours_min_common": 25},
    {"ours_standing_links": False, "ours_stitch_gap": 0},
    *({"ours_standing_links": False, "ours_stitch_gap": 0, "ours_min_common": m} for m in (15, 25, 50)))]
PEDESTRIAN_KEYS = ("ours_standing_links", "ours_stitch_gap", "ours_min_common")
GRIDS = {"links": ("ours-links", GRID, GRID_KEYS), "pedestrians": ("ours", PEDESTRIAN_GRID, PEDESTRIAN_KEYS)}
#: Frame rate of each sequence's frame numbers (0.4 s annotation steps of 6 and 10 frames).
FPS = {"ETH": 15.0, "Hotel": 25.0, "Zara01": 25.0}
#: ``--grid pairs``: ``tracks.groups=pairs`` (groupleader.roles.ours_groups); near in heights
#: (x 1.7 m: 1.25, 1.375, 1.5, 1.625, 1.75 m), velocity tolerance as a share of the mean speed,
#: share of the walking time together, seconds together, and the longer time asked of pairs
#: farther apart than close (0.53-0.71 x 1.7 m = 0.9-1.2 m; 9.0: never).
PAIR_GRID = {"pair_near": (0.74, 0.81, 0.88, 0.96, 1.03), "pair_velocity_rel": (0.5, 0.8),
             "pair_share": (0.6, 0.7, 0.8), "pair_min_seconds": (1.2, 2.0, 3.2),
             "pair_close": (0.53, 0.59, 0.65, 0.71, 9.0), "pair_far_seconds": (4.0, 6.0, 7.2, 8.0, 10.0)}
#: ``--grid wide``: the wide tier (``pair_wide_*``) on the default thresholds above; near in
#: heights (x 1.7 m: 2.0, 2.2, 2.5, 3.0 m; 0: off), seconds in step and share of the walking time.
WIDE_GRID = {"pair_wide_near": (0.0, 1.18, 1.3, 1.47, 1.76), "pair_wide_seconds": (9.0, 10.0, 11.0, 12.0, 14.0),
             "pair_wide_share": (0.6, 0.7, 0.8, 0.9)}
#: ``--grid joint``: the wide tier with the thresholds of the tiers before it around their
#: defaults (a wide tier may let those be stricter).
JOINT_GRID = {"pair_near": (0.81, 0.88, 0.96), "pair_share": (0.6, 0.7, 0.8), "pair_close": (0.53, 0.59, 0.65),
              "pair_far_seconds": (6.0, 7.2, 8.0), "pair_wide_near": (0.0, 1.3, 1.47),
              "pair_wide_seconds": (10.0, 11.0, 12.0), "pair_wide_share": (0.6, 0.7, 0.9)}
GRID_CHOICES = {"pairs": PAIR_GRID, "wide": WIDE_GRID, "joint": JOINT_GRID}
#: Fields whose change needs the pair evidence recomputed; the others are thresholds on it.
EVIDENCE = ("pair_near", "pair_velocity_rel", "pair_wide_near")


class LinkGroups:
    """Wraps ``OurRoles``: every connected component of its link graph becomes a group, with a
    persistent id (a component takes the id of the previous groups it shares most members with,
    ties to the lower id; otherwise a new one)."""

    def __init__(self, params: RoleParams):
        from groupleader.roles.ours import OurRoles

        logic = self.logic = OurRoles(params=params)
        self._next = 1
        self._ids: dict[int, int] = {}  # track -> group id, as of the last decision
        original = logic.groups

        def groups():
            comps = original()
            self._assign(comps)
            return comps

        logic.groups = groups
        release = logic._release

        def _release(frame_index, detections, persons):
            # Groups are of persons (a track id split in two continues one person), not track ids.
            index, out = release(frame_index, detections, persons)
            out.group_ids = np.array([self._ids.get(int(p), -1) if p >= 0 else -1 for p in persons], dtype=int)
            return index, out

        logic._release = _release

    def _assign(self, comps: list[list[int]]) -> None:
        ids: dict[int, int] = {}
        used: set[int] = set()
        for comp in sorted(comps, key=lambda c: (-len(c), c[0])):
            votes: dict[int, int] = {}
            for t in comp:
                g = self._ids.get(t)
                if g is not None and g not in used:
                    votes[g] = votes.get(g, 0) + 1
            if votes:
                gid = min(votes, key=lambda g: (-votes[g], g))
            else:
                gid, self._next = self._next, self._next + 1
            used.add(gid)
            for t in comp:
                ids[t] = gid
        self._ids = ids

    def update(self, *args):
        return self.logic.update(*args)

    def flush(self):
        return self.logic.flush()


def run_one(job: tuple[str, str, dict]) -> dict:
    """(sequence, logic, role overrides) -> scores; the run folder is cached by its arguments."""
    from groupleader.evaluation.groups import read_run_groups, read_true_groups, score_groups, stated_note
    from groupleader.pipeline.params import AnalyzeParams
    from groupleader.pipeline.tracks import analyze_tracks

    seq, logic, overrides = job
    folder = DATA / SEQUENCES[seq]
    defaults = RoleParams()
    tag = logic + "".join(f"_{k.replace('ours_', '')}{v}" for k, v in sorted(overrides.items())
                          if getattr(defaults, k) != v)
    out = OUT / seq / tag
    mode = "ours" if logic.startswith("ours") else logic
    roles = AnalyzeParams().with_overrides({"roles.mode": mode, **{f"roles.{k}": v for k, v in overrides.items()}}).roles
    seconds = None
    done = out / "params.json"
    meta = json.loads(done.read_text()) if done.is_file() else {}
    if meta.get("partial", True) or meta.get("params", {}).get("roles") != json.loads(
            json.dumps(__import__("dataclasses").asdict(roles))):  # a failed or other run is redone
        began = time.perf_counter()
        wrapped = LinkGroups(roles) if logic == "ours-links" else None
        analyze_tracks(folder / "obsmat.txt", out_dir=out, roles=roles, tracks=TracksParams(), logic=wrapped)
        seconds = time.perf_counter() - began
    truth = read_true_groups(folder / "groups.txt")
    score = score_groups(read_run_groups(out), truth, name=seq)
    return {"seq": seq, "logic": logic, "overrides": overrides, "row": score.row(), "seconds": seconds,
            "run": str(out), "notes": truth.notes, "stated": stated_note(score)}


def fmt(v: float) -> str:
    return "n/a" if v != v else f"{v:.3f}"


COLS = ("Pairwise P", "Pairwise R", "Pairwise F1", "Groups@2/3 P", "Groups@2/3 R", "Groups@2/3 F1",
        "Groups@1 F1", "G-MITRE P", "G-MITRE R", "G-MITRE F1", "True groups", "Found groups")


def table(results: list[dict], label) -> str:
    lines = ["| sequence | logic | " + " | ".join(COLS) + " |", "|---|---|" + "---|" * len(COLS)]
    for r in results:
        cells = [str(int(r["row"][c])) if c in ("True groups", "Found groups") else fmt(r["row"][c]) for c in COLS]
        lines.append(f"| {r['seq']} | {label(r)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def leadership(results: list[dict]) -> str:
    """The leadership rules on each run's groups (members = the majority partition)."""
    from groupleader.evaluation.groups import majority_partition, read_run_groups
    from groupleader.evaluation.leadership import RULES, LeadershipParams, leaders
    from groupleader.pipeline.tracks import interpolate, read_trajectories

    lines = ["| sequence | logic | groups | " + " | ".join(f"{r} named | {r} stable" for r in RULES)
             + " | rules agree |", "|---|---|---|" + "---|---|" * len(RULES) + "---|"]
    tracks_params = TracksParams()
    for res in results:
        folder = DATA / SEQUENCES[res["seq"]]
        traj = interpolate(read_trajectories(folder / "obsmat.txt", params=tracks_params), max_gap=tracks_params.max_gap)
        feet = np.c_[traj.xywh[:, 0] + traj.xywh[:, 2] / 2, traj.xywh[:, 1] + traj.xywh[:, 3]]
        tracks: dict[int, dict[int, np.ndarray]] = {}
        for f, i, x in zip(traj.frame, traj.ids, feet):
            tracks.setdefault(int(i), {})[int(f)] = x
        height = tracks_params.body_height * tracks_params.units_per_metre
        groups = [sorted(g) for g in majority_partition(read_run_groups(res["run"])) if len(g) >= 2]
        named = {r: 0 for r in RULES}
        stable = {r: 0 for r in RULES}
        agree = tried = 0
        for g in groups:
            out = leaders(tracks, g, height=height, p=LeadershipParams())
            for r in RULES:
                named[r] += out[r][0] is not None
                stable[r] += out[r][1]
            got = {out[r][0] for r in RULES if out[r][0] is not None}
            if got:
                tried += 1
                agree += len(got) == 1
        n = max(1, len(groups))
        cells = []
        for r in RULES:
            cells += [f"{named[r]}/{len(groups)} ({named[r] / n:.0%})",
                      "n/a" if r == "first" else f"{stable[r]}/{named[r]}" if named[r] else "-"]
        lines.append(f"| {res['seq']} | {res['logic']} | {len(groups)} | " + " | ".join(cells)
                     + f" | {agree}/{tried} |")
    return "\n".join(lines)


#: Second groups the hand-labelling NOTES record but the one-group protocol (R5) labels
#: non-member: annotations/pets09-s2l1/NOTES.md (9 + 15 at the lamp post) and
#: annotations/tud-stadtmitte/NOTES.md (6 + 8 from about frame 143).
SECOND_GROUPS = {"pets09-s2l1": [{9, 15}], "tud-stadtmitte": [{6, 8}]}
HOG_CACHE = Path("/tmp/groups/hogcache")


def real_sequences(logics: list[str]) -> str:
    """groups.csv of each logic on the four labelled videos (HOG cached once, then matching,
    activeness filter and the logic as ``analyze`` runs them) against the hand labels: the one
    labelled group (leader + members, PROTOCOL.md R5), and with the NOTES' second groups added."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import dataclasses

    import roles_compare as rc

    from groupleader.core.types import Frame, FrameResult
    from groupleader.evaluation.groups import (
        TrueGroups,
        groups_from_roles,
        map_tracks_to_gt,
        read_run_groups,
        score_groups,
    )
    from groupleader.evaluation.gt import read_ground_truth
    from groupleader.io.outputs import RunWriter
    from groupleader.pipeline.video import make_role_logic
    from groupleader.roles.common import ActivenessFilter
    from groupleader.track.params import MatchingParams, TrackingParams
    from groupleader.track.tracking import make_tracker

    lines = ["| video | logic | truth | pairwise P | pairwise R | pairwise F1 | groups@2/3 F1 | found groups |",
             "|---|---|---|---|---|---|---|---|"]
    for video in rc.real_videos():
        det = rc.cached(video.name, video.source, HOG_CACHE, start=video.start, end=video.end)
        gt = read_ground_truth(video.gt, roles=video.roles)
        keep = (gt.frames >= video.start) & (True if video.end is None else gt.frames <= video.end)
        gt = gt.on_frames(gt.frames[keep])
        one = groups_from_roles(gt)
        two = TrueGroups(one.groups + [frozenset(g) for g in SECOND_GROUPS.get(video.name, [])], one.path)
        for logic in logics:
            mode = "ours" if logic.startswith("ours") else logic
            roles = RoleParams(mode=mode)
            if video.state is not None:
                roles = dataclasses.replace(roles, state=video.state)
            out = OUT / "real" / video.name / logic
            writer = RunWriter(out, meta={"source": {"path": str(video.source)}, "params": {"roles": {}}})
            # The person tracker ``analyze`` picks for the logic (matching.kind=auto: the paper's
            # matcher for paper/exponential, the Kalman tracker for ours); the cache holds no
            # frames, so the Kalman tracker runs without its appearance re-identification.
            matcher = make_tracker(matching=MatchingParams(), tracking=TrackingParams(), role_mode=roles.mode)
            active = ActivenessFilter(params=roles)
            impl = LinkGroups(roles) if logic == "ours-links" else make_role_logic(roles)
            blank = np.zeros((1, 1, 3), np.uint8)

            def finish(released):
                for index, d in released:
                    active.observe(d, index)  # noqa: B023  (called within this iteration)
                    writer.write(FrameResult(Frame(index, 0, blank), None, d))  # noqa: B023

            for index, d, box in rc.cached_frames(det):
                m = matcher.update(d, index)
                m = m[active.keep(m)]
                finish(impl.update(index, m, box))
            finish(impl.flush())
            writer.close()
            id_map = map_tracks_to_gt(out, gt)
            run = read_run_groups(out)
            for label, truth in (("R5 one group", one), ("+ NOTES groups", two)):
                if label != "R5 one group" and video.name not in SECOND_GROUPS:
                    continue
                row = score_groups(run, truth, name=video.name, id_map=id_map).row()
                lines.append(f"| {video.name} | {logic} | {label} | {fmt(row['Pairwise P'])} | {fmt(row['Pairwise R'])} | "
                             f"{fmt(row['Pairwise F1'])} | {fmt(row['Groups@2/3 F1'])} | {int(row['Found groups'])} |")
    return "\n".join(lines)


def partition_scores(links: list, people: list[int], truth, name: str = "") -> tuple[float, float]:
    """(group F1 at 2/3, pairwise F1) of the components of ``links`` over ``people`` (everyone
    not in a component alone) against ``truth`` (``read_true_groups``), cut to ``people``."""
    from groupleader.evaluation.groups import GroupScore, cut
    from groupleader.roles.ours_groups import components

    pred = [frozenset(c) for c in components(links, people)]
    alone = set(people) - {t for c in pred for t in c}
    score = GroupScore(name)
    score.add(pred + [frozenset([t]) for t in sorted(alone)], cut(truth.groups, set(people)))
    row = score.row()
    return row["Groups@2/3 F1"], row["Pairwise F1"]


def pair_scores(sequences: list[str], grid: dict = PAIR_GRID) -> dict[tuple, dict[str, tuple[float, float]]]:
    """(group F1 at 2/3, pairwise F1) of every setting of ``grid`` (a tuple in its order; fields
    not in it at their defaults) on every sequence, scored on the partition ``tracks.groups=pairs``
    writes (one group per person for the whole file, so the majority partition is the components
    themselves); the pair evidence is computed once per setting of the :data:`EVIDENCE` fields,
    the thresholds on it re-applied."""
    import dataclasses
    import itertools

    from groupleader.evaluation.groups import read_true_groups
    from groupleader.pipeline.tracks import interpolate, read_trajectories
    from groupleader.roles.ours_groups import judge, judge_wide, pair_links

    base = TracksParams()
    keys = tuple(grid)
    slow = [k for k in keys if k in EVIDENCE]
    fast = [k for k in keys if k not in EVIDENCE]
    scores: dict[tuple, dict[str, tuple[float, float]]] = {}
    for seq in sequences:
        folder = DATA / SEQUENCES[seq]
        traj = interpolate(read_trajectories(folder / "obsmat.txt", params=base), max_gap=base.max_gap)
        truth = read_true_groups(folder / "groups.txt")
        people = sorted(set(traj.ids.tolist()))
        for values in itertools.product(*(grid[k] for k in slow)):
            params = dataclasses.replace(base, **dict(zip(slow, values)))
            links, _ = pair_links(traj.frame, traj.ids, traj.xywh, fps=FPS[seq], params=params)
            for rest in itertools.product(*(grid[k] for k in fast)):
                rule = dataclasses.replace(params, **dict(zip(fast, rest)))
                judged = [dataclasses.replace(k, linked=judge(k, rule), wide_linked=judge_wide(k, rule)) for k in links]
                setting = dict(zip(slow, values)) | dict(zip(fast, rest))
                scores.setdefault(tuple(setting[k] for k in keys), {})[seq] = partition_scores(judged, people, truth,
                                                                                              seq)
    return scores


def pairs_grid(sequences: list[str], scores: dict | None = None, grid: dict = PAIR_GRID,
               default: tuple | None = None) -> str:
    """The tuned / unseen table of :func:`pair_scores` (computed unless given): each sequence
    tunes in turn (best of the worse of group F1 at 2/3 and pairwise F1) with the others unseen,
    then each two of them with the third unseen; ``default``: the setting whose spread over
    its one-step neighbours is reported (the fields' defaults unless given)."""
    import itertools

    scores = pair_scores(sequences, grid) if scores is None else scores
    keys = tuple(grid)
    base = TracksParams()

    def name(setting) -> str:
        return ", ".join(f"{k.replace('pair_', '')} {v}" for k, v in zip(keys, setting))

    def cells(setting, only=None) -> str:
        return ", ".join(f"{s} {scores[setting][s][0]:.3f} / {scores[setting][s][1]:.3f}" for s in sequences
                         if only is None or s in only)

    def best(tune) -> tuple:
        # the goals ask both F1s of every sequence: the worst of them over the tuning sequences,
        # ties to the higher sum
        return max(scores, key=lambda k: (min(min(scores[k][s]) for s in tune), sum(sum(scores[k][s]) for s in tune)))

    lines = [f"{len(scores)} settings of {', '.join(keys)} (group F1 at 2/3 / pairwise F1)", ""]
    lines += ["| tuned on | setting | tuned | unseen |", "|---|---|---|---|"]
    for n in (1, 2):
        for tune in itertools.combinations(sequences, n):
            k = best(tune)
            rest = [s for s in sequences if s not in tune]
            lines.append(f"| {' + '.join(tune)} | {name(k)} | {cells(k, tune)} | {cells(k, rest)} |")
    k = best(sequences)
    lines += ["", f"- best worst case over all three (not unseen): {name(k)}: {cells(k)}"]
    default = tuple(getattr(base, f) for f in keys) if default is None else default
    if default in scores:
        lines.append(f"- {name(default)}: {cells(default)}")
        # one grid step up or down in one parameter at a time
        steps = []
        for i, key in enumerate(keys):
            values = grid[key]
            j = values.index(default[i])
            steps += [default[:i] + (values[m],) + default[i + 1:] for m in (j - 1, j + 1) if 0 <= m < len(values)]
        spread = ", ".join(f"{s} {min(scores[k][s][0] for k in steps):.3f}-{max(scores[k][s][0] for k in steps):.3f}"
                           f" / {min(scores[k][s][1] for k in steps):.3f}-{max(scores[k][s][1] for k in steps):.3f}"
                           for s in sequences)
        lines.append(f"- spread over the {len(steps)} settings one grid step from it: {spread}")
    return "\n".join(lines)


def main(argv=None) -> None:
    global OUT
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logics", nargs="+", default=["paper", "exponential", "ours-links"])
    ap.add_argument("--sequences", nargs="+", default=list(SEQUENCES))
    ap.add_argument("--grid", nargs="?", const="links", choices=sorted(GRIDS) + sorted(GRID_CHOICES),
                    help="Tune the ours link parameters: links (GRID), pedestrians (PEDESTRIAN_GRID), "
                         "pairs (PAIR_GRID, tracks.groups=pairs), wide (WIDE_GRID, its wide tier) or joint "
                         "(JOINT_GRID, both).")
    ap.add_argument("--around", nargs="*", type=float, default=None,
                    help="pairs, wide, joint grids: the setting (in the grid's order) whose neighbours' "
                         "spread is shown [default: the defaults].")
    ap.add_argument("--out", type=Path, default=OUT, help=f"Run folders [default: {OUT}].")
    ap.add_argument("--scores", type=Path, help="pairs, wide, joint grids: every setting's scores to this JSON file.")
    ap.add_argument("--leaders", action="store_true", help="Leadership rules on the default runs' groups.")
    ap.add_argument("--real", action="store_true", help="Only the four labelled videos (HOG cached in /tmp/groups).")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--set", dest="sets", nargs="*", default=[], help="Role overrides FIELD=VALUE for every run.")
    args = ap.parse_args(argv)
    OUT = args.out  # run_one's folders; workers read the module's OUT
    base = dict(s.split("=", 1) for s in args.sets)
    from groupleader.core.params import _coerce

    for k, v in list(base.items()):
        base[k] = _coerce(v, getattr(RoleParams(), k))
    ours_base = dict(base)
    if args.real:
        print(real_sequences(args.logics))
        return
    if args.grid in GRID_CHOICES:
        grid = GRID_CHOICES[args.grid]
        scores = pair_scores(args.sequences, grid)
        if args.scores:
            args.scores.write_text(json.dumps({"keys": list(grid), "scores": [[list(k), v] for k, v in scores.items()]}))
        print(pairs_grid(args.sequences, scores, grid=grid, default=tuple(args.around) if args.around else None))
        return
    jobs = [(s, lg, dict(ours_base) if lg.startswith("ours") else dict(base)) for lg in args.logics
            for s in args.sequences]
    grid = []
    grid_logic, grid_settings, grid_keys = GRIDS[args.grid] if args.grid else (None, [], ())
    for setting in grid_settings:
        grid += [(s, grid_logic, {**ours_base, **setting}) for s in args.sequences]
    began = time.perf_counter()
    defaults = RoleParams()

    def norm(job):  # the same run however its overrides are spelt
        s, lg, o = job
        return s, lg, tuple(sorted((k, v) for k, v in o.items() if getattr(defaults, k) != v))

    known = {norm(j) for j in jobs}
    todo = jobs + [g for g in grid if norm(g) not in known]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_one, todo))
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}; "
          f"{time.perf_counter() - began:.0f} s wall")
    default = results[:len(jobs)]
    print("\n### Whole-sequence group scores (default parameters)\n")
    print(table(default, lambda r: r["logic"]))
    for r in default:
        if r["seconds"] is not None:
            print(f"- {r['seq']} {r['logic']}: analyze-tracks {r['seconds']:.1f} s")
        if r["stated"]:
            print(f"- {r['logic']}, {r['stated']}")
    for seq in args.sequences:
        notes = next((r["notes"] for r in results if r["seq"] == seq), [])
        if notes:
            print(f"- {seq} groups.txt, as read: " + "; ".join(notes))
    if args.grid:
        in_grid = {norm(g) for g in grid}
        runs = [dict(r, overrides={**{k: getattr(defaults, k) for k in grid_keys}, **r["overrides"]})
                for r in results if norm((r["seq"], r["logic"], r["overrides"])) in in_grid]
        settings = list(dict.fromkeys(json.dumps({k: r["overrides"][k] for k in grid_keys}) for r in runs))
        print(f"\n### Tuning the {args.grid} grid: each sequence tunes, the others are unseen\n")
        by = {(r["seq"], json.dumps({k: r["overrides"][k] for k in grid_keys})): r for r in runs}
        print(table([by[(s, k)] for k in settings for s in args.sequences if (s, k) in by],
                    lambda r: f"{r['logic']} " + " ".join(f"{k.replace('ours_', '')}={r['overrides'][k]}"
                                                         for k in grid_keys)))
        print()
        for tune in args.sequences:
            best = max(settings, key=lambda k: (np.nan_to_num(by[(tune, k)]["row"]["Groups@2/3 F1"]),
                                                np.nan_to_num(by[(tune, k)]["row"]["Pairwise F1"])))
            unseen = ", ".join(f"{s} {fmt(by[(s, best)]['row']['Groups@2/3 F1'])} / {fmt(by[(s, best)]['row']['Pairwise F1'])}"
                               for s in args.sequences if s != tune)
            print(f"- tuned on {tune} ({best}): {tune} {fmt(by[(tune, best)]['row']['Groups@2/3 F1'])} / "
                  f"{fmt(by[(tune, best)]['row']['Pairwise F1'])}; unseen (group F1@2/3 / pairwise F1): {unseen}")
        worst = max(settings, key=lambda k: min(np.nan_to_num(by[(s, k)]["row"]["Groups@2/3 F1"]) for s in args.sequences
                                                if (s, k) in by))
        print(f"- one setting for all three (best worst-case group F1@2/3; chosen on all three, so not unseen): {worst}: "
              + ", ".join(f"{s} {fmt(by[(s, worst)]['row']['Groups@2/3 F1'])} / {fmt(by[(s, worst)]['row']['Pairwise F1'])}"
                          for s in args.sequences))
    if args.leaders:
        print("\n### Leadership on the detected groups (no leader labels exist)\n")
        print(leadership([r for r in default if r["logic"].startswith("ours")]))


if __name__ == "__main__":
    main()
