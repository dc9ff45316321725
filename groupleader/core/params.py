"""What every stage's frozen parameter dataclass shares: the allowed ranges and choices of its
fields, their check, and the conversions to and from ``params.json``.

Each stage's dataclass lives with its stage (``groupleader.detect.params``, ``groupleader.track.params``,
``groupleader.roles.params``, ``groupleader.evaluation.params``, ``groupleader.synth.params``) and
registers its ranges here as it is defined; :mod:`groupleader.pipeline.params` assembles them.
Sections cited are of the method paper, "Towards robots reasoning about group behavior of museum
visitors: Leader detection and group tracking".
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


def to_dict(params: Any) -> dict[str, Any]:
    """Plain dict of a (nested) params dataclass, tuples as lists, for JSON."""
    return dataclasses.asdict(params)


#: The name each stage has in params.json and ``--set STAGE.FIELD``.
STAGE_NAMES = {"MotionParams": "motion", "DSSTParams": "dsst", "HeadingParams": "heading", "HOGParams": "hog",
               "DetectorParams": "detector",
               "MatchingParams": "matching", "EvalParams": "eval", "RoleParams": "roles",
               "PipelineParams": "pipeline", "SynthParams": "synth", "TracksParams": "tracks"}

#: Allowed range of a field, "stage.field" -> (low, high, low_open, high_open); None = unbounded.
#: Every number must also be finite (checked for every numeric field, listed here or not). A
#: value outside its range fails at once with a line naming it, where it would otherwise raise
#: deep inside OpenCV or silently give nothing (``hog.upscale <= 0``: no detections at all).
RANGES: dict[str, tuple[float | None, float | None, bool, bool]] = {}


def _ranges(stage: str, spec: str) -> None:
    """``"field:>0 field:>=1 field:0..1 field:(0..1]"`` -> RANGES entries of ``stage``."""
    for item in spec.split():
        name, _, rule = item.partition(":")
        if ".." in rule:
            lo, hi = rule.strip("()[]").split("..")
            RANGES[f"{stage}.{name}"] = (float(lo), float(hi), rule.startswith("("), rule.endswith(")"))
        elif rule.startswith(">="):
            RANGES[f"{stage}.{name}"] = (float(rule[2:]), None, False, False)
        elif rule.startswith(">"):
            RANGES[f"{stage}.{name}"] = (float(rule[1:]), None, True, False)
        else:
            raise ValueError(f"bad range rule {item!r}")


#: Fields that name one of a few choices (each stage's module adds its own).
CHOICES: dict[str, tuple[str, ...]] = {}


def _describe(rule: tuple[float | None, float | None, bool, bool]) -> str:
    lo, hi, lo_open, hi_open = rule
    g = "{:g}".format
    if hi is None:
        return f"{'>' if lo_open else '>='} {g(lo)}"
    return f"in {'(' if lo_open else '['}{g(lo)}, {g(hi)}{')' if hi_open else ']'}"


def check_ranges(params: Any, stage: str | None = None) -> None:
    """ValueError naming the first field of a stage dataclass outside its range (or not finite).
    ``stage``: its name in params.json (default: from :data:`STAGE_NAMES`)."""
    stage = stage or STAGE_NAMES.get(type(params).__name__, type(params).__name__)
    for f in dataclasses.fields(params):
        key = f"{stage}.{f.name}"
        value = getattr(params, f.name)
        if key in CHOICES and value not in CHOICES[key]:
            raise ValueError(f"{key} must be one of {', '.join(CHOICES[key])}, got {value!r}")
        values = value if isinstance(value, tuple) else (value,)
        for v in values:
            if v is None or isinstance(v, (bool, str)):
                continue
            if not isinstance(v, (int, float)):
                continue
            if not math.isfinite(v):
                raise ValueError(f"{key} must be a finite number, got {value!r}")
            rule = RANGES.get(key)
            if rule is None:
                continue
            lo, hi, lo_open, hi_open = rule
            if (lo is not None and (v <= lo if lo_open else v < lo)) or (
                    hi is not None and (v >= hi if hi_open else v > hi)):
                raise ValueError(f"{key} must be {_describe(rule)}, got {value!r}")


def _coerce(value: Any, current: Any) -> Any:
    if isinstance(current, bool):
        if isinstance(value, str):
            lowered = value.strip().lower()
            if lowered not in {"true", "false", "1", "0", "yes", "no"}:
                raise ValueError(f"expected a boolean, got {value!r}")
            return lowered in {"true", "1", "yes"}
        return bool(value)
    if isinstance(current, tuple):
        if isinstance(value, str):
            value = [v for v in value.replace("x", ",").split(",") if v.strip()]
        if len(value) == len(current):
            return tuple(type(c)(v) for c, v in zip(current, value))
        # A variable-length tuple (mot_iou_thresholds): its items keep the type of the default's.
        return tuple(type(current[0])(v) for v in value) if current else tuple(value)
    if current is None:
        if value in (None, "", "none", "None"):
            return None
        return int(value) if str(value).lstrip("-").isdigit() else float(value)
    if isinstance(current, (int, float, str)):
        return type(current)(value)
    return value
