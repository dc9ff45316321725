"""One spelling per concept on the command line, and the old spellings kept for one version.

``VOCABULARY`` is the table every command's options are checked against (tests/test_vocabulary.py
walks the click group): a concept has one spelling, and one spelling names one concept. An
option renamed in version 0.x keeps working as a hidden :class:`Renamed` option that warns on
stderr and hands its value to the new option.

``--roles`` changed meaning in ``evaluate`` and ``compare`` (it was the roles file, it is now the
role logic, as in ``analyze``); :class:`RoleLogic` tells the two apart by the value: one of
``paper|exponential|ours`` is a logic, anything else is taken for the old roles file, with a
warning.
"""

from __future__ import annotations

from pathlib import Path

import click
from click.core import ParameterSource

#: The role logics (paper Table 1; its exponential variant of 6.6; ours).
ROLE_LOGICS = ("paper", "exponential", "ours")

#: Concept -> the one long spelling every command uses for it. A new concept needs a row here
#: (tests/test_vocabulary.py fails on an option spelled in no row).
VOCABULARY: dict[str, str] = {
    # what is analysed and how
    "role logic (paper | exponential | ours)": "--roles",
    "the paper's Transitory/Stationary state": "--state",
    "first frame": "--start",
    "last frame": "--end",
    "frames to show (render)": "--frame",
    "the video a run analysed (render)": "--source",
    "MCAP image topic": "--topic",
    "a parameter override STAGE.FIELD=VALUE": "--set",
    "a params.json to start from": "--params",
    "the --fast speed preset": "--fast",
    "the group-link preset for passers-by on trajectories (analyze-tracks)": "--pedestrians",
    "no annotated.mp4": "--no-video",
    "frame rate of a source without one": "--fps",
    "an image -> world homography (trajectories in metres)": "--homography",
    "synthetic scene seed": "--seed",
    "synthetic scenario": "--scenario",
    "number of synthetic frames": "--frames",
    "synthetic camera shake": "--shake",
    "synthetic camera motion (still | pan | walk)": "--camera",
    "list and exit": "--list",
    "trajectories to render as video (synth)": "--trajectories",
    "the scene image trajectories are drawn over (synth)": "--background",
    "the trajectory file's frame the background was taken at (synth)": "--reference-frame",
    "frame rate of a trajectory file's frame numbers (synth)": "--source-fps",
    # where things are written
    "a run folder or an output folder (render: the image)": "--out",
    "a runs root holding <video name>/ run folders": "--runs",
    "a report file instead of standard output": "--output",
    "results as Foxglove annotations in an MCAP file": "--mcap-out",
    "a figure file": "--figure",
    "replace an existing run folder": "--overwrite",
    # what is scored against what
    "ground truth boxes": "--gt",
    "a roles ground-truth file (id,role[,first_frame,last_frame][,group])": "--roles-file",
    "a groups ground-truth file": "--groups",
    "score groups per window of N frames": "--group-window",
    "a dataset manifest": "--manifest",
    "only read existing runs": "--no-run",
    "score partial runs too": "--allow-partial",
    "IoU threshold": "--iou",
    "keep every N-th labelled frame": "--sampling-rate",
    "video length when params.json lacks it": "--total-frames",
    "row name": "--name",
    "variant names": "--label",
    # how a report looks
    "output format": "--format",
    "which table": "--table",
    "digits of percentages": "--decimals",
    "the \\label of a LaTeX table": "--latex-label",
    "the LaTeX environment of a table": "--latex-env",
    # running
    "parallel worker processes": "--workers",
    "a Dask scheduler": "--dask",
    "no progress output": "--quiet",
    "full tracebacks": "--debug",
    "version": "--version",
    "help": "--help",
}

#: Short spellings, each bound to one long one.
SHORT: dict[str, str] = {"-o": "--output", "-q": "--quiet", "-h": "--help"}

#: Old spelling -> new spelling, per command ("*" = every command that has the new one).
RENAMED: dict[str, dict[str, str]] = {
    "evaluate": {"--roles-mode": "--roles", "--out": "--output"},
    "compare": {"--runs-root": "--runs", "--out": "--output"},
    "batch": {"--roles-mode": "--roles", "--out": "--runs"},
}


def warn_renamed(old: str, new: str, *, meaning: str = "") -> None:
    """One line on stderr: ``old`` still works in this version, ``new`` is the name to use."""
    click.echo(f"warning: {old}{meaning} is deprecated and will be removed in the next version; "
               f"use {new}", err=True)


class OldRolesFile(str):
    """A ``--roles`` value that is not a role logic: the roles file of the old spelling."""


class RoleLogic(click.ParamType):
    """``paper|exponential|ours``; any other value is kept as an :class:`OldRolesFile` for the
    command to reroute (``--roles FILE`` meant ``--roles-file FILE`` before)."""

    name = "roles"

    def get_metavar(self, param, ctx=None) -> str:
        return "[" + "|".join(ROLE_LOGICS) + "]"

    def convert(self, value, param, ctx):
        if isinstance(value, OldRolesFile) or value in ROLE_LOGICS:
            return value
        text = str(value)
        if Path(text).is_file() or any(ch in text for ch in "/\\.") :
            return OldRolesFile(text)
        self.fail(f"{text!r} is not one of {', '.join(ROLE_LOGICS)}", param, ctx)


class Renamed(click.Option):
    """The hidden old spelling of an option: its value goes to ``new`` (the new option's
    destination name) after a warning. Giving both spellings is a usage error."""

    def __init__(self, decls, *, new: str, **kwargs):
        kwargs.setdefault("hidden", True)
        super().__init__(decls, **kwargs)
        self.new = new


def _given(value) -> bool:
    return value not in (None, (), False)


def _param(ctx: click.Context, name: str) -> click.Parameter | None:
    return next((p for p in ctx.command.params if p.name == name), None)


def _flag(param: click.Parameter) -> str:
    return max(param.opts, key=len) if param.opts else param.name


class VocabCommand(click.Command):
    """A command that forwards :class:`Renamed` options and old ``--roles FILE`` values to
    their new names once parsing is done."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        rest = super().parse_args(ctx, args)
        for param in self.params:
            if isinstance(param, Renamed):
                value = ctx.params.pop(param.name, None)
                if _given(value):
                    target = _param(ctx, param.new)
                    self._forward(ctx, target, value, old=_flag(param))
            elif isinstance(param.type, RoleLogic) and isinstance(ctx.params.get(param.name), OldRolesFile):
                value = ctx.params[param.name]
                target = _param(ctx, "roles_file")
                if target is None:
                    raise click.BadParameter(f"{value!r} is not one of {', '.join(ROLE_LOGICS)}",
                                             ctx=ctx, param=param)
                ctx.params[param.name] = None
                self._forward(ctx, target, Path(value), old=f"{_flag(param)} FILE",
                              meaning=" (a roles file)")
        return rest

    @staticmethod
    def _forward(ctx: click.Context, target: click.Parameter, value, *, old: str, meaning: str = "") -> None:
        new = _flag(target)
        if ctx.get_parameter_source(target.name) == ParameterSource.COMMANDLINE:
            raise click.UsageError(f"{old} and {new} name the same thing; give {new} only", ctx=ctx)
        warn_renamed(old, new, meaning="" if meaning == "" else meaning)
        if target.multiple and not isinstance(value, (tuple, list)):
            value = (value,)
        ctx.params[target.name] = value
