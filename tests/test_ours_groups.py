"""Groups from whole trajectories (``tracks.groups=pairs``): synthetic walkers with known answers."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.roles.ours_groups import (
    components,
    decide,
    front_leader,
    judge,
    judge_wide,
    pair_links,
)
from groupleader.roles.pair_evidence import PairLink, velocities
from groupleader.roles.params import RoleParams, TracksParams

H = 170.0  # a 1.7 m person in the 100-units-per-metre boxes of obsmat input


def _rows(people, frames):
    """frame, id, box rows for ``people``: id -> callable frame -> (x, y) foot in metres."""
    frame, ids, xywh = [], [], []
    for pid, where in people.items():
        for f in frames:
            x, y = where(f)
            frame.append(f)
            ids.append(pid)
            xywh.append([100 * x - H / 4, 100 * y - H, H / 2, H])
    return np.array(frame), np.array(ids), np.array(xywh, float)


def _walk(y, speed=1.3, fps=25.0, x0=0.0):
    return lambda f: (x0 + speed * f / fps, y)


def test_velocities_are_per_second_from_the_window():
    frames = np.arange(10)
    feet = np.c_[2.0 * frames, np.zeros(10)]  # 2 units a frame
    v = velocities(frames, feet, fps=25.0, window=0.8)  # +-10 frames, cut at the ends
    np.testing.assert_allclose(v[:, 0], 50.0)
    # a gap: frames 0, 1 then 11, 12 at the same 2 units a frame -> still 2 units a frame
    frames = np.array([0, 1, 11, 12])
    v = velocities(frames, np.c_[2.0 * frames, np.zeros(4)], fps=10.0, window=0.2)
    np.testing.assert_allclose(v[:, 0], 20.0)


def test_pair_abreast_links_strangers_and_standers_do_not():
    fps = 25.0
    frames = np.arange(1, 251)  # 10 s
    people = {1: _walk(0.0), 2: _walk(0.8),  # abreast 0.8 m apart, 1.3 m/s: a group
              3: lambda f: (13.0 - 1.3 * f / fps, 0.4),  # walks through them the other way
              4: lambda f: (3.0, 5.0), 5: lambda f: (3.0, 5.5)}  # stand 0.5 m apart all along
    links, tracks = pair_links(*_rows(people, frames), fps=fps)
    linked = {(k.a, k.b) for k in links if k.linked}
    assert linked == {(1, 2)}
    one = next(k for k in links if (k.a, k.b) == (1, 2))
    assert one.walked == pytest.approx(10.0)  # every frame, in seconds
    assert one.together == pytest.approx(10.0)
    assert one.apart == pytest.approx(80 / H)  # heights
    # standing side by side is no evidence: never judged walking, so no link
    assert all(not k.linked for k in links if {k.a, k.b} == {4, 5})
    assert components(links, sorted(tracks)) == [[1, 2]]


@pytest.mark.parametrize("fps", [15.0, 25.0])
def test_far_pairs_need_the_longer_time_in_seconds_whatever_the_frame_rate(fps):
    # 1.3 m apart (0.76 heights: beyond pair_close 0.59, within pair_near 0.88)
    p = TracksParams(pair_far_seconds=6.0, pair_min_seconds=2.0)
    for seconds, expect in ((4.0, False), (8.0, True)):
        frames = np.arange(1, int(seconds * fps) + 1)
        links, _ = pair_links(*_rows({1: _walk(0.0, fps=fps), 2: _walk(1.3, fps=fps)}, frames), fps=fps, params=p)
        assert [k.linked for k in links] == [expect], (seconds, fps)
    # the same 4 s at 0.8 m apart: a close pair, 2 s are enough
    frames = np.arange(1, int(4 * fps) + 1)
    links, _ = pair_links(*_rows({1: _walk(0.0, fps=fps), 2: _walk(0.8, fps=fps)}, frames), fps=fps, params=p)
    assert [k.linked for k in links] == [True]


def test_judge_share_of_walking_time():
    p = TracksParams(pair_share=0.7, pair_min_seconds=2.0, pair_close=0.59, pair_far_seconds=6.0)
    assert judge(PairLink(1, 2, walked=10.0, together=7.0, apart=0.4), p)
    assert not judge(PairLink(1, 2, walked=10.0, together=6.9, apart=0.4), p)  # 69 % of the time
    assert not judge(PairLink(1, 2, walked=1.5, together=1.5, apart=0.4), p)  # under 2 s
    assert not judge(PairLink(1, 2, walked=5.0, together=5.0, apart=0.7), p)  # far: under 6 s
    assert judge(PairLink(1, 2, walked=6.0, together=6.0, apart=0.7), p)


def test_components_chain_people_walking_in_file():
    links = [PairLink(1, 2, 5, 5, 0.3, True), PairLink(2, 3, 5, 5, 0.3, True), PairLink(4, 5, 5, 0, 1, False)]
    assert components(links, [1, 2, 3, 4, 5, 6]) == [[1, 2, 3]]


def test_front_leader_in_front_or_nobody_abreast():
    fps = 25.0
    frames = np.arange(1, 101)
    roles = RoleParams()  # front-most, the runner-up behind (2:1 cone), on 60 % of the frames
    ahead = {1: _walk(0.0, x0=1.0), 2: _walk(0.3), 3: _walk(-0.3)}  # 1 walks 1 m (0.59 h) ahead
    _, tracks = pair_links(*_rows(ahead, frames), fps=fps)
    assert front_leader([1, 2, 3], tracks, roles) == 1
    abreast = {1: _walk(0.0), 2: _walk(0.6)}
    _, tracks = pair_links(*_rows(abreast, frames), fps=fps)
    assert front_leader([1, 2], tracks, roles) is None


def test_front_leader_needs_the_runner_up_behind_not_beside_as_on_video():
    # The geometry of the video test (tests/test_roles_ours.py) in metres: a pair askew of its
    # heading, one 0.6 m (0.35 heights) ahead along the walk and 0.5 m beside. The lead is 1.2x
    # the sideways offset, under ours_primary_margin (2): beside, not behind, so no leader,
    # whichever side he walks on; with the cone off, the one ahead leads.
    fps = 25.0
    frames = np.arange(1, 101)
    roles = RoleParams()
    for side in (0.5, -0.5):
        askew = {1: _walk(0.0), 2: _walk(side, x0=0.6)}
        _, tracks = pair_links(*_rows(askew, frames), fps=fps)
        assert front_leader([1, 2], tracks, roles) is None
        assert front_leader([1, 2], tracks, RoleParams(ours_primary_margin=0.0)) == 2
    # A file: 0.2 m ahead (0.12 heights: no minimum lead is asked) and 0.05 m beside leads,
    # walking either way along the x axis.
    for speed in (1.3, -1.3):
        file = {1: _walk(0.0, speed=speed), 2: _walk(0.05, speed=speed, x0=0.2 if speed > 0 else -0.2)}
        _, tracks = pair_links(*_rows(file, frames), fps=fps)
        assert front_leader([1, 2], tracks, roles) == 2


def test_decide_roles_primary_group_and_a_second_one():
    fps = 25.0
    frames = np.arange(1, 301)
    people = {1: _walk(0.0, x0=1.0), 2: _walk(0.5), 3: _walk(-0.5),  # a guided three, 12 s
              7: _walk(20.0), 8: _walk(20.6)}  # a pair abreast far off
    logic = decide(*_rows(people, frames), fps=fps)
    assert logic.group_of[1] == logic.group_of[2] == logic.group_of[3] != logic.group_of[7] == logic.group_of[8]
    assert logic.primary == logic.group_of[1]  # three pairs together beat one
    assert logic.leader_of == {logic.group_of[1]: 1}


def _obsmat(path, people, frames):
    lines = []
    for f in frames:
        for pid, where in sorted(people.items()):
            x, y = where(f)
            lines.append(f"{f:.7e} {pid:.7e} {x:.7e} 0 {y:.7e} 0 0 0\n")
    path.write_text("".join(lines))
    return path


def test_analyze_tracks_pedestrians_writes_whole_file_groups(tmp_path):
    fps = 25.0
    people = {1: _walk(0.0), 2: _walk(0.7), 5: lambda f: (30.0 - 1.3 * f / fps, 4.0)}
    p = _obsmat(tmp_path / "obsmat.txt", people, range(1, 201, 10))  # a sample every 0.4 s
    res = CliRunner().invoke(cli, ["analyze-tracks", str(p), "--pedestrians", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    tracks = json.loads((tmp_path / "r" / "params.json").read_text())["params"]["tracks"]
    assert tracks["groups"] == "pairs"
    with open(tmp_path / "r" / "groups.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["track_id"] for r in rows} == {"1", "2"} and len({r["group_id"] for r in rows}) == 1
    assert {r["role"] for r in rows} == {"member"}  # abreast: no leader
    assert len(rows) == 2 * 191  # both, on every interpolated frame 1..191
    # --set wins: the frame-by-frame logic again
    res = CliRunner().invoke(cli, ["analyze-tracks", str(p), "--pedestrians", "--set", "tracks.groups=logic",
                                   "--out", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "s" / "params.json").read_text())["params"]["tracks"]["groups"] == "logic"


def test_analyze_tracks_defaults_find_both_groups_and_the_one_group_logics_say_so(tmp_path):
    """No option: the ours logic with the passers-by preset names both walking pairs; the paper's
    logic (kept by name) reports one group at most, and a note says so; tracks.groups=logic gives
    ours frame by frame."""
    people = {1: _walk(0.0), 2: _walk(0.7), 3: _walk(6.0), 4: _walk(6.7)}
    p = _obsmat(tmp_path / "obsmat.txt", people, range(1, 201, 10))
    runner = CliRunner()
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--out", str(tmp_path / "d")])
    assert res.exit_code == 0 and "note:" not in res.output, res.output
    meta = json.loads((tmp_path / "d" / "params.json").read_text())["params"]
    assert meta["roles"]["mode"] == "ours" and meta["tracks"]["groups"] == "pairs"
    assert meta["tracks"]["sample_seconds"] == 0.4
    with open(tmp_path / "d" / "groups.csv") as fh:
        groups = {}
        for r in csv.DictReader(fh):
            groups.setdefault(r["group_id"], set()).add(r["track_id"])
    assert sorted(map(sorted, groups.values())) == [["1", "2"], ["3", "4"]]
    for logic in ("paper", "exponential"):
        res = runner.invoke(cli, ["analyze-tracks", str(p), "--roles", logic, "--out", str(tmp_path / logic)])
        assert res.exit_code == 0, res.output
        notes = [ln for ln in res.output.splitlines() if ln.startswith("note:")]
        assert len(notes) == 1 and f"the {logic} role logic reports at most one group" in notes[0]
        tracks = json.loads((tmp_path / logic / "params.json").read_text())["params"]["tracks"]
        assert tracks["groups"] == "logic" and tracks["sample_seconds"] == 0.0  # the logic as on video
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--set", "tracks.groups=logic", "--out", str(tmp_path / "n")])
    meta = json.loads((tmp_path / "n" / "params.json").read_text())["params"]
    assert res.exit_code == 0 and meta["roles"]["mode"] == "ours" and meta["tracks"]["groups"] == "logic"
    assert "note:" not in res.output  # ours frame by frame names every group
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--roles", "paper", "--pedestrians", "--out",
                              str(tmp_path / "pp")])  # the preset asked for with the paper's logic: pairs decide
    tracks = json.loads((tmp_path / "pp" / "params.json").read_text())["params"]["tracks"]
    assert res.exit_code == 0 and tracks["groups"] == "pairs" and "note:" not in res.output


def test_tracks_params_ranges():
    with pytest.raises(ValueError, match="tracks.groups"):
        TracksParams(groups="nearest")
    with pytest.raises(ValueError, match="tracks.pair_share"):
        TracksParams(pair_share=1.5)


def test_frame_rate_from_the_obsmat_sample_step(tmp_path):
    from groupleader.pipeline.tracks import frame_rate, read_trajectories

    people = {1: _walk(0.0, fps=15.0), 2: _walk(0.7, fps=15.0)}
    p = _obsmat(tmp_path / "obsmat.txt", people, range(1, 301, 6))  # every 6th frame: 15 fps at 0.4 s
    traj = read_trajectories(p)
    assert frame_rate(traj, TracksParams()) == 25.0  # fps as given when sample_seconds is 0
    assert frame_rate(traj, TracksParams(sample_seconds=0.4)) == pytest.approx(15.0)
    runner = CliRunner()
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--pedestrians", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    meta = json.loads((tmp_path / "r" / "params.json").read_text())
    assert meta["source"]["fps"] == pytest.approx(15.0)
    res = runner.invoke(cli, ["analyze-tracks", str(p), "--pedestrians", "--set", "tracks.fps=30",
                              "--out", str(tmp_path / "s")])
    meta = json.loads((tmp_path / "s" / "params.json").read_text())
    assert meta["source"]["fps"] == 30.0 and meta["params"]["tracks"]["sample_seconds"] == 0.0


WIDE = TracksParams(pair_wide_near=1.47, pair_wide_seconds=11.0, pair_wide_share=0.7)  # 2.5 m


def test_judge_wide_time_and_share_of_walking_time():
    assert judge_wide(PairLink(1, 2, walked=12.0, together=0.0, apart=9.0, wide=11.0), WIDE)
    assert not judge_wide(PairLink(1, 2, walked=12.0, together=0.0, apart=9.0, wide=10.9), WIDE)  # under 11 s
    assert not judge_wide(PairLink(1, 2, walked=20.0, together=0.0, apart=9.0, wide=13.0), WIDE)  # 65 % < 70 %
    off = TracksParams(pair_wide_seconds=0.0, pair_wide_share=0.0)  # pair_wide_near 0: off whatever the rest
    assert not judge_wide(PairLink(1, 2, walked=12.0, together=0.0, apart=9.0, wide=12.0), off)


def _groups(people, seconds, params, fps=25.0):
    frames = np.arange(1, int(seconds * fps) + 1)
    links, tracks = pair_links(*_rows(people, frames), fps=fps, params=params)
    return components(links, sorted(tracks))


@pytest.mark.parametrize("fps", [15.0, 25.0])
def test_wide_tier_joins_a_member_two_metres_off_after_eleven_seconds(fps):
    # a pair abreast 0.8 m apart and a third 2.0 m beside it (1.18 heights: past pair_near), in step
    people = {1: _walk(0.0, fps=fps), 2: _walk(0.8, fps=fps), 3: _walk(2.8, fps=fps)}
    assert _groups(people, 12.0, TracksParams(), fps) == [[1, 2]]  # off (the default): 3 walks alone
    assert _groups(people, 12.0, WIDE, fps) == [[1, 2, 3]]
    assert _groups(people, 10.0, WIDE, fps) == [[1, 2]]  # 10 s in step: not long enough
    # 3.0 m beside (1.76 heights, past pair_wide_near): alone however long
    far = {**people, 3: _walk(3.8, fps=fps)}
    assert _groups(far, 20.0, WIDE, fps) == [[1, 2]]


def test_wide_tier_never_joins_two_groups():
    # two pairs abreast 2.0 m apart for 14 s: two groups, as the tiers before say
    pairs = {1: _walk(0.0), 2: _walk(0.8), 3: _walk(2.8), 4: _walk(3.6)}
    assert _groups(pairs, 14.0, WIDE) == [[1, 2], [3, 4]]
    # a lone walker 2.0 m from each of two pairs joins one of them (its first longest link), and
    # the pairs stay apart
    between = {1: _walk(0.0), 2: _walk(0.8), 3: _walk(2.8), 4: _walk(4.8), 5: _walk(5.6)}
    assert _groups(between, 14.0, WIDE) == [[1, 2, 3], [4, 5]]
    # two lone walkers 2.0 m apart in step: a pair of the wide tier
    assert _groups({1: _walk(0.0), 2: _walk(2.0)}, 14.0, WIDE) == [[1, 2]]
