"""The terminal (issue 14, part 7): the tables of `analyze` and `steer`, the help, the progress lines.

The tables are read back cell by cell from the plain text printed off a terminal; the progress
reporter runs on a fake clock, so that a "long" sweep takes no time.
"""

from __future__ import annotations

import itertools
import pickle
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import eectl
import eectl.analysis.controllability
import eectl.reporting.render
from eectl.analysis.analyze import AnalysisOptions, analyze
from eectl.cli import main
from eectl.model.robot import load_robot
from eectl.pipeline import cached_analysis
from eectl.reporting.terminal import PLAIN_WIDTH, Progress, analysis_summary, duration, how_far

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
ANSI = re.compile(r"\x1b\[")


def invoke(args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


@pytest.fixture(scope="module")
def analyses(tmp_path_factory):
    """The analyses of the PPR and the PRR (default grid), computed once for the module."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EECTL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        return {
            name: cached_analysis(ROBOTS / f"{name}.toml", grid=101, passive=None, symbolic=False)
            for name in ("ppr", "prr")
        }


def table_rows(text: str) -> dict:
    """The rows of a framed table, by their first cell: {first cell: [cell, ...]}, a cell's lines
    joined by spaces."""
    rows, current, body = {}, None, False
    for line in text.splitlines():
        body |= line.startswith("├")  # below the head
        if not (body and line.startswith("│")):
            continue
        cells = [c.strip() for c in line.strip("│").split("│")]
        if cells[0]:
            current = rows[cells[0]] = cells
        else:
            current[:] = [f"{a} {b}".strip() for a, b in zip(current, cells)]
    return rows


def flat(text: str) -> str:
    return " ".join(text.split())


# --- the table of eectl analyze ----------------------------------------------------------------


PPR_ROWS = {
    "(q1)": ["(q1)", "yes", "Čaplygin (16)-(17)", "5*sin(q3)", "holds (29), 97.0 %", "holds at 97.0 %", "fails"],
    "(q2)": ["(q2)", "yes", "Čaplygin (16)-(17)", "3*cos(q3)", "holds (29), 98.0 %", "holds at 98.0 %", "fails"],
    "(q3)": [
        "(q3)",
        "yes",
        "general (8)-(9)",
        "-2/3",
        "inconclusive (26), 5.0 %",
        "holds generically at 100.0 %",
        "fails",
    ],
}
PRR_ROWS = {
    "(q1)": [
        "(q1)",
        "yes",
        "triangular (11)-(12)",
        "2*sin(q3) + sin(2*q2 + q3)/2",
        "inconclusive (28), 2.0 %",
        "holds on part at 99.6 %",
        "fails",
    ],
    "(q2)": [
        "(q2)",
        "yes",
        "general (8)-(9)",
        "-3*cos(q2)/4 + cos(q2 - q3)/2 + …",  # det (5) shortened after a whole term
        "inconclusive (26), 2.1 %",
        "holds on part at 99.7 %",
        "fails",
    ],
    "(q3)": [
        "(q3)",
        "yes",
        "general (8)-(9)",
        "3*cos(q2)/4",
        "inconclusive (26), 0.1 %",
        "holds on part at 97.8 %",
        "fails",
    ],
}


@pytest.mark.parametrize("name, expected", [("ppr", PPR_ROWS), ("prr", PRR_ROWS)])
def test_the_table_of_the_partitions(analyses, name, expected):
    text = analysis_summary(analyses[name])
    assert table_rows(text) == expected


@pytest.mark.parametrize("name", ["ppr", "prr"])
def test_the_detail_keeps_everything_the_summary_says(analyses, name):
    """Below the table, each partition's formulas, reasons, verdicts and their reasons, whole."""
    a = analyses[name]
    text = flat(analysis_summary(a))
    for row in a.B + a.J:
        for entry in row:
            assert entry in text
    for p in a.partitions:
        assert f"q_b = ({', '.join(p.passive)}), q_a = ({', '.join(p.active)})" in text
        assert f"det = {p.rank_condition.determinant};" in text  # whole here, shortened in the table only
        for r in p.reasons:
            assert f"[{'x' if r.holds else ' '}] {r.statement}" in text
        for value in [*p.f_tilde, *p.G_tilde[0], *p.psi.values()]:
            assert value in text
        for test in (p.stlc, p.stlc_input_change):
            assert flat(test.reason) in text
        assert flat(p.brockett) in text
    assert "for example T = [" in text and "accessible (generic rank 6 of 6" in text


@pytest.mark.parametrize("name", ["ppr", "prr"])
def test_plain_text_at_a_fixed_width(analyses, name):
    text = analysis_summary(analyses[name])
    assert not ANSI.search(text)
    assert max(len(line) for line in text.splitlines()) <= PLAIN_WIDTH
    assert all(line == line.rstrip() for line in text.splitlines())


def test_styles_only_for_a_terminal(analyses):
    assert ANSI.search(analysis_summary(analyses["ppr"], width=100, color=True))


def test_narrow_terminals_keep_the_words_whole(analyses):
    """At 80 columns the table drops its frame; every verdict still reads whole."""
    text = analysis_summary(analyses["prr"], width=80)
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "inconclusive" in text and "triangular" in text and "admissible" in text


def test_the_cli_prints_the_same_plain_table_whatever_the_environment(tmp_path, analyses):
    """Off a terminal the width is PLAIN_WIDTH whatever COLUMNS says, and nothing is styled."""
    outputs = []
    for columns in ("40", "250"):
        result = invoke(["analyze", ROBOTS / "ppr.toml", "--out", tmp_path], env={"COLUMNS": columns})
        assert result.exit_code == 0, result.output
        outputs.append(result.stdout)
    assert outputs[0] == outputs[1]
    assert not ANSI.search(outputs[0] + result.stderr)
    assert table_rows(outputs[0]) == PPR_ROWS


# --- the table of eectl steer ------------------------------------------------------------------


def test_the_steer_table(tmp_path):
    """Sect. 6.1: no phase 1, one cycle U = (-0.581115, -0.658918) moving q2 by -0.5, dq2 by -0.05."""
    result = invoke(["steer", ROBOTS / "ppr.toml", "--out", tmp_path])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert not ANSI.search(text) and max(len(line) for line in text.splitlines()) <= PLAIN_WIDTH
    rows = {cells[0]: cells[1:] for cells in table_rows(text).values()}
    assert rows == {
        "phase 1, bang-bang": ["0", "0", "|u1| <= 1", "|u2| <= 1", "", ""],
        "cycle 1": ["0", "8", "-0.581115", "-0.658918", "-0.5", "-0.05"],
        "total": ["", "8", "", "", "", ""],
    }
    assert "U1 (q1)" in text and "U2 (q3)" in text and "change of dq2" in text
    assert re.search(r"final error +\d\.\d+e-1\d", text)
    assert re.search(r"largest \|F\| +2\.29984 N", text)
    assert re.search(r"time spent +plan [\d.]+ ms, verification \d+ ms", text)


# --- help --------------------------------------------------------------------------------------


@pytest.mark.parametrize("columns", ["80", "120"])
def test_every_summary_is_one_whole_line_of_the_help(columns):
    result = invoke(["--help"], env={"COLUMNS": columns})
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    for name, command in main.commands.items():
        summary = command.get_short_help_str()
        assert summary.endswith(".")
        assert any(re.fullmatch(rf"  {re.escape(name)} +{re.escape(summary)}", line) for line in lines), (
            name,
            result.stdout,
        )


@pytest.mark.parametrize("name", sorted(main.commands))
def test_each_command_help_has_an_example(name):
    result = invoke([name, "--help"])
    assert result.exit_code == 0
    assert re.search(rf"^ +eectl {name} \S", result.stdout, re.M)


# --- progress ----------------------------------------------------------------------------------


def fake_clock(step: float):
    """A clock that advances ``step`` seconds at every reading."""
    return itertools.count(0.0, step).__next__


def test_durations_and_the_time_left():
    assert [duration(s) for s in (0.2, 7.4, 250, 7500)] == ["< 1 s", "7 s", "4 min 10 s", "2 h 5 min"]
    assert how_far(0.4, 6.0) == "40 % (6 s, about 9 s left)"


def test_a_long_step_shows_its_fraction_throttled(capsys):
    times = iter([0, 1, 3, 3.5, 4.5, 9, 9.2])
    progress = Progress(clock=lambda: next(times))
    progress("sweep")  # t = 0
    progress("sweep", 0.1)  # 1 s: too early to say
    progress("sweep", 0.3)  # 3 s
    progress("sweep", 0.35)  # 3.5 s: less than a second after the last line
    progress("sweep", 0.45)  # 4.5 s
    progress("sweep", 1.0)  # over: the next step's line follows
    progress("next step")
    assert capsys.readouterr().err.splitlines() == [
        "eectl: sweep",
        "eectl: sweep: 30 % (3 s, about 7 s left)",
        "eectl: sweep: 45 % (4 s, about 6 s left)",
        "eectl: next step",
    ]
    assert progress.step == "next step"


def test_a_short_run_shows_no_fraction(capsys):
    progress = Progress(clock=fake_clock(0.1))
    progress("sweep")
    for k in range(1, 10):
        progress("sweep", k / 10)
    assert capsys.readouterr().err.splitlines() == ["eectl: sweep"]


def test_a_long_grid_reports_its_sweeps_with_the_time_left(capsys, monkeypatch):
    """The PRR's grid, in chunks of 1000 points on a clock that ticks a second per reading: the
    sweeps of (28) and of the input change, and the count of partitions, say how long is left."""
    monkeypatch.setattr(eectl.analysis.controllability, "CHUNK", 1000)
    progress = Progress(clock=fake_clock(1.0))
    analyze(load_robot(ROBOTS / "prr.toml"), AnalysisOptions(grid=101, passive=("q1",)), progress)
    lines = capsys.readouterr().err.splitlines()
    assert not any(ANSI.search(line) or "\r" in line for line in lines)
    left = r": \d+ % \((\d+ s|\d+ min \d+ s), about (\d+ s|\d+ min \d+ s) left\)$"
    for sweep in ("psi (27) and condition (28) over the grid", "(26) after an input change u = T v, over the grid"):
        step = f"eectl: partition 1 of 1: q_b = (q1): {sweep}"
        assert step in lines
        fractions = [line for line in lines if line.startswith(step + ":")]
        assert len(fractions) >= 3 and all(re.search(left, line) for line in fractions), lines
        percents = [int(re.search(r": (\d+) %", line).group(1)) for line in fractions]
        assert percents == sorted(percents) and percents[-1] < 100


def test_report_progress_names_the_robot(monkeypatch, tmp_path):
    """With several robots every line says whose it is (two workers interleave their lines)."""

    def fake_report(path, *, use_cache=True, progress, studies):
        progress("drawing the figures")
        progress("psi (27) and condition (29) over the grid", 0.5)
        return eectl.reporting.render.Report(path.stem.upper(), {}, None)

    monkeypatch.setattr(eectl.reporting.render, "build_report", fake_report)
    heard = []
    paths = [tmp_path / "ppr.toml", tmp_path / "prr.toml"]
    results = list(eectl.reporting.render.build_reports(paths, progress=lambda *a: heard.append(a), workers=1))
    assert [r.robot for _, r in results] == ["PPR", "PRR"]
    assert heard == [
        ("the 2 reports", 0.0),
        ("[ppr] drawing the figures", None),
        ("[ppr] psi (27) and condition (29) over the grid", 0.5),
        ("the 2 reports", 0.5),
        ("[prr] drawing the figures", None),
        ("[prr] psi (27) and condition (29) over the grid", 0.5),
        ("the 2 reports", 1.0),
    ]


def test_a_worker_process_gets_plain_lines():
    """The reporter sent to a worker of `report --all` draws no bar there: two bars would collide."""
    progress = Progress(live=True)
    progress("a step")
    copy = pickle.loads(pickle.dumps(progress))
    assert copy.live is False and copy.step == "a step"


#: What must never reach a terminal from a file (C0, DEL, C1, bidirectional overrides).
CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def test_a_cached_title_is_shown_inert(analyses):
    """A title that reached a document (a planted cache entry) is printed with its escapes written out:
    neither an escape sequence (OSC retitles the window, CSI recolours) nor a line of its own."""
    hostile = "PPR\x1b]0;owned\x07\x1b[31m\neectl: error: a line of its own\u202e"
    doc = {**analyses["ppr"].to_document(), "title": hostile}
    for color in (False, True):
        text = analysis_summary(type(analyses["ppr"]).from_document(doc), color=color)
        head = text.splitlines()[0]
        assert not CONTROL.search(ANSI.sub("", text).replace("\n", "")), "a control character was printed"
        assert "\\x1b]0;owned\\x07\\x1b[31m\\neectl: error: a line of its own\\u202e" in flat(head)
        assert not any(line.startswith("eectl: error") for line in text.splitlines())


def test_an_error_quoting_a_path_is_one_inert_line(tmp_path):
    """A message quotes what the user or a file gave (here a path holding an escape sequence)."""
    result = invoke(["analyze", tmp_path / "a\x1b]0;owned\x07\nb.toml", "--out", tmp_path / "out"])
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1 and not CONTROL.search(result.stderr.rstrip("\n"))
    assert "a\\x1b]0;owned\\x07 b.toml" in result.stderr


def test_a_condition_without_an_equation_says_how_it_was_decided():
    """The PRR's det Psi for q_b = q2 is decided at random points (too dear to multiply out,
    tests/test_conditions.py): its row gives the method in place of an equation, then the effect."""
    a = eectl.analyze(ROBOTS / "prr.toml", grid=5, passive="q2", conditions=True, cache=False)
    text = flat(analysis_summary(a))
    assert "condition det_psi randomized, not exact: multiplying out takes 849924 term products" in text
    assert "whose equations are not computed on it, det Psi = 0 identically" in text
