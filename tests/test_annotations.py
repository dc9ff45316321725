"""Hand-labelled roles of the shared real sequences (annotations/, datasets/real.toml).

These check properties of the labels against the MOT ground truth and the frames that exist:
coverage of exactly the imaged ids, valid spans, one leader at a time, NOTES that agree with
the CSVs, and a manifest whose paths resolve.  Anything needing ../shared skips without it.
"""

from __future__ import annotations

import csv
import importlib.util
import re
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from groupleader.core.types import FINAL_ROLES, LEADER
from groupleader.evaluation.gt import read_mot, read_roles

ROOT = Path(__file__).resolve().parents[1]
ANN = ROOT / "annotations"
MANIFEST = ROOT / "datasets" / "real.toml"
SEQS = ("pets09-s3mf1", "tud-campus", "tud-stadtmitte", "pets09-s2l1")


def _rows(seq: str) -> list[dict[str, str]]:
    with open(ANN / seq / "roles.csv", newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == ["id", "role", "first_frame", "last_frame"]
        return list(reader)


def _span(row: dict[str, str]) -> tuple[float, float]:
    lo = int(row["first_frame"]) if row["first_frame"] else -np.inf
    hi = int(row["last_frame"]) if row["last_frame"] else np.inf
    return lo, hi


def _manifest() -> dict:
    return tomllib.loads(MANIFEST.read_text(encoding="utf-8"))


def _video(seq: str) -> dict:
    return next(v for v in _manifest()["video"] if v["name"] == seq)


def _n_images(source: Path) -> int:
    """Frames that exist: image files in a folder, or the frame count of a video."""
    if source.is_dir():
        return sum(1 for p in source.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
    cap = cv2.VideoCapture(str(source))
    try:
        return int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()


def _imaged_gt(seq: str) -> tuple[np.ndarray, int]:
    """GT rows (frame, id) on frames that have an image and lie within the manifest's ``end``."""
    video = _video(seq)
    source = (MANIFEST.parent / video["source"]).resolve()
    last = _n_images(source)
    if "end" in video:
        assert video["end"] <= last, f"{seq}: end {video['end']} beyond the {last} frames that exist"
        last = video["end"]
    gt = np.loadtxt((MANIFEST.parent / video["gt"]).resolve(), delimiter=",", ndmin=2)[:, :2].astype(int)
    return gt[gt[:, 0] <= last], last


# --- the labels on their own --------------------------------------------------------------


@pytest.mark.parametrize("seq", SEQS)
def test_roles_parse_with_known_roles_and_valid_spans(seq):
    rows = _rows(seq)
    table = read_roles(ANN / seq / "roles.csv")  # the evaluator's own reader accepts the file
    assert rows
    ids = [r["id"] for r in rows if r["id"] != "*"]
    assert len(ids) == len(set(ids)) or all(r["first_frame"] or r["last_frame"] for r in rows), \
        "an id with several rows needs spans"
    for r in rows:
        assert r["role"] in FINAL_ROLES, r
        lo, hi = _span(r)
        assert lo <= hi, r
    assert set(table.ranges) == {int(i) for i in ids}


@pytest.mark.parametrize("seq", SEQS)
def test_notes_table_agrees_with_roles_csv(seq):
    """NOTES.md states each id's role in a table; it must say what roles.csv says."""
    text = (ANN / seq / "NOTES.md").read_text(encoding="utf-8")
    noted = {int(m.group(1)): m.group(2) for m in re.finditer(r"^\| (\d+) \| ([a-z-]+) \|", text, re.M)}
    labelled = {int(r["id"]): r["role"] for r in _rows(seq) if r["id"] != "*"}
    assert noted == labelled


def test_protocol_states_sampling_date_and_second_look():
    text = (ANN / "PROTOCOL.md").read_text(encoding="utf-8")
    assert "2026-12-13" in text
    assert "Second look" in text
    for seq in SEQS:
        assert seq in text
    for seq in SEQS:  # the step in the protocol's table is the manifest's sampling_rate
        step = _video(seq)["sampling_rate"]
        assert re.search(rf"\| {re.escape(seq)} \|[^|]*\| every {step}th", text), seq


# --- against the ground truth -----------------------------------------------------------


@pytest.mark.parametrize("seq", SEQS)
def test_every_imaged_gt_id_has_a_role_and_no_other(seq, shared_datasets):
    gt, last = _imaged_gt(seq)
    gt_ids = set(gt[:, 1].tolist())
    rows = _rows(seq)
    labelled = {int(r["id"]) for r in rows if r["id"] != "*"}
    assert labelled == gt_ids, f"{seq}: missing {sorted(gt_ids - labelled)}, extra {sorted(labelled - gt_ids)}"
    if any(r["id"] == "*" for r in rows):
        # a default row may only stand for ids that have no image at all
        all_ids = set(np.loadtxt(shared_datasets / seq / "gt" / "gt.txt", delimiter=",", ndmin=2)[:, 1].astype(int))
        assert all_ids - gt_ids, f"{seq}: default row '*' but every GT id is imaged"


@pytest.mark.parametrize("seq", SEQS)
def test_spans_lie_within_the_track(seq, shared_datasets):
    gt, _ = _imaged_gt(seq)
    for r in _rows(seq):
        if r["id"] == "*":
            continue
        frames = gt[gt[:, 1] == int(r["id"]), 0]
        lo, hi = _span(r)
        if np.isfinite(lo):
            assert frames.min() <= lo <= frames.max(), r
        if np.isfinite(hi):
            assert frames.min() <= hi <= frames.max(), r


@pytest.mark.parametrize("seq", SEQS)
def test_at_most_one_leader_per_frame(seq, shared_datasets):
    gt, _ = _imaged_gt(seq)
    table = read_roles(ANN / seq / "roles.csv")
    leaders: dict[int, list[int]] = {}
    for frame, pid in gt:
        if table.lookup(int(pid), int(frame)) == LEADER:
            leaders.setdefault(int(frame), []).append(int(pid))
    crowded = {f: ids for f, ids in leaders.items() if len(ids) > 1}
    assert not crowded, f"{seq}: several leaders on frames {sorted(crowded)[:5]}"


@pytest.mark.parametrize("seq", SEQS)
def test_evaluator_reads_gt_with_these_roles(seq, shared_datasets):
    """read_mot refuses a GT id without a role, so this fails on any uncovered (frame, id)."""
    path = shared_datasets / seq / "gt" / "gt.txt"
    truth = read_mot(path, ANN / seq / "roles.csv")
    _, last = _imaged_gt(seq)
    raw = np.loadtxt(path, delimiter=",", ndmin=2)
    kept = (raw[:, 0] <= last) & ((raw[:, 6] != 0) if raw.shape[1] > 6 else True)  # conf 0 = ignore mark
    imaged = truth.frame <= last
    assert imaged.sum() == kept.sum()
    assert set(truth.roles[imaged]) <= set(FINAL_ROLES)


# --- the manifest ------------------------------------------------------------------------


def test_manifest_lists_each_annotated_sequence_once():
    data = _manifest()
    assert data["name"] == "real"
    names = [v["name"] for v in data["video"]]
    assert sorted(names) == sorted(SEQS) == sorted(p.name for p in ANN.iterdir() if p.is_dir())
    for v in data["video"]:
        assert (MANIFEST.parent / v["roles"]).resolve() == (ANN / v["name"] / "roles.csv").resolve()
        assert isinstance(v["sampling_rate"], int) and v["sampling_rate"] >= 1
        assert v.get("state", "auto") in ("auto", "transitory", "stationary")


def test_manifest_paths_resolve(shared_datasets):
    for v in _manifest()["video"]:
        for key in ("source", "gt", "roles"):
            path = (MANIFEST.parent / v[key]).resolve()
            assert path.exists(), f"{v['name']}.{key}: {path}"
        source = (MANIFEST.parent / v["source"]).resolve()
        assert source.is_relative_to(shared_datasets.resolve()), "frames must come from ../shared, not the repo"
        # labelled frames must exist as images: either all GT frames do, or `end` cuts them off
        gt = np.loadtxt((MANIFEST.parent / v["gt"]).resolve(), delimiter=",", ndmin=2)
        n = _n_images(source)
        assert v.get("end", int(gt[:, 0].max())) <= n, f"{v['name']}: GT frames beyond the {n} images need `end`"


# --- the sheet tool's measuring aid -------------------------------------------------------


def _tool():
    spec = importlib.util.spec_from_file_location("label_sheet", ROOT / "tools" / "label_sheet.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_pair_stats_on_a_known_pair(tmp_path):
    """Two people 1 m apart walking in parallel, a third 3 m away walking the other way."""
    lines = []
    for f in range(1, 21):
        x = 0.1 * f
        lines.append(f"{f},1,0,0,10,20,1,{x},0,0")
        lines.append(f"{f},2,0,0,10,20,1,{x},1,0")
        lines.append(f"{f},3,0,0,10,20,1,{2 - x},3,0")
    gt = tmp_path / "gt.txt"
    gt.write_text("\n".join(lines) + "\n")
    out = _tool().pair_stats(gt, last=20)
    one_two = next(s for s in out if s.startswith("1-2:"))
    assert "dist median 1.00 min 1.00, 20 frames < 1.5 m [1..20], heading cos 1.00" in one_two
    one_three = next(s for s in out if s.startswith("1-3:"))
    assert "0 frames < 1.5 m" in one_three and "heading cos -1.00" in one_three


def test_iter_frames_numbers_from_one_in_file_order(tmp_path):
    for k in (3, 1, 2):  # written out of order; sorted by name they are frames 1, 2, 3
        cv2.imwrite(str(tmp_path / f"{k:06d}.png"), np.full((4, 4, 3), 10 * k, np.uint8))
    got = [(k, int(img[0, 0, 0])) for k, img in _tool().iter_frames(tmp_path, 2)]
    assert got == [(1, 10), (2, 20)]


# --- the multi-group labels (roles-groups.csv, R5 lifted) -----------------------------------


GROUPS_MANIFEST = ROOT / "datasets" / "real-groups.toml"


def test_groups_manifest_is_real_toml_with_the_multi_group_roles():
    """Same videos, frames and settings as real.toml (and the same name: the same run folders);
    only the roles files differ."""
    one, several = _manifest(), tomllib.loads(GROUPS_MANIFEST.read_text(encoding="utf-8"))
    assert several["name"] == one["name"]
    for a, b in zip(one["video"], several["video"], strict=True):
        assert (GROUPS_MANIFEST.parent / b["roles"]).resolve() == (ANN / a["name"] / "roles-groups.csv").resolve()
        assert {k: v for k, v in a.items() if k != "roles"} == {k: v for k, v in b.items() if k != "roles"}


@pytest.mark.parametrize("seq", SEQS)
def test_multi_group_labels_lift_only_r5(seq, shared_datasets):
    """On every imaged GT row: the labelled group of roles.csv keeps its roles in roles-groups.csv
    (as one group), and a person roles.csv calls a non-member is either in no group or in another
    group (R5's second groups); nobody is labelled leader of two groups, nor one group led twice."""
    gt, _ = _imaged_gt(seq)
    one = read_roles(ANN / seq / "roles.csv")
    several = read_roles(ANN / seq / "roles-groups.csv")
    assert several.groups is not None and set(several.ranges) == set(one.ranges)
    primary = {several.group(int(p), int(f)) for f, p in gt if one.lookup(int(p), int(f)) != "non-member"}
    assert len(primary) == 1 and "" not in primary, primary
    for frame, pid in gt:
        a, b = one.lookup(int(pid), int(frame)), several.lookup(int(pid), int(frame))
        label = several.group(int(pid), int(frame))
        if a != "non-member":
            assert (b, label) == (a, *primary), (seq, frame, pid)
        else:
            assert label not in primary and (b == "non-member") == (label == ""), (seq, frame, pid)
