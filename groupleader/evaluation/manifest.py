"""Dataset manifests (TOML): the videos of one Table, their ground truth and analyze settings.

```
name = "real"
[[video]]
name = "pets09-s3mf1"
source = "../../shared/datasets/pets09-s3mf1/img"   # paths relative to the manifest file
gt = "../../shared/datasets/pets09-s3mf1/gt/gt.txt"
roles = "../annotations/pets09-s3mf1/roles.csv"     # optional, for MOT gt
sampling_rate = 5                                    # optional, default 1
state = "transitory"                                 # optional, passed to analyze as roles.state
total_frames = 107                                   # optional, when params.json lacks it
params = { "hog.upscale" = 2.0 }                     # optional analyze overrides "stage.field"
```
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groupleader.core.errors import InputError

_VIDEO_KEYS = {"name", "source", "gt", "roles", "sampling_rate", "state", "params", "total_frames", "start", "end"}


@dataclass(frozen=True)
class VideoSpec:
    """One ``[[video]]`` entry, paths resolved against the manifest's folder."""

    name: str
    source: Path
    gt: Path
    roles: Path | None = None
    sampling_rate: int = 1
    state: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    total_frames: int | None = None
    #: Frame range analysed and scored (1-based, inclusive): ground truth outside it is ignored,
    #: e.g. when only the first 300 of 795 labelled frames have images.
    start: int = 1
    end: int | None = None


@dataclass(frozen=True)
class Manifest:
    path: Path
    name: str
    videos: tuple[VideoSpec, ...]


def read_manifest(path: str | Path) -> Manifest:
    """Parse and validate a manifest; every problem is an InputError naming the file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        found = re.search(r"line (\d+)", str(exc))
        raise InputError(path, f"not valid TOML: {exc}", line=int(found.group(1)) if found else None) from None
    extra = set(data) - {"name", "video"}
    if extra:
        raise InputError(path, f"unknown top-level key(s) {', '.join(sorted(extra))}; expected name, [[video]]")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise InputError(path, "name must be a non-empty string")
    entries = data.get("video")
    if not isinstance(entries, list) or not entries:
        raise InputError(path, "no [[video]] entries")
    base = path.parent
    videos, seen = [], set()
    for k, entry in enumerate(entries, start=1):
        where = f"[[video]] #{k}"
        extra = set(entry) - _VIDEO_KEYS
        if extra:
            raise InputError(path, f"{where}: unknown key(s) {', '.join(sorted(extra))}")
        for key in ("name", "source", "gt"):
            if not isinstance(entry.get(key), str) or not entry[key]:
                raise InputError(path, f"{where}: '{key}' (string) is required")
        vname = entry["name"]
        if vname in seen:
            raise InputError(path, f"{where}: duplicate video name {vname!r}")
        seen.add(vname)
        if "/" in vname or "\\" in vname or vname in (".", ".."):
            raise InputError(path, f"{where}: video name {vname!r} must not contain path separators")
        rate = entry.get("sampling_rate", 1)
        if not isinstance(rate, int) or isinstance(rate, bool) or rate < 1:
            raise InputError(path, f"{where}: sampling_rate must be an integer >= 1, got {rate!r}")
        total = entry.get("total_frames")
        if total is not None and (not isinstance(total, int) or isinstance(total, bool) or total < 1):
            raise InputError(path, f"{where}: total_frames must be an integer >= 1, got {total!r}")
        start, end = entry.get("start", 1), entry.get("end")
        for key, value in (("start", start), ("end", end)):
            if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < 1):
                raise InputError(path, f"{where}: {key} must be an integer >= 1, got {value!r}")
        if end is not None and end < start:
            raise InputError(path, f"{where}: end ({end}) is before start ({start})")
        state = entry.get("state")
        if state is not None and not isinstance(state, str):
            raise InputError(path, f"{where}: state must be a string")
        params = entry.get("params", {})
        if not isinstance(params, dict) or any("." not in key for key in params):
            raise InputError(path, f"{where}: params must be a table of \"stage.field\" = value")
        roles = entry.get("roles")
        if roles is not None and not isinstance(roles, str):
            raise InputError(path, f"{where}: roles must be a path string")
        videos.append(VideoSpec(
            name=vname,
            source=(base / entry["source"]).resolve(),
            gt=(base / entry["gt"]).resolve(),
            roles=(base / roles).resolve() if roles else None,
            sampling_rate=rate,
            state=state,
            params=dict(params),
            total_frames=total,
            start=start,
            end=end,
        ))
    return Manifest(path, name, tuple(videos))
