"""`eectl report --plant --replan --robustness --sweep` (issue 15): Sect. 5 of the report holds the
studies of `eectl steer --plant`, `eectl robustness --replan` and `eectl sweep`, the same results as
those commands give (one cache), with their figures laid out like the others."""

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner
from layout import assert_laid_out

from eectl.cli import main
from eectl.reporting import study_figures
from eectl.reporting import terminal as text
from eectl.reporting.render import pdf_engine_problem
from eectl.store.results import ExecutionResult
from eectl.store.study_results import RobustnessResult, SweepResult

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
PPR, PLANT = ROBOTS / "ppr.toml", ROBOTS / "plants" / "ppr_measured.toml"
STUDIES = [
    "--plant",
    str(PLANT),
    "--replan",
    "--robustness",
    "0.05",
    "--trials",
    "3",
    "--sweep",
    "l=1.5:2.5:3",
    "--sweep-exact",
]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def reported(tmp_path_factory, cache):
    """The report of the PPR with all three studies, written by the CLI."""
    out = tmp_path_factory.mktemp("report") / "ppr"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EECTL_CACHE_DIR", str(cache))
        result = CliRunner().invoke(main, ["report", str(PPR), *STUDIES, "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, result


def _command(cache, monkeypatch, args, out):
    monkeypatch.setenv("EECTL_CACHE_DIR", str(cache))
    result = CliRunner().invoke(main, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    return result


@pytest.mark.slow
def test_the_studies_files_are_written_beside_the_report(reported):
    out, result = reported
    names = {p.name for p in out.iterdir()}
    for study in ("replan", "robustness", "sweep"):
        assert {f"{study}.svg", f"{study}.pdf"} <= names
        assert f"## `{study}.svg`, `{study}.pdf`" in (out / "figures.md").read_text()
    assert {"robustness.json", "sweep.json", "steer.json", "trajectory.csv"} <= names
    if pdf_engine_problem() is None:
        assert "report.pdf" in names
    assert result.stdout.strip() == str(out / "report.html")  # the re-planning reached its tolerance


@pytest.mark.slow
def test_the_report_holds_the_same_results_as_the_commands(reported, cache, monkeypatch, tmp_path):
    """robustness.json, sweep.json and steer.json of the report are those of the three commands,
    byte for byte, and the commands read them from the cache the report filled."""
    out, _ = reported
    commands = {
        "robustness.json": ["robustness", str(PPR), "--perturb", "0.05", "--trials", "3", "--replan"],
        "sweep.json": ["sweep", str(PPR), "--param", "l=1.5:2.5:3", "--exact"],
        "steer.json": ["steer", str(PPR), "--plant", str(PLANT), "--replan"],
    }
    for name, args in commands.items():
        result = _command(cache, monkeypatch, args, tmp_path / name)
        assert "from the cache" in result.stderr, name
        assert (tmp_path / name / name).read_bytes() == (out / name).read_bytes(), name


@pytest.mark.slow
def test_the_re_planned_run_is_reported_with_its_numbers(reported):
    out, _ = reported
    run = json.loads((out / "steer.json").read_text())["execution"]
    replan = run["replan"]
    assert run["plant"]["robot"] == "PPR_measured"
    assert replan["reached"] and run["final_error"] <= 6**0.5 * 1e-4  # six components, each within 1e-4
    # 3-5 % off: the open loop misses by 0.038 and the re-planned run ends at 8.5e-5 (measured)
    assert replan["open_loop_error"] > 100 * run["final_error"]
    page = html.unescape((out / "report.html").read_text())
    section = page[page.index('<section id="robust">') : page.index("</section>", page.index('<section id="robust">'))]
    assert "5.1 The plan on the plant ppr_measured.toml" in section
    assert f"{replan['open_loop_error']:.3g}" in section
    assert f"{len(replan['history'])} stretches" in section
    assert 'id="figure-replan"' in section and 'id="figure-robustness"' in section and 'id="figure-sweep"' in section
    assert 'href="#robust"' in page  # in the contents
    assert "show its run on the plant" in page[: page.index('<section id="robust">')]  # Sect. 3 says so


@pytest.mark.slow
def test_the_tables_show_the_documents_numbers(reported):
    out, _ = reported
    page = html.unescape((out / "report.html").read_text())
    robust = json.loads((out / "robustness.json").read_text())
    assert robust["trials"] == 3 and robust["perturb"] == 0.05 and "replanned" in robust
    for row in text.robustness_rows(RobustnessResult.from_document(robust)):
        cells = re.escape('</td><td class="num">').join(re.escape(x) for x in row[1:])
        assert re.search(rf"<td>{re.escape(row[0])}</td><td class=\"num\">{cells}</td>", page), row
    swept = SweepResult.from_document(json.loads((out / "sweep.json").read_text()))
    assert [p.values for p in swept.points] == [(1.5,), (2.0,), (2.5,)]
    cells = page.replace('<td class="num">', "<td>")
    for row in text.sweep_rows(swept):
        assert "<tr>" + "".join(f"<td>{x}</td>" for x in row) + "</tr>" in cells, row
    assert "Čaplygin (3)" in page
    assert swept.exact
    for row in text.sweep_exact_rows(swept):  # every point analysed exactly: the PPR's forms at every l
        assert "<tr>" + "".join(f"<td>{x}</td>" for x in row) + "</tr>" in cells, row
    assert [x[1] for x in text.sweep_exact_rows(swept)] == ["Čaplygin (3)", "Čaplygin (3)", "general (3)"]


@pytest.mark.slow
def test_the_studies_figures_overlap_nothing(reported):
    out, _ = reported
    run = ExecutionResult.from_document(json.loads((out / "steer.json").read_text())["execution"]).replan
    drawn = {
        "replan": study_figures.replan_history(run.history, run.open_loop_error, run.tolerance),
        "robustness": study_figures.robustness_histogram(
            RobustnessResult.from_document(json.loads((out / "robustness.json").read_text()))
        ),
        "sweep": study_figures.sweep_map(SweepResult.from_document(json.loads((out / "sweep.json").read_text()))),
    }
    for name, fig in drawn.items():
        assert_laid_out(fig, name, least=5)


@pytest.mark.slow
@pytest.mark.skipif(
    pdf_engine_problem() is not None or shutil.which("pdftotext") is None,
    reason="needs WeasyPrint's pango and pdftotext (apt-get install poppler-utils)",
)
def test_the_pdf_has_section_5(reported):
    out, _ = reported
    pdf = subprocess.run(["pdftotext", str(out / "report.pdf"), "-"], capture_output=True, text=True).stdout
    assert "5 Beyond the paper: robust reconfiguration" in pdf
    assert "5.2 Monte Carlo over parameter errors" in pdf and "5.3 Controllability over the design parameters" in pdf


@pytest.mark.parametrize(
    "args, named",
    [
        (["--replan"], "--replan"),
        (["--robustness", "0.5"], "--robustness"),
        (["--robustness", "0.1", "--trials", "0"], "--trials"),
        (["--sweep", "l=1:2"], "--sweep"),
        (["--sweep", "l=1:2:3", "--sweep", "l=1:2:2"], "--sweep"),
        (["--plant", str(ROBOTS / "prr.toml")], "--plant"),
    ],
)
def test_bad_study_options_are_refused(tmp_path, args, named):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["report", str(PPR), *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("eectl: error")]
    assert len(lines) == 1, result.output
    assert lines[0].startswith((f"eectl: error: {named}:", f"eectl: error: Invalid value for '{named}':")), lines[0]
    assert "Traceback" not in result.output and not out.exists()


def test_a_plant_or_a_sweep_is_one_robots(tmp_path):
    for args in (["--plant", str(PLANT)], ["--sweep", "l=1:2:2"]):
        result = CliRunner().invoke(main, ["report", "--all", str(ROBOTS), *args, "--out", str(tmp_path)])
        assert result.exit_code == 2 and "not with --all" in result.output
    assert not any(tmp_path.iterdir())
