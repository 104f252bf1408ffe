"""eectl.reporting.render and `eectl report`: the page renders strictly, is self-contained, lists every printed value
of the reference file, is deterministic, and looks like a page in a browser and in the PDF."""

import html as html_text
import importlib.abc
import re
import shutil
import subprocess
import sys
from pathlib import Path

import jinja2
import numpy as np
import pytest
from click.testing import CliRunner
from markupsafe import escape

from eectl.cli import main
from eectl.reporting.render import _environment, _inline, pdf_engine_problem, print_page, prose, render_pdf
from eectl.reporting.reproduction import load_reference

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
CHROMIUM = "/usr/bin/chromium"

#: The tests that read report.pdf need WeasyPrint's system libraries (pango); without them they skip.
needs_pdf = pytest.mark.skipif(pdf_engine_problem() is not None, reason=str(pdf_engine_problem()))
needs_pdftotext = pytest.mark.skipif(
    shutil.which("pdftotext") is None, reason="pdftotext is not installed (apt-get install poppler-utils)"
)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One cache for the module's reports of the PPR and the PRR."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def built(tmp_path_factory, cache):
    """`eectl report` on the PPR and the PRR (one shared cache), written by the CLI (a minute or two: the tests
    of these reports are marked slow, for `pytest -m slow`)."""
    out = tmp_path_factory.mktemp("reports")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EECTL_CACHE_DIR", str(cache))
        for name in ("ppr", "prr"):
            result = CliRunner().invoke(main, ["report", str(ROBOTS / f"{name}.toml"), "--out", str(out / name)])
            assert result.exit_code == 0, result.output
    return out


@pytest.mark.slow
@needs_pdf
def test_the_cli_writes_every_file(built):
    out = built
    for name in ("ppr", "prr"):
        files = sorted(p.name for p in (out / name).iterdir())
        figures = sorted({p.stem for p in (out / name).glob("*.svg")})
        assert {"sketch", "fig3", "fig4", "fig5", "fig6", "fig7"} <= set(figures)
        per_figure = [f"{x}.{kind}" for x in figures for kind in ("pdf", "svg")]
        documents = ["analysis.json", "figures.md", "report.html", "report.pdf", "steer.json", "trajectory.csv"]
        assert files == sorted(documents + per_figure)
        assert not list((out / name).glob(".*.tmp"))


@pytest.fixture(scope="module")
def made_again(built):
    """The PPR's report.pdf made again from its written report.html by `render_pdf`, and the number of pages
    WeasyPrint laid out for it, counted as it renders (one rendering of the page for the two tests)."""
    import weasyprint

    laid_out = []
    render = weasyprint.HTML.render

    def counted(self, *args, **kwargs):
        document = render(self, *args, **kwargs)
        laid_out.append(len(document.pages))
        return document

    html = (built / "ppr" / "report.html").read_text(encoding="utf-8")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(weasyprint.HTML, "render", counted)
        pdf = render_pdf(html)
    [pages] = laid_out
    return pdf, pages


@pytest.mark.slow
@needs_pdf
def test_the_same_page_gives_a_byte_identical_pdf(built, made_again):
    """report.pdf made again from the written report.html. The page itself renders byte-identically
    (test_typeset), so do the figures and their files (test_figures); .ci/run regenerates every
    report in another process and compares."""
    pdf, _ = made_again
    assert pdf == (built / "ppr" / "report.pdf").read_bytes()


@pytest.mark.slow
@needs_pdf
def test_the_pdf_carries_no_date(built):
    out = built
    pdf = (out / "ppr" / "report.pdf").read_bytes()
    assert b"/CreationDate" not in pdf and b"/ModDate" not in pdf


def test_template_is_strict():
    template = _environment().get_template("report.html.j2")
    with pytest.raises(jinja2.UndefinedError):
        template.render(a={}, s=None)


@pytest.mark.slow
def test_html_is_self_contained(built):
    out = built
    for name in ("ppr", "prr"):
        html = (out / name / "report.html").read_text()
        assert "http://" not in html and "https://" not in html
        assert not re.search(r"""(src|href)\s*=\s*["'](?!#|data:)""", html), "only fragment and data: references"
        assert html.count("<svg") >= 8  # the sketch, Figs. 3-7, the maps and the animation, inline
        assert html.count('<figure class="animation"') == 1 and "<animate " in html
        assert "sha256" in html and "eectl 0.1.0" in html
        assert 'id="robust"' not in html and "Beyond the paper" not in html  # no study asked for: no Sect. 5


def _overview(page: str) -> str:
    """The summary table of Sect. 4, as HTML."""
    return re.search(r'<table class="repro overview">.*?</table>', page, re.S).group(0)


@pytest.mark.slow
def test_reproduction_lists_every_reference_entry(built):
    """The summary names every printed value (a run of reproduced ones shares a row); Appendix A holds each in full."""
    out = built
    reference = load_reference()
    pages = {name: (out / name / "report.html").read_text() for name in ("ppr", "prr")}
    for entry in reference["entry"] + [dict(e, robot="ppr") for e in reference["sect61"]]:
        page = pages[entry["robot"]]
        assert f"<code>{entry['id']}</code>" in _overview(page), entry["id"]
        assert f'id="a-{entry["id"]}"' in page, entry["id"]
        if not entry["reproduced"]:  # its own row, with its cause in one line
            assert f"cause: {escape(prose(entry['cause']))}</td>" in _overview(page), entry["id"]
    for entry in reference["partition"]:
        assert f'<th colspan="4">q_b = {entry["qb"]} · ' in pages[entry["robot"]]
    for robot in ("ppr", "prr"):  # one screen: a row per difference, one per run of reproduced values
        differ = [e for e in reference["entry"] if e["robot"] == robot and not e["reproduced"]]
        differ += [e for e in reference["sect61"] if robot == "ppr" and not e["reproduced"]]
        assert _overview(pages[robot]).count('<tbody class="differs">') == len(differ) > 0
        assert _overview(pages[robot]).count("<tbody") <= 20


@pytest.mark.slow
def test_reproduction_marks_agree_with_the_reference_file(built, tmp_path, monkeypatch):
    """Computed now, the reproduced marks are the file's, and eectl equals the independent derivation."""
    from eectl.reporting.reproduction import reproduction

    monkeypatch.setenv("EECTL_CACHE_DIR", str(tmp_path))
    for robot in ("ppr", "prr"):
        result = reproduction(robot, ROBOTS)
        for row in result["entries"] + result["sect61"]:
            assert row["reproduced"] == row["recorded_reproduced"], row["id"]
            assert row["agrees_with_reference"], row["id"]
            if not row["reproduced"]:
                assert row["note"], row["id"]
        assert all(row["agrees"] for row in result["partitions"])


@pytest.mark.slow
def test_a_robot_without_a_plan_still_gets_a_report(tmp_path):
    """q_b = q1 at q3 = 0 is singular for the PPR: steering fails (exit-1 kind), the report says why."""
    text = (ROBOTS / "ppr.toml").read_text().replace('name = "PPR"', 'name = "PPR_no_plan"')
    text = text.replace('passive = ["q2"]', 'passive = ["q1"]')
    robot = tmp_path / "no_plan.toml"
    robot.write_text(text)
    args = ["report", str(robot), "--robustness", "0.05", "--out", str(tmp_path / "out")]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    html = (tmp_path / "out" / "report.html").read_text()
    assert "no plan: " in html and "singular" in html
    assert "no Monte Carlo over parameter errors: its trials run the file&#39;s plan, and there is none" in html
    assert not (tmp_path / "out" / "robustness.json").exists()
    assert (tmp_path / "out" / "report.pdf").exists() == (pdf_engine_problem() is None)
    assert not (tmp_path / "out" / "steer.json").exists()
    assert "does not treat this robot" in html


def test_all_needs_a_folder(tmp_path):
    result = CliRunner().invoke(main, ["report", "--all", str(tmp_path / "nothing")])
    assert result.exit_code == 2 and "not a folder" in result.output


@pytest.mark.slow
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (apt-get install chromium)")
def test_chromium_screenshot_is_not_blank(built, tmp_path):
    from PIL import Image

    out = built
    png = tmp_path / "page.png"
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            f"--screenshot={png}",
            "--window-size=1200,1600",
            (out / "ppr" / "report.html").as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    grey = np.asarray(Image.open(png).convert("L"))
    assert grey.shape == (1600, 1200)
    assert np.mean(grey < 128) > 0.01, "the screenshot is (nearly) blank"
    colours = np.asarray(Image.open(png).convert("RGB")).reshape(-1, 3)
    assert len(np.unique(colours, axis=0)) > 50


@pytest.mark.slow
@needs_pdf
@pytest.mark.skipif(
    shutil.which("pdftoppm") is None, reason="pdftoppm is not installed (apt-get install poppler-utils)"
)
def test_pdf_pages_as_images(built, made_again, tmp_path):
    out = built
    _, expected = made_again
    subprocess.run(
        ["pdftoppm", "-png", "-r", "30", str(out / "ppr" / "report.pdf"), str(tmp_path / "page")],
        check=True,
        capture_output=True,
        timeout=120,
    )
    pages = sorted(tmp_path.glob("page-*.png"))
    assert len(pages) == expected and expected >= 5


def _small_page(code=True) -> str:
    """A page of the report's kinds of content: a formula (typeset), a matplotlib figure, code with <wbr>."""
    from eectl.reporting import figures
    from eectl.reporting.typeset import Typesetter

    formula = Typesetter(("dq3",)).expression("-dq3**2*cos(q3)/2 + 27777888889*sin(q3)/1000000000000", "c_3")
    fig, ((ax,),) = figures.new_figure(3.0, 2.0)
    ax.plot([0, 1, 2], [0, 1, 0], label="q3")
    ax.set_xlabel("time t [s]")
    css = (ROOT / "templates" / "report.css").read_text()
    expression = "(a1·l<wbr> - a4)·<wbr>sin(q3)/<wbr>" * 12
    return (
        f"<!DOCTYPE html><html><head><style>{css}</style></head><body><p>c(q) = {formula} where</p>"
        f"<figure>{_inline(figures.svg(fig, 'f'))}<figcaption>a figure</figcaption></figure>"
        + (f'<table class="record"><tr><td><code class="expr">{expression}</code></td></tr></table>' if code else "")
        + "</body></html>"
    )


def test_the_print_page_has_no_svg_or_wbr_element_and_keeps_each_svg_as_an_image():
    import base64

    page = _small_page()
    printed = print_page(page)
    body = page.partition("</style>")[2]
    assert body.count("<svg") == 2 and body.count("<wbr>") == 36
    assert "<svg" not in printed and "<wbr>" not in printed.partition("</style>")[2]
    assert printed.count("\u200b") == 36
    images = re.findall(r'<img src="data:image/svg\+xml;base64,([^"]+)"([^>]*)>', printed)
    assert len(images) == 2
    math = base64.b64decode(images[0][0]).decode()
    assert math.startswith('<svg xmlns="http://www.w3.org/2000/svg" class="math"')
    assert "<use " not in math and "<symbol" not in math and math.count('<path transform="matrix(') >= 20
    assert re.fullmatch(r' class="math" style="vertical-align: -[\d.]+px"', images[0][1])
    assert "svg.math" not in printed and "img.math { max-width: 100%" in printed  # the stylesheet reads img


def _pdf_of(page: str, fast: bool, folder: Path) -> tuple[np.ndarray, str]:
    """The first page of ``page``'s PDF, by render_pdf (``fast``) or by WeasyPrint from the page itself,
    as grey pixels at 80 dpi and as text (pdftotext -layout, zero-width spaces dropped)."""
    import weasyprint
    from PIL import Image

    pdf = folder / f"{'fast' if fast else 'page'}{len(page)}.pdf"
    pdf.write_bytes(render_pdf(page) if fast else weasyprint.HTML(string=page).write_pdf())
    subprocess.run(["pdftoppm", "-png", "-r", "80", "-singlefile", str(pdf), str(pdf.with_suffix(""))], check=True)
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], check=True, capture_output=True, text=True)
    return np.asarray(Image.open(pdf.with_suffix(".png")).convert("L")), text.stdout.replace("\u200b", "")


@needs_pdf
@needs_pdftotext
@pytest.mark.skipif(
    shutil.which("pdftoppm") is None, reason="pdftoppm is not installed (apt-get install poppler-utils)"
)
def test_the_print_page_draws_the_pdf_of_the_page_itself(tmp_path):
    """render_pdf lays out `print_page`: the formula and the figure are, pixel for pixel, what WeasyPrint
    draws from the page itself; code is broken into the same lines (shaped as one run, its glyphs may
    move by a fraction of a pixel)."""
    page = _small_page(code=False)
    fast, same = _pdf_of(page, True, tmp_path)[0], _pdf_of(page, False, tmp_path)[0]
    assert (fast < 128).sum() > 2000 and np.array_equal(fast, same)  # the formula and the figure are drawn
    page = _small_page()
    fast, same = _pdf_of(page, True, tmp_path)[1], _pdf_of(page, False, tmp_path)[1]
    lines = [line for line in fast.splitlines() if "sin(q3)/" in line]
    assert len(lines) >= 2 and all(line.rstrip().endswith("/") for line in lines) and fast == same


# --- report --all: one robot's failure is its own (issue 9) -------------------------------------


def test_all_reports_the_good_robots_and_names_the_bad_one(tmp_path):
    folder = tmp_path / "robots"
    folder.mkdir()
    text = (ROOT / "tests" / "data" / "robots" / "ppp_horizontal.toml").read_text()  # a short report
    (folder / "good.toml").write_text(text.replace('name = "ppp_horizontal"', 'name = "good"'))
    shutil.copy(ROOT / "tests" / "data" / "bad" / "negative_mass.toml", folder / "broken.toml")
    result = CliRunner().invoke(main, ["report", "--all", str(folder), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    errors = [x for x in result.stderr.splitlines() if x.startswith("eectl: error: ")]
    assert len(errors) == 1 and "broken.toml" in errors[0] and "joints[1].link.mass" in errors[0]
    assert (tmp_path / "out" / "good" / "report.html").exists()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["good"]


def test_all_refuses_two_robots_that_would_share_a_folder(tmp_path):
    folder = tmp_path / "robots"
    folder.mkdir()
    shutil.copy(ROBOTS / "ppr.toml", folder / "a.toml")
    (folder / "b.toml").write_text((ROBOTS / "ppr.toml").read_text().replace('name = "PPR"', 'name = "ppr"'))
    result = CliRunner().invoke(main, ["report", "--all", str(folder), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    [line] = result.stderr.strip().splitlines()
    assert "a.toml" in line and "b.toml" in line and "share one folder" in line
    assert not (tmp_path / "out").exists()


def test_a_paper_file_name_with_another_robot_gets_no_reproduction(tmp_path):
    """A ppr.toml whose coordinates are not the paper's q1, q2, q3: the section says so, nothing crashes."""
    from eectl.reporting.reproduction import paper_robot, reproduction

    for name in ("ppr.toml", "ppr_explicit.toml", "ppr_sect61_variant.toml"):
        shutil.copy(ROBOTS / name, tmp_path / name)
    text = (ROBOTS / "ppr.toml").read_text()
    for old, new in (('"q1"', '"x"'), ('"q2"', '"y"'), ('"q3"', '"theta"'), ('passive = ["y"]', 'passive = ["y"]')):
        text = text.replace(old, new)
    (tmp_path / "ppr.toml").write_text(text)
    assert paper_robot(tmp_path / "ppr.toml") == "ppr" and paper_robot(tmp_path / "my_arm.toml") is None
    result = reproduction("ppr", tmp_path, use_cache=False)
    assert result["missing"] == [] and "ppr.toml is not the paper's PPR" in result["mismatch"]


# --- the page in print: no number broken, no header split or overlapped (issue 14, parts 5 and 8) -----

_WORD = re.compile(r'<word xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">(.*?)</word>')
_NUMBER = re.compile(r"-?\d+(\.\d+)?(e[-+]\d+)?")


def _pdf_words(pdf: Path) -> list[list[tuple]]:
    """The words of each page, as (x0, y0, x1, y1, text), by ``pdftotext -bbox-layout``."""
    xml = subprocess.run(["pdftotext", "-bbox-layout", str(pdf), "-"], check=True, capture_output=True, text=True)
    return [
        [(float(a), float(b), float(c), float(d), html_text.unescape(w)) for a, b, c, d, w in _WORD.findall(page)]
        for page in xml.stdout.split("<page ")[1:]
    ]


@pytest.mark.slow
@needs_pdf
@needs_pdftotext
def test_no_table_cell_of_the_reproduction_breaks_a_number(built):
    """Each number of the summary and of the Sect. 6.1 table is one word on one line of the PDF
    (a number wrapped mid-digit, "-0.65891 83348", would be two words)."""
    out = built
    page = (out / "ppr" / "report.html").read_text()
    tables = re.findall(r'<table class="repro (?:overview|sect61)">.*?</table>', page, re.S)
    cells = [c for table in tables for c in re.findall(r'<td class="(?:num|value)">([^<]*)</td>', table)]
    numbers = [c for c in cells if _NUMBER.fullmatch(c)]
    assert len(numbers) >= 20 and "-0.6589183348" in numbers
    words = [w[4] for words in _pdf_words(out / "ppr" / "report.pdf") for w in words]
    for number in set(numbers):
        assert words.count(number) >= numbers.count(number), number


HEADERS = {
    "overview": "sect., eq. printed value printed eectl now reproduced",
    "sect61": "value printed ± ppr.toml ✓ variant ✓ cause",
    "partitions": "field reference derivation eectl now agree",
}


@pytest.mark.slow
@needs_pdf
@needs_pdftotext
@pytest.mark.parametrize("table", sorted(HEADERS))
def test_no_header_of_the_reproduction_tables_is_split_or_overlapped(built, table):
    """The header row of each table is found on one baseline, word after word, with no two words overlapping
    (the old "repr." and "variant" were drawn over each other)."""
    out = built
    expected = HEADERS[table].split()
    rows = []
    for words in _pdf_words(out / "ppr" / "report.pdf"):
        for first in (w for w in words if w[4] == expected[0]):
            row = sorted(w for w in words if abs(w[1] - first[1]) < 1 and w[0] >= first[0])[: len(expected)]
            if [w[4] for w in row] == expected:
                rows.append(row)
    assert rows, f"the header of the {table} table is not on one line: {HEADERS[table]}"
    for row in rows:
        assert all(a[2] <= b[0] for a, b in zip(row, row[1:])), row


# --- without the PDF engine's system libraries (issue 14, part 6) --------------------------------


class _NoPango(importlib.abc.MetaPathFinder):
    """``import weasyprint`` fails as it does when libpango-1.0 is missing (cffi's OSError)."""

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "weasyprint":
            raise OSError("cannot load library 'libpango-1.0-0': libpango-1.0-0: cannot open shared object file")
        return None


@pytest.mark.slow
def test_without_pango_the_html_is_written_and_the_pdf_skipped_in_one_line(built, cache, tmp_path, monkeypatch):
    out = built
    monkeypatch.setenv("EECTL_CACHE_DIR", str(cache))
    for name in [m for m in sys.modules if m.split(".")[0] == "weasyprint"]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setattr(sys, "meta_path", [_NoPango(), *sys.meta_path])
    folder = tmp_path / "ppr"
    folder.mkdir()
    (folder / "report.pdf").write_bytes(b"%PDF of an earlier run")  # would not match the new HTML
    result = CliRunner().invoke(main, ["report", str(ROBOTS / "ppr.toml"), "--out", str(folder)])
    assert result.exit_code == 0, result.output
    written = sorted(p.name for p in folder.iterdir() if p.suffix not in (".svg", ".pdf"))
    assert written == ["analysis.json", "figures.md", "report.html", "steer.json", "trajectory.csv"]
    assert "report.pdf" not in {p.name for p in folder.iterdir()} and (folder / "fig3.pdf").exists()
    assert (folder / "report.html").read_bytes() == (out / "ppr" / "report.html").read_bytes()
    assert result.stdout.strip() == str(folder / "report.html")
    [warning] = [line for line in result.stderr.splitlines() if "warning" in line]
    assert warning.startswith("eectl: warning: report.pdf skipped: WeasyPrint cannot load")
    assert "libpango-1.0-0 libpangoft2-1.0-0" in warning and "install pango" in warning
    assert all(line.startswith("eectl: ") for line in result.stderr.splitlines()), result.stderr


def test_the_plan_table_states_the_bounds_and_cycle_times_the_plan_used():
    """The report's plan table reads phase 1's bounds and the cycles' T2 = 4 delta from the plan,
    not from the options: the planner may take a slower phase 1 (the general form; near the
    singular set) and, in the general form, shorter cycles than --cycle-time."""
    env = _environment()
    doc = {
        "options": {"phase1_gain": [1.0, 1.0], "cycle_time_used": 8.0},
        "segments": [
            {"t0": 0.0, "t1": 4.0, "u": [0.0625, -0.0625], "phase": 1},
            {"t0": 4.0, "t1": 8.0, "u": [-0.0625, 0.03], "phase": 1},
            {"t0": 8.0, "t1": 8.5, "u": [1.0, 0.0], "phase": 2},
        ],
    }
    assert env.filters["phase1_bounds"](doc) == [0.0625, 0.0625]
    assert env.filters["phase1_bounds"]({**doc, "segments": doc["segments"][2:]}) == [1.0, 1.0]
    cycles = [{"duration": 4.0}, {"duration": 3.5, "skew": 0.5}, {"duration": 8.0}]
    assert env.filters["periods"](cycles) == [4.0, 8.0]
