"""Where a number came from: a short hash of the parameters, content hashes of a run's tables,
and the check that a run folder is finished, intact and made with the parameters asked for.

The parameter hash is the first 8 hex digits of the SHA-256 of the canonical JSON of
``params.json``'s ``"params"`` (keys sorted, no whitespace), so every field that can change a
result changes it, and the same parameters give the same hash on any machine. Each table's
SHA-256 is recorded in ``params.json`` (``"tables"``) when the run closes; a table that no
longer matches (edited, or left by an earlier run) is refused by ``evaluate``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from groupleader.core.errors import InputError

#: Hex digits of the parameter hash shown in folder names and tables (32 bits: a clash between
#: two parameter sets a researcher compares is about 1 in 4 billion).
HASH_DIGITS = 8
#: Tables whose content hash params.json records (the CSVs evaluate reads or joins; groups.csv is
#: what ``evaluate --groups`` scores). Runs written before a table was added simply lack its hash.
HASHED_TABLES = ("detections.csv", "motion.csv", "leader.csv", "frames.csv", "groups.csv", "camera.csv")


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no whitespace: one spelling per value."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


#: Parameters that decide only how the work is scheduled (threads, frames decoded ahead): every
#: table is byte-identical whatever their values, under load too (measured, and tested by the
#: contention test), so runs that differ only in them share one parameter hash.
SCHEDULING = (("pipeline", "hog_threads"), ("pipeline", "decode_ahead"), ("pipeline", "opencv_threads"))


def params_hash(params: Any) -> str:
    """Short hash of a parameter dict (``to_dict(AnalyzeParams)``) or an ``AnalyzeParams``."""
    if not isinstance(params, dict):
        from groupleader.core.params import to_dict

        params = to_dict(params)
    # through JSON first, so tuples and lists (params.json holds lists) hash alike
    plain = json.loads(json.dumps(params))
    for stage, field in SCHEDULING:
        if isinstance(plain.get(stage), dict):
            plain[stage].pop(field, None)
    return hashlib.sha256(canonical_json(plain).encode("ascii")).hexdigest()[:HASH_DIGITS]


def combined_hash(hashes: dict[str, str]) -> str:
    """Short hash of several named parameter hashes (a manifest's videos)."""
    return hashlib.sha256(canonical_json(dict(hashes)).encode("ascii")).hexdigest()[:HASH_DIGITS]


def file_sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return "sha256:" + digest.hexdigest()


def table_hashes(folder: str | Path) -> dict[str, str]:
    """SHA-256 of each of :data:`HASHED_TABLES` present in ``folder``."""
    folder = Path(folder)
    return {name: file_sha256(folder / name) for name in HASHED_TABLES if (folder / name).is_file()}


def incoming_dir(out_dir: str | Path) -> Path:
    """The sibling folder a new run is written into before it replaces ``out_dir``."""
    out_dir = Path(out_dir)
    return out_dir.with_name(f".{out_dir.name}.incoming")


@dataclass(frozen=True)
class RunProvenance:
    """What a scored run folder says about itself. mode: role logic; params_hash: short hash of
    its parameters (``None`` when unknown); checked: params.json present, complete and matching
    its tables; problem: why not (scored anyway with ``allow_partial``)."""

    mode: str | None
    params_hash: str | None
    checked: bool
    problem: str | None = None
    #: Tables written by another tool (a MOTChallenge result file, or a folder of tables with no
    #: params.json beside them): scored as given, nothing to check them against.
    external: bool = False


#: What the tables say of an external run in place of the role logic and the parameter hash.
EXTERNAL = "external"


def external_provenance() -> RunProvenance:
    """The provenance of results another tool wrote."""
    return RunProvenance(EXTERNAL, EXTERNAL, checked=False, external=True)


def _mode_of(meta: dict) -> str | None:
    roles = (meta.get("params") or {}).get("roles") or {}
    return roles.get("mode") if isinstance(roles, dict) else None


def describe_run(meta: dict) -> str:
    """'role logic paper, parameters 1a2b3c4d' for a params.json dict."""
    h = meta.get("params_hash") or (params_hash(meta["params"]) if isinstance(meta.get("params"), dict) else None)
    return f"role logic {_mode_of(meta) or 'unknown'}, parameters {h or 'unknown'}"


def check_run(run_dir: str | Path, meta: dict | None, *, allow_partial: bool = False) -> RunProvenance:
    """Refuse (InputError, one line naming the folder) a run folder that is unfinished, partial,
    or whose tables do not match the hashes its ``params.json`` recorded; with ``allow_partial``
    score it anyway and say why in the returned provenance. Tables without any ``params.json``
    (and no unfinished run of ours beside them) are another tool's: their provenance says
    external (:func:`external_provenance`), and they are scored as given."""
    run_dir = Path(run_dir)
    problem = None
    if meta is None and not incoming_dir(run_dir).exists():
        # Tables with no params.json and no run of ours under way beside them: another tool's.
        return external_provenance()
    if meta is None:
        problem = "no params.json (an unfinished run: its re-run has not finished)"
    elif meta.get("partial"):
        problem = f"a partial run ({meta.get('error') or 'stopped early'})"
    elif not isinstance(meta.get("tables"), dict):
        problem = "params.json records no table hashes (written before they were recorded, or by hand)"
    else:
        for name, recorded in sorted(meta["tables"].items()):
            path = run_dir / name
            if not path.is_file():
                problem = f"{name} is missing though params.json lists it"
                break
            if file_sha256(path) != recorded:
                problem = f"{name} does not match the hash params.json recorded (changed after the run)"
                break
    if problem is None and incoming_dir(run_dir).exists():
        problem = (f"a re-run into it started and has not finished ({incoming_dir(run_dir).name}); "
                   "this folder still holds the earlier run")
    mode = _mode_of(meta) if meta else None
    h = None
    if meta and isinstance(meta.get("params"), dict):
        h = meta.get("params_hash") or params_hash(meta["params"])
    if problem is not None and not allow_partial:
        raise InputError(run_dir, f"{problem}; re-run analyze, or pass --allow-partial to score it anyway "
                                  "(marked in the tables)")
    return RunProvenance(mode, h, problem is None, problem)


def check_requested(run_dir: str | Path, meta: dict | None, *, mode: str | None = None,
                    params: Any | None = None) -> None:
    """Refuse a run made with another role logic (``mode``) or other parameters (``params``,
    an AnalyzeParams or its dict) than those requested, naming the folder and what it holds."""
    if mode is None and params is None:
        return
    meta = meta or {}
    held_mode = _mode_of(meta)
    held = params_hash(meta["params"]) if isinstance(meta.get("params"), dict) else None
    wanted = params_hash(params) if params is not None else None
    if params is not None and mode is None:
        mode = _mode_of({"params": params if isinstance(params, dict) else _as_dict(params)})
    if mode is not None and held_mode != mode:
        asked = f"{mode} ({wanted})" if wanted else mode
        raise InputError(run_dir, f"holds a run of role logic {held_mode or 'unknown'} (parameters {held or 'unknown'}), "
                                  f"not {asked} as requested")
    if wanted is not None and held != wanted:
        raise InputError(run_dir, f"holds a run of role logic {held_mode or 'unknown'} with parameters "
                                  f"{held or 'unknown'}, not {wanted} as requested (same role logic, other parameters)")


def _as_dict(params: Any) -> dict:
    from groupleader.core.params import to_dict

    return to_dict(params)


def read_params(path: str | Path) -> dict | None:
    """``params.json`` of a run folder as a dict; None when absent."""
    path = _in_run(path, "params.json")
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON: {exc.msg}", line=exc.lineno) from None
    if not isinstance(data, dict):
        raise InputError(path, "params.json must hold a JSON object")
    return data


def _in_run(path: str | Path, name: str) -> Path:
    """``path`` itself, or the file ``name`` inside it when ``path`` is a run folder."""
    path = Path(path)
    if path.is_dir():
        return path / name
    if path.is_file() and path.suffix.lower() != Path(name).suffix:
        if path.suffix.lower() == ".csv":  # a run's detections.csv given for the run: its sibling
            return path.with_name(name)
        raise InputError(path, "not a run folder: expected a folder written by 'groupleader analyze' "
                               "(or its detections.csv)")
    return path
