"""One CLI grammar: groups, the older names as aliases, one --quiet, help on everything."""

import argparse

import pytest

from uavpatrol.bench import BenchResult
from uavpatrol.cli import bench
from uavpatrol.cli.main import ALIASES, build_parser, canonical_argv, main, subcommands


@pytest.fixture(scope="module")
def parser():
    return build_parser()


def every_parser(parser, path=("uavpatrol",)):
    """(command path, parser, help of the command) of every command and group."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                assert helps.get(name), f"{' '.join(path)} {name} has no help line"
                yield from every_parser(sub, (*path, name))


def test_every_command_and_option_has_help(parser):
    missing = []
    for path, command in every_parser(parser):
        for action in command._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if not action.help:
                missing.append(f"{' '.join(path)} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, "options without help: " + ", ".join(missing)


def test_the_groups_and_their_commands(parser):
    groups = {name: sorted(subcommands(p)) for name, p in subcommands(parser).items() if subcommands(p)}
    assert groups["simulate"] == ["map", "observe", "serve"]
    assert groups["label"] == ["batch", "eval", "export-patrol", "import-patrol", "run"]
    assert groups["patrol"] == ["bench", "compare", "run"]
    assert groups["dataset"] == ["build", "export", "import"]
    hyphenated_top = [name for name in subcommands(parser) if name in ALIASES]
    assert hyphenated_top == []


@pytest.mark.parametrize("old, new", [
    (["simulate-serve", "--world", "3", "--port", "-1"], ["simulate", "serve", "--world", "3", "--port", "-1"]),
    (["label-eval", "ds", "--truth", "t.csv"], ["label", "eval", "ds", "--truth", "t.csv"]),
    (["label-batch", "videos", "--out", "o"], ["label", "batch", "videos", "--out", "o"]),
    (["label-import-patrol", "root", "--out", "o"], ["label", "import-patrol", "root", "--out", "o"]),
    (["label-export-patrol", "a", "b", "--out", "o"], ["label", "export-patrol", "a", "b", "--out", "o"]),
    (["patrol-bench", "--worlds", "2"], ["patrol", "bench", "--worlds", "2"]),
    (["patrol-compare", "a", "b"], ["patrol", "compare", "a", "b"]),
    (["label", "v.mp4", "--box", "1,2,3,4", "--out", "o"], ["label", "run", "v.mp4", "--box", "1,2,3,4", "--out", "o"]),
    (["patrol", "--world", "3", "--out", "o"], ["patrol", "run", "--world", "3", "--out", "o"]),
])
def test_an_older_name_parses_exactly_as_the_current_one(parser, old, new):
    assert canonical_argv(parser, old) == new
    assert parser.parse_args(canonical_argv(parser, old)) == parser.parse_args(new)


def test_a_group_word_before_its_own_command_or_help_is_left_alone(parser):
    for argv in (["label", "eval", "ds", "--truth", "t"], ["label", "--help"], ["patrol", "-h"], ["label"],
                 ["simulate", "observe", "--out", "o"]):
        assert canonical_argv(parser, argv) == argv


def test_quiet_everywhere_and_no_progress_is_its_hidden_older_name(parser):
    with_quiet = []
    for path, command in every_parser(parser):
        options = {o: a for a in command._actions for o in a.option_strings}
        if "--no-progress" in options:
            assert options["--no-progress"].help == argparse.SUPPRESS and options["--no-progress"].dest == "quiet"
        if "--quiet" in options:
            assert options["--quiet"].dest == "quiet"
            with_quiet.append(" ".join(path[1:]))
    assert {"simulate observe", "label run", "dataset build", "patrol run", "patrol bench", "evaluate", "train", "test-views",
            "branch-recall"} <= set(with_quiet)
    old = parser.parse_args(canonical_argv(parser, ["patrol", "--world", "3", "--out", "o", "--no-progress"]))
    assert old.quiet is True


def test_the_shipped_model_is_the_default_wherever_a_model_is_needed(parser):
    for argv in (["patrol", "run", "--world", "3", "--out", "o"], ["predict", "f.png"],
                 ["evaluate", "--data", "d", "--out", "o"], ["fly", "--link", "sim"]):
        args = parser.parse_args(argv)
        assert (args.models if argv[0] == "evaluate" else args.model) is None  # resolved to the shipped model


def test_bench_writes_into_runs_unless_record_names_the_doc(parser, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("uavpatrol.bench.link.run",
                        lambda args: BenchResult("link", "Link figures", [("round trip [ms]", "1.0", "<= 5")]))
    assert main(["bench", "link"]) == 0
    assert (tmp_path / bench.DEFAULT_OUT).read_text().count("| round trip [ms] | 1.0 | <= 5 |") == 1
    assert not (tmp_path / "docs").exists()
    assert main(["bench", "link", "--record"]) == 0
    assert "| round trip [ms] | 1.0 | <= 5 |" in (tmp_path / "docs" / "benchmarks.md").read_text()
    assert main(["bench", "link", "--record", "notes.md"]) == 0 and (tmp_path / "notes.md").is_file()
    assert f"recorded in {bench.DEFAULT_OUT}" in capsys.readouterr().out


def test_export_into_a_missing_folder_is_one_line(tmp_path, capsys):
    out = tmp_path / "missing" / "dir" / "a.onnx"
    from uavpatrol.models.shipped import ASSETS_DIR

    assert main(["export", "--model", str(ASSETS_DIR / "uavpatrolnet.pt"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (f"uavpatrol: error: --out {out}: folder {out.parent} does not exist; create it or give an "
                   "--out in an existing folder\n")
    assert not out.parent.exists()
