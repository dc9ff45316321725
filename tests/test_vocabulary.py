"""One spelling per concept across every command (click introspection of the group), and the
old spellings still working, with a warning, for one version."""

import json

import click
import pytest
from click.testing import CliRunner

from groupleader.cli.main import cli
from groupleader.cli.vocab import RENAMED, ROLE_LOGICS, SHORT, VOCABULARY, Renamed, RoleLogic
from groupleader.io.outputs import seal_run


def walk(group: click.Group, prefix=()):
    """(command path, click.Command) for every command, nested groups included."""
    for name, command in sorted(group.commands.items()):
        yield prefix + (name,), command
        if isinstance(command, click.Group):
            yield from walk(command, prefix + (name,))


def options(command: click.Command):
    return [p for p in command.params if isinstance(p, click.Option)]


def is_role_logic(opt: click.Option) -> bool:
    """The role logic: our RoleLogic type, or a plain choice of exactly the three logics."""
    return isinstance(opt.type, RoleLogic) or set(getattr(opt.type, "choices", ()) or ()) == set(ROLE_LOGICS)


def kind(opt: click.Option) -> str:
    if opt.is_flag:
        return "flag"
    return "role logic" if is_role_logic(opt) else type(opt.type).__name__


COMMANDS = [(" ".join(path), command) for path, command in walk(cli)]
SPELLINGS = set(VOCABULARY.values())


def test_the_table_names_each_concept_once():
    spellings = list(VOCABULARY.values())
    assert len(spellings) == len(set(spellings)), "one spelling for two concepts in VOCABULARY"
    assert set(SHORT.values()) <= SPELLINGS


@pytest.mark.parametrize("name, command", [("(group)", cli)] + COMMANDS, ids=lambda v: v if isinstance(v, str) else "")
def test_every_visible_option_is_spelled_as_the_vocabulary_says(name, command):
    for opt in options(command):
        if opt.hidden:
            continue
        longs = [o for o in opt.opts + opt.secondary_opts if o.startswith("--")]
        shorts = [o for o in opt.opts + opt.secondary_opts if not o.startswith("--")]
        # One long name per option: a second would be the same concept spelled twice.
        assert len(longs) == 1, f"{name}: {opt.opts} spells one option several ways"
        assert longs[0] in SPELLINGS, (f"{name}: {longs[0]} is in no row of VOCABULARY (groupleader/cli/vocab.py); "
                                       "use the existing spelling of its concept, or add a row for a new one")
        for short in shorts:
            assert SHORT.get(short) == longs[0], f"{name}: {short} is bound to {SHORT.get(short)}, not {longs[0]}"


@pytest.mark.parametrize("name, command", COMMANDS, ids=lambda v: v if isinstance(v, str) else "")
def test_a_spelling_means_one_thing(name, command):
    for opt in options(command):
        if is_role_logic(opt):
            # The role logic is --roles wherever it is asked for (a hidden old spelling aside).
            assert opt.opts == ["--roles"] or isinstance(opt, Renamed), f"{name}: role logic spelled {opt.opts}"
        if "--roles" in opt.opts:
            assert is_role_logic(opt), f"{name}: --roles is not the role logic"
        if "--runs" in opt.opts or "--roles-file" in opt.opts or "--gt" in opt.opts:
            assert isinstance(opt.type, click.Path), f"{name}: {opt.opts[0]} takes a path"
        if opt.help and "instead of standard output" in opt.help:
            assert "--output" in opt.opts, f"{name}: a report file is --output/-o, not {opt.opts}"
        if "--output" in opt.opts:
            assert "-o" in opt.opts


@pytest.mark.parametrize("name, command", COMMANDS, ids=lambda v: v if isinstance(v, str) else "")
def test_hidden_options_are_old_spellings_of_visible_ones(name, command):
    visible = {p.name: p for p in options(command) if not p.hidden}
    for opt in options(command):
        if not opt.hidden:
            continue
        if isinstance(opt, Renamed):
            assert opt.new in visible, f"{name}: {opt.opts} forwards to {opt.new}, which {name} lacks"
            assert RENAMED[name][opt.opts[0]] in visible[opt.new].opts
        else:
            # compare's --roles: only the old meaning (a roles file) is kept, rerouted by value.
            assert isinstance(opt.type, RoleLogic) and "roles_file" in visible, f"{name}: unexplained {opt.opts}"


def test_concepts_used_by_several_commands_share_one_spelling():
    where: dict[str, set[str]] = {}
    for name, command in COMMANDS:
        for opt in options(command):
            if not opt.hidden:
                where.setdefault(opt.opts[0] if opt.opts[0].startswith("--") else opt.opts[-1], set()).add(name)
    # The renames of this version: the old spelling is visible nowhere.
    for renames in RENAMED.values():
        for old, _new in renames.items():
            if old not in SPELLINGS:
                assert old not in where, f"{old} still visible in {where.get(old)}"
    assert {"analyze", "demo", "evaluate", "batch"} <= where["--roles"]
    assert {"evaluate", "compare", "batch"} <= where["--runs"]
    assert {"evaluate", "compare"} <= where["--roles-file"] and {"evaluate", "compare", "batch"} <= where["--table"]


# --- the old spellings, one version long ----------------------------------------------------


def _outcome(args, **kw):
    res = CliRunner().invoke(cli, args, **kw)
    return res.exit_code, res.stdout, res.stderr


@pytest.fixture
def run_and_gt(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "detections.csv").write_text("frame,track_id,x,y,w,h,score,role,tag\n"
                                        "1,1,10,10,20,40,1,leader,permanent\n1,2,60,10,20,40,1,non-member,\n")
    seal_run(run, {"source": "x", "total_frames": 1})
    gt = tmp_path / "gt.txt"
    # MOT ground truth: the roles come from a roles file.
    gt.write_text("1,1,10,10,20,40,1,-1,-1,-1\n1,2,60,10,20,40,1,-1,-1,-1\n")
    roles = tmp_path / "roles.csv"
    roles.write_text("id,role\n1,leader\n2,member\n")
    return run, gt, roles


def test_old_roles_file_spelling_warns_and_gives_the_same_table(run_and_gt, tmp_path):
    run, gt, roles = run_and_gt
    base = ["evaluate", str(run), "--gt", str(gt), "--table", "table2", "--format", "csv"]
    new = _outcome(base + ["--roles-file", str(roles)])
    old = _outcome(base + ["--roles", str(roles)])
    assert new[0] == old[0] == 0, old
    assert new[1] == old[1] and "Leader correct" in new[1]
    assert new[2] == "" and "--roles FILE (a roles file) is deprecated" in old[2] and "--roles-file" in old[2]
    code, _, err = _outcome(base + ["--roles", str(roles), "--roles-file", str(roles)])
    assert code == 2 and "give --roles-file only" in err
    code, _, err = _outcome(base + ["--roles", "ourz"])
    assert code == 2 and "'ourz' is not one of paper, exponential, ours" in err
    code, _, err = _outcome(["compare", str(run), "--gt", str(gt), "--roles", "ours"])
    assert code == 2 and "analyze --roles" in err
    code, out, err = _outcome(["compare", str(run), str(run), "--gt", str(gt), "--roles", str(roles), "--label", "a",
                               "--label", "b", "--format", "csv"])
    assert code == 0 and "deprecated" in err and "a" in out
    code, _, err = _outcome(["analyze", str(tmp_path), "--roles", str(roles)])
    assert code == 2 and "not one of paper, exponential, ours" in err


def test_old_out_and_renamed_options_warn(run_and_gt, tmp_path):
    run, gt, roles = run_and_gt
    base = ["evaluate", str(run), "--gt", str(gt), "--roles-file", str(roles), "--format", "json"]
    code, out, err = _outcome(base + ["--out", str(tmp_path / "old.json")])
    assert code == 0 and out == "" and "--out is deprecated" in err and "use --output" in err
    code, out, err = _outcome(base + ["-o", str(tmp_path / "new.json")])
    assert code == 0 and out == "" and err == ""
    assert (tmp_path / "old.json").read_text() == (tmp_path / "new.json").read_text()
    assert json.loads((tmp_path / "new.json").read_text())["tables"]


def test_compare_table_option(run_and_gt):
    run, gt, roles = run_and_gt
    base = ["compare", str(run), str(run), "--gt", str(gt), "--roles-file", str(roles), "--label", "a", "--label", "b"]
    code, out, _ = _outcome(base)
    assert code == 0 and "variants compared" in out
    code, out, _ = _outcome(base + ["--table", "detection"])
    assert code == 0 and "variants compared" not in out
    assert out.count("a: ") == 1 and out.count("b: ") == 1


def test_old_runs_root_spelling_is_forwarded(monkeypatch, tmp_path):
    from groupleader.pipeline import evaluate as commands

    seen = {}
    monkeypatch.setattr(commands, "compare_command", lambda **kw: seen.update(kw) or "")
    code, _, err = _outcome(["compare", "--manifest", "m.toml", "--runs-root", "a", "--runs-root", "b"])
    assert code == 0 and [str(p) for p in seen["runs_roots"]] == ["a", "b"]
    assert "--runs-root is deprecated" in err and "use --runs" in err
    code, _, err = _outcome(["compare", "--manifest", "m.toml", "--runs-root", "a", "--runs", "b"])
    assert code == 2


def test_batch_old_spellings_are_forwarded(monkeypatch):
    import groupleader.pipeline.batch as batch

    seen = {}

    class Stop(Exception):
        pass

    def fake(manifest, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(batch, "run_batch", fake)
    res = CliRunner().invoke(cli, ["batch", "m.toml", "--out", "R", "--roles-mode", "ours"])
    assert isinstance(res.exception, Stop)
    assert str(seen["out_dir"]) == "R" and seen["roles_mode"] == "ours"
    assert "--out is deprecated" in res.stderr and "use --runs" in res.stderr and "use --roles" in res.stderr


def test_one_spelling_takes_one_kind_of_value_everywhere():
    kinds: dict[str, set[str]] = {}
    for _, command in COMMANDS:
        for opt in options(command):
            if not opt.hidden:
                kinds.setdefault(opt.opts[0], set()).add(kind(opt))
    assert {k: v for k, v in kinds.items() if len(v) > 1} == {}
