"""`eectl report` (`eectl.render`): a short technical note on one robot, as self-contained HTML and as PDF.

jinja2 enters eectl here (autoescape, StrictUndefined), WeasyPrint too.  The
page only renders: the `Analysis` and `SteerResult` of the pipeline (from the cache when
possible), the numbers of `eectl.maps` (controllability maps, arm frames) and the Reproduction
section of `eectl.reproduction`.  Figures are inline SVG; nothing refers to the network.

Determinism: no dates, no timings, no absolute paths enter the page; the PDF
gets no creation or modification date (WeasyPrint writes them only when the
HTML has ``dcterms.created`` / ``dcterms.modified`` meta tags) and a fixed
file identifier, the sha256 of the HTML.  The same inputs give byte-identical
``report.html`` and ``report.pdf``.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import numpy as np

from eectl import __version__, typeset
from eectl.errors import BadInputError, EectlError, OptionError
from eectl.files import read_robot_bytes
from eectl.maps import GRID, cached_figure_data
from eectl.pipeline import cached_analysis, cached_steer
from eectl.results import Analysis, SteerResult

#: The folder of the jinja2 template and its stylesheet.
#: The report's templates: inside the package when installed from a wheel (pyproject.toml maps
#: templates/ to eectl/templates), at the top of the repository in a checkout or an editable install.
_PACKAGE = Path(__file__).resolve().parent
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


def build_report(path, *, use_cache=True, progress=lambda message: None) -> Report:
    """Analyse and steer ``path`` (cached), then render report.html and report.pdf.

    A robot whose steering fails (an error of exit status 1, or a file without
    a goal) still gets a report, with the reason in its plan section.
    """
    from eectl.files import dumps_json

    path = Path(path)
    analysis = cached_analysis(path, grid=GRID, passive=None, symbolic=False, use_cache=use_cache, progress=progress)
    try:
        steer, plan_error = cached_steer(path, use_cache=use_cache, progress=progress), None
    except EectlError as error:
        if isinstance(error, BadInputError) and not (isinstance(error, OptionError) and error.option == "goal"):
            raise  # a robot file without a goal still gets a report
        steer, plan_error = None, str(error)
    progress("drawing the figures")
    data = cached_figure_data(path, analysis, steer, use_cache)
    from eectl.reproduction import paper_robot, reproduction

    paper = paper_robot(path)
    if paper:
        progress("reproduction of the paper's printed values")
    repro = reproduction(paper, path.parent, use_cache=use_cache) if paper else None
    html = render_html(analysis, steer, data, repro, plan_error, read_robot_bytes(path), path.name)
    progress("rendering the PDF")
    files = {"analysis.json": dumps_json(analysis.to_document()).encode(), "report.html": html.encode()}
    if steer is not None:
        files["steer.json"] = dumps_json(steer.to_document()).encode()
        files["trajectory.csv"] = steer.trajectory_csv.encode()
    files["report.pdf"] = render_pdf(html)
    return Report(analysis.robot, files, plan_error)


def build_reports(paths, *, use_cache=True, progress=lambda message: None, workers=None, time_limit=None):
    """`build_report` for several robot files, in up to ``workers`` processes (default: 2 or the CPU count).

    Yields ``(path, Report or EectlError)`` in the order of ``paths``: a robot
    that fails (bad input, a failed computation, ``time_limit`` seconds spent
    on it) gives its error and the others go on.  With the cache on, the
    reproductions of the paper's robots are computed first (one process each):
    that also fills the cache with the analyses and plans of the robot files
    they use, which the reports then share.
    """
    import os
    from concurrent.futures import ProcessPoolExecutor

    from eectl.reproduction import paper_robot

    paths = [Path(p) for p in paths]
    workers = workers or min(2, os.cpu_count() or 1)
    if workers <= 1 or len(paths) <= 1:
        for path in paths:
            yield path, _build_one(path, use_cache, progress, time_limit)
        return
    with ProcessPoolExecutor(workers) as pool:
        if use_cache:
            papers = sorted({(paper, p.parent) for p in paths if (paper := paper_robot(p))})
            list(pool.map(_warm_reproduction, papers, [time_limit] * len(papers)))
        futures = [pool.submit(_build_one, path, use_cache, progress, time_limit) for path in paths]
        for path, future in zip(paths, futures):
            yield path, future.result()


def _build_one(path, use_cache, progress, time_limit):
    """`build_report` under a deadline; its error, if any, is returned (it crosses processes)."""
    from eectl.budget import deadline
    from eectl.errors import ComputationError

    step = ["starting"]

    def track(message):
        step[0] = message
        progress(message)

    try:
        with deadline(time_limit, lambda: f"{step[0]} ({path.name})"):
            return build_report(path, use_cache=use_cache, progress=track)
    except EectlError as error:
        return error
    except (ArithmeticError, LookupError, TypeError, ValueError, MemoryError, RecursionError) as error:
        return ComputationError(f"{path}: internal error ({type(error).__name__}: {error})")


def _warm_reproduction(paper_and_folder, time_limit):
    from eectl.budget import deadline
    from eectl.reproduction import reproduction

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
        name = _declared_name(file)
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


def _declared_name(file: Path) -> str | None:
    """The ``name`` of a robot file, or None if the file cannot say (its load will)."""
    from eectl.robot import read_toml

    try:
        name = read_toml(file).get("name")
    except EectlError:
        return None
    return name if isinstance(name, str) else None


# ---------------------------------------------------------------------------- the figures


def figures(analysis: Analysis, steer: SteerResult | None, data) -> dict:
    """SVG text of every figure, by name (the names the template uses)."""
    from eectl import figures as fig

    units = data["units"]
    out = {"maps": {}}
    for part in analysis.admissible:
        key = ",".join(part.passive)
        maps = data["maps"].get(key)
        stlc = part.stlc
        if maps is None or not stlc.available:
            continue
        if maps["det_psi"] is not None:  # JSON null -> NaN where the model is singular
            maps = {**maps, "det_psi": np.array(maps["det_psi"], dtype=float)}
        j, k = stlc.j, stlc.k
        exceptional = None
        if stlc.exceptional_set:  # the zeros of psi_jk off the singular set
            exceptional = (stlc.exceptional_set, np.array(maps["psi"][f"{min(j, k)},{max(j, k)}"], dtype=float))
        entry = {
            "condition26": fig.condition26_map(
                maps, j, k, units, f"(26) with j = {j}, k = {k}, q_b = {key}", exceptional
            )
        }
        if maps["det_psi"] is not None:
            entry["det_psi"] = fig.det_psi_map(maps, units, f"det Psi (input change), q_b = {key}")
        out["maps"][key] = entry
    if steer is None:
        return out
    columns = steer.trajectory()
    names = steer.coordinates
    t = columns["t"]
    q = np.column_stack([columns[x] for x in names])
    F = np.column_stack([columns["Fx"], columns["Fy"]])
    u = np.column_stack([columns[f"u{i + 1}"] for i in range(len(steer.active))])
    T1 = steer.phase1_time
    cycle_windows = [(c.t0, c.t0 + c.duration) for c in steer.cycles]
    phase2 = (cycle_windows[0][0], cycle_windows[-1][1]) if cycle_windows else (T1, steer.total_time)
    if steer.cycles:
        out["fig3"] = fig.rectangular_path(steer, units)
        out["fig4"] = fig.velocity_change_curve(steer, units)
    out["fig5"] = fig.joint_variables(t, q, names, units, phase2)
    out["fig6"] = fig.forces(t, F, phase2, cycle_windows)
    arm = data["arm"]
    if arm and arm["corners"]:
        out["fig7"] = fig.stroboscopic(arm["frames"], np.array(arm["path"]), np.array(arm["corners"]), data["unit_xy"])
        out["fig7_frames"] = len(arm["frames"])
    if T1 > 0:
        out["phase1"] = fig.phase1(t, q, u, names, units, steer.active, T1)
        out["whole"] = fig.whole_motion(t, q, names, units, T1)
    return out


# ---------------------------------------------------------------------------- HTML and PDF

_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def readable(text) -> str:
    """A sympy string made easier to read: powers as superscripts, products as a middle dot.

    Only a ``*`` between two operands is a product (sympy writes ``3*sin(q3)``): the star of
    prose such as ``U2* = 0.3`` or ``(U2*)`` stays.
    """
    text = str(text)
    text = re.sub(r"\*\*(-?\d+)", lambda m: m.group(1).translate(_SUPERSCRIPT), text)
    return re.sub(r"(?<=[\w)])\*(?=[\w(])", "·", text)


#: eectl's plain-text notation in the analysis' sentences, and how the report prints it.
_PROSE = (
    (r"\bCaplygin\b", "Čaplygin"),
    (r"\bcaplygin\b", "Čaplygin"),
    (r"\bpsi~", "ψ̃"),
    (r"\bf~", "f̃"),
    (r"\bG~", "G̃"),
    (r"\bg~", "g̃"),
    (r"\bJ\^T\b", "Jᵀ"),
    (r"\bc''", "c″"),
    (r"\bdb_(\w+)/dq_(\w+)", r"∂b_\1/∂q_\2"),
    (r"\bdq_([ab])\b", r"q̇_\1"),
    (r"\bpsi_(\d)(\d)\b", lambda m: "ψ" + typeset.subscript(m.group(1) + m.group(2))),
    (r"\bPsi\b", "Ψ"),
    (r"\bpsi\b", "ψ"),
    (r"\bU(\d)\*", lambda m: "U" + typeset.subscript(m.group(1)) + "*"),
    (r"\^(\d+)", lambda m: m.group(1).translate(_SUPERSCRIPT)),
    (r"<=", "≤"),
    (r">=", "≥"),
    (r"->", "→"),
)


def prose(text) -> str:
    """A sentence of the analysis with the paper's notation: Čaplygin, f̃, G̃, Jᵀ, ψ₁₂, U₂*, ≤."""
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
        from eectl.urdf import urdf_table

        return urdf_table(robot_bytes, robot_name)
    import tomllib

    return tomllib.loads(robot_bytes.removeprefix(b"\xef\xbb\xbf").decode("utf-8"))


def _written(raw, values: dict) -> dict:
    """A value of the robot file as written, and its value where it is an expression.

    ``text``: a string as written; a float by its shortest repr, which is how the file wrote it
    unless it used an exponent or trailing zeros (``1e3``, ``1.50``).  ``value``: an expression's
    value in the parameters (None for a plain number).
    """
    if isinstance(raw, str):
        from eectl.expressions import parse_expression

        expr = parse_expression(raw, {k: typeset.parse(v) for k, v in values.items()})
        value = _plain(expr)
        return {"text": raw, "value": None if value == raw else value, "default": False}
    return {"text": repr(raw) if isinstance(raw, float) else str(raw), "value": None, "default": False}


def _plain(expr) -> str:
    """An exact number as the page's text: 0.083333, 1/3, π/2 ≈ 1.5708."""
    import sympy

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

    def __init__(self, velocities):
        self._ts = typeset.Typesetter(velocities)

    def __getattr__(self, name):
        from markupsafe import Markup

        method = getattr(self._ts, name)
        return lambda *args, **kwargs: Markup(method(*args, **kwargs))

    def equation(self, text):
        """An equation of eectl's typeset; one that is not made of expressions (``det(Psi) = 0``) as prose."""
        from markupsafe import Markup

        try:
            return Markup(self._ts.equation(text))
        except (SyntaxError, TypeError, ValueError):
            return Markup.escape(prose(re.sub(r"det\((\w+)\)", r"det \1", text)))


def _environment():
    import jinja2
    from markupsafe import Markup

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        autoescape=jinja2.select_autoescape(["html", "j2"], default=True),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters["readable"] = readable
    env.filters["prose"] = prose
    env.filters["num"] = typeset.number
    env.filters["nums"] = lambda values, digits=6: ", ".join(typeset.numbers(values, digits))
    env.filters["quantities"] = _quantities
    env.filters["sub"] = typeset.subscript
    env.filters["extract"] = lambda key, mapping: mapping[key]
    env.globals["FORM_NAMES"] = FORM_NAMES
    env.filters["mark"] = lambda ok: "✓" if ok else "✗"
    env.filters["svg"] = lambda text: Markup(_inline(text))  # eectl's own figures
    return env


def render_html(
    analysis: Analysis, steer: SteerResult | None, data, repro, plan_error, robot_bytes: bytes, robot_name: str
) -> str:
    """The report page (one string, self-contained).  The template reads the documents."""
    env = _environment()
    from markupsafe import Markup

    css = Markup((TEMPLATES / "report.css").read_text(encoding="utf-8"))  # eectl's own stylesheet
    from eectl.reproduction import reference_path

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
        math=_Math(a["velocities"]),
        links=links(_robot_table(robot_bytes, robot_name), a["parameters"]),
        tolerance=typeset.TOLERANCE,
        fold=typeset.FOLD,
        a=a,
        s=s,
        plan_error=plan_error,
        figures=figures(analysis, steer, data),
        repro=repro,
        css=css,
        footer=footer,
        units=data["units"],
    )


def render_pdf(html: str) -> bytes:
    """The PDF of the page, by WeasyPrint: no dates, a fixed identifier (the HTML's sha256)."""
    import logging

    import weasyprint

    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    identifier = hashlib.sha256(html.encode()).hexdigest()[:32].encode()
    # Without libharfbuzz-subset, fontTools subsets the fonts and stamps their 'head' table with
    # the current time unless SOURCE_DATE_EPOCH is set (reproducible-builds.org): a fixed date.
    os.environ.setdefault("SOURCE_DATE_EPOCH", "0")
    return weasyprint.HTML(string=html, base_url=str(TEMPLATES)).write_pdf(
        pdf_identifier=identifier, uncompressed_pdf=False
    )
