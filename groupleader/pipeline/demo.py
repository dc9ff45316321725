"""The embedded default: render a synthetic museum scene, analyse it, score it.

Needs no data of the user's: the scene is drawn by :mod:`groupleader.synth` with exact ground
truth, so the printed Table 2 row is a real measurement of the pipeline on that scene.
"""

from __future__ import annotations

from pathlib import Path

from groupleader.pipeline.params import AnalyzeParams


def run_demo(out_dir: Path, *, scenario: str = "transitory", seed: int = 0, params: AnalyzeParams = AnalyzeParams(),
             sampling_rate: int | None = None, render_video: bool = True, progress: bool = True,
             fmt: str = "table") -> str:
    """Render ``scenario`` into ``out_dir/scene``, analyse it into ``out_dir`` and return the
    rendered evaluation (Table 2, then the tables beyond the paper). ``sampling_rate``: default
    that of ``evaluate`` (every labelled frame)."""
    from groupleader.evaluation.formats import render
    from groupleader.evaluation.gt import read_ground_truth
    from groupleader.evaluation.metrics import evaluate_run
    from groupleader.evaluation.params import EvalParams
    from groupleader.evaluation.report import all_tables
    from groupleader.pipeline.video import analyze
    from groupleader.synth.render import render_scenario

    out_dir = Path(out_dir)
    scene = render_scenario(scenario, out_dir / "scene", seed=seed)
    analyze(scene / "video.mp4", out_dir=out_dir, params=params, render_video=render_video, progress=progress,
            keep=("scene",))
    truth = read_ground_truth(scene / "gt.csv")
    rate = sampling_rate if sampling_rate is not None else EvalParams().sampling_rate
    evaluation = evaluate_run(out_dir, truth, params=EvalParams(sampling_rate=rate),
                              name=f"{scenario} (seed {seed})")
    return render(all_tables([evaluation]), fmt)
