"""``groupleader synth --trajectories``: a trajectory file rendered as video with exact labels.

The trajectory file is read as ``analyze-tracks`` reads it (:func:`groupleader.pipeline.tracks.
read_trajectories`): an OpenTraj ``obsmat.txt`` placed on the image by its ``H.txt`` with each
person's standing height ``body_height`` (1.7 m) times the ground plane's local scale there, or a
MOTChallenge file of pixel boxes (feet = bottom centre, height = box height). The file's frame
numbers become seconds at its own rate (obsmat: the 0.4 s annotation step; MOT: ``fps``), and
:mod:`groupleader.synth.trajectories` draws the people at the video's rate.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.errors import InputError
from groupleader.pipeline.tracks import frame_rate, read_trajectories
from groupleader.roles.common import per_person
from groupleader.roles.params import TracksParams
from groupleader.synth.trajectories import Walker, build_path_scene, write_path_video

#: OpenTraj's BIWI and UCY files annotate every 0.4 s (info.txt of the ETH and Hotel sequences).
SAMPLE_SECONDS = 0.4


def read_walkers(path: str | Path, *, homography: str | Path | None,
                 source_fps: float | None = None) -> tuple[list[Walker], float, int, str]:
    """(walkers with times in seconds from the file's first frame, the file's frame rate, its
    first frame number, its kind)."""
    params = TracksParams()
    traj = read_trajectories(path, homography=homography, params=params)
    if traj.kind == "obsmat" and homography is None:
        raise InputError(path, "obsmat positions are metres: give --homography H.txt to place them on the background")
    if source_fps is not None:
        rate = float(source_fps)
    else:
        rate = frame_rate(traj, dataclasses.replace(params, sample_seconds=SAMPLE_SECONDS if traj.kind == "obsmat"
                                                    else 0.0))
    first = int(traj.frame[0])
    walkers = []
    for fs, ids, boxes in per_person(traj.frame, traj.ids, traj.xywh):
        if not len(fs):
            continue
        feet = np.c_[boxes[:, 0] + boxes[:, 2] / 2, boxes[:, 1] + boxes[:, 3]]
        walkers.append(Walker(int(ids[0]), (fs - first) / rate, feet, boxes[:, 3].copy()))
    return walkers, rate, first, traj.kind


def synth_from_trajectories(path: str | Path, *, background: str | Path, out_dir: str | Path,
                            homography: str | Path | None = None, groups: str | Path | None = None,
                            frames: int | None = None, fps: float = 25.0, seed: int = 0,
                            reference_frame: int | None = None, source_fps: float | None = None) -> dict:
    """Render ``path`` over the image ``background`` into ``out_dir``. ``reference_frame``: the
    file's frame number the background was taken at (its people are inpainted where the file puts
    someone then). Returns a summary (frames, people, seconds of source)."""
    from groupleader.evaluation.groups import read_true_groups

    walkers, rate, first, kind = read_walkers(path, homography=homography, source_fps=source_fps)
    image = cv2.imread(str(background), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(background, "cannot read the background image")
    members: set[int] = set()
    groups_text = None
    if groups is not None:
        truth = read_true_groups(groups)
        members = {i for g in truth.groups if len(g) >= 2 for i in g}
        groups_text = Path(groups).read_text()
    span = max(float(w.t[-1]) for w in walkers)
    n = int(np.floor(span * fps)) + 1 if frames is None else int(frames)
    if n < 1:
        raise InputError("--frames", f"must be >= 1, got {n}")
    # a person is absent across more than two missed samples (the max_gap analyze-tracks bridges)
    max_gap_s = TracksParams().max_gap / rate
    t_ref = None if reference_frame is None else (reference_frame - first) / rate
    scene = build_path_scene(walkers, image, fps=fps, frames=n, seed=seed, members=members,
                             max_gap_s=max_gap_s, reference_time=t_ref)
    source = {"trajectories": str(path), "kind": kind, "homography": None if homography is None else str(homography),
              "background": str(background), "groups": None if groups is None else str(groups),
              "source_fps": rate, "source_first_frame": first, "reference_frame": reference_frame,
              "frame_map": f"video frame k shows source frame {first} + (k - 1) * {rate:g} / {fps:g}",
              "body_height_m": TracksParams().body_height}
    write_path_video(scene, Path(out_dir), source=source, groups_text=groups_text)
    return {"frames": n, "people": int(scene.present.any(axis=1).sum()), "source_fps": rate,
            "last_source_frame": first + (n - 1) * rate / fps}
