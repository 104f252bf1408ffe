"""`eectl report` (`eectl.reporting.render`): a short technical note on one robot, as self-contained HTML and as PDF.

jinja2 enters eectl here (autoescape, StrictUndefined), WeasyPrint too.  The
page only renders: the `Analysis` and `SteerResult` of the pipeline (from the cache when
possible), the numbers of `eectl.reporting.maps` (controllability maps, arm frames) and the Reproduction
section of `eectl.reporting.reproduction`.  Figures are inline SVG; nothing refers to the network.

Determinism: no dates, no timings, no absolute paths enter the page; the PDF
gets no creation or modification date (WeasyPrint writes them only when the
HTML has ``dcterms.created`` / ``dcterms.modified`` meta tags) and a fixed
file identifier, the sha256 of the HTML.  The same inputs give byte-identical
``report.html`` and ``report.pdf``.
"""

from __future__ import annotations

import base64
import hashlib
import logging
import os
import re
import tomllib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from importlib.metadata import version
from itertools import groupby
from pathlib import Path

import jinja2
import sympy
from markupsafe import Markup, escape

from eectl.defaults import GRID, TIP_FORCE
from eectl.errors import BadInputError, ComputationError, EectlError, OptionError
from eectl.limits import deadline
from eectl.model.expressions import parse_expression
from eectl.model.robot import read_toml
from eectl.model.urdf import urdf_table
from eectl.pipeline import cached_analysis, cached_steer
from eectl.reporting import conditions_section, terminal, typeset
from eectl.reporting.figure_set import figure_files, figures, replan_of
from eectl.reporting.maps import cached_figure_data
from eectl.reporting.reproduction import load_reference, paper_robot, reference_path, reproduction
from eectl.store.files import Outputs, dumps_json, read_robot_bytes
from eectl.store.results import Analysis, SteerResult, cycle_delta, phase1_bounds
from eectl.store.study_results import RobustnessResult, SweepResult
from eectl.studies.cached import cached_robustness, cached_sweep
from eectl.studies.robustness import check as check_robustness
from eectl.studies.sweep import check as check_sweep
from eectl.version import __version__

#: The folder of the jinja2 template and its stylesheet.
#: The report's templates: inside the package when installed from a wheel (pyproject.toml maps
#: templates/ to eectl/templates), at the top of the repository in a checkout or an editable install.
_PACKAGE = Path(__file__).resolve().parent.parent  # eectl/, above reporting/
TEMPLATES = next(
    (p for p in (_PACKAGE / "templates", _PACKAGE.parent / "templates") if (p / "report.html.j2").is_file()),
    _PACKAGE / "templates",
)


@dataclass(frozen=True)
class Report:
    """The files of one report, as bytes, by name (report.html, report.pdf, analysis.json, ...)."""

    robot: str
    files: dict
    plan_error: str | None
    pdf_skipped: str | None = None  # why report.pdf is not among the files (the PDF engine cannot load)
    replan_missed: str | None = None  # why the re-planned run on the plant stopped short of its tolerance


@dataclass(frozen=True)
class Studies:
    """What a report carries beyond the paper (issue 15), each a cached step shared with
    `eectl steer` / `robustness` / `sweep`: the plan run on ``plant`` (open loop, and re-planned
    with ``replan``); ``trials`` plants with every link parameter times U[1 - ``perturb``,
    1 + ``perturb``], open loop and re-planned; a sweep of [parameters] ((name, lo, hi, N), ...),
    each point also analysed exactly with ``sweep_exact``."""

    plant: Path | None = None
    replan: bool = False
    perturb: float | None = None
    trials: int = 20
    sweep: tuple = ()
    sweep_exact: bool = False
    conditions: bool = False  # the section "What changes the structure" (issue 36), for files with [parameters]

    def __post_init__(self):
        if self.replan and self.plant is None:
            raise OptionError("replan", "needs a plant to run on (give {plant})")
        if self.sweep_exact and not self.sweep:
            raise OptionError("sweep_exact", "needs points to analyse (give {sweep})")
        if self.perturb is not None:  # bad values refused before anything is computed
            check_robustness(self.perturb, self.trials, "robustness")
        if self.sweep:
            check_sweep(self.sweep, "sweep")


def build_report(path, *, use_cache=True, progress=lambda message, done=None: None, studies=Studies()) -> Report:
    """Analyse and steer ``path`` (cached), then render report.html and report.pdf.

    A robot whose steering fails (an error of exit status 1, or a file without
    a goal) still gets a report, with the reason in its plan section.  Without
    WeasyPrint's system libraries the files are all but report.pdf, and
    ``pdf_skipped`` says why in one line (`pdf_engine_problem`).  ``studies``
    add Sect. 5 of the report and their own files (robustness.json, sweep.json).
    """
    path = Path(path)
    conditions = studies.conditions and conditions_section.asks_conditions(path)
    analysis = cached_analysis(
        path, grid=GRID, passive=None, symbolic=False, conditions=conditions, use_cache=use_cache, progress=progress
    )
    try:
        on_plant = {"plant": studies.plant, "replan": studies.replan}
        steer, plan_error = cached_steer(path, use_cache=use_cache, progress=progress, **on_plant), None
    except EectlError as error:
        if isinstance(error, BadInputError) and not (isinstance(error, OptionError) and error.option == "goal"):
            raise  # a robot file without a goal still gets a report
        steer, plan_error = None, str(error)
    robust = swept = None
    if studies.perturb is not None and steer is not None:  # the trials run the file's plan
        robust = cached_robustness(
            path, perturb=studies.perturb, trials=studies.trials, replan=True, use_cache=use_cache, progress=progress
        )
    if studies.sweep:
        swept = cached_sweep(path, studies.sweep, exact=studies.sweep_exact, use_cache=use_cache, progress=progress)
    progress("drawing the figures")
    data = cached_figure_data(path, analysis, steer, use_cache)

    paper = paper_robot(path)
    if paper:
        progress("reproduction of the paper's printed values")
    repro = reproduction(paper, path.parent, use_cache=use_cache) if paper else None
    skipped = ("no Monte Carlo over parameter errors: its trials run the file's plan, and there is none",)
    skipped = skipped if studies.perturb is not None and steer is None else ()
    beyond = Beyond(studies.plant.name if studies.plant else None, robust, swept, skipped)
    changes = conditions_section.section(path, analysis, use_cache, progress) if studies.conditions else None
    plots = figures(analysis, steer, data, repro, beyond) | (conditions_section.plots(changes) if changes else {})
    robot_bytes = read_robot_bytes(path)
    html = render_html(
        analysis, steer, data, repro, plan_error, robot_bytes, path.name, plots, beyond, changes, use_cache
    )
    files = {"analysis.json": dumps_json(analysis.to_document()).encode(), "report.html": html.encode()}
    if steer is not None:
        files["steer.json"] = dumps_json(steer.to_document()).encode()
        files["trajectory.csv"] = steer.trajectory_csv.encode()
    for name, study in (("robustness.json", robust), ("sweep.json", swept)):
        if study is not None:
            files[name] = dumps_json(study.to_document()).encode()
    files.update(figure_files(analysis.robot, plots))
    skipped = pdf_engine_problem()
    if skipped is None:
        progress("rendering the PDF")
        files["report.pdf"] = render_pdf(html)
    return Report(analysis.robot, files, plan_error, skipped, _missed(steer))


#: The figures of a report with a fixed name (`figures`), beside ``map26_<q_b>``, ``detpsi_<q_b>`` and
#: ``conditions_<parameters>`` (`conditions_section`).
FIGURE_NAMES = ("sketch", "phase1", "whole", "fig3", "fig4", "fig5", "fig6", "fig7", "replan", "robustness", "sweep")

#: Every file a report may write into its folder (`write_report`), checked before any computation.
REPORT_FILES = Outputs(
    (
        "analysis.json",
        "steer.json",
        "trajectory.csv",
        "robustness.json",
        "sweep.json",
        *(f"{name}.{kind}" for name in FIGURE_NAMES for kind in ("svg", "pdf")),
        "figures.md",
        "report.html",
        "report.pdf",
    ),
    patterns=tuple(f"{name}_*.{kind}" for name in ("map26", "detpsi", "conditions") for kind in ("svg", "pdf")),
)


def write_report(folder, report: Report) -> None:
    """Write the files of ``report`` into ``folder`` as one set (`eectl.store.files.Outputs.write`).
    Without its PDF (`pdf_skipped`), the set removes the report.pdf of an earlier run, which
    would not match the page."""
    REPORT_FILES.write(folder, report.files, remove=("report.pdf",) if report.pdf_skipped else ())


def _missed(steer: SteerResult | None) -> str | None:
    replan = replan_of(steer)
    if not replan or replan.reached:
        return None
    return f"re-planning stopped before the tolerance {replan.tolerance:g}: {replan.stopped}"


@dataclass(frozen=True)
class Beyond:
    """Sect. 5 of the report: the plant's file name (its run is the plan's ``execution``), the
    robustness and sweep studies, each None when not asked for, and the studies
    asked for that could not run."""

    plant: str | None = None
    robustness: RobustnessResult | None = None
    sweep: SweepResult | None = None
    skipped: tuple[str, ...] = ()  # a study asked for that could not run, and why

    def __bool__(self):
        return bool(self.skipped) or any(x is not None for x in (self.plant, self.robustness, self.sweep))


def build_reports(
    paths,
    *,
    use_cache=True,
    progress=lambda message, done=None: None,
    workers=None,
    time_limit=None,
    studies=Studies(),
):
    """`build_report` for several robot files, in up to ``workers`` processes (default: 2 or the CPU count).

    Yields ``(path, Report or EectlError)`` in the order of ``paths``: a robot
    that fails (bad input, a failed computation, ``time_limit`` seconds spent
    on it) gives its error and the others go on.  With the cache on, the
    reproductions of the paper's robots are computed first (one process each):
    that also fills the cache with the analyses and plans of the robot files
    they use, which the reports then share.
    """
    paths = [Path(p) for p in paths]
    workers = workers or min(2, os.cpu_count() or 1)
    every = f"the {len(paths)} reports"
    progress(every, 0.0)
    if workers <= 1 or len(paths) <= 1:
        for number, path in enumerate(paths, 1):
            yield path, _build_one(path, use_cache, progress, time_limit, studies)
            progress(every, number / len(paths))
        return
    with ProcessPoolExecutor(workers) as pool:
        if use_cache:
            papers = sorted({(paper, p.parent) for p in paths if (paper := paper_robot(p))})
            if papers:
                names = " and ".join(paper.upper() for paper, _ in papers)
                progress(f"the values the paper prints for the {names}, first (the reports share them)")
            list(pool.map(_warm_reproduction, papers, [time_limit] * len(papers)))
        futures = [pool.submit(_build_one, path, use_cache, progress, time_limit, studies) for path in paths]
        for number, (path, future) in enumerate(zip(paths, futures), 1):
            yield path, future.result()
            progress(every, number / len(paths))


def _build_one(path, use_cache, progress, time_limit, studies):
    """`build_report` under a deadline; its error, if any, is returned (it crosses processes).
    Every progress line names the robot file, ``[ppr] drawing the figures``: two workers interleave."""
    step = ["starting"]

    def track(message, done=None):
        if done is None:
            step[0] = message
        progress(f"[{path.stem}] {message}", done)

    try:
        with deadline(time_limit, lambda: f"{step[0]} ({path.name})"):
            return build_report(path, use_cache=use_cache, progress=track, studies=studies)
    except EectlError as error:
        return error
    except (ArithmeticError, LookupError, TypeError, ValueError, MemoryError, RecursionError) as error:
        return ComputationError(f"{path}: internal error ({type(error).__name__}: {error})")


def _warm_reproduction(paper_and_folder, time_limit):
    paper, folder = paper_and_folder
    try:
        with deadline(time_limit):
            reproduction(paper, folder)
    except EectlError:
        pass  # the report itself will say what is wrong


def robot_files(path, every: bool) -> list[Path]:
    """The robot file itself, or with ``every`` each ``*.toml`` of the folder ``path``, sorted.

    With ``every``, two robots whose names differ only in case would share one
    output folder: refused (exit 2) before anything is computed.
    """
    path = Path(path)
    if not every:
        return [path]
    if not path.is_dir():
        raise OptionError("all", f"{path} is not a folder")
    found = sorted(path.glob("*.toml"))
    if not found:
        raise OptionError("all", f"no *.toml robot files in {path}")
    seen = {}
    for file in found:
        name = declared_name(file)
        if name is None:
            continue  # a bad file: its own error comes with its report
        if name.lower() in seen:
            raise OptionError(
                "all",
                f"{seen[name.lower()]} and {file} both name a robot '{name.lower()}' "
                f"(case aside): their reports would share one folder; rename one",
            )
        seen[name.lower()] = file
    return found


def declared_name(file: Path) -> str | None:
    """The ``name`` of a robot file, or None if the file cannot say (its load will)."""
    try:
        name = read_toml(file).get("name")
    except EectlError:
        return None
    return name if isinstance(name, str) else None


# ---------------------------------------------------------------------------- HTML and PDF


#: eectl's plain-text notation in the analysis' sentences, and how the report prints it.
_PROSE = (
    (r"\bCaplygin\b", "Čaplygin"),
    (r"\bcaplygin\b", "Čaplygin"),
    (r"\bpsi(~?)_([\djk])([\djk])\b", lambda m: ("ψ̃" if m.group(1) else "ψ") + _indices(m.group(2) + m.group(3))),
    (r"\bpsi~", "ψ̃"),
    (r"\bdf~\(q, 0\)/dq\b", "∂f̃(q, 0)/∂q"),
    (r"\bf~", "f̃"),
    (r"\bG~", "G̃"),
    (r"\bg~", "g̃"),
    (r"\bJ\^T\b", "Jᵀ"),
    (r"\bc''", "c″"),
    (r"\bdb_(\w+)/dq_(\w+)", r"∂b_\1/∂q_\2"),
    (r"\bdq_([ab])\b", r"q̇_\1"),
    (r"\bPsi\b", "Ψ"),
    (r"\bpsi\b", "ψ"),
    (r"\bU(\d)\*", lambda m: "U" + typeset.subscript(m.group(1)) + "*"),
    (r"\^(\d+)", lambda m: m.group(1).translate(typeset.SUPERSCRIPT)),
    (r"<=", "≤"),
    (r">=", "≥"),
    (r"->", "→"),
)


def _indices(text) -> str:
    """Indices as subscripts: ``12`` -> ``₁₂``, ``jk`` -> ``ⱼₖ``."""
    return typeset.subscript(text).translate(str.maketrans("jk", "ⱼₖ"))


def prose(text) -> str:
    """A sentence of the analysis with the paper's notation: Čaplygin, f̃, G̃, Jᵀ, ψ₁₂, ψ̃ⱼₖ, U₂*, ≤."""
    text = str(text)
    for pattern, replacement in _PROSE:
        text = re.sub(pattern, replacement, text)
    return text


#: The forms of Sect. 3 by their key in analysis.json.
FORM_NAMES = {"caplygin": "Čaplygin (16)–(17)", "triangular": "triangular (11)–(12)", "general": "general (8)–(9)"}


def _quantities(values, units, digits=6, per="") -> str:
    """``(0 m, 0.5 m, 0 rad)``: numbers read together (`typeset.numbers`), each with its unit (+ ``per``)."""
    shown = typeset.numbers(values, digits)
    return "(" + ", ".join(f"{x} {u}{per}" if u else x for x, u in zip(shown, units)) + ")"


def _inline(svg: str) -> str:
    """An SVG document made an element of the HTML page.

    The XML declaration, DOCTYPE and RDF metadata go; so do the namespace
    declarations (implied for ``<svg>`` in HTML), and ``xlink:href`` becomes
    the SVG 2 ``href``: the page then holds no URL at all.
    """
    svg = svg[svg.index("<svg") :]
    svg = re.sub(r"<metadata>.*?</metadata>\s*", "", svg, flags=re.S)
    svg = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", svg)
    return svg.replace("xlink:href=", "href=")


def breakable(text) -> str:
    """`readable`, with a line-break opportunity after each product, quotient, comma and ``[``, so that a
    long expression wraps at a space or an operator, never inside a name or a number."""
    return Markup(re.sub(r"([·/,\[])", r"\1<wbr>", str(escape(typeset.readable(text)))))


# ---------------------------------------------------------------------------- the links


#: The link fields of a robot file (robot-format.md): key, what it is, unit, default when absent.
LINK_FIELDS = (
    ("length", "length", "m", 0),
    ("mass", "mass", "kg", None),
    ("com", "COM distance", "m", 0),
    ("inertia", "central inertia", "kg·m²", 0),
)


def _robot_table(robot_bytes: bytes, robot_name: str) -> dict:
    """The robot file as the table it was loaded from (it has loaded: it is valid)."""
    if robot_name.lower().endswith(".urdf"):
        return urdf_table(robot_bytes, robot_name)

    return tomllib.loads(robot_bytes.removeprefix(b"\xef\xbb\xbf").decode("utf-8"))


def _written(raw, values: dict) -> dict:
    """A value of the robot file as written, and its value where it is an expression.

    ``text``: a string as written; a float by its shortest repr, which is how the file wrote it
    unless it used an exponent or trailing zeros (``1e3``, ``1.50``).  ``value``: an expression's
    value in the parameters (None for a plain number).
    """
    if isinstance(raw, str):
        expr = parse_expression(raw, {k: typeset.parse(v) for k, v in values.items()})
        value = _plain(expr)
        return {"text": raw, "value": None if value == raw else value, "default": False}
    return {"text": repr(raw) if isinstance(raw, float) else str(raw), "value": None, "default": False}


def _plain(expr) -> str:
    """An exact number as the page's text: 0.083333, 1/3, π/2 ≈ 1.5708."""
    if expr.is_Integer:
        return str(expr)
    if expr.is_Rational:
        return typeset.decimal(expr.p, expr.q, smallest=1) or f"{expr} ≈ {typeset.number(float(expr))}"
    return f"{sympy.sstr(expr)} ≈ {typeset.number(float(expr))}".replace("pi", "π")


def links(table: dict, parameters: dict) -> dict | None:
    """The links of a chain for the report's table, values as written; None for an explicit model.

    ``rows``: per joint its name, type, axis (rad), the link fields of `LINK_FIELDS` and its range;
    ``parameters``: each parameter as written, its value, and the link fields that use it.
    """
    if "joints" not in table:
        return None
    rows, uses = [], {}
    for i, joint in enumerate(table["joints"], 1):
        link = joint.get("link", {})
        unit = "m" if joint["type"] == "prismatic" else "rad"
        row = {"name": joint["name"], "type": joint["type"], "axis": _field(joint, "axis", 0, parameters)}
        for name, label, field_unit, default in LINK_FIELDS:
            row[name] = _field(link, name, default, parameters)
            if isinstance(link.get(name), str):
                for word in sorted(set(re.findall(r"[A-Za-z_]\w*", link[name])) & set(parameters)):
                    exact = link[name].strip() == word  # the parameter is the field: it has its unit
                    uses.setdefault(word, []).append((f"{label} of link {i}", field_unit if exact else None))
        lo, hi = joint.get("range", ("-pi", "pi") if unit == "rad" else (-1, 1))
        row["range"] = f"[{_written(lo, parameters)['text']}, {_written(hi, parameters)['text']}] {unit}"
        rows.append(row)
    written = table.get("parameters", {})
    params = [
        {
            "name": name,
            **_written(raw, parameters),
            "uses": [f"{u} [{unit}]" if unit else u for u, unit in uses.get(name, [])],
        }
        for name, raw in written.items()
    ]
    return {"rows": rows, "parameters": params}


def _field(table: dict, name: str, default, parameters: dict) -> dict:
    if name in table:
        return _written(table[name], parameters)
    return {"text": str(default), "value": None, "default": True}


class _Math:
    """The template's math: a `typeset.Typesetter` for the page, its SVG marked safe (eectl's own)."""

    def __init__(self, velocities, use_cache=True):
        self._ts = typeset.Typesetter(velocities, use_cache)

    @property
    def rounded(self) -> bool:
        return self._ts.rounded

    def __getattr__(self, name):
        method = getattr(self._ts, name)
        return lambda *args, **kwargs: Markup(method(*args, **kwargs))

    def equation(self, text):
        """An equation of eectl's typeset; one that is not made of expressions (``det(Psi) = 0``) as prose."""
        try:
            return Markup(self._ts.equation(text))
        except (SyntaxError, TypeError, ValueError):
            return Markup.escape(prose(re.sub(r"det\((\w+)\)", r"det \1", text)))


def _environment():
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        autoescape=jinja2.select_autoescape(["html", "j2"], default=True),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters["readable"] = typeset.readable
    env.filters["wrap"] = breakable
    env.filters["prose"] = prose
    env.filters["num"] = typeset.number
    env.filters["nums"] = lambda values, digits=6: ", ".join(typeset.numbers(values, digits))
    env.filters["quantities"] = _quantities
    env.filters["sub"] = typeset.subscript
    env.filters["extract"] = lambda key, mapping: mapping[key]
    env.globals["FORM_NAMES"] = FORM_NAMES
    env.globals["TIP_FORCE"] = TIP_FORCE
    env.filters["mark"] = lambda ok: "✓" if ok else "✗"
    env.filters["svg"] = lambda text: Markup(_inline(text))  # eectl's own figures
    env.filters["phase1_bounds"] = phase1_bounds
    env.filters["periods"] = lambda cycles: sorted({4 * cycle_delta(c["duration"], c.get("skew", 1.0)) for c in cycles})
    return env


def render_html(
    analysis: Analysis,
    steer: SteerResult | None,
    data,
    repro,
    plan_error,
    robot_bytes: bytes,
    robot_name: str,
    plots: dict | None = None,
    beyond=None,
    conditions=None,
    use_cache=True,
) -> str:
    """The report page (one string, self-contained).  The template reads the documents;
    ``plots``: `figures` of the same inputs, when the caller has them already; ``beyond``: `Beyond`;
    ``conditions``: `conditions_section.section` (None: no section "What changes the structure");
    ``use_cache``: False: the formulas drawn anew (`typeset.draw`)."""
    beyond = beyond or Beyond()
    plots = plots if plots is not None else figures(analysis, steer, data, repro, beyond)
    env = _environment()

    css = Markup((TEMPLATES / "report.css").read_text(encoding="utf-8"))  # eectl's own stylesheet

    a, s = analysis.to_document(), None if steer is None else steer.to_document()
    footer = {
        "eectl_version": __version__,
        "robot_file": robot_name,
        "sha256": hashlib.sha256(robot_bytes).hexdigest(),
        "analysis_options": a["options"],
        "steer_options": None if s is None else s["options"],
        "reference_sha256": hashlib.sha256(reference_path().read_bytes()).hexdigest(),
        "versions": {name: version(name) for name in ("sympy", "numpy", "scipy", "matplotlib", "weasyprint")},
    }
    return env.get_template("report.html.j2").render(
        math=_Math(a["velocities"], use_cache),
        links=links(_robot_table(robot_bytes, robot_name), a["parameters"]),
        tolerance=typeset.TOLERANCE,
        fold=typeset.FOLD,
        measured_digits=typeset.MEASURED_DIGITS,
        a=a,
        s=s,
        plan_error=plan_error,
        figures=plots,
        repro=repro,
        repro_view=reproduction_view(repro),
        css=css,
        footer=footer,
        units=data["units"],
        beyond=beyond,
        tables=_study_tables(beyond),
        conditions=conditions,
    )


def _study_tables(beyond) -> dict:
    """Sect. 5's tables as (columns, rows), the terminal's (`eectl.reporting.terminal`), by study."""
    tables = {}
    if beyond.robustness:
        tables["robustness"] = (terminal.ROBUSTNESS_COLUMNS, terminal.robustness_rows(beyond.robustness))
    if beyond.sweep:
        tables["sweep"] = (terminal.SWEEP_COLUMNS, terminal.sweep_rows(beyond.sweep))
        if beyond.sweep.exact:
            tables["sweep_exact"] = (terminal.SWEEP_EXACT_COLUMNS, terminal.sweep_exact_rows(beyond.sweep))
    return tables


def reproduction_view(repro) -> dict | None:
    """The Reproduction section's tables, from the rows of `eectl.reporting.reproduction.reproduction`.

    ``summary``: a run of reproduced values of one section is one row, every other printed value a row of
    its own with printed and computed shortened and the cause in one line (the ``cause`` of the
    reference file); ``causes`` by id; ``partitions``: the rows of Appendix A.2 by q_b and source.
    """
    if not repro or not repro.get("entries"):
        return None

    reference = load_reference()
    causes = {e["id"]: e.get("cause", "") for e in reference["entry"] + reference["sect61"]}
    summary = []
    for r in repro["entries"] + repro["sect61"]:
        last = summary[-1] if summary else None
        if r["reproduced"] and last and last["reproduced"] and last["section"] == r["section"]:
            last["ids"].append(r["id"])
            continue
        numeric = "tolerance" in r  # a number of Sect. 6.1, the others are expressions or claims
        summary.append(
            {
                **{k: r[k] for k in ("section", "equation", "reproduced")},
                "quantity": _short(r["quantity"], 64),
                "ids": [r["id"]],
                "numeric": numeric,
                "printed": typeset.number(r["printed"]) if numeric else _short(typeset.readable(r["printed"])),
                "computed": typeset.number(r["computed"], 4) if numeric else _short(typeset.readable(r["computed"])),
                "cause": causes[r["id"]],
            }
        )
    partitions = [
        {"qb": qb, "source": source, "rows": list(rows)}
        for (qb, source), rows in groupby(repro["partitions"], key=lambda r: (r["qb"], r["source"]))
    ]
    return {"summary": summary, "causes": causes, "partitions": partitions}


def _short(text, width=30) -> str:
    """``text`` cut to about ``width`` characters at a space or an operator (the whole is in the appendix)."""
    if len(text) <= width:
        return text
    cut = max(text.rfind(c, 0, width) for c in " ·,(")
    return text[: cut if cut > width // 2 else width].rstrip(" ·,(") + " …"


#: What WeasyPrint needs from the system, for the one line of `eectl report` when it is missing.
PDF_PACKAGES = "pango (Debian/Ubuntu: apt-get install libpango-1.0-0 libpangoft2-1.0-0)"


def pdf_engine_problem() -> str | None:
    """None if WeasyPrint loads; else why not, in one line naming the system packages to install.

    WeasyPrint raises OSError on import when its system libraries (pango, pangoft2) are missing.
    """
    try:
        import weasyprint  # noqa: F401
    except (OSError, ImportError) as error:
        reason = " ".join(str(error).split(":")[0].split())  # cffi: "cannot load library 'libpango-1.0-0'"
        return f"report.pdf skipped: WeasyPrint cannot load ({reason}); install {PDF_PACKAGES}"
    return None


#: An SVG element of the page (a figure, a formula or the animation; none holds another).
_SVG = re.compile(r"<svg\b[^>]*>.*?</svg>", re.S)
#: The ``svg`` of a selector in the page's stylesheet (``figure svg``, ``svg.math``).
_SVG_SELECTOR = re.compile(r"\bsvg(?=[\s.{,>:])")


def print_page(html: str) -> str:
    """The page as WeasyPrint lays it out in less time, drawn the same: each SVG element an
    ``<img>`` of its own document (a data: URL), its class and style kept and the stylesheet's
    ``svg`` selectors read as ``img``, a formula's glyphs as paths (`typeset.glyph_paths`); each
    ``<wbr>`` a zero-width space, the same line-break opportunity without an element.

    WeasyPrint parses, styles and lays out every element of an inline SVG as part of the page
    (16 000 on the PPR's page) and each ``<wbr>`` as a box of its own (1 345 on the PRR's); a
    linked SVG document it parses once, with the XML parser.
    """

    def image(match) -> str:
        svg = match.group(0)
        head = svg[: svg.index(">")]
        if head.startswith('<svg class="math"'):
            svg = typeset.glyph_paths(svg)
        kept = "".join(f' {k}="{v}"' for k, v in re.findall(r'\s(class|style)="([^"]*)"', head))
        svg = svg.replace("<svg", '<svg xmlns="http://www.w3.org/2000/svg"', 1)
        return f'<img src="data:image/svg+xml;base64,{base64.b64encode(svg.encode()).decode()}"{kept}>'

    head, style, rest = html.partition("</style>")
    return _SVG_SELECTOR.sub("img", head) + style + _SVG.sub(image, rest).replace("<wbr>", "\u200b")


def render_pdf(html: str) -> bytes:
    """The PDF of the page (`print_page`), by WeasyPrint: no dates, a fixed identifier (the HTML's sha256)."""
    # WeasyPrint: where used, so that without pango the HTML is still written
    import weasyprint

    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    identifier = hashlib.sha256(html.encode()).hexdigest()[:32].encode()
    # Without libharfbuzz-subset, fontTools subsets the fonts and stamps their 'head' table with
    # the current time unless SOURCE_DATE_EPOCH is set (reproducible-builds.org): a fixed date.
    os.environ.setdefault("SOURCE_DATE_EPOCH", "0")
    return weasyprint.HTML(string=print_page(html), base_url=str(TEMPLATES)).write_pdf(
        pdf_identifier=identifier, uncompressed_pdf=False
    )
