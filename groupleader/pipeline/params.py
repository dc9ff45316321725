"""Every stage's parameters assembled into one :class:`AnalyzeParams` (the object ``params.json``
holds), and the presets ``--fast`` and ``--pedestrians``. Each stage's own dataclass lives with its
stage; this module only assembles them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from groupleader.core.params import _coerce, check_ranges
from groupleader.detect.params import DetectorParams, HOGParams, MotionParams, PipelineParams
from groupleader.evaluation.params import EvalParams  # noqa: F401  (one import point for callers)
from groupleader.roles.params import RoleParams
from groupleader.track.params import DSSTParams, HeadingParams, LeaderCheckParams, MatchingParams, TrackingParams

#: ``groupleader analyze --fast`` (ours; docs/notebook/2026-12-17-lab-notebook.md "Speed"): HOG on every 6th frame
#: with the boxes between interpolated from both ends, and the heading flow on a ROI at most 128
#: px tall. On the four labelled real sequences it finds more of the people than HOG on every
#: frame (recall +4 points, precision -3: interpolation fills HOG's misses) at 4.7x the speed;
#: role accuracy moves within the spread a 0.7 % frame resize alone causes. Every 12th frame is
#: 7.4x, at precision -9. Explicit ``--set`` wins.
FAST = {"pipeline.detect_every": 6, "pipeline.propagate": "interpolate", "heading.max_height": 128}

#: ``groupleader analyze-tracks --pedestrians`` (ours; docs/notebook/2026-12-17-lab-notebook.md "Groups on
#: trajectories: standing people and the person tracker on video"): the ``ours`` links for
#: passers-by on surveillance trajectories rather than a guided group on video. Walking together
#: within 0.7 heights (1.2 m), standing side by side no evidence (people wait next to strangers),
#: no evidence before 25 frames of it (1 s at 25 fps; a few steps abreast is chance), and the
#: file's ids taken as people (no id stitching: trajectories come with their identities).
#: Groups and roles come from each pair judged on its whole common time (``tracks.groups=pairs``,
#: docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: pairs in a crowd"); ``--set tracks.groups=logic``
#: gives the frame-by-frame ``ours`` logic with the link settings above. Explicit ``--set`` wins.
PEDESTRIANS = {"roles.ours_near": 0.7, "roles.ours_standing_links": False,
               "roles.ours_min_common": 25, "roles.ours_stitch_gap": 0, "tracks.groups": "pairs",
               "tracks.sample_seconds": 0.4}


@dataclass(frozen=True)
class AnalyzeParams:
    """Every parameter of ``groupleader analyze``, one field per stage; written to params.json."""

    motion: MotionParams = MotionParams()
    hog: HOGParams = HOGParams()
    detector: DetectorParams = DetectorParams()
    matching: MatchingParams = MatchingParams()
    tracking: TrackingParams = TrackingParams()
    roles: RoleParams = RoleParams()
    dsst: DSSTParams = DSSTParams()
    leader: LeaderCheckParams = LeaderCheckParams()
    heading: HeadingParams = HeadingParams()
    pipeline: PipelineParams = PipelineParams()

    def __post_init__(self) -> None:
        # Every stage again, by its field name: also stages whose class does not check itself.
        for f in dataclasses.fields(self):
            check_ranges(getattr(self, f.name), f.name)
        calibrating = [n for n, on in (("hog.auto_upscale", self.hog.auto_upscale),
                                       ("hog.auto_levels", self.hog.auto_levels)) if on]
        if self.detector.kind == "ssd" and calibrating:
            # Said at once: the calibration tunes HOG's resize, and SSD never runs HOG.
            raise ValueError(f"{' and '.join(calibrating)} {'calibrates' if len(calibrating) == 1 else 'calibrate'} HOG, which detector.kind=ssd does not run; "
                             "drop them or use detector.kind=hog, union or auto")

    def with_overrides(self, overrides: dict[str, Any]) -> AnalyzeParams:
        """Copy with ``{"stage.field": value}`` overrides, e.g. ``{"hog.upscale": 2.0}``.

        Values are coerced to the field's type (lists to tuples), so TOML and CLI strings work.
        Unknown names raise ``KeyError`` naming the valid ones.
        """
        stages: dict[str, Any] = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for key, value in overrides.items():
            stage_name, _, field_name = key.partition(".")
            if stage_name not in stages:
                raise KeyError(f"unknown parameter stage {stage_name!r} in {key!r}; stages: {', '.join(stages)}")
            stage = stages[stage_name]
            fields = {f.name: f for f in dataclasses.fields(stage)}
            if field_name not in fields:
                raise KeyError(f"unknown parameter {key!r}; {stage_name} has: {', '.join(fields)}")
            current = getattr(stage, field_name)
            try:
                # A field that may be None (off) takes "none" whatever its default is.
                optional = current is not None and "None" in str(fields[field_name].type)
                coerced = None if optional and value in (None, "none", "None") else _coerce(value, current)
            except (ValueError, TypeError, OverflowError):
                kind = "a number" if current is None else type(current).__name__
                raise ValueError(f"{key} must be {'an' if kind == 'int' else 'a'} {kind}, got {value!r}") from None
            stages[stage_name] = dataclasses.replace(stage, **{field_name: coerced})
        return AnalyzeParams(**stages)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AnalyzeParams:
        """Inverse of :func:`to_dict` (as read back from params.json)."""
        flat = {f"{stage}.{name}": value for stage, fields in data.items() for name, value in fields.items()}
        return cls().with_overrides(flat)
