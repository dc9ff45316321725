"""Shared fixtures: the read-only real data lives beside the project, in ../shared."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "datasets"


@pytest.fixture
def shared_datasets() -> Path:
    """../shared/datasets, or skip: the shared footage is absent on this machine."""
    if not SHARED.is_dir():
        pytest.skip(f"shared datasets not found at {SHARED}")
    return SHARED


def write_transitory_clip(folder: Path, frames: int) -> Path:
    """The synthetic ``transitory`` scene's first ``frames`` frames as PNGs in ``folder``."""
    import cv2

    from groupleader.synth.render import iter_scenario_frames

    for k, image, _ in iter_scenario_frames("transitory", frames=frames):
        cv2.imwrite(str(folder / f"frame_{k:04d}.png"), image)
    return folder
