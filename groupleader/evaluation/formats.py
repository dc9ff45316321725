"""The report's tables rendered for a reader: a text table, Markdown, CSV, LaTeX (booktabs) and JSON.

Numbers stay raw in the :class:`~groupleader.evaluation.report.Table` frames and are formatted only
here, as py-motmetrics formats only in ``render_summary``: in CSV and JSON a column shown in
percent elsewhere holds a fraction and is named ``(fraction)``.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from decimal import ROUND_HALF_UP, Decimal

import numpy as np

from groupleader.core.version import __version__
from groupleader.evaluation.metrics import VideoEvaluation
from groupleader.evaluation.report import Table, _prov


def _half_up(value: float, decimals: int) -> str:
    """Round half away from zero (the paper's 62.5 % -> 63 %), not Python's round-half-even."""
    q = Decimal(1).scaleb(-decimals)
    return str(Decimal(repr(float(value))).quantize(q, rounding=ROUND_HALF_UP))


def format_cell(value, kind: str, decimals: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if kind == "int":
        return str(int(round(value)))
    if kind == "pct":
        return _half_up(value, decimals)
    if kind == "ratio":
        return _half_up(100.0 * value, decimals)
    if kind == "deg":
        return _half_up(value, 1)
    return _half_up(value, 3)


def _label(col) -> str:
    return " ".join(str(c) for c in col) if isinstance(col, tuple) else str(col)


def _cells(table: Table, decimals: int) -> tuple[list[str], list[list[str]]]:
    header = [table.df.index.name or ""] + [_label(c) for c in table.df.columns]
    body = [[str(idx)] + [format_cell(v, table.kinds.get(c, "float3"), decimals) for c, v in row.items()]
            for idx, row in table.df.iterrows()]
    return header, body


def render_text(table: Table, decimals: int = 1) -> str:
    header, body = _cells(table, decimals)
    widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]
    fmt = lambda r: "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))  # noqa: E731
    rule = "-" * len(fmt(header))
    lines = [table.title, rule, fmt(header), rule]
    n = len(body) - table.summary
    lines += [fmt(r) for r in body[:n]]
    if table.summary:
        lines.append(rule)
        lines += [fmt(r) for r in body[n:]]
    lines.append(rule)
    lines += table.notes
    if table.provenance:
        lines.append(table.provenance)
    return "\n".join(lines) + "\n"


def render_markdown(table: Table, decimals: int = 1) -> str:
    header, body = _cells(table, decimals)
    esc = lambda s: s.replace("|", "\\|")  # noqa: E731
    lines = [f"**{table.title}**", "", "| " + " | ".join(map(esc, header)) + " |",
             "|" + "|".join([":---"] + ["---:"] * (len(header) - 1)) + "|"]
    n = len(body) - table.summary
    for i, r in enumerate(body):
        cells = [esc(c) for c in r]
        if i >= n:
            cells[0] = f"*{cells[0]}*"
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + [f"{note}" for note in table.notes]
    if table.provenance:
        lines += ["", table.provenance]
    return "\n".join(lines) + "\n"


_LATEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
          "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX.get(ch, ch) for ch in text)


#: LaTeX environments ``--latex-env`` offers: a float over both columns, one column, or the bare tabular.
LATEX_ENVS = ("table*", "table", "tabular")


def _stack(text: str, width: int = 8) -> str:
    """A header cell on several short lines (``\\shortstack``), so many columns fit a page."""
    lines: list[str] = []
    for word in text.replace("@", " @").split():
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += ("" if word.startswith("@") else " ") + word
        else:
            lines.append(word)
    if len(lines) <= 1:
        return latex_escape(text)
    return r"\shortstack[c]{" + r"\\".join(latex_escape(line) for line in lines) + "}"


def latex_caption(table: Table) -> str:
    """Title, sequences, then the provenance line (role logic, sampling rate, parameter hash)."""
    parts = [table.title + "."]
    if table.sequences:
        parts.append("Sequences: " + ", ".join(table.sequences) + ".")
    if table.provenance:
        parts.append(table.provenance)
    return latex_escape(" ".join(parts))


def render_latex(table: Table, decimals: int = 1, *, label: str | None = None, env: str = "table*") -> str:
    """A booktabs table ready to paste: ``table*`` (spans both columns of a two-column page, the
    default), ``table`` or the bare ``tabular`` (``env``), captioned with the role logic,
    sequences, sampling rate and parameter hash, labelled ``label`` (default ``tab:<key>``)."""
    if env not in LATEX_ENVS:
        raise ValueError(f"LaTeX environment must be one of {', '.join(LATEX_ENVS)}, got {env!r}")
    header, body = _cells(table, decimals)
    if table.groups:
        header = [header[0]] + [_label(c[1]) for c in table.df.columns]
    lines = [f"% {latex_escape(table.title)}: written by groupleader {__version__}",
             r"% Needs \usepackage{booktabs} in the preamble (for \toprule, \midrule, \bottomrule, \cmidrule)."]
    if env != "tabular":
        # more than nine columns (Table 2 with what it leaves out, the MOT and role tables) only fit
        # the width of a two-column page (469 pt in article's twocolumn) in \scriptsize
        size = r"\scriptsize" if len(header) > 9 else r"\footnotesize"
        lines += [rf"\begin{{{env}}}[t]", r"\centering", size, r"\setlength{\tabcolsep}{2.5pt}",
                  r"\caption{" + latex_caption(table) + "}", r"\label{" + (label or f"tab:{table.key}") + "}"]
    else:
        lines += ["% " + line for line in latex_caption(table).split("\n")]
    lines += [r"\begin{tabular}{l" + "r" * (len(header) - 1) + "}", r"\toprule"]
    if table.groups:
        start, spans, rules = 2, [""], []
        for name, span in table.groups:
            spans.append(rf"\multicolumn{{{span}}}{{c}}{{{latex_escape(name)}}}")
            rules.append(rf"\cmidrule(lr){{{start}-{start + span - 1}}}")
            start += span
        lines += [" & ".join(spans) + r" \\", " ".join(rules)]
    lines.append(" & ".join([latex_escape(header[0])] + [_stack(h) for h in header[1:]]) + r" \\")
    lines.append(r"\midrule")
    n = len(body) - table.summary
    for i, r in enumerate(body):
        if i == n and table.summary:
            lines.append(r"\midrule")
        lines.append(" & ".join(latex_escape(c) for c in r) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    if env != "tabular":
        if table.notes:
            lines.append(r"\par\smallskip\parbox{\linewidth}{\scriptsize " + latex_escape(" ".join(table.notes)) + "}")
        lines.append(rf"\end{{{env}}}")
    else:
        lines += ["% " + note for note in table.notes]
    return "\n".join(lines) + "\n"


def _raw_label(table: Table, column) -> str:
    """A column's name where its raw number is written (CSV, JSON): a ratio column is a fraction
    there, so a name saying "(%)" says "(fraction)" instead (0.61, not 0.61 %)."""
    label = _label(column)
    if table.kinds.get(column) == "ratio" and "(%)" in label:
        return label.replace("(%)", "(fraction)")
    return label


def render_csv(table: Table) -> str:
    """Raw numbers, full precision (percent columns in percent, ratio columns as fractions, named
    so by :func:`_raw_label`)."""
    df = table.df.copy()
    kinds = {_raw_label(table, c): table.kinds.get(c, "") for c in df.columns}
    df.columns = list(kinds)
    for c in df.columns:
        if kinds[c] == "int":
            df[c] = df[c].astype("Int64")
    if table.rowinfo:  # role logic, sampling rate and parameter hash on every row
        cols = list(dict.fromkeys(c for info in table.rowinfo.values() for c in info))
        for c in cols:
            df[c] = [table.rowinfo.get(str(i), {}).get(c, "") for i in df.index]
    buf = io.StringIO()
    df.to_csv(buf, lineterminator="\n")
    return buf.getvalue()


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return None if math.isnan(value) else float(value)
    return value


def table_records(table: Table) -> list[dict]:
    """Rows as dicts of raw numbers (counts as ints, missing as None)."""
    def value(c, v):
        v = _jsonable(v)
        return int(v) if v is not None and table.kinds.get(c) == "int" else v

    return [{(table.df.index.name or "name"): str(idx)} | {_raw_label(table, c): value(c, v) for c, v in row.items()}
            for idx, row in table.df.iterrows()]


def render_json(tables: Sequence[Table], evals: Sequence[VideoEvaluation] = ()) -> str:
    """All tables as records, plus each video's full results (confusion matrices included)."""
    doc = {"tables": {t.key: {"title": t.title, "rows": table_records(t), "notes": t.notes,
                              "provenance": t.provenance, "row_provenance": t.rowinfo} for t in tables}}
    if evals:
        doc["videos"] = {
            ev.name: _jsonable({"role_logic": _prov(ev)[0], "parameters": _prov(ev)[2],
                                "sampling_rate_asked": ev.thinning,
                                "checked": bool(ev.provenance.checked) if ev.provenance else False,
                                "external": bool(ev.provenance.external) if ev.provenance else False,
                                "unchecked_reason": ev.provenance.problem if ev.provenance else "no run folder",
                                "total_frames": ev.total_frames, "total_frames_known": ev.total_frames_known,
                                "sampling_rate": ev.sampling_rate, "sample_frames": ev.sample_frames,
                                "counts": ev.counts, "accuracy": ev.accuracy, "detection": ev.detection,
                                "confusion": ev.confusion.to_dict(orient="index"),
                                "roles": ev.roles.to_dict(orient="index"),
                                "mot": {f"{t:g}": d for t, d in ev.mot.items()}, "leader": ev.leader,
                                "warnings": list(ev.warnings)})
            for ev in evals}
    return json.dumps(doc, indent=2, sort_keys=False, allow_nan=False) + "\n"


def render(tables: Sequence[Table], fmt: str = "table", *, decimals: int = 1,
           evals: Sequence[VideoEvaluation] = (), latex_label: str | None = None, latex_env: str = "table*") -> str:
    """Render tables in ``fmt`` (:data:`FORMATS`); CSV sections are separated by ``# title`` lines.
    LaTeX: ``latex_label`` labels a single table, or is the prefix ``<label>-<key>`` of several."""
    if fmt == "json":
        return render_json(tables, evals)
    if fmt == "csv":
        if len(tables) == 1:
            return render_csv(tables[0])
        return "\n".join(f"# {t.title}\n" + render_csv(t) for t in tables)
    if fmt == "latex":
        def label(t: Table) -> str | None:
            if latex_label is None:
                return None
            return latex_label if len(tables) == 1 else f"{latex_label}-{t.key}"

        return "\n".join(render_latex(t, decimals, label=label(t), env=latex_env) for t in tables)
    one = {"table": render_text, "md": render_markdown}[fmt]
    return "\n".join(one(t, decimals) for t in tables)
