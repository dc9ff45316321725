"""LaTeX that compiles as pasted (with a real TeX engine when one is installed) and figures that
name the role logic, label their average lines and keep 100 % inside the axes."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from groupleader.core.params import to_dict
from groupleader.evaluation.formats import render
from groupleader.evaluation.gt import read_ground_truth
from groupleader.evaluation.metrics import evaluate_run
from groupleader.evaluation.report import all_tables, compare_table, table2
from groupleader.io.outputs import seal_run
from groupleader.io.provenance import params_hash
from groupleader.pipeline.params import AnalyzeParams

GT = ("frame,id,x,y,w,h,role\n1,1,0,0,50,100,leader\n1,2,100,0,50,100,member\n1,3,300,0,50,100,non-member\n"
      "2,1,10,0,50,100,leader\n2,2,110,0,50,100,member\n")
# frame 1 all right; frame 2: the member missed, a false positive called non-member
DETECTIONS = ("frame,track_id,x,y,w,h,score,role,tag\n1,1,0,0,50,100,1,leader,permanent\n"
              "1,2,100,0,50,100,1,member,permanent\n1,3,300,0,50,100,1,non-member,\n"
              "2,1,10,0,50,100,1,leader,permanent\n2,9,600,0,50,100,1,non-member,\n")
SEQUENCES = ("pets09-s3mf1", "tud-campus", "tud-stadtmitte", "pets09-s2l1")
PARAMS = AnalyzeParams().with_overrides({"roles.mode": "ours"})


@pytest.fixture
def evals(tmp_path):
    (tmp_path / "gt.csv").write_text(GT)
    run = tmp_path / "run"
    run.mkdir()
    (run / "detections.csv").write_text(DETECTIONS)
    seal_run(run, {"source": "x", "total_frames": 2, "params": to_dict(PARAMS)})
    truth = read_ground_truth(tmp_path / "gt.csv")
    return [evaluate_run(run, truth, name=name) for name in SEQUENCES]


def test_caption_names_role_logic_sequences_rate_and_hash(evals):
    tex = render([table2(evals)], "latex", latex_label="tab:mine")
    caption = next(line for line in tex.splitlines() if line.startswith(r"\caption{"))
    for needle in ("role logic ours", "sampling rate 1", params_hash(PARAMS), *SEQUENCES):
        assert needle in caption
    assert r"\label{tab:mine}" in tex and r"\begin{table*}[t]" in tex and tex.rstrip().endswith(r"\end{table*}")
    assert "% Needs \\usepackage{booktabs}" in tex
    bare = render([table2(evals)], "latex", latex_env="tabular")
    assert r"\begin{table" not in bare and r"\caption" not in bare and r"\begin{tabular}" in bare
    assert "role logic ours" in bare  # the caption's text, as a comment
    several = render(all_tables(evals), "latex", latex_label="tab:r")
    assert r"\label{tab:r-table2}" in several and r"\label{tab:r-mot}" in several


def _compile(folder: Path, body: str) -> str:
    (folder / "doc.tex").write_text("\\documentclass[twocolumn]{article}\n\\usepackage{booktabs}\n"
                                    "\\begin{document}\n" + body + "\n\\end{document}\n")
    proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"], cwd=folder,
                          capture_output=True, text=True, timeout=120)
    log = (folder / "doc.log").read_text(errors="replace")
    assert proc.returncode == 0, log[-2000:]
    return log


@pytest.mark.skipif(shutil.which("pdflatex") is None,
                    reason="no TeX engine: pdflatex not installed (Debian: apt-get install texlive-latex-base "
                           "texlive-latex-recommended)")
def test_latex_compiles_as_pasted_and_fits_a_two_column_page(evals, tmp_path):
    tables = render(all_tables(evals), "latex", latex_label="tab:r")
    tables += render([compare_table({"paper": evals, "ours": evals})], "latex")
    (tmp_path / "tables.tex").write_text(tables)
    log = _compile(tmp_path, "\\input{tables.tex}\nSee Table~\\ref{tab:r-table2}.")
    assert "Overfull \\hbox" not in log  # every table fits the text width of a two-column page
    assert "\\newlabel{tab:r-table2}" in (tmp_path / "doc.aux").read_text()
    bare = render([table2(evals)], "latex", latex_env="tabular")
    _compile(tmp_path, "\\begin{table*}\\scriptsize\n" + bare + "\\end{table*}")


def test_figure_names_the_role_logic_labels_averages_and_keeps_100_inside(evals, tmp_path):
    from groupleader.evaluation.figure import draw, write_figure

    fig = draw({"": evals})
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0] == "role logic ours"
    # per video 5 of 5 boxes right (the false positive called non-member is right; the missed member
    # is in no cell): both averages 100 %, and the bars at 100 % stay inside the axes
    assert labels[1:] == ["general average 100.0 %", "actual average 100.0 %"]
    assert ax.get_ylim()[1] > 100 and max(ax.get_yticks()) == 100
    assert "role logic ours" in fig._suptitle.get_text() and params_hash(PARAMS) in fig._suptitle.get_text()
    pdf = write_figure(tmp_path / "fig.pdf", {"": evals})
    assert pdf.read_bytes().startswith(b"%PDF")
    again = write_figure(tmp_path / "fig2.pdf", {"": evals})
    assert again.read_bytes() == pdf.read_bytes()  # no creation date: same input, same bytes
    png = write_figure(tmp_path / "fig.png", {"A": evals, "B": evals})
    assert png.read_bytes().startswith(b"\x89PNG")
