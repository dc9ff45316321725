"""Print the role-accuracy tables of benchmarks/README.md from a stability sweep's records.

Input: the ``--json`` file of ``benchmarks/stability.py`` (one record per sequence, role logic,
speed and ``hog.upscale``: ``mode``, ``speed`` = ``all`` | ``fast``, ``upscale``, ``sequence``,
``accuracy`` in %). Output, as Markdown: Table 2's general average (the mean of the sequences'
accuracies) per logic, its mean and lowest-highest over the upscales, HOG on every frame and
``--fast``; then each sequence's mean / spread (max - min, points) for one logic.

    PYTHONPATH=. nice python benchmarks/stability.py --jobs 2 --cache /tmp/stable --json /tmp/stable/now.json
    python tools/figures_table.py /tmp/stable/now.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from statistics import mean

LOGICS = ("paper", "exponential", "ours")


def general_by_upscale(records: list[dict], mode: str, speed: str) -> list[float]:
    """Table 2's general average at each upscale (sequences without a number left out)."""
    out = []
    for up in sorted({r["upscale"] for r in records if (r["mode"], r["speed"]) == (mode, speed)}):
        accs = [r["accuracy"] for r in records if (r["mode"], r["speed"], r["upscale"]) == (mode, speed, up)
                and not math.isnan(r["accuracy"])]
        if accs:
            out.append(mean(accs))
    return out


def render(records: list[dict], per_sequence: str) -> str:
    modes = [m for m in LOGICS if any(r["mode"] == m for r in records)]
    ups = sorted({r["upscale"] for r in records})
    lines = [f"| general average over `hog.upscale` {ups[0]:.2f}-{ups[-1]:.2f} | " + " | ".join(modes) + " |",
             "|---" * (1 + len(modes)) + "|"]
    for speed, label in (("all", "HOG on every frame: mean (lowest-highest)"), ("fast", "`--fast`: mean (lowest-highest)")):
        cells = []
        for m in modes:
            g = general_by_upscale(records, m, speed)
            cells.append(f"{mean(g):.1f} % ({min(g):.1f}-{max(g):.1f})" if g else "-")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    seqs = list(dict.fromkeys(r["sequence"] for r in records))
    lines += ["", f"`{per_sequence}` per sequence, mean / spread over the upscales:", "",
              "| | " + " | ".join(seqs) + " |", "|---" * (1 + len(seqs)) + "|"]
    for speed, label in (("all", "every frame"), ("fast", "`--fast`")):
        cells = []
        for s in seqs:
            accs = [r["accuracy"] for r in records if (r["mode"], r["speed"], r["sequence"]) == (per_sequence, speed, s)
                    and not math.isnan(r["accuracy"])]
            cells.append(f"{mean(accs):.1f} / {max(accs) - min(accs):.1f}" if accs else "-")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("records", type=Path, help="the --json file of benchmarks/stability.py")
    ap.add_argument("--per-sequence", default="ours", choices=LOGICS, help="the logic of the per-sequence table")
    args = ap.parse_args(argv)
    records = json.loads(args.records.read_text())
    if not records:
        raise SystemExit(f"error: {args.records}: no records")
    print(render(records, args.per_sequence), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
