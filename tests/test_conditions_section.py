"""The report's section "What changes the structure" (eectl/reporting/conditions_section.py).

The numbers checked by hand: the PRR's psi_22 for q_b = q1 vanishes identically where
I3 + d3^2 m3 - d3 l3 m3 = 0 (docs/algorithms/conditions.md, tests/test_conditions.py).  With the
file's m3 = 1, I3 = 1 and d3 = l3/2 following l3 (robots/prr.toml), that is 1 - l3^2/4 = 0: l3 = 2;
with d3 swept itself, d3^2 - d3 l3 + 1 = 0.
"""

import itertools
import json
import re
from html import unescape
from pathlib import Path

import numpy as np
import pytest
from layout import assert_laid_out

import eectl
from eectl.reporting import conditions_section, render, typeset
from eectl.reporting.render import REPORT_FILES
from eectl.store.results import Analysis

ROOT = Path(__file__).resolve().parent.parent
PRR = ROOT / "robots" / "prr.toml"
PSI22 = "I3 + d3**2*m3 - d3*l3*m3"


@pytest.fixture(scope="module")
def prr_maps():
    analysis = eectl.analyze(PRR, conditions=True, cache=False)
    return analysis, {m["name"]: m for m in conditions_section.condition_maps(PRR, analysis)}


@pytest.fixture(scope="module")
def prr_report(tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("EECTL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        patch.setattr(render, "pdf_engine_problem", lambda: "report.pdf skipped: not needed here")
        return render.build_report(PRR, studies=render.Studies(conditions=True))


def _curve(found_map, equation):
    return next(c for c in found_map["curves"] if equation in c["equations"])


def test_the_prr_report_typesets_the_psi22_condition_in_its_section(prr_report):
    html = prr_report.files["report.html"].decode()
    start = html.index('<article class="partition" id="conditions">')
    section = html[start : html.index("</article>", start)]
    assert "2.4 What changes the structure" in section  # after the PRR's three choices of q_b
    analysis = Analysis.from_document(json.loads(prr_report.files["analysis.json"]))
    rows = [conditions_section.grouped(p)["rows"] for p in analysis.partitions]
    name = conditions_section.named(side for r in rows for row in r for side in row["sides"])[PSI22]["name"]
    # the row of q_b = q1 whose set is psi_22's condition alone: named P_k, on it psi_22 = 0 identically
    q1 = section[section.index("q_b = (q1)") : section.index("q_b = (q2)")]
    cell = f'<tr><td><span class="num">P{typeset.subscript(name[2:])} = 0</span></td>'
    row = q1[q1.index(cell) : q1.index("</tr>", q1.index(cell))]
    assert "on it: ψ₂₂ = 0 identically" in row and '<code class="muted">psi_22</code>' in row
    # P_k typeset once, by the Typesetter, in the list below the tables
    labels = [unescape(x) for x in re.findall(r'aria-label="([^"]*)"', section)]
    assert labels.count(f"{name} = {typeset.Typesetter().latex(PSI22)}") == 1
    assert "where ψⱼₖ is not 0" in q1  # the effects in the report's notation, psi_jk too


def test_the_prr_report_says_where_a_decision_was_randomized(prr_report):
    """det Psi for q_b = q2 is too dear to multiply out (tests/test_conditions.py): its row has no
    equation, says what changes, and the method (randomized, with its budget) is listed."""
    html = unescape(prr_report.files["report.html"].decode())
    section = html[html.index('<article class="partition" id="conditions">') :]
    q2 = section[section.index("q_b = (q2)") : section.index("q_b = (q3)")]
    assert "<td>not computed</td>\n<td>on it: det Ψ = 0 identically: Ψ is semidefinite everywhere" in q2
    assert '<code class="muted">det_psi</code>' in q2
    assert "randomized, not exact: multiplying out takes 849924 term products" in section


def test_the_prr_report_writes_and_shows_its_maps(prr_report):
    names = {"conditions_l2_l3", "conditions_l3_d3"}
    for name in names:
        assert prr_report.files[f"{name}.svg"].startswith(b"<?xml") and prr_report.files[f"{name}.pdf"]
        assert REPORT_FILES.covers(f"{name}.svg") and REPORT_FILES.covers(f"{name}.pdf")
    html = prr_report.files["report.html"].decode()
    assert all(f'id="figure-{name}"' in html for name in names)
    assert all(f"## `{name}.svg`" in prr_report.files["figures.md"].decode() for name in names)


def test_the_prr_analysis_json_of_the_report_carries_the_conditions(prr_report):
    doc = json.loads(prr_report.files["analysis.json"])
    assert doc["options"]["conditions"] is True
    q1 = next(p for p in doc["partitions"] if p["passive"] == ["q1"])
    assert any(c["decision"] == "psi_22" and c["equation"] == f"{PSI22} = 0" for c in q1["parameter_conditions"])


def test_the_map_of_l2_l3_draws_psi22_at_l3_2_where_the_numeric_analysis_flips(prr_maps):
    _, maps = prr_maps
    plane = maps["conditions_l2_l3"]
    assert plane["parameters"] == ["l2", "l3"] and plane["file"] == [1.0, 1.0]
    curve = _curve(plane, f"{PSI22} = 0")
    assert curve["restricted"] == "(l3 - 2)*(l3 + 2) = 0"  # d3 = l3/2 follows l3: l3 = 2 in the range
    assert curve["lines"] == [[[plane["axes"][0][0], 2.0], [plane["axes"][0][-1], 2.0]]]
    q1 = plane["passive"].index(["q1"])
    assert {tuple(s)[1] for s in curve["samples"]} == {2.0}
    assert {found[q1] for found in curve["found"]} == {"triangular, (26) on most of the grid"}
    at_file = plane["grid"][list(itertools.product(*plane["axes"])).index((1.0, 1.0))]
    assert at_file[q1] == "triangular, (26) on little of the grid"  # off it: inconclusive


def test_the_map_of_l3_d3_traces_the_psi22_curve_exactly(prr_maps):
    _, maps = prr_maps
    plane = maps["conditions_l3_d3"]
    assert plane["file"] == [1.0, 0.5]
    curve = _curve(plane, f"{PSI22} = 0")
    assert curve["restricted"] == "d3**2 - d3*l3 + 1 = 0"
    (l3_lo, l3_hi), (d3_lo, d3_hi) = ((a[0], a[-1]) for a in plane["axes"])
    assert l3_hi > 2.5  # the file's d3 = 1/2 meets the curve at l3 = 1/2 + 2 = 2.5
    vertices = np.concatenate([np.array(line) for line in curve["lines"]])
    residual = vertices[:, 1] ** 2 - vertices[:, 1] * vertices[:, 0] + 1
    step = max((l3_hi - l3_lo), (d3_hi - d3_lo)) / (conditions_section.CURVE_SAMPLES - 1)
    assert np.abs(residual).max() < 4 * step  # linear interpolation between grid values
    samples = np.array(curve["samples"])
    assert samples.size and np.abs(samples[:, 1] ** 2 - samples[:, 1] * samples[:, 0] + 1).max() < 1e-9
    q1 = plane["passive"].index(["q1"])
    assert {found[q1] for found in curve["found"]} == {"triangular, (26) on most of the grid"}


def test_the_figure_shows_the_file_point_and_the_curve(prr_maps):
    _, maps = prr_maps
    plane = maps["conditions_l2_l3"]
    fig = conditions_section.condition_map(plane)
    panel = fig.axes[0]
    stars = [c.get_offsets().tolist() for c in panel.collections if c.get_offsets().shape == (1, 2)]
    assert [plane["file"]] in stars
    drawn = [line.get_xydata().tolist() for line in panel.get_lines()]
    assert [[plane["axes"][0][0], 2.0], [plane["axes"][0][-1], 2.0]] in drawn


def test_no_text_of_a_map_overlaps_another_or_leaves_the_figure(prr_maps):
    """The panels' titles and labels, the ticks and the legend below: a plane (the PRR's) and a
    line (the PPR's, its rows labelled by q_b)."""
    _, maps = prr_maps
    ppr = ROOT / "robots" / "ppr.toml"
    (line,) = conditions_section.condition_maps(ppr, eectl.analyze(ppr, conditions=True, cache=False))
    for name, data in (*maps.items(), (line["name"], line)):
        assert_laid_out(conditions_section.condition_map(data), name)


def test_a_robot_without_parameters_gets_a_sentence_not_a_section():
    path = ROOT / "tests" / "data" / "field" / "acrobot.toml"
    assert not conditions_section.asks_conditions(path) and conditions_section.asks_conditions(PRR)
    data = conditions_section.section(path, eectl.analyze(path, grid=5, cache=False))
    assert data["reason"] == conditions_section.NO_PARAMETERS and data["maps"] == []
    page = (
        render._environment()
        .get_template("conditions.html.j2")
        .render(a={"partitions": [None, None]}, conditions=data, math=render._Math(()))
    )
    assert "2.3 What changes the structure" in page and "has no [parameters]" in page and "<table" not in page


def test_a_map_whose_range_leaves_the_accepted_robots_narrows_it():
    """ppr_explicit's plane (a4, l) reaches a4 = 0 (a condition there); B(q) is not positive
    definite for a4 >= 2 at l = 0, so the map is of a4 and l within half their values."""
    path = ROOT / "robots" / "ppr_explicit.toml"
    (plane,) = conditions_section.condition_maps(path, eectl.analyze(path, conditions=True, cache=False))
    assert plane["skipped"] is None and plane["parameters"] == ["a4", "l"]
    assert [(a[0], a[-1]) for a in plane["axes"]] == [(0.5, 1.5), (1.0, 3.0)]
    (curve,) = plane["curves"]
    assert curve["restricted"] == "3*a4*l - 4 = 0"  # a3 - a4*l = 0 with the file's a3 = 4/3
    q3 = plane["passive"].index(["q3"])
    assert {found[q3] for found in curve["found"]} == {conditions_section.NOT_ADMISSIBLE}


def test_the_section_is_asked_for_and_the_shipped_reports_do_without_it():
    """--conditions adds it (its analysis, maps and typesetting cost a PRR report about 18 s of CPU):
    by default there is none, and the committed reports, made with `eectl report --all robots/`, have none."""
    assert render.Studies().conditions is False
    html = (ROOT / "reports" / "prr" / "report.html").read_text()
    assert "What changes the structure" not in html
    assert "parameter_conditions" not in (ROOT / "reports" / "prr" / "analysis.json").read_text()
