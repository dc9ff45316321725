"""Ground-truth and run-folder readers on good and malformed input."""

import numpy as np
import pytest

from groupleader.core.errors import InputError
from groupleader.evaluation.gt import detect_format, read_ground_truth, read_roles
from groupleader.evaluation.run import read_detections, read_leader
from groupleader.io.provenance import read_params


def write(path, text):
    path.write_text(text)
    return path


def test_native_csv_with_ids_headings_and_empty_frame(tmp_path):
    p = write(tmp_path / "gt.csv", "frame,id,x,y,w,h,role,heading_dx,heading_dy\n"
              "3,1,10,20,30,60,Leader,1,0\n1,2,0,0,5,10,non_member,,\n5,,,,,,,,\n")
    gt = read_ground_truth(p)
    assert gt.format == "native"
    assert gt.frames.tolist() == [1, 3, 5]  # frame 5 is labelled, with nobody
    assert gt.frame.tolist() == [1, 3]  # sorted by frame
    assert gt.roles.tolist() == ["non-member", "leader"]
    assert gt.xywh[1].tolist() == [10, 20, 30, 60]
    assert gt.heading[1].tolist() == [1, 0] and np.isnan(gt.heading[0]).all()
    assert gt.has_ids


def test_native_csv_without_id_column(tmp_path):
    gt = read_ground_truth(write(tmp_path / "g.csv", "frame,x,y,w,h,role\n1,0,0,5,10,member\n"))
    assert gt.ids.tolist() == [-1] and not gt.has_ids


@pytest.mark.parametrize("row, problem, line", [
    ("1,1,0,0,0,10,member", "non-positive size", 3),
    ("1,1,0,0,-4,10,member", "non-positive size", 3),
    ("1,1,0,0,5,10,visitor", "unknown role 'visitor'", 3),
    ("1,1,0,0,5,10,potential-member", "unknown role", 3),
    ("1,1,a,0,5,10,member", "x is not a number", 3),
    ("0,1,0,0,5,10,member", "1-based", 3),
    ("1,1,0,0,5,10", "expected 7 fields", 3),
    ("1,1,9,9,5,10,member", "duplicate id 1 on frame 1", 3),
])
def test_native_csv_malformed_rows_name_file_and_line(tmp_path, row, problem, line):
    p = write(tmp_path / "gt.csv", f"frame,id,x,y,w,h,role\n1,1,0,0,5,10,leader\n{row}\n")
    with pytest.raises(InputError) as err:
        read_ground_truth(p)
    assert problem in err.value.problem
    assert err.value.line == line and err.value.path == str(p)


def test_native_header_missing_columns(tmp_path):
    with pytest.raises(InputError, match="role"):
        read_ground_truth(write(tmp_path / "gt.csv", "frame,id,x,y,w,h,person\n1,1,0,0,5,10,a\n"))


def _mot(tmp_path, rows, roles=None, roles_name="roles.csv"):
    seq = tmp_path / "seq"
    (seq / "gt").mkdir(parents=True)
    gt = write(seq / "gt" / "gt.txt", rows)
    if roles is not None:
        write(seq / roles_name, roles)
    return gt


MOT_ROWS = ("1,1,10,10,20,40,-1,-1,-1,-1\n1,2,50,10,20,40,-1,-1,-1,-1\n"
            "2,1,12,10,20,40,-1,-1,-1,-1\n2,2,52,10,20,40,-1,-1,-1,-1\n2,3,90,10,20,40,-1,-1,-1,-1\n"
            "3,3,92,10,20,40,0,-1,-1,-1\n")


def test_mot_with_roles_found_one_folder_up_and_ranges(tmp_path):
    gt_path = _mot(tmp_path, MOT_ROWS, "id,role,first_frame,last_frame\n1,leader,,\n2,non-member,1,1\n"
                   "2,member,2,\n3,non-member,,\n")
    gt = read_ground_truth(gt_path.parent.parent)  # the sequence folder works too
    assert gt.format == "mot"
    assert gt.frames.tolist() == [1, 2, 3]  # frame 3's only row is an ignore mark (conf 0), still labelled
    assert len(gt) == 5
    roles = dict(zip(zip(gt.frame.tolist(), gt.ids.tolist()), gt.roles.tolist()))
    assert roles[(1, 2)] == "non-member" and roles[(2, 2)] == "member" and roles[(2, 1)] == "leader"


def test_mot_nine_columns_and_explicit_roles(tmp_path):
    gt_path = _mot(tmp_path, "1,7,0,0,10,20,1,1,1.0\n")
    roles = write(tmp_path / "r.csv", "id,role\n7,member\n")
    gt = read_ground_truth(gt_path, roles=roles)
    assert gt.roles.tolist() == ["member"] and gt.ids.tolist() == [7]


def test_mot_ids_without_roles_are_an_error_unless_a_default_row(tmp_path):
    gt_path = _mot(tmp_path, MOT_ROWS, "id,role\n1,leader\n")
    with pytest.raises(InputError, match="ids 2, 3 have no role") as err:
        read_ground_truth(gt_path)
    assert err.value.line == 2
    write(gt_path.parent.parent / "roles.csv", "id,role\n1,leader\n*,non-member\n")
    gt = read_ground_truth(gt_path)
    assert sorted(set(gt.roles[gt.ids != 1].tolist())) == ["non-member"]


def test_mot_without_roles_file_reads_ids_and_boxes_alone(tmp_path):
    gt = read_ground_truth(_mot(tmp_path, MOT_ROWS))
    assert not gt.roles_known and gt.has_ids and len(gt)  # enough for the identity tables


@pytest.mark.parametrize("rows, problem, line", [
    ("1,1,0,0,10,20,-1,-1,-1,-1\n1,1,5,0,10,20,-1,-1,-1,-1\n", "duplicate id 1 on frame 1", 2),
    ("1,1,0,0,10,0,-1,-1,-1,-1\n", "non-positive size", 1),
    ("1,1,0,0,10\n", "6 to 10 fields", 1),
    ("1,1,0,0,10,20,-1,-1,-1,-1\n2,x,0,0,10,20,-1,-1,-1,-1\n", "id is not a number", 2),
])
def test_mot_malformed(tmp_path, rows, problem, line):
    gt_path = _mot(tmp_path, rows, "id,role\n*,member\n")
    with pytest.raises(InputError) as err:
        read_ground_truth(gt_path)
    assert problem in err.value.problem and err.value.line == line


@pytest.mark.parametrize("text, problem, line", [
    ("id,role\n1,boss\n", "unknown role 'boss'", 2),
    ("id,kind\n1,leader\n", "header must be", 1),
    ("id,role,first_frame,last_frame\n1,leader,1,10\n1,member,5,20\n", "overlaps the one on line 2", 3),
    ("id,role,first_frame,last_frame\n1,leader,9,3\n", "after last_frame", 2),
])
def test_roles_file_malformed(tmp_path, text, problem, line):
    with pytest.raises(InputError) as err:
        read_roles(write(tmp_path / "roles.csv", text))
    assert problem in err.value.problem and err.value.line == line


CVAT = """<?xml version="1.0" encoding="utf-8"?>
<annotations>
  <version>1.1</version>
  <track id="0" label="person" source="manual">
    <box frame="0" outside="0" occluded="0" keyframe="1" xtl="10.0" ytl="20.0" xbr="40.0" ybr="80.0" z_order="0">
      <attribute name="role">leader</attribute>
    </box>
    <box frame="1" outside="1" occluded="0" keyframe="1" xtl="10.0" ytl="20.0" xbr="40.0" ybr="80.0" z_order="0">
      <attribute name="role">leader</attribute>
    </box>
  </track>
  <track id="1" label="Member" source="manual">
    <box frame="0" outside="0" occluded="1" keyframe="1" xtl="100" ytl="20" xbr="130" ybr="80" z_order="0"></box>
    <box frame="2" outside="0" occluded="0" keyframe="0" xtl="104" ytl="20" xbr="134" ybr="80" z_order="0"></box>
  </track>
</annotations>
"""


def test_cvat_video_xml(tmp_path):
    gt = read_ground_truth(write(tmp_path / "annotations.xml", CVAT))
    assert gt.format == "cvat"
    assert gt.frames.tolist() == [1, 2, 3]  # CVAT frames 0..2 -> 1..3; frame 2 has only an outside box
    assert gt.frame.tolist() == [1, 1, 3]
    assert gt.roles.tolist() == ["leader", "member", "member"]  # attribute, then label name
    assert gt.xywh[0].tolist() == [10, 20, 30, 60]
    assert gt.ids.tolist() == [0, 1, 1]


@pytest.mark.parametrize("edit, problem", [
    (("label=\"Member\"", "label=\"dog\""), "unknown role 'dog'"),
    (("xbr=\"130\"", "xbr=\"90\""), "non-positive size"),
    (("ytl=\"20\" xbr=\"130\"", "ytl=\"abc\" xbr=\"130\""), "non-numeric"),
    (("</annotations>", ""), "not well-formed XML"),
    (("<track id=\"1\"", "<track id=\"0\""), "duplicate id 0 on frame 1"),
])
def test_cvat_malformed(tmp_path, edit, problem):
    p = write(tmp_path / "a.xml", CVAT.replace(*edit))
    with pytest.raises(InputError) as err:
        read_ground_truth(p)
    assert problem in err.value.problem and err.value.path == str(p)


def test_detect_format_and_unknown(tmp_path):
    assert detect_format(write(tmp_path / "a.txt", "# c\nframe,x,y,w,h,role\n")) == "native"
    assert detect_format(write(tmp_path / "b.txt", "1,1,0,0,1,1\n")) == "mot"
    assert detect_format(write(tmp_path / "c.txt", "<annotations/>")) == "cvat"
    with pytest.raises(InputError, match="unrecognised"):
        read_ground_truth(write(tmp_path / "d.txt", "hello,world\n"))
    with pytest.raises(InputError, match="not found"):
        read_ground_truth(tmp_path / "missing.csv")
    with pytest.raises(InputError, match="only used with MOT"):
        read_ground_truth(write(tmp_path / "e.csv", "frame,x,y,w,h,role\n"), roles=tmp_path / "r.csv")


def test_detections_csv_good_and_bad(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    write(run / "detections.csv", "frame,track_id,x,y,w,h,score,role,tag\n2,4,0,0,5,10,0.9,potential-member,\n"
          "1,3,0,0,5,10,0.9,leader,permanent\n")
    pred = read_detections(run)
    assert pred.frame.tolist() == [1, 2]
    assert pred.roles.tolist() == ["leader", "non-member"]
    assert pred.raw_roles.tolist() == ["leader", "potential-member"]
    write(run / "detections.csv", "frame,track_id,x,y,w,h,score,role,tag\n1,3,0,0,5,10,0.9,boss,\n")
    with pytest.raises(InputError) as err:
        read_detections(run)
    assert err.value.line == 2 and "unknown role" in err.value.problem
    with pytest.raises(InputError, match="detections.csv not found"):
        read_detections(tmp_path)


def test_leader_and_params_readers(tmp_path):
    assert read_leader(tmp_path) is None and read_params(tmp_path) is None
    write(tmp_path / "leader.csv", "frame,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude\n"
          "1,0,0,5,10,8,False,,,\n2,1,0,5,10,3,1,0.5,-0.5,0.7\n3,,,,,,,,,\n")
    track = read_leader(tmp_path)
    assert track.frame.tolist() == [1, 2] and track.lost.tolist() == [False, True]
    assert track.heading[1].tolist() == [0.5, -0.5] and np.isnan(track.heading[0]).all()
    # The current format: lost / none rows carry no box and are not leader positions.
    write(tmp_path / "leader.csv", "frame,source,track_id,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude\n"
          "1,none,-1,,,,,,0,,,\n2,detection,4,1,0,5,10,9,0,,,\n3,tracker,4,2,0,5,10,8,0,0.5,0,0.5\n"
          "4,lost,4,,,,,,1,,,\n")
    track = read_leader(tmp_path)
    assert track.frame.tolist() == [2, 3] and track.source.tolist() == ["detection", "tracker"]
    assert track.lost_frames.tolist() == [4] and track.frames_without_box.tolist() == [1, 4]
    write(tmp_path / "leader.csv", "frame,source,track_id,x,y,w,h,psr,lost,heading_dx,heading_dy,magnitude\n"
          "1,gone,-1,,,,,,0,,,\n")
    with pytest.raises(InputError, match="unknown source"):
        read_leader(tmp_path)
    write(tmp_path / "params.json", "{\"source\": 1,\n")
    with pytest.raises(InputError, match="not valid JSON"):
        read_params(tmp_path)
