"""Print every command's options as a Markdown table (click introspection of the CLI group),
with the old spellings that still work for one version: `python tools/option_table.py`."""

from __future__ import annotations

import click

from groupleader.cli.main import cli
from groupleader.cli.vocab import Renamed, RoleLogic


def _kind(param: click.Parameter) -> str:
    if isinstance(param, click.Option) and param.is_flag:
        return "flag"
    if param.metavar:
        return param.metavar
    if isinstance(param.type, RoleLogic):
        return "paper\\|exponential\\|ours"
    if isinstance(param.type, click.Choice):
        return "\\|".join(param.type.choices)
    return param.type.name.upper().replace(" ", "_")


def rows():
    for name, command in sorted(cli.commands.items()):
        args = [p for p in command.params if isinstance(p, click.Argument)]
        visible = [p for p in command.params if isinstance(p, click.Option) and not p.hidden]
        old = [p for p in command.params if isinstance(p, click.Option) and p.hidden]
        yield (name, " ".join(a.human_readable_name + ("..." if a.nargs == -1 else "") for a in args) or "-",
               ", ".join(f"`{'/'.join(p.opts)}`" + ("" if _kind(p) == "flag" else f" {_kind(p)}")
                         + (" (repeat)" if p.multiple else "") for p in visible if p.name != "help"),
               ", ".join([f"`{p.opts[0]}` -> `{_new(command, p)}" + ("" if _new(command, p).endswith(")") else "`") for p in old]
                         + [f"`{p.opts[0]} FILE` -> `--roles-file FILE`" for p in visible
                            if isinstance(p.type, RoleLogic) and any(q.name == "roles_file" for q in command.params)])
               or "-")


def _new(command: click.Command, param: click.Option) -> str:
    if isinstance(param, Renamed):
        target = next(p for p in command.params if p.name == param.new)
        return max(target.opts, key=len)
    return "--roles-file` (a file; a role logic is refused)"


def main() -> None:
    print("| command | arguments | options | old spellings (warn; removed in the next version) |")
    print("|---|---|---|---|")
    for row in rows():
        print("| " + " | ".join(row) + " |")
    group = [p for p in cli.params if isinstance(p, click.Option) and p.name != "help"]
    print("\nGroup options (before the command): " + ", ".join(f"`{'/'.join(p.opts)}`" for p in group) + ".")


if __name__ == "__main__":
    main()
