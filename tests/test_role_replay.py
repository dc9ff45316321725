"""``benchmarks/role_replay.py``: a replay with the recorded parameters writes the recorded run's
``detections.csv`` byte for byte, also when the frames were analysed reduced (``pipeline.max_side``:
the role logic sees analysed pixels, the writer input pixels)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from benchmarks import role_replay

FRAMES = 12


def _manifest(root: Path, params: str) -> Path:
    from groupleader.synth.render import iter_scenario_frames

    folder = root / "clip" / "img"
    folder.mkdir(parents=True)
    gt = ["frame,id,x,y,w,h,role"]
    for k, (_, image, rows) in enumerate(iter_scenario_frames("transitory", frames=FRAMES), start=1):
        cv2.imwrite(str(folder / f"{k:06d}.png"), image)
        gt += [f"{k},{r['id']},{r['x']},{r['y']},{r['w']},{r['h']},{r['role']}" for r in rows]
    (root / "clip" / "gt.csv").write_text("\n".join(gt) + "\n")
    path = root / "tiny.toml"
    path.write_text("\n".join(['name = "tiny"', "[[video]]", 'name = "clip"', 'source = "clip/img"',
                               'gt = "clip/gt.csv"', 'state = "transitory"', f"params = {{ {params} }}"]) + "\n")
    return path


@pytest.mark.parametrize("max_side", [0, 560])
def test_replay_with_recorded_parameters_is_byte_identical(tmp_path, max_side):
    manifest = _manifest(tmp_path, f'"hog.scale" = 1.2, "pipeline.max_side" = {max_side}')
    job = {"sequence": "clip", "family": "original", "cache": str(tmp_path / "cache"), "speeds": ["all"],
           "copies": ["original"], "modes": ["ours"], "extra": {}, "manifests": {"original": str(manifest)},
           "rec": str(tmp_path / "rec")}
    (record,) = role_replay.record_job(job)
    recorded = Path(record["run"]) / "detections.csv"
    assert len(recorded.read_text().splitlines()) > 1  # somebody was found
    scale = json.loads((Path(record["run"]) / "params.json").read_text())["resolved"].get("pipeline.scale", 1.0)
    assert (scale > 1.0) == bool(max_side)  # the 640 px synthetic frames analysed reduced, or not
    out = role_replay.replay_one(tmp_path / "rec" / "original" / "clip-all.pkl", {}, tmp_path / "replayed", True)
    assert out["identical"] is True
    assert out["accuracy"] == pytest.approx(record["accuracy"])
