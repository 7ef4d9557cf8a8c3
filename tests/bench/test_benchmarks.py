"""``uavpatrol bench``: sections recorded into a markdown file, and real runs of the quick benchmarks."""

import re

import pytest

from uavpatrol.bench import BenchResult, record, render_section
from uavpatrol.cli.main import main


def result(name="demo", value="1.0"):
    return BenchResult(name, "A demo benchmark", [("figure [ms]", value, "<= 2")], notes=["a note"])


def test_a_section_holds_the_command_the_table_and_the_notes():
    text = render_section(result(), "uavpatrol bench demo")
    lines = text.splitlines()
    assert lines[0] == "<!-- bench:demo -->" and lines[-1] == "<!-- /bench:demo -->"
    assert lines[1] == "## A demo benchmark"
    assert "Command: `uavpatrol bench demo`  " in lines
    assert "| figure [ms] | 1.0 | <= 2 |" in lines and "- a note" in lines
    assert re.fullmatch(r"Run: \d{4}-\d\d-\d\d \d\d:\d\d UTC", lines[5])


def test_recording_replaces_its_own_section_and_keeps_the_rest(tmp_path):
    doc = tmp_path / "benchmarks.md"
    doc.write_text("# Benchmarks\n\nintro\n\n<!-- bench:other -->\nkept\n<!-- /bench:other -->\n")
    record(result(value="1.0"), doc, command="uavpatrol bench demo")
    record(result(value="2.0"), doc, command="uavpatrol bench demo")
    text = doc.read_text()
    assert text.count("<!-- bench:demo -->") == 1 and "| figure [ms] | 2.0 | <= 2 |" in text
    assert "| figure [ms] | 1.0 |" not in text
    assert "<!-- bench:other -->\nkept\n<!-- /bench:other -->" in text and text.startswith("# Benchmarks\n\nintro")


def test_an_unknown_benchmark_is_one_line(capsys):
    assert main(["bench", "nonesuch", "--no-record"]) == 2
    err = capsys.readouterr().err
    assert "unknown benchmark(s) nonesuch; choose from" in err and err.count("\n") == 1


@pytest.mark.slow
def test_bench_sim_and_control_run_and_record(tmp_path, capsys):
    doc = tmp_path / "benchmarks.md"
    assert main(["bench", "sim", "control", "--sim-frames", "12", "--sim-steps", "30", "--control-steps", "5",
                 "--doc", str(doc)]) == 0
    text = doc.read_text()
    assert "<!-- bench:sim -->" in text and "<!-- bench:control -->" in text
    assert "Command: `uavpatrol bench control`" in text
    assert "footage as above with the full look (road surface, shadows, haze), wall clock [frames/s]" in text
    printed = capsys.readouterr().out
    assert "== bench sim" in printed and "== bench control" in printed and f"recorded in {doc}" in printed
