"""Command-line interface: thin wrappers over the library; each command's help is its docstring."""

from __future__ import annotations

import sys

import click

from groupleader import __version__
from groupleader.errors import GroupleaderError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="groupleader")
@click.option("--debug", is_flag=True, help="Show full tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Find the people in recorded video, decide who leads a group and who belongs to it,
    track the leader and its heading, and score it all against hand-labelled ground truth."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


# --- commands are added below this line, one function each -------------------------------


def main() -> None:
    """Console entry point: one-line errors with exit 2 (bad input) or 1 (processing failure)."""
    debug = "--debug" in sys.argv[1:]
    try:
        cli.main(standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except GroupleaderError as exc:
        if debug:
            raise
        click.echo(f"error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
