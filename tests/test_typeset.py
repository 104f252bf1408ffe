"""eectl.reporting.typeset and the report's sections 1-3: typeset math as self-contained SVG, numbers as a reader
wants them (noise as 0, the file's decimals), the table of the links with units, the paper's notation."""

import json
import re
from pathlib import Path

import pytest
import sympy

from eectl.reporting import typeset
from eectl.reporting.render import _robot_table, links, prose, render_html
from eectl.reporting.typeset import COLUMN, FOLD, TOLERANCE, Typesetter, number, numbers, readable, to_latex
from eectl.store.results import Analysis, SteerResult

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
REPORTS = ROOT / "reports"  # the shipped reports' documents: rendered again, nothing recomputed


def _page(name: str) -> str:
    """Sections 1-3 of the report of ``robots/<name>.toml`` from its shipped analysis and plan."""
    folder = REPORTS / name
    analysis = Analysis.from_document(json.loads((folder / "analysis.json").read_text()))
    steer = SteerResult.from_document(
        json.loads((folder / "steer.json").read_text()), (folder / "trajectory.csv").read_text()
    )
    robot_bytes = (ROBOTS / f"{name}.toml").read_bytes()
    units = {x: ("rad" if x == "q3" or (name == "prr" and x == "q2") else "m") for x in analysis.coordinates}
    data = {"units": units, "maps": {}, "arm": None, "unit_xy": "m"}
    return render_html(analysis, steer, data, None, None, robot_bytes, f"{name}.toml")


@pytest.fixture(scope="module")
def pages():
    return {name: _page(name) for name in ("ppr", "prr")}


def _widths(svg: str) -> list[float]:
    return [float(w) for w in re.findall(r'<svg class="math"[^>]* width="([\d.]+)"', svg)]


def test_the_inertia_matrix_is_an_svg_of_glyph_paths_in_brackets():
    B = json.loads((REPORTS / "ppr" / "analysis.json").read_text())["B"]["str"]
    svg = Typesetter(("dq1", "dq2", "dq3")).matrix(B, "B(q)")
    assert svg.startswith('<svg class="math"') and svg.count("<svg") == 1
    assert "<text" not in svg and "font-family" not in svg  # every glyph is a path: no font needed
    assert svg.count("<symbol") > 10 and "<path" in svg
    ids = re.findall(r'id="([^"]+)"', svg)
    hrefs = set(re.findall(r'href="#([^"]+)"', svg))
    assert len(ids) == len(set(ids)) and hrefs <= set(ids)  # self-contained: every glyph used is defined
    # the brackets: two vertical strokes with serifs at the top and bottom, [ and ]
    bracket = re.search(r'<path d="M([\d.]+) ([-\d.]+)H([\d.]+)V([-\d.]+)H([\d.]+)M', svg)
    assert bracket and float(bracket[1]) > float(bracket[3]) and bracket[1] == bracket[5]
    assert r"\sin(q_3)" in svg and r"\frac{4}{3}" in svg  # the label (aria) reads as the drawing


def test_decimals_of_the_file_are_decimals_and_small_fractions_stay():
    assert to_latex("83333*q3/1000000") == r"0.083333 q_3"
    latex = to_latex("27777888889*sin(q3)/1000000000000 + 4/3 + cos(q3)/2")
    assert "0.027777888889" in latex and "1000000000000" not in latex
    assert r"\frac{4}{3}" in latex and r"\frac{1}{2} \cos(q_3)" in latex
    assert to_latex("-dq3**2*cos(q3)", {"dq3"}) == r"- \dot{q}_3^2 \cos(q_3)"
    assert typeset.decimal(1, 3, smallest=1) is None and typeset.decimal(1, 20) == "0.05"


def test_an_inertia_written_0_083333_reads_as_written_in_the_typeset_B(tmp_path):
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    text = (ROBOTS / "ppr.toml").read_text().replace('inertia = "1.0*l**2/12"', "inertia = 0.083333")
    (tmp_path / "user.toml").write_text(text)
    B = derive(load_robot(tmp_path / "user.toml")).B
    assert B[2, 2] == sympy.Rational(1083333, 1000000)  # exact: 1 * (l/2)^2 + 0.083333
    svg = Typesetter().matrix([[str(x) for x in B.row(i)] for i in range(3)], "B(q)")
    assert "1.083333" in svg and "1083333" not in svg  # in the label too: the drawing itself is paths
    assert to_latex(str(B[2, 2])) == "1.083333"


def test_noise_below_the_stated_tolerance_is_zero_on_both_sides_of_it():
    assert TOLERANCE == 1e-12
    assert number(4.441e-16) == "0" and number(-7.236e-16) == "0" and number(5.579e-15) == "0"
    assert number(0.99e-12) == "0"
    assert number(1.01e-12, 3) == "1.01×10⁻¹²"
    assert number(5e-10, scale=1e3) == "0" and number(5e-10, scale=1e2) == "5×10⁻¹⁰"
    assert numbers([0.0, 4.441e-16, 0.5]) == ["0", "0", "0.5"]
    assert numbers([-1.0, -7.236e-16, 3e-13, 0.9762]) == ["-1", "0", "0", "0.9762"]
    assert numbers([1e-13, 2e-13]) == ["0", "0"]  # a vector of noise alone is noise: scale max(1, |x|)


def test_a_long_expression_is_folded_with_its_size_and_no_svg_is_wider_than_the_column():
    expression = " + ".join(f"{k}*cos({k}*q2 + q3)" for k in range(1, 60))
    assert len(to_latex(expression)) > FOLD
    html = Typesetter().expression(expression, r"\det\,\Psi")
    assert html.startswith('<details class="long">')
    assert f"an expression of {len(expression):,} characters".replace(",", " ") in html
    assert len(_widths(html)) == 2 and max(_widths(html)) <= COLUMN  # the name in the summary, the lines
    fraction = "(" + expression + ")/(3*cos(q2) + 2*cos(q2 - q3) + 5)"
    assert max(_widths(Typesetter().expression(fraction))) <= COLUMN  # N/D, N split over lines


def test_notation_in_prose_and_the_star_of_prose_kept():
    assert readable("3*sin(q3)**2") == "3·sin(q3)²"
    assert readable("U2* = 0.31 (U2*)") == "U2* = 0.31 (U2*)"
    assert prose("U2* marked") == "U₂* marked"
    assert (
        prose("Caplygin: f~ = 0, c'' in the range of J^T, det Psi = -psi_12^2")
        == ("Čaplygin: f̃ = 0, c″ in the range of Jᵀ, det Ψ = -ψ₁₂² ").strip()
    )


def test_prose_writes_the_conditions_effects_in_the_papers_notation():
    """The effects of the parameter conditions name psi_jk, psi~_jj and df~(q, 0)/dq
    (eectl/analysis/conditions.py): each as the rest of the report writes them."""
    assert prose("(with a k where psi_jk is not 0)") == "(with a k where ψⱼₖ is not 0)"
    assert prose("psi~_11 = 0 and the psi~_jk span") == "ψ̃₁₁ = 0 and the ψ̃ⱼₖ span"
    assert prose("rank df~(q, 0)/dq < n - m") == "rank ∂f̃(q, 0)/∂q < n - m"
    assert prose("psi_2 and psi_123 and psi (27)") == "psi_2 and psi_123 and ψ (27)"


def test_the_links_tables_give_units_and_values_as_written():
    parameters = json.loads((REPORTS / "prr" / "analysis.json").read_text())["parameters"]
    prr = links(_robot_table((ROBOTS / "prr.toml").read_bytes(), "prr.toml"), parameters)
    q2 = prr["rows"][1]
    assert (q2["length"]["text"], q2["inertia"]["text"], q2["com"]["text"]) == ("l2", "I2", "d2")
    assert q2["com"]["value"] == "0.5" and q2["range"] == "[-pi, pi] rad" and prr["rows"][0]["range"] == "[-1, 1] m"
    uses = {p["name"]: p["uses"] for p in prr["parameters"]}
    assert uses["l2"] == ["length of link 2 [m]"] and uses["I2"] == ["central inertia of link 2 [kg·m²]"]
    ppr = links(_robot_table((ROBOTS / "ppr.toml").read_bytes(), "ppr.toml"), {"l": "2"})
    q3 = ppr["rows"][2]
    assert q3["inertia"] == {"text": "1.0*l**2/12", "value": "1/3 ≈ 0.333333", "default": False}
    assert ppr["rows"][1]["axis"]["text"] == "1.5707963267948966"  # the float as the file wrote it
    assert links(_robot_table((ROBOTS / "ppr_explicit.toml").read_bytes(), "ppr_explicit.toml"), {}) is None


def test_the_page_has_units_the_paper_notation_and_typeset_math(pages):
    for name, html in pages.items():
        links_table = html[html.index('<table class="data links">') :]
        links_table = links_table[: links_table.index("</table>")]
        for unit in ("[rad]", "[m]", "[kg]", "[kg·m²]"):
            assert unit in links_table, (name, unit)
        assert "U2·" not in html and "Caplygin" not in html.replace("caplygin", "")
        assert "27777888889" not in html and "f~" not in html and "J^T" not in html
        section = html[html.index('<section id="model">') : html.index('<section id="reproduction">')]
        assert "<code>" + "-sin(q3)" not in section and 'class="matrix"' not in section  # no monospace matrices
        assert max(_widths(section)) <= COLUMN
        assert "t₀ [s]" in section and "/s²]" in section  # the plan's tables have units
    assert "Čaplygin (16)–(17)" in pages["ppr"] and "Čaplygin form" in pages["ppr"]  # the form's name, in prose too
    assert "length of link 2 [m]" in pages["prr"] and "central inertia of link 2 [kg·m²]" in pages["prr"]


def test_the_page_renders_byte_identically(pages):
    typeset.draw.cache_clear()
    assert _page("ppr") == pages["ppr"]


def test_an_expression_too_long_to_read_is_named_by_its_size_and_not_drawn():
    """Past UNTYPESET characters (a measured chain's f~) no SVG is made: the page names the size."""
    from eectl.reporting.typeset import UNTYPESET

    expression = " + ".join(f"{k}*cos({k}*q2 + q3 - 1234/1000)" for k in range(1, 140))
    assert len(expression) > UNTYPESET
    html = Typesetter().expression(expression, r"\tilde f_1")
    assert "<svg" in html.split("—")[0] and "<svg" not in html.split("—")[1]  # the name only
    size = f"{len(expression):,}".replace(",", " ")
    assert f"an expression of {size} characters, not typeset" in html


def test_a_folded_expression_of_measured_numbers_is_not_drawn_but_one_of_short_numbers_is():
    """Past FOLD characters, measured rationals (13 digits and more) are not typeset; 1/2, 3/5 are."""
    measured = " + ".join(f"{1234567890123 + k}*cos({k}*q2 + q3)/1000000000000" for k in range(1, 12))
    short = " + ".join(f"{k}*cos({k}*q2 + q3)/{k + 1}" for k in range(1, 30))
    assert len(measured) > FOLD and len(short) > FOLD
    assert "not typeset" in Typesetter().expression(measured)
    drawn = Typesetter().expression(short)
    assert drawn.startswith('<details class="long">') and "not typeset" not in drawn


def test_measured_numbers_are_typeset_to_four_digits_and_said_to_be():
    """A rational of 13 digits or more (a measured chain's products) is typeset to
    MEASURED_DIGITS significant digits, the typesetter remembers it for the report's note, and a
    G~ factor too long to typeset is named by its size as an expression is."""
    t = typeset.Typesetter()
    assert not t.rounded
    svg = t.expression("1091897807191129*sin(q2)/2000000000000 + q3/3")
    assert "545.9" in svg  # 1091897807191129 / 2e12 = 545.9489... and "1091897807191129" not in svg and t.rounded
    exact = typeset.Typesetter()
    assert "0.027777888889" in exact.expression("27777888889*sin(q3)/1000000000000")  # 11 digits: exact
    assert not exact.rounded
    long = " + ".join(f"1091897807191129*sin({k}*q2)/2000000000000" for k in range(1, 12))
    assert "not typeset" in typeset.Typesetter().product("3/7", long, r"\tilde{g}_1")


def test_a_fraction_whose_numerator_is_a_parenthesized_factor_keeps_its_braces():
    """\\frac{\\left(2 q_2 + 1\\right) ...}{...} is not a function call: it was flattened to \\frac(...,
    which ziamath refused (an RPRR's G~, 'ExtraLeftOrMissingRightError')."""
    latex = to_latex("900*(2*q2 + 1)*sin(q3)/(200*q2 + 3*(600*q2**2 + 400*q2 + 123)*cos(q3) + 100)")
    assert latex.startswith(r"\frac{\left(1800 q_2 + 900\right) \sin(q_3)}{")
    assert latex.count(r"\left(") == latex.count(r"\right)")
    assert typeset.draw(latex).width > 0
    root = to_latex("sqrt((q2 + 1)*q3)")
    assert root.count(r"\left(") == root.count(r"\right)") and typeset.draw(root).width > 0
    assert to_latex("sin(q2 + q3)**2") == r"\sin^2(q_2 + q_3)"


# --- the formulas' drawings in eectl's cache (issue 35, item 1) -----------------------------------


def _math_entries(cache: Path) -> list[Path]:
    return sorted(cache.glob("v*/*/math-*.json"))


@pytest.fixture
def fresh_drawings():
    """`typeset.draw` without the drawings this process kept, before and after the test."""
    typeset.draw.cache_clear()
    yield
    typeset.draw.cache_clear()


def test_a_formula_drawn_in_one_process_is_read_back_by_the_next(tmp_path, monkeypatch, fresh_drawings):
    latex = r"\frac{3}{2} \sin(q_3) + \dot{q}_2^2"
    first = typeset.draw(latex)
    [entry] = _math_entries(tmp_path / "cache")
    typeset.draw.cache_clear()  # as a new process finds it: only the cache entry

    def no_ziamath(latex):
        raise AssertionError("drawn again")

    monkeypatch.setattr(typeset, "_draw", no_ziamath)
    again = typeset.draw(latex)
    assert again == first and again.width > 20 and len(again.symbols) >= 8
    page = Typesetter().math(latex)  # composed from the entry as from the drawing: the same SVG
    monkeypatch.undo()
    typeset.draw.cache_clear()
    assert Typesetter(use_cache=False).math(latex) == page
    assert json.loads(entry.read_text())["value"]["width"] == first.width


def test_a_planted_drawing_is_a_miss_and_no_cache_draws_anew(tmp_path, fresh_drawings):
    latex = r"q_1 + q_2"
    true = typeset.draw(latex)
    [entry] = _math_entries(tmp_path / "cache")
    stored = json.loads(entry.read_text())
    for body in (
        true.body + "<script>alert(1)</script>",  # an element ziamath never writes
        true.body.replace("<use ", '<use onload="alert(1)" ', 1),  # an event handler
        true.body.replace('href="#', 'href="http://example.org/x.svg#', 1),  # a URL
    ):
        entry.write_text(json.dumps({**stored, "value": {**stored["value"], "body": body}}))
        typeset.draw.cache_clear()
        assert typeset.draw(latex) == true  # the entry failed its schema: drawn anew
    planted = {**stored["value"], "width": 123.0}  # of the right form, but not ziamath's drawing
    entry.write_text(json.dumps({**stored, "value": planted}))
    typeset.draw.cache_clear()
    assert typeset.draw(latex).width == 123.0  # read back: the entry is what counts
    assert typeset.draw(latex, use_cache=False) == true  # --no-cache does not read it ...
    assert json.loads(entry.read_text())["value"]["width"] == true.width  # ... and refreshes it


def test_glyph_paths_put_each_glyph_where_its_use_drew_it():
    svg = Typesetter().expression("a1*sin(q3)**2 + 3*q2/2", "y")
    uses = re.findall(r'<use href="#([^"]+)" x="([^"]+)" y="([^"]+)" width="([^"]+)" height="([^"]+)"', svg)
    boxes = dict(re.findall(r'<symbol id="([^"]+)" viewBox="([^"]+)"', svg))
    outlines = dict(re.findall(r'<symbol id="([^"]+)"[^>]*><path d="([^"]*)"', svg))
    printed = typeset.glyph_paths(svg)
    assert "<use" not in printed and "<symbol" not in printed
    assert printed.startswith(svg[: svg.index(">")])  # the same box and label
    placed = re.findall(r'<path transform="matrix\(([^)]*)\)" d="([^"]*)" fill="black"/>', printed)
    drawn = [u for u in uses if u[0] in outlines]  # a space has no outline
    assert len(placed) == len(drawn) >= 10
    for (ident, x, y, width, height), (matrix, d) in zip(drawn, placed):
        # the symbol's viewBox in the use's box, as SVG draws a <use> of a <symbol>: scaled to
        # fit (the smaller of the two ratios) and centred (xMidYMid meet)
        vx, vy, vw, vh = map(float, boxes[ident].split())
        x, y, width, height = map(float, (x, y, width, height))
        s, _, _, s2, dx, dy = map(float, matrix.split())
        assert d == outlines[ident] and s == s2 == pytest.approx(min(width / vw, height / vh), rel=1e-5)
        centre = (dx + s * (vx + vw / 2), dy + s * (vy + vh / 2))
        assert centre == pytest.approx((x + width / 2, y + height / 2), abs=1e-4)
    # markup of another form (a glyph used but not defined here) is left as it is
    other = svg.replace(f'href="#{uses[0][0]}"', 'href="#elsewhere"', 1)
    assert typeset.glyph_paths(other) == other
