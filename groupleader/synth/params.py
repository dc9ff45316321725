"""Parameters of the synthetic scene renderer (ours, not in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass

from groupleader.core.params import _ranges, check_ranges

_ranges("synth", "width:>=64 height:>=64 fps:>0 noise_sigma:>=0 blur_sigma:>=0 shake_px:>=0")


@dataclass(frozen=True)
class SynthParams:
    """Synthetic scene rendering (groupleader.synth; ours, not in the paper)."""

    def __post_init__(self) -> None:
        check_ranges(self)

    width: int = 640  # frame size (px): the paper's test videos are VGA-class, so 640x480
    height: int = 480
    fps: float = 25.0  # the paper samples its filters every 25 frames (4.2): one second at 25 fps
    #: Gaussian sensor noise, std in grey levels per channel (ours): enough that three-frame
    #: differencing (4.1) must threshold it away, small enough not to hide a gesture.
    noise_sigma: float = 2.0
    #: Lens blur before the noise, Gaussian std in px (ours): without it the figures' hard
    #: polygon edges plus white noise cost default HOG ~10 points of recall (docs/notebook/2026-12-17-lab-notebook.md).
    blur_sigma: float = 0.7
    #: Camera shake amplitude in px (0 = tripod, as the paper's fixed camera); integer offsets.
    shake_px: float = 0.0
