"""The report's math and numbers as a reader wants them (`eectl.reporting.typeset`).

Math: eectl's expression strings (``str`` of a sympy expression, as in analysis.json) are read back
with sympy and printed as LaTeX by `to_latex`, then drawn as inline SVG by ziamath: every glyph of
its STIX Two Math font is an SVG path, so the page needs no font, no TeX and no JavaScript, and
WeasyPrint draws the same picture in the PDF.  A matrix is set entry by entry and framed with
brackets here (ziamath lays out a whole ``bmatrix`` several times over, in seconds); a sum too wide
for the text column is split over lines at its terms, and an expression longer than `FOLD`
characters of LaTeX is folded (``<details>``) with its size named.

Numbers: a float smaller than `TOLERANCE` times the scale of the values shown with it is rounding
noise and is shown as 0; a rational of the exact decimal arithmetic (denominator 2^a 5^b, as
``0.083333`` of a robot file becomes 83333/1000000) is shown as its decimal.

Every rendering is deterministic (no ids but those derived from the page order); each formula's
drawing is kept in the process and in eectl's cache (`draw`), so that the processes of
``report --all`` and later reports share it.
"""

from __future__ import annotations

import functools
import hashlib
import math
import re
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import ziamath
from sympy import Rational, Symbol, fraction
from sympy.parsing.sympy_parser import parse_expr
from sympy.printing.latex import LatexPrinter

from eectl.store.cache import Cache
from eectl.store.schema import MATH_DRAWING

#: Relative size below which a float is rounding noise: |x| < TOLERANCE * max(1, scale) is shown as 0.
TOLERANCE = 1e-12
#: Font size of the math, in CSS px (the body text is 10 pt = 13.3 px).
FONT_SIZE = 14.0
#: Widest SVG, in CSS px: the A4 text column is 182 mm = 688 px; the screen column is wider.
COLUMN = 640.0
#: Expressions whose LaTeX is longer than this many characters are folded (``<details>``).
FOLD = 400
#: Expressions longer than this many characters are not typeset at all, only named by their size
#: (analysis.json holds them in full); nor are those longer than `FOLD` with measured numbers (a
#: rational of 13 digits or more): drawing B and f~ of a measured 4-joint chain, folded or not,
#: took WeasyPrint minutes.
UNTYPESET = 3000
_MEASURED = re.compile(r"\d{13}")
#: A rational of 13 digits or more (a measured number multiplied through a chain: 1243/1000 times
#: 0521/1000 ...) is typeset to this many significant digits, and the report says so; the
#: documents keep it exact.
MEASURED_DIGITS = 4
#: Rationals with a denominator below this stay fractions (1/2, 3/5, 4/3); larger denominators
#: 2^a 5^b are shown as their exact decimal (83333/1000000 -> 0.083333).
SMALL_DENOMINATOR = 10

SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
_SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


# ---------------------------------------------------------------------------- numbers


def number(x, digits: int = 6, scale: float = 0.0) -> str:
    """``x`` with ``digits`` significant digits; noise below `TOLERANCE` of ``max(1, |scale|)`` as 0.

    Powers of ten are written ×10ⁿ; None is a dash.

    >>> number(4.441e-16), number(-7.236e-16, scale=1), number(0.5), number(1.5e-7, 3)
    ('0', '0', '0.5', '1.5×10⁻⁷')
    """
    if x is None:
        return "–"
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if abs(x) < TOLERANCE * max(1.0, abs(scale)):
        return "0"
    text = f"{x:.{digits}g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}×10{str(int(exponent)).translate(SUPERSCRIPT)}"
    return text


def numbers(values, digits: int = 6) -> list[str]:
    """`number` of each value with the scale of the largest: a vector or a matrix's entries read together."""
    values = list(values)
    scale = max((abs(float(v)) for v in values if v is not None), default=0.0)
    return [number(v, digits, scale) for v in values]


def subscript(text: str) -> str:
    """Digits as Unicode subscripts: ``U2`` -> ``U₂``."""
    return str(text).translate(_SUBSCRIPT)


def measured(p: int, q: int) -> bool:
    """Whether p/q needs 13 digits or more: as its exact decimal when q = 2^a 5^b (significant
    digits), else in its numerator or denominator (see MEASURED_DIGITS)."""
    shown = decimal(p, q, smallest=1)
    if shown is not None:
        return len(shown.lstrip("-").replace(".", "").lstrip("0")) > 12
    return max(abs(p), q) >= 10**12


def decimal(p: int, q: int, smallest: int = SMALL_DENOMINATOR) -> str | None:
    """The exact decimal of p/q (reduced) when q = 2^a 5^b, q >= ``smallest``; else None.

    >>> decimal(27777888889, 1000000000000), decimal(1, 2), decimal(1, 3, smallest=1)
    ('0.027777888889', None, None)
    """
    if q == 1 or q < smallest:
        return None
    twos = fives = 0
    rest = q
    while rest % 2 == 0:
        rest, twos = rest // 2, twos + 1
    while rest % 5 == 0:
        rest, fives = rest // 5, fives + 1
    if rest != 1:
        return None
    places = max(twos, fives)
    digits = str(abs(p) * 10**places // q).rjust(places + 1, "0")
    return ("-" if p < 0 else "") + digits[:-places] + "." + digits[-places:]


# ---------------------------------------------------------------------------- LaTeX


#: Names of eectl's expression grammar that are not symbols.
_FUNCTIONS = frozenset({"sin", "cos", "tan", "sqrt", "exp", "pi", "log", "Abs", "sign"})


def _printer_class():
    class Printer(LatexPrinter):
        """sympy's LaTeX with decimals for 2^a 5^b rationals and q̇ for the velocities ``dq``."""

        def __init__(self, velocities):
            super().__init__({"mat_str": "bmatrix"})
            self.velocities = velocities

        def _print_Rational(self, expr):
            if measured(expr.p, expr.q):  # 4 significant digits: the report says so (`Typesetter.rounded`)
                return _latex_number(number(float(expr), MEASURED_DIGITS))
            shown = decimal(expr.p, expr.q)
            return shown if shown is not None else super()._print_Rational(expr)

        def _print_Mul(self, expr):
            coefficient, rest = expr.as_coeff_Mul()
            if not isinstance(coefficient, Rational) or coefficient.q == 1 or rest == 1:
                return super()._print_Mul(expr)
            if decimal(coefficient.p, coefficient.q) is None and fraction(rest)[1] != 1:
                return super()._print_Mul(expr)  # a quotient: sympy's one fraction bar
            # the paper's way: the coefficient ahead, as 3/2 sin(q2) or 0.083333 q3
            sign, coefficient = ("- ", -coefficient) if coefficient < 0 else ("", coefficient)
            body = self._print(rest)
            if rest.is_Add:
                body = rf"\left({body}\right)"
            return f"{sign}{self._print_Rational(coefficient)} {body}"

        def _print_Symbol(self, expr, style="plain"):
            if expr.name in self.velocities:
                base, _, index = super()._print_Symbol(type(expr)(expr.name[1:])).partition("_")
                return rf"\dot{{{base}}}" + (f"_{index}" if index else "")
            return super()._print_Symbol(expr, style)

    return Printer


@functools.cache
def _printer(velocities: frozenset):
    return _printer_class()(velocities)


def parse(expression: str):
    """An expression string of eectl's (sympy ``str``) back as a sympy expression.

    Every identifier that is not a function of the grammar is a plain Symbol, so that parameter
    names such as ``I2`` or ``E`` are not read as sympy's constants.
    """
    names = set(re.findall(r"[A-Za-z_]\w*", expression)) - _FUNCTIONS
    return parse_expr(expression, local_dict={name: Symbol(name) for name in names})


def to_latex(expression, velocities=frozenset()) -> str:
    """LaTeX of an expression (a string of eectl's, or a sympy expression), flat for ziamath.

    ``velocities``: the names of the joint velocities (``dq3`` -> q̇₃).  Function arguments lose
    sympy's ``\\left( \\right)`` and one-character subscripts their braces: each group costs
    ziamath a second layout of everything inside it.

    >>> to_latex("27777888889*sin(q3)/1000000000000 + 4/3")
    '0.027777888889 \\\\sin(q_3) + \\\\frac{4}{3}'
    """
    expr = parse(expression) if isinstance(expression, str) else expression
    text = _printer(frozenset(velocities)).doprint(expr)
    return _flat(text)


#: A function call as sympy prints it: a function's name, perhaps a power, then {\left(.
_CALLED = "sin|cos|tan|cot|sec|csc|sinh|cosh|tanh|arcsin|arccos|arctan|exp|log"
_CALL = re.compile(rf"(\\(?:{_CALLED})(?:\^\{{[^{{}}]*\}})?)\{{\\left\(")


def _flat(text: str) -> str:
    # sympy writes a function call \sin{\left(x \right)} (the space before \right is its own); a
    # fraction or a root of a parenthesized factor, \frac{\left(2 q + 1\right) ...}, is not one
    text = re.sub(_CALL, r"\1(", text).replace(r" \right)}", ")")
    return re.sub(r"([_^]){(\w)}", r"\1\2", text)


def terms(expression, velocities=frozenset()) -> list[str]:
    """The LaTeX of each term of a sum, with its sign (``+ t`` or ``- t``), in sympy's printing order."""
    expr = parse(expression) if isinstance(expression, str) else expression
    if not expr.is_Add:
        return [to_latex(expr, velocities)]
    printer = _printer(frozenset(velocities))
    out = []
    for term in printer._as_ordered_terms(expr):
        if term.could_extract_minus_sign():
            out.append("- " + to_latex(-term, velocities))
        else:
            out.append("+ " + to_latex(term, velocities))
    return out


# ---------------------------------------------------------------------------- SVG


@dataclass(frozen=True)
class Drawing:
    """One ziamath rendering: its glyph symbols by id, the drawing itself, and its box around the baseline."""

    symbols: tuple[tuple[str, str], ...]
    body: str
    x0: float  # left edge in the drawing's own coordinates
    width: float
    ascent: float  # above the baseline (y = 0)
    descent: float  # below it


_SYMBOL = re.compile(r'<symbol id="([^"]+)"[^>]*?(?:/>|>.*?</symbol>)', re.S)  # an empty glyph (space) self-closes


@functools.cache
def draw(latex: str, use_cache: bool = True) -> Drawing:
    """ziamath's SVG of ``latex`` (inline style), taken apart for composition.

    Each formula is drawn once: kept in the process, and in eectl's cache across processes and
    runs (kind ``math``, keyed by the LaTeX, this module's source and ziamath's packages);
    ``use_cache=False`` draws it anew and refreshes the entry.
    """
    cache = Cache(enabled=use_cache)
    key = cache.key("math", latex.encode(), _drawing_versions())
    stored = cache.get(key, MATH_DRAWING)
    if stored is not None:
        return Drawing(tuple(stored.pop("symbols").items()), **stored)
    drawing = _draw(latex)
    value = {"symbols": dict(drawing.symbols), **{k: getattr(drawing, k) for k in _MEASURES}}
    cache.put(key, value, durable=False)
    return drawing


_MEASURES = ("body", "x0", "width", "ascent", "descent")


@functools.cache
def _drawing_versions() -> dict:
    """What a drawing depends on besides its LaTeX: this module and ziamath's packages (its font
    comes with ziafont, its LaTeX reader is latex2mathml)."""
    source = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
    return {"typeset": source, **{name: version(name) for name in ("ziamath", "ziafont", "latex2mathml")}}


def _draw(latex: str) -> Drawing:
    # ziamath spaces a leading minus as a binary one; TeX does not (after "(", "=", or at the start)
    latex = re.sub(r"(^|\\left\(|\(|\{|=) ?- ", r"\1{-}", latex)
    ziamath.config.svg2 = True  # glyphs as <symbol> + <use>: a third of the size of repeated paths
    svg = ziamath.Latex(latex, size=FONT_SIZE).svg()
    x0, y0, width, height = (float(v) for v in re.search(r'viewBox="([^"]+)"', svg).group(1).split())
    inner = svg[svg.index(">") + 1 : svg.rindex("</svg>")]
    symbols = tuple((m.group(1), m.group(0)) for m in _SYMBOL.finditer(inner))
    body = _SYMBOL.sub("", inner)
    return Drawing(symbols, body, x0, width, -y0, height + y0)


@dataclass(frozen=True)
class Placed:
    """A drawing at (x, baseline) in a composed picture."""

    drawing: Drawing
    x: float
    baseline: float


def compose(pieces: list[Placed], width: float, top: float, bottom: float, extra: str = "", label: str = "") -> str:
    """One SVG element of ``pieces`` (and ``extra`` SVG, e.g. brackets), the page's baseline at y = 0.

    ``top``/``bottom``: the extent above and below the baseline.  Glyph ids get the prefix ``@``,
    which `Typesetter` replaces by one unique per SVG of the page.
    """
    symbols = {}
    parts = []
    for p in pieces:
        symbols.update((k, v) for k, v in p.drawing.symbols if k not in symbols)
        parts.append(f'<g transform="translate({_f(p.x - p.drawing.x0)} {_f(p.baseline)})">{p.drawing.body}</g>')
    height = top + bottom
    body = "".join(v for _, v in sorted(symbols.items())) + "".join(parts) + extra
    body = body.replace('id="', 'id="@').replace('href="#', 'href="#@')
    return (
        f'<svg class="math" role="img" aria-label="{_escape(label)}" width="{_f(width)}" height="{_f(height)}" '
        f'viewBox="0 {_f(-top)} {_f(width)} {_f(height)}" style="vertical-align: {_f(-bottom)}px">{body}</svg>'
    )


#: ziamath's glyphs (`draw`) and their uses in a composed formula (`compose`).
_GLYPH = re.compile(r'<symbol id="([^"]+)" viewBox="([^"]+)"\s*(?:/>|><path d="([^"]*)"\s*/></symbol>)')
_USE = re.compile(r'<use href="#([^"]+)" x="([^"]+)" y="([^"]+)" width="([^"]+)" height="([^"]+)" fill="black"\s*/>')


def glyph_paths(svg: str) -> str:
    """A formula's SVG (`compose`) drawn the same with fewer elements: each glyph a ``<path>``
    placed by its own transform, instead of a ``<use>`` of a ``<symbol>`` holding the path.

    For WeasyPrint, whose time in a formula goes by element (the PRR's page: about 1 s less of its
    7 s). The outlines stay as ziamath wrote them, so that the PDF's repeated glyphs compress as
    before; markup of another form leaves the SVG as it is.
    """
    glyphs = {ident: (*(float(v) for v in box.split()), d) for ident, box, d in _GLYPH.findall(svg)}

    def path(use) -> str:
        vx, vy, vw, vh, d = glyphs[use.group(1)]
        x, y, w, h = (float(v) for v in use.group(2, 3, 4, 5))
        if not d or vw <= 0 or vh <= 0:
            return ""  # a space
        s = min(w / vw, h / vh)  # the symbol's viewBox in the use's box: xMidYMid meet
        dx, dy = x + (w - vw * s) / 2 - vx * s, y + (h - vh * s) / 2 - vy * s
        return f'<path transform="matrix({_f6(s)} 0 0 {_f6(s)} {_f6(dx)} {_f6(dy)})" d="{d}" fill="black"/>'

    try:
        drawn = _USE.sub(path, _GLYPH.sub("", svg))
    except KeyError:  # a use of a glyph not defined in this form
        return svg
    return svg if "<use" in drawn or "<symbol" in drawn else drawn


def _f6(x: float) -> str:
    return f"{x:.6f}".rstrip("0").rstrip(".")


def _f(x: float) -> str:
    return f"{x:.3f}".rstrip("0").rstrip(".")


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")


def bracketed(rows: list[list[Drawing]], lhs: Drawing | None = None) -> tuple[list[Placed], float, float, float, str]:
    """A matrix of drawings between square brackets, after ``lhs`` if given.

    Entries are centred in their columns and share a baseline per row; the block is centred on
    the math axis (a quarter em above the baseline), as TeX centres a matrix.
    Returns the placed pieces, the width, the extent above and below the baseline, and the brackets.
    """
    em = FONT_SIZE
    gap, lead, pad, serif = em, 0.35 * em, 0.25 * em, 0.3 * em
    columns = [max(r[j].width for r in rows) for j in range(len(rows[0]))]
    ascents = [max(d.ascent for d in r) for r in rows]
    descents = [max(d.descent for d in r) for r in rows]
    total = sum(ascents) + sum(descents) + lead * (len(rows) - 1) + 2 * pad
    axis = 0.25 * em
    top, bottom = total / 2 + axis, total / 2 - axis  # the block's extent around the baseline
    x = 0.0
    pieces = []
    if lhs is not None:
        pieces.append(Placed(lhs, 0.0, 0.0))
        x = lhs.width + 0.3 * em
    left = x + 1
    x = left + serif + pad
    y = -top + pad
    for r, row in enumerate(rows):
        y += ascents[r]
        cx = x
        for j, d in enumerate(row):
            pieces.append(Placed(d, cx + (columns[j] - d.width) / 2, y))
            cx += columns[j] + gap
        y += descents[r] + lead
    right = x + sum(columns) + gap * (len(columns) - 1) + pad + serif
    y0, y1 = _f(-top + 1), _f(bottom - 1)
    brackets = (
        f'<path d="M{_f(left + serif)} {y0}H{_f(left)}V{y1}H{_f(left + serif)}'
        f"M{_f(right - serif)} {y0}H{_f(right)}V{y1}H{_f(right - serif)}"
        '" fill="none" stroke="currentColor" stroke-width="1"/>'
    )
    return pieces, right + 1, max(top, lhs.ascent if lhs else 0), max(bottom, lhs.descent if lhs else 0), brackets


class Typesetter:
    """The math of one page: SVG elements with ids unique on the page (numbered in page order).

    Parameters
    ----------
    velocities : names of the joint velocities (``dq1``, ...), typeset as q̇.
    use_cache : False: every formula drawn anew (`draw`), as ``--no-cache`` asks.
    """

    def __init__(self, velocities=(), use_cache: bool = True):
        self.velocities = frozenset(velocities)
        self.use_cache = use_cache  # read drawings from eectl's cache (`draw`)
        self.count = 0
        self.rounded = False  # whether a measured number was typeset to MEASURED_DIGITS digits

    def _draw(self, latex: str) -> Drawing:
        return draw(latex, self.use_cache)

    def _svg(self, composed: str) -> str:
        self.count += 1
        return composed.replace('id="@', f'id="m{self.count}-').replace('href="#@', f'href="#m{self.count}-')

    def latex(self, expression) -> str:
        expr = parse(expression) if isinstance(expression, str) else expression
        if not self.rounded and _MEASURED.search(str(expression)):
            self.rounded = any(measured(r.p, r.q) for r in expr.atoms(Rational))
        return to_latex(expr, self.velocities)

    def math(self, latex: str) -> str:
        """One line of LaTeX as an inline SVG element."""
        d = self._draw(latex)
        return self._svg(compose([Placed(d, 0.0, 0.0)], d.width, d.ascent, d.descent, label=latex))

    def expression(self, expression, lhs: str | None = None) -> str:
        """``lhs = expression`` (or the expression alone) as SVG.

        Too wide for `COLUMN`: a sum is split over lines at its terms, a fraction is written N/D
        with N and D below; longer than `FOLD` characters of LaTeX: folded, with its size named;
        longer than `UNTYPESET` characters, or than `FOLD` with measured numbers: only its size.
        A sum is drawn term by term (each term once, cached), so that its width is known before
        anything is drawn twice.
        """
        text = str(expression)
        if _untypeset(text):
            return self._not_typeset(text, lhs)
        expr = parse(expression) if isinstance(expression, str) else expression
        latex = self.latex(expr)
        head = f"{lhs} = " if lhs else ""
        numerator, denominator = fraction(expr)
        if len(latex) <= FOLD:
            if expr.is_Add:
                row = self._row(head, expr)
                if _width(row[1]) <= COLUMN:
                    return self._svg(self._stack([row], head + latex))
            elif max(_width(self._row("", numerator)[1]), _width(self._row("", denominator)[1])) <= COLUMN:
                whole = self._draw(head + latex)  # a product or a fraction narrow enough: drawn as one
                if whole.width <= COLUMN:
                    return self.math(head + latex)
        if denominator != 1:
            heads = [(head + r"\frac{N}{D}, \quad \text{where}", None), ("N = ", numerator), ("D = ", denominator)]
        else:
            heads = [(head, expr)]
        rows = [(0.0, [self._draw(h)]) if e is None else self._row(h, e) for h, e in heads]
        svg = self._svg(self._stack(rows, head + latex))
        if len(latex) <= FOLD:
            return svg
        size = f"{len(str(expression)):,}".replace(",", " ")
        summary = (self.math(lhs) + " — " if lhs else "") + f"an expression of {size} characters"
        return f'<details class="long"><summary>{summary}</summary>{svg}</details>'

    def _row(self, head: str, expr) -> tuple[float, list[Drawing]]:
        """``head + expr`` drawn term by term: the first term with the head, the others as ``{}+ t``
        (the empty group makes the sign binary, with its spaces); and the width of the head."""
        parts = terms(expr, self.velocities)
        first = self._draw(head + parts[0].removeprefix("+ "))
        return (self._draw(head + "{}").width if head else 0.0), [first] + [
            self._draw("{}" + part) for part in parts[1:]
        ]

    def _stack(self, rows: list[tuple[float, list[Drawing]]], label: str) -> str:
        """Rows of drawings (`_row`) one under the other, each broken into lines narrower than
        `COLUMN`; continuation lines start under the first term (as in an aligned environment)."""
        gap = 0.4 * FONT_SIZE
        lines = []  # (indent, drawings)
        for indent, row in rows:
            lines.append((0.0, [row[0]]))
            x = row[0].width
            for d in row[1:]:
                if x + d.width > COLUMN:
                    lines.append((indent, []))
                    x = indent
                lines[-1][1].append(d)
                x += d.width
        pieces, y, width, top = [], 0.0, 0.0, None
        for indent, line in lines:
            ascent, descent = max(d.ascent for d in line), max(d.descent for d in line)
            if top is None:
                top = ascent
            else:
                y += gap + ascent
            x = indent
            for d in line:
                pieces.append(Placed(d, x, y))
                x += d.width
            width = max(width, x)
            y += descent
        return compose(pieces, width, top, y, label=label)

    def matrix(self, rows, lhs: str | None = None) -> str:
        """A matrix of expressions in brackets, after ``lhs =``; entry by entry (``lhs_ij = …``) when
        it would be wider than `COLUMN` or an entry is longer than `FOLD`."""
        latex = [[self.latex(x) for x in row] for row in rows]
        head = self._draw(f"{lhs} =") if lhs else None
        if all(len(x) <= FOLD for row in latex for x in row):
            pieces, width, top, bottom, brackets = bracketed([[self._draw(x) for x in row] for row in latex], head)
            if width <= COLUMN:
                label = (f"{lhs} = " if lhs else "") + _bmatrix(latex)
                return self._svg(compose(pieces, width, top, bottom, brackets, label))
        name = re.sub(r"\\left\(.*|\(.*", "", lhs) if lhs else "M"
        items = []
        for i, row in enumerate(rows, 1):
            for j, x in enumerate(row, 1):
                index = f"{i}{j}" if len(rows) > 1 and len(row) > 1 else f"{i if len(rows) > 1 else j}"
                items.append(f"<li>{self.expression(x, f'{name}_{{{index}}}')}</li>")
        return '<ul class="entries">' + "".join(items) + "</ul>"

    def equation(self, text: str) -> str:
        """An equation of eectl's, ``"lhs = rhs"`` (as the singular set ``sin(q3) = 0``)."""
        left, _, right = str(text).partition(" = ")
        return self.expression(right, self.latex(left)) if right else self.expression(left)

    def product(self, coefficient: str, function: str, lhs: str) -> str:
        """``lhs = coefficient · function``, as the factors of G̃ (17) (only its size when the
        function is not typeset, as in `expression`)."""
        if _untypeset(str(function)):
            return self._not_typeset(f"{coefficient}*{function}", lhs)
        return self.math(rf"{lhs} = {self.latex(coefficient)} \cdot {self.latex(function)}")

    def _not_typeset(self, text: str, lhs: str | None) -> str:
        size = f"{len(text):,}".replace(",", " ")
        name = self.math(lhs) + " — " if lhs else ""
        return f'<p class="long">{name}an expression of {size} characters, not typeset: analysis.json holds it</p>'

    def numbers(self, rows, lhs: str, digits: int = 4) -> str:
        """A matrix of floats in brackets, read together (`numbers`: noise shown as 0)."""
        flat = numbers([x for row in rows for x in row], digits)
        width = len(rows[0])
        latex = [[_latex_number(x) for x in flat[i : i + width]] for i in range(0, len(flat), width)]
        pieces, w, top, bottom, brackets = bracketed(
            [[self._draw(x) for x in row] for row in latex], self._draw(f"{lhs} =")
        )
        return self._svg(compose(pieces, w, top, bottom, brackets, f"{lhs} = {_bmatrix(latex)}"))


def _untypeset(text: str) -> bool:
    """Longer than UNTYPESET characters, or than FOLD with measured numbers: named by its size."""
    return len(text) > UNTYPESET or (len(text) > FOLD and bool(_MEASURED.search(text)))


def _width(row: list[Drawing]) -> float:
    return sum(d.width for d in row)


def _bmatrix(rows) -> str:
    """The LaTeX of a matrix of LaTeX entries (the label of its drawing)."""
    return r"\begin{bmatrix}" + r" \\ ".join(" & ".join(row) for row in rows) + r"\end{bmatrix}"


_UNSUPERSCRIPT = {v: k for k, v in zip("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")}


def _latex_number(text: str) -> str:
    """`number`'s text as LaTeX: ``1.5×10⁻⁷`` -> ``1.5 \\times 10^{-7}``."""
    mantissa, times, exponent = text.partition("×10")
    if not times:
        return text
    return rf"{mantissa} \times 10^{{{''.join(_UNSUPERSCRIPT[c] for c in exponent)}}}"


def readable(text) -> str:
    """A sympy string made easier to read: powers as superscripts, products as a middle dot.

    Only a ``*`` between two operands is a product (sympy writes ``3*sin(q3)``): the star of
    prose such as ``U2* = 0.3`` or ``(U2*)`` stays.
    """
    text = str(text)
    text = re.sub(r"\*\*(-?\d+)", lambda m: m.group(1).translate(SUPERSCRIPT), text)
    return re.sub(r"(?<=[\w)])\*(?=[\w(])", "·", text)
