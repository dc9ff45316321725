"""Tables of evaluations (DataFrames indexed by video, summary rows last) and their renderings.

Like py-motmetrics ``compute_many(generate_overall=True)`` / ``render_summary``: the tables hold
raw numbers (percentages as floats, fractions as fractions) and are formatted only when
rendered, so CSV and JSON keep full precision. Table 2 ends with the paper's two averages (6.3):
*General average* = mean of the videos' accuracies (videos without detection boxes are left out);
*Actual average* = pooled over all boxes, its row holding the column totals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from groupleader.core.errors import InputError
from groupleader.core.types import FINAL_ROLES
from groupleader.evaluation.counting import CELLS, role_scores
from groupleader.evaluation.groups import GroupScore, pooled
from groupleader.evaluation.metrics import VideoEvaluation

TABLE2_COLUMNS = ("Total frames", "Sampling frame rate", "Sample frames", "Detection boxes", "Leader correct",
                  "Leader incorrect", "Member correct", "Member incorrect", "Accuracy (%)")
#: Beside the paper's columns: what its accuracy leaves out (GT people no box matched).
TABLE2_BEYOND = ("Missed GT", "Never counted (%)", "Accuracy over all GT (%)")
#: Per-row provenance columns of CSV output.
PROVENANCE_COLUMNS = ("Role logic", "Sampling rate", "Parameters")
GENERAL, ACTUAL, OVERALL = "General average", "Actual average", "Overall"
COMPARE_COLUMNS = ("Boxes", "LC", "LI", "MC", "MI", "Acc. (%)")
FORMATS = ("table", "md", "csv", "latex", "json")
TABLES = ("table2", "detection", "roles", "confusion", "mot", "leader")


@dataclass
class Table:
    """A titled DataFrame; ``kinds`` says how each column is shown: ``int``, ``pct`` (already in
    percent), ``ratio`` (fraction shown as percent), ``float3``, ``deg``. ``summary``: how many
    trailing rows are summaries (a rule is drawn above them). ``groups``: column-group labels
    (label, span) for side-by-side comparisons."""

    key: str
    title: str
    df: pd.DataFrame
    kinds: dict[str, str]
    summary: int = 0
    notes: list[str] = field(default_factory=list)
    groups: list[tuple[str, int]] | None = None
    #: One line saying what was scored: role logic, sampling rate, parameter hash.
    provenance: str = ""
    #: Row name -> provenance column -> value (CSV and JSON carry them per row).
    rowinfo: dict[str, dict[str, str]] = field(default_factory=dict)
    #: The sequences (videos) scored, for a caption.
    sequences: list[str] = field(default_factory=list)


# --- provenance ------------------------------------------------------------------------------


def _prov(ev: VideoEvaluation) -> tuple[str, str, str]:
    p = ev.provenance
    mode = (p.mode if p else None) or "unknown"
    h = (p.params_hash if p else None) or "unknown"
    return mode, str(ev.thinning), h


def _grouped(values: dict[str, str]) -> str:
    """'x' when every video has x, else 'x (a, b), y (c)'."""
    by: dict[str, list[str]] = {}
    for name, v in values.items():
        by.setdefault(v, []).append(name)
    if len(by) <= 1:
        return next(iter(by), "unknown")
    return ", ".join(f"{v} ({', '.join(names)})" for v, names in by.items())


def _need_roles(evals: Sequence[VideoEvaluation], what: str) -> None:
    """A role table of evaluations without roles is refused, saying which roles are missing."""
    missing = next((ev.roles_missing for ev in evals if ev.roles_missing), None)
    if missing:
        raise InputError(what, f"scores roles: {missing} (the identity and detection tables need none: "
                               "--table mot or --table detection)")


def provenance_line(evals: Sequence[VideoEvaluation], label: str = "") -> str:
    """'Scored: role logic paper; sampling rate 1 (every labelled frame kept); parameters 1a2b3c4d.'"""
    if not evals:
        return ""
    info = {ev.name: _prov(ev) for ev in evals}
    rate = _grouped({k: v[1] for k, v in info.items()})
    external = [ev.name for ev in evals if ev.provenance and ev.provenance.external]
    if len(external) == len(evals):
        return (f"Scored{' ' + label if label else ''}: external (tables written by another tool, no params.json: "
                f"scored as given, role logic and parameters unknown); sampling rate {rate} (every N-th labelled "
                "frame kept).")
    line = (f"Scored{' ' + label if label else ''}: role logic {_grouped({k: v[0] for k, v in info.items()})}; "
            f"sampling rate {rate} (every N-th labelled frame kept); "
            f"parameters {_grouped({k: v[2] for k, v in info.items()})} (short hash of the analysis parameters, as params.json holds them).")
    if external:
        line += (" External (tables written by another tool, no params.json: scored as given, role logic and "
                 "parameters unknown): " + ", ".join(external) + ".")
    unchecked = [f"{ev.name} ({ev.provenance.problem})" for ev in evals
                 if ev.provenance and not ev.provenance.checked and not ev.provenance.external]
    if unchecked:
        line += " Scored unchecked (--allow-partial): " + "; ".join(unchecked) + "."
    return line


def _rowinfo(evals: Sequence[VideoEvaluation], summaries: Sequence[str] = ()) -> dict[str, dict[str, str]]:
    rows = {ev.name: dict(zip(PROVENANCE_COLUMNS, _prov(ev))) for ev in evals}
    for s in summaries:  # a summary row names a value only when all its videos share it
        rows[s] = {c: (vals.pop() if len(vals := {r[c] for r in list(rows.values())[:len(evals)]}) == 1 else "mixed")
                   for c in PROVENANCE_COLUMNS} if evals else {}
    return rows


def with_provenance(table: Table, evals: Sequence[VideoEvaluation]) -> Table:
    """``table`` stating the role logic, sampling rate and parameter hash of ``evals``."""
    table.provenance = provenance_line(evals)
    names = [ev.name for ev in evals]
    table.sequences = list(dict.fromkeys(names))
    table.rowinfo = _rowinfo(evals, [i for i in table.df.index if i not in names])
    return table


# --- building --------------------------------------------------------------------------------


def table2(evals: Sequence[VideoEvaluation]) -> Table:
    """The paper's Table 2 ("Categorization - Accuracy test") with both averages below."""
    _need_roles(evals, "Table 2")
    rows = {}
    for ev in evals:
        c = ev.counts
        missed = ev.detection.get("missed", np.nan)
        gt_boxes = ev.detection.get("gt_boxes", np.nan)
        right = c["leader_correct"] + c["member_correct"]
        seen = c["detection_boxes"] + missed  # every GT box plus every false positive
        rows[ev.name] = [ev.total_frames, ev.sampling_rate, ev.sample_frames, c["detection_boxes"],
                         *(c[k] for k in CELLS), ev.accuracy, missed,
                         100.0 * missed / gt_boxes if gt_boxes else np.nan,
                         100.0 * right / seen if seen else np.nan]
    columns = list(TABLE2_COLUMNS + TABLE2_BEYOND)
    df = pd.DataFrame.from_dict(rows, orient="index", columns=columns, dtype=float)
    general = [np.nan] * len(columns)
    for col in ("Accuracy (%)", "Never counted (%)", "Accuracy over all GT (%)"):
        vals = df[col].dropna()
        general[columns.index(col)] = vals.mean() if len(vals) else np.nan
    counted = list(TABLE2_COLUMNS[:-1]) + ["Missed GT"]
    totals = df[counted].sum(min_count=1)
    totals["Sampling frame rate"] = np.nan
    boxes = totals["Detection boxes"]
    right = totals["Leader correct"] + totals["Member correct"]
    gt_total = sum(ev.detection.get("gt_boxes", 0) for ev in evals)
    missed = totals["Missed GT"]
    actual = [*totals[list(TABLE2_COLUMNS[:-1])].tolist(), 100.0 * right / boxes if boxes else np.nan, missed,
              100.0 * missed / gt_total if gt_total else np.nan,
              100.0 * right / (boxes + missed) if boxes + missed else np.nan]
    df.loc[GENERAL] = general
    df.loc[ACTUAL] = actual
    df.index.name = "Test name"
    notes = ["Accuracy = (Leader correct + Member correct) / Detection boxes (paper 6.3); a false positive's "
             "right answer is non-member; predicted potential-member/unassigned count as non-member.",
             "General average: mean of the videos' accuracies. Actual average: pooled over all detection boxes.",
             "What the paper's accuracy leaves out: Missed GT = labelled people on the sample frames no box "
             "matched, in no cell; Never counted = Missed GT / labelled people; Accuracy over all GT = (Leader correct "
             "+ Member correct) / (labelled people + false positives), a missed person counting as wrong."]
    several = [ev.name for ev in evals if ev.multigroup]
    if several:
        notes.append("Multi-group reading (" + ", ".join(several) + "): the roles file names every group; a "
                     "person's predicted role is their role inside their own group (groups.csv: the leader or a "
                     "member of some group, else non-member), the true one their role in their labelled group.")
    unknown = [ev.name for ev in evals if not ev.total_frames_known]
    if unknown:
        notes.append("Total frames not recorded (last frame seen used) for: " + ", ".join(unknown))
    kinds = {c: "int" for c in TABLE2_COLUMNS[:-1]} | {"Accuracy (%)": "pct", "Missed GT": "int",
                                                       "Never counted (%)": "pct", "Accuracy over all GT (%)": "pct"}
    return with_provenance(Table("table2", "Categorization - Accuracy test", df, kinds, summary=2, notes=notes), evals)


def _pooled_confusion(evals: Sequence[VideoEvaluation]) -> pd.DataFrame:
    total = sum((ev.confusion for ev in evals[1:]), evals[0].confusion.copy()) if evals else None
    return total


def _detection_frame(evals: Sequence[VideoEvaluation]) -> pd.DataFrame:
    def row(det: dict, roles: pd.DataFrame) -> list[float]:
        share = det["leader_found"] / det["leader_frames"] if det["leader_frames"] else np.nan
        out = [det["gt_boxes"], det["matched"], det["missed"], det["false_positives"], det["leader_frames"],
               det["leader_found"], share]
        for role in FINAL_ROLES:
            out += [roles.loc[role, "precision"], roles.loc[role, "recall"], roles.loc[role, "f1"]]
        return out

    names = ["GT boxes", "Matched", "Missed GT", "False positives", "Leader frames", "Leader found",
             "Leader found (%)"]
    for role in FINAL_ROLES:
        label = role.capitalize()
        names += [f"{label} P (%)", f"{label} R (%)", f"{label} F1 (%)"]
    rows = {ev.name: row(ev.detection, ev.roles) for ev in evals}
    if evals:
        keys = ("gt_boxes", "matched", "missed", "false_positives", "leader_frames", "leader_found")
        det = {k: sum(ev.detection[k] for ev in evals) for k in keys}
        rows[OVERALL] = row(det, role_scores(_pooled_confusion(evals)))
    df = pd.DataFrame.from_dict(rows, orient="index", columns=names, dtype=float)
    df.index.name = "Test name"
    return df


def detection_table(evals: Sequence[VideoEvaluation]) -> Table:
    """What Table 2 hides about detection: misses, false positives, sample frames whose leader is found."""
    df = _detection_frame(evals).iloc[:, :7]
    kinds = {n: ("ratio" if "%" in n else "int") for n in df.columns}
    notes = ["On the sample frames. Missed GT people are in no cell of Table 2. Leader found: sample frames "
             "whose GT leader is matched by a box predicted leader."]
    return with_provenance(Table("detection", "Detection beyond Table 2", df, kinds, summary=1 if evals else 0,
                                 notes=notes), evals)


def roles_table(evals: Sequence[VideoEvaluation]) -> Table:
    """Per-role precision, recall, F1 (percent) on the sample frames."""
    _need_roles(evals, "the roles table")
    df = _detection_frame(evals).iloc[:, 7:]
    notes = ["P/R count detection errors: a false positive predicted as r lowers r's precision, a missed person "
             "of role r lowers r's recall."]
    return with_provenance(Table("roles", "Per-role precision, recall, F1", df, {n: "ratio" for n in df.columns},
                                 summary=1 if evals else 0, notes=notes), evals)


def _mot_pool(dicts: list[dict]) -> dict:
    keys = ("num_objects", "num_predictions", "num_matches", "num_misses", "num_false_positives", "num_switches",
            "idtp")
    s = {k: sum(d[k] for d in dicts) for k in keys}
    motp_sum = sum(d["motp"] * d["num_matches"] for d in dicts if d["num_matches"])
    n, h = s["num_objects"], s["num_predictions"]
    return s | {"mota": 1 - (s["num_misses"] + s["num_false_positives"] + s["num_switches"]) / n if n else np.nan,
                "motp": motp_sum / s["num_matches"] if s["num_matches"] else np.nan,
                "idf1": 2 * s["idtp"] / (n + h) if n + h else np.nan}


def mot_table(evals: Sequence[VideoEvaluation]) -> Table:
    """MOTA, MOTP (mean 1 - IoU), IDF1, ID switches, FP, misses at each IoU threshold."""
    thresholds = sorted({t for ev in evals for t in ev.mot}, reverse=True)
    names = [f"{m}@{t:g}" for t in thresholds for m in ("MOTA", "MOTP", "IDF1", "IDSW", "FP", "FN")]
    kinds = {n: {"MOTA": "ratio", "MOTP": "float3", "IDF1": "ratio"}.get(n.split("@")[0], "int") for n in names}

    def row(per: dict) -> list[float]:
        out = []
        for t in thresholds:
            d = per.get(t)
            out += ([d["mota"], d["motp"], d["idf1"], d["num_switches"], d["num_false_positives"], d["num_misses"]]
                    if d else [np.nan] * 6)
        return out

    rows = {ev.name: row(ev.mot) for ev in evals}
    with_mot = [ev for ev in evals if ev.mot]
    if with_mot:
        rows[OVERALL] = row({t: _mot_pool([ev.mot[t] for ev in with_mot if t in ev.mot]) for t in thresholds})
    df = pd.DataFrame.from_dict(rows, orient="index", columns=names, dtype=float)
    df.index.name = "Test name"
    notes = ["Person tracks on every labelled frame (CLEAR MOT, Bernardin & Stiefelhagen 2008; IDF1, Ristani et "
             "al. 2016). MOTP is the mean 1 - IoU of matched pairs (0 is perfect), as in Volkhardt, Weinrich and "
             "Gross (2013, 'People tracking on a mobile companion robot') and py-motmetrics."]
    return with_provenance(Table("mot", "Person tracking (MOT metrics)", df, kinds, summary=1 if with_mot else 0,
                                 notes=notes), evals)


def leader_table(evals: Sequence[VideoEvaluation]) -> Table:
    """Leader-tracker overlap (success at 0.5, AUC) and heading error."""
    names = ["Leader frames", "Mean IoU", "Success@0.5 (%)", "Success AUC (%)", "Heading frames",
             "Heading error mean (deg)", "Heading error median (deg)"]
    keys = ("leader_frames", "mean_iou", "success_50", "success_auc", "heading_frames", "heading_error_mean",
            "heading_error_median")
    rows = {ev.name: [ev.leader[k] for k in keys] for ev in evals}
    scored = [ev.leader for ev in evals if ev.leader["leader_frames"]]
    if scored:
        n = sum(d["leader_frames"] for d in scored)
        hd = [d for d in scored if d["heading_frames"]]
        nh = sum(d["heading_frames"] for d in hd)
        rows[OVERALL] = [n, *(sum(d[k] * d["leader_frames"] for d in scored) / n for k in keys[1:4]), nh,
                         sum(d["heading_error_mean"] * d["heading_frames"] for d in hd) / nh if nh else np.nan, np.nan]
    # The other protocol: frames without a box (lost / no leader) left out instead of scored 0.
    names += ["Box reported (%)", "Mean IoU, reported frames"]
    for name, row in rows.items():
        d = next((ev.leader for ev in evals if ev.name == name), None)
        if d is not None:
            row += [d.get("reported", np.nan), d.get("mean_iou_reported", np.nan)]
        else:
            n_rep = sum(d["leader_frames"] * d.get("reported", np.nan) for d in scored)
            row += [n_rep / n, sum(d["leader_frames"] * d.get("reported", np.nan) * d.get("mean_iou_reported", 0.0)
                                   for d in scored if d.get("reported", 0) > 0) / n_rep if n_rep else np.nan]
    df = pd.DataFrame.from_dict(rows, orient="index", columns=names, dtype=float)
    df.index.name = "Test name"
    kinds = dict(zip(names, ("int", "float3", "ratio", "ratio", "int", "deg", "deg", "ratio", "float3")))
    notes = ["Labelled frames with a GT leader from the tracker's first box on; lost or absent boxes overlap 0 "
             "(the last two columns leave them out instead). Success AUC: mean success rate over IoU thresholds "
             "0..1 (OTB)."]
    return with_provenance(Table("leader", "Leader tracker", df, kinds, summary=1 if scored else 0, notes=notes),
                           evals)


def confusion_table(evals: Sequence[VideoEvaluation]) -> Table:
    """Pooled true x predicted role counts; ``none`` row = false positives, column = missed."""
    _need_roles(evals, "the confusion table")
    df = _pooled_confusion(evals) if evals else pd.DataFrame()
    df = df.copy().astype(float)
    df.index.name = "true \\ predicted"
    table = Table("confusion", "Role confusion, all videos (rows true, columns predicted)", df,
                  {c: "int" for c in df.columns}, notes=["none row: false positives; none column: missed GT people."])
    table.provenance = provenance_line(evals)  # rows are roles, not videos: no per-row columns
    table.sequences = list(dict.fromkeys(ev.name for ev in evals))
    return table


def all_tables(evals: Sequence[VideoEvaluation]) -> list[Table]:
    """Every table that applies; without roles (another tool's tracks, ground truth without a
    roles file) the role tables are left out and the detection table says why."""
    missing = next((ev.roles_missing for ev in evals if ev.roles_missing), None)
    if missing:
        detection = detection_table(evals)
        detection.notes.append(f"Table 2, roles and confusion not scored: {missing}.")
        tables = [detection]
    else:
        tables = [table2(evals), detection_table(evals), roles_table(evals), confusion_table(evals)]
    if any(ev.mot for ev in evals):
        tables.append(mot_table(evals))
    if any(ev.leader["leader_frames"] for ev in evals):
        tables.append(leader_table(evals))
    if any(ev.groups is not None for ev in evals):
        tables.append(groups_table(evals))
    return tables


def groups_table(evals: Sequence[VideoEvaluation]) -> Table:
    """Who shares a group, for evaluations read with several groups (a roles file with a group
    column), pooled over the videos in a last row."""
    scores = [ev.groups for ev in evals if ev.groups is not None]
    note = ("Multi-group reading: the true groups are the roles file's group column; a video run's tracks are "
            "mapped to the GT ids they matched, and the people are those the ground truth shows on the frames scored.")
    return with_provenance(group_table(scores, notes=[note], pooled_row=len(scores) > 1), evals)


def group_table(scores: list[GroupScore], *, notes: list[str] = (), pooled_row: bool = False):
    """The scores as a report Table (fractions shown as percentages); ``pooled_row``: a last row
    of the counts summed over the sequences."""
    rows = {s.name: s.row() for s in scores + ([pooled(scores)] if pooled_row else [])}
    df = pd.DataFrame.from_dict(rows, orient="index", dtype=float)
    df.index.name = "Sequence"
    kinds = {c: ("int" if c in ("True groups", "Found groups") else "ratio") for c in df.columns}
    text = ["Pairwise: pairs of people together. Groups@T: a found group (2+ people) matches a true one when "
            "they share >= T x the larger group's members (Setti et al. 2015, T = 2/3; 1 = exact). G-MITRE: "
            "Solera et al. 2016, singletons paired with fake counterparts. A person's group: the one they were "
            "in on most frames of the span.", *notes]
    return Table("groups", "Groups", df, kinds, notes=text, summary=int(pooled_row))


def compare_table(variants: dict[str, Sequence[VideoEvaluation]]) -> Table:
    """Table 2's cells of several variants side by side per video (as Tables 2 and 3 compare),
    with both averages, and each later variant's accuracy change against the first."""
    for evals in variants.values():
        _need_roles(evals, "compare's Table 2 cells")
    cols = ["Detection boxes", "Leader correct", "Leader incorrect", "Member correct", "Member incorrect",
            "Accuracy (%)"]
    labels = list(variants)
    parts, groups, kinds = [], [], {}
    for k, label in enumerate(labels):
        t = table2(variants[label]).df[cols].copy()
        t.columns = list(COMPARE_COLUMNS)
        if k:
            base = parts[0][(labels[0], "Acc. (%)")]
            t["Change (pp)"] = t["Acc. (%)"] - base.reindex(t.index)
        t.columns = pd.MultiIndex.from_tuples([(label, c) for c in t.columns])
        parts.append(t)
        groups.append((label, len(t.columns)))
        kinds |= {col: ("pct" if col[1] in ("Acc. (%)", "Change (pp)") else "int") for col in t.columns}
    df = pd.concat(parts, axis=1)
    order = [i for i in df.index if i not in (GENERAL, ACTUAL)] + [GENERAL, ACTUAL]
    df = df.loc[order]
    df.index.name = "Test name"
    table = Table("compare", "Categorization - Accuracy test, variants compared", df, kinds, summary=2, groups=groups,
                  notes=["Boxes: detection boxes; LC/LI: leader correct/incorrect; MC/MI: member correct/incorrect; "
                         "Acc.: accuracy (paper 6.3). Change (pp): accuracy minus that of " + labels[0] + "."])
    table.provenance = " ".join(provenance_line(variants[label], label) for label in labels)
    table.sequences = [i for i in df.index if i not in (GENERAL, ACTUAL)]
    for label in labels:
        info = _rowinfo(variants[label], [GENERAL, ACTUAL])
        for row, cols in info.items():
            table.rowinfo.setdefault(row, {}).update({f"{label} {c}": v for c, v in cols.items()})
    return table


# --- rendering -------------------------------------------------------------------------------
