"""The same frames as an MCAP log and as a JPEG folder give the same result tables (issue 7, 9)."""

import pytest

from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.video import analyze


def test_mcap_and_image_folder_give_identical_tables(shared_datasets, tmp_path):
    log = shared_datasets / "pets09-s3mf1-mcap" / "pets09_s3mf1_compressed.mcap"
    folder = shared_datasets / "pets09-s3mf1" / "img"
    if not log.is_file() or not folder.is_dir():
        pytest.skip("pets09-s3mf1 (MCAP and JPEG) not in ../shared")
    # 12 frames keep it fast; the tables cover motion, detection, matching and roles.
    params = AnalyzeParams().with_overrides({"roles.state": "transitory"})
    analyze(log, out_dir=tmp_path / "mcap", params=params, progress=False, end=12)
    analyze(folder, out_dir=tmp_path / "img", params=params, progress=False, end=12)
    for table in ("detections.csv", "motion.csv", "leader.csv"):
        assert (tmp_path / "mcap" / table).read_bytes() == (tmp_path / "img" / table).read_bytes()
    mcap_times = (tmp_path / "mcap" / "frames.csv").read_text().splitlines()
    # Message k is GT frame k+1, logged at 1236000000 s + k/7 s.
    assert mcap_times[1] == "1,1236000000000000000"
    # (the log's writer truncated k/7 s to whole nanoseconds)
    assert abs(int(mcap_times[2].split(",")[1]) - (1236000000000000000 + 1e9 / 7)) < 1
    assert len(mcap_times) == 13
