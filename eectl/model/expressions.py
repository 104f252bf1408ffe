"""The grammar of expressions in robot files, producing sympy objects.

An expression is built from numbers (``2``, ``0.5``, ``1e-3``), names, the
constant ``pi``, the binary operators ``+ - * / **``, unary ``+ -``,
parentheses and the one-argument functions ``sin cos tan sqrt exp``::

    expression := term (("+" | "-") term)*
    term       := unary (("*" | "/") unary)*
    unary      := ("+" | "-") unary | power
    power      := primary ("**" unary)?
    primary    := number | name | function "(" expression ")" | "(" expression ")"

Precedence is Python's: ``-2**2`` is -4, ``2**-1`` is 1/2.  The text is
tokenized and parsed here, by hand; nothing reaches ``eval``, ``exec``,
``compile``, ``sympify`` or ``parse_expr``, so an expression can never run
code.  Input that could make sympy work for long is refused up front:
exponent towers (``**`` or ``exp`` inside an exponent or inside ``exp``),
numeric powers with more than about 300 digits, integer literals over 100
digits, functions of numbers too large to evaluate in double precision,
texts over 2000 characters, nesting deeper than 50.  Only the ASCII digits
0-9 make numbers.
"""

from __future__ import annotations

import keyword
import math
import re
import types
from collections.abc import Mapping
from dataclasses import dataclass

import mpmath
import sympy

from eectl.errors import ExpressionError

FUNCTIONS = types.MappingProxyType(
    {"sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan, "sqrt": sympy.sqrt, "exp": sympy.exp}
)
"""The functions of the grammar, by name (each takes one argument)."""

MAX_LENGTH = 2000
MAX_DEPTH = 50
MAX_LITERAL_DIGITS = 100
MAX_DIGITS = 300
MAX_SYMBOLIC_EXPONENT = 100

_DIGITS = "0123456789"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NUMBER = re.compile(r"(?P<int>[0-9]*)(?:\.(?P<frac>[0-9]*))?(?:[eE](?P<exp>[+-]?[0-9]+))?")
_OPERATORS = ("**", "+", "-", "*", "/", "(", ")")
_REFUSED_CHARACTERS = {
    ".": "attribute access is not accepted",
    "[": "brackets [] are not accepted",
    "]": "brackets [] are not accepted",
    "{": "braces {} are not accepted",
    "}": "braces {} are not accepted",
    ",": "commas are not accepted (every function takes one argument)",
    "'": "strings are not accepted",
    '"': "strings are not accepted",
    ";": "';' is not accepted",
    "=": "'=' is not accepted",
    ":": "':' is not accepted",
}
_NOT_FINITE = (sympy.zoo, sympy.oo, -sympy.oo, sympy.nan)


@dataclass(frozen=True)
class _Token:
    kind: str  # "number", "name", "op" or "end"
    text: str
    position: int  # 1-based column, for messages


@dataclass(frozen=True)
class _Value:
    """A parsed subexpression, and whether it contains ``**`` (for towers)."""

    expr: sympy.Expr
    has_power: bool = False


def check_name(text: str) -> None:
    """Refuse a name that an expression could not refer to.

    Parameters
    ----------
    text : str
        A candidate name for a parameter or a joint coordinate.

    Raises
    ------
    ExpressionError
        If `text` is not an ASCII identifier, is a Python keyword, ``pi``
        or a function name.

    Examples
    --------
    >>> check_name("q1")
    >>> check_name("pi")
    Traceback (most recent call last):
    ...
    eectl.errors.ExpressionError: 'pi' is reserved (the constant pi)
    """
    if not _NAME.fullmatch(text):
        raise ExpressionError(f"{text!r} is not a valid name (letters, digits and '_', not starting with a digit)")
    if keyword.iskeyword(text):
        raise ExpressionError(f"{text!r} is reserved (a Python keyword)")
    if text == "pi":
        raise ExpressionError("'pi' is reserved (the constant pi)")
    if text in FUNCTIONS:
        raise ExpressionError(f"{text!r} is reserved (a function name)")


def parse_expression(text: str, names: Mapping[str, sympy.Expr]) -> sympy.Expr:
    """Parse an expression of the robot-file grammar into a sympy object.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"m3*l**2/12"``.
    names : Mapping[str, sympy.Expr]
        What each name stands for (a Symbol or a value); ``pi`` is always
        the constant.

    Returns
    -------
    sympy.Expr
        The exact, finite value of the expression.

    Raises
    ------
    ExpressionError
        If `text` is outside the grammar, too large, or not finite; the
        message says what is wrong.

    Examples
    --------
    >>> l = sympy.Symbol("l", real=True)
    >>> parse_expression("0.5*l**2 - 2**-1", {"l": l})
    l**2/2 - 1/2
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression too long ({len(text)} characters, at most {MAX_LENGTH})")
    if not text.strip():
        raise ExpressionError("empty expression")
    expr = _Parser(_tokenize(text), names).parse()
    if expr.has(*_NOT_FINITE):
        raise ExpressionError("the expression is not finite (division by zero?)")
    return expr


def exact_number(value: int | float) -> sympy.Expr:
    """Make a TOML number exact.

    Integers become sympy Integers; a float becomes the Rational of its
    shortest repr, except the double nearest to p*pi/q (|p| <= 24,
    1 <= q <= 12, p != 0), which becomes p*pi/q exactly.  So does the double
    that Python computes as ``p * math.pi / q``, which can be one unit in
    the last place away (``math.pi / 3`` is not the double nearest to pi/3).

    Parameters
    ----------
    value : int or float
        A number as read from TOML (not a bool).

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExpressionError
        If `value` is a bool, not a number, NaN or infinite.

    Examples
    --------
    >>> exact_number(0.1), exact_number(1.5707963267948966), exact_number(3)
    (1/10, pi/2, 3)
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ExpressionError(f"expected a number, got {type(value).__name__}")
    if isinstance(value, int):
        return sympy.Integer(value)
    if not math.isfinite(value):
        raise ExpressionError(f"{value!r} is not a finite number")
    if value in _PI_MULTIPLES:
        p, q = _PI_MULTIPLES[value]
        return sympy.Rational(p, q) * sympy.pi
    return sympy.Rational(repr(value))


def _pi_multiples() -> Mapping[float, tuple[int, int]]:
    """Doubles that stand for p*pi/q, |p| <= 24, 1 <= q <= 12, p != 0: (p, q) (numbers, not
    sympy expressions: the table is built at import)."""
    table = {}
    with mpmath.workprec(120):
        for q in range(1, 13):
            for p in range(-24, 25):
                if p:
                    exact = (p, q)  # sympy.Rational reduces it
                    table.setdefault(p * math.pi / q, exact)
                    table[float(mpmath.pi * p / q)] = exact  # the nearest double wins
    return types.MappingProxyType(table)


_PI_MULTIPLES = _pi_multiples()


def _tokenize(text: str) -> list[_Token]:
    tokens = []
    i = 0
    while i < len(text):
        char = text[i]
        if char.isspace():
            i += 1
        elif char in _DIGITS or (char == "." and text[i + 1 : i + 2] in _DIGITS and text[i + 1 : i + 2]):
            match = _NUMBER.match(text, i)
            tokens.append(_Token("number", match.group(), i + 1))
            i = match.end()
        elif name := _NAME.match(text, i):
            tokens.append(_Token("name", name.group(), i + 1))
            i = name.end()
        elif op := next((op for op in _OPERATORS if text.startswith(op, i)), None):
            tokens.append(_Token("op", op, i + 1))
            i += len(op)
        elif char in _REFUSED_CHARACTERS:
            raise ExpressionError(f"{_REFUSED_CHARACTERS[char]} (at column {i + 1})")
        elif char.isdigit() or char.isnumeric():
            raise ExpressionError(f"unexpected character {char!r} at column {i + 1} (only the digits 0-9 are numbers)")
        else:
            raise ExpressionError(f"unexpected character {char!r} at column {i + 1}")
    tokens.append(_Token("end", "", len(text) + 1))
    return tokens


def _number(token: _Token) -> sympy.Rational:
    """The exact value of a number literal, refusing huge ones."""
    match = _NUMBER.fullmatch(token.text)
    whole, fraction, exponent = match["int"], match["frac"] or "", match["exp"]
    mantissa_digits = (whole + fraction).lstrip("0")
    if len(whole) + len(fraction) > MAX_LITERAL_DIGITS:
        raise ExpressionError(f"number too large: {token.text[:20]}... has more than {MAX_LITERAL_DIGITS} digits")
    if exponent is not None and len(exponent.lstrip("+-").lstrip("0")) > 4:
        raise ExpressionError(f"number too large: exponent of {token.text!r}")
    shift = int(exponent or 0) - len(fraction)
    mantissa = int(whole + fraction)
    if mantissa and len(mantissa_digits) + shift > MAX_DIGITS:
        raise ExpressionError(f"number too large: {token.text!r} has more than {MAX_DIGITS} digits")
    if mantissa and shift < -MAX_DIGITS:
        raise ExpressionError(
            f"number too small to keep exactly: {token.text!r} needs more than {MAX_DIGITS} decimal places"
        )
    if shift >= 0:
        return sympy.Integer(mantissa * 10**shift)
    return sympy.Rational(mantissa, 10**-shift)


def _describe(token: _Token) -> str:
    if token.kind == "end":
        return "unexpected end of the expression"
    return f"unexpected {token.text!r} at column {token.position}"


class _Parser:
    """Recursive descent over a token list; one instance per expression."""

    def __init__(self, tokens: list[_Token], names: Mapping[str, sympy.Expr]):
        self._tokens = tokens
        self._names = names
        self._index = 0
        self._depth = 0

    def parse(self) -> sympy.Expr:
        value = self._expression()
        if self._peek().kind != "end":
            raise ExpressionError(_describe(self._peek()))
        return value.expr

    def _peek(self) -> _Token:
        return self._tokens[self._index]

    def _take(self) -> _Token:
        token = self._tokens[self._index]
        self._index += 1
        return token

    def _accept(self, *ops: str) -> str | None:
        token = self._peek()
        if token.kind == "op" and token.text in ops:
            self._index += 1
            return token.text
        return None

    def _expect_close(self) -> None:
        if self._accept(")") is None:
            raise ExpressionError(_describe(self._peek()) + " (expected ')')")

    def _expression(self) -> _Value:
        left = self._term()
        while op := self._accept("+", "-"):
            right = self._term()
            expr = left.expr + right.expr if op == "+" else left.expr - right.expr
            left = _Value(expr, left.has_power or right.has_power)
        return left

    def _term(self) -> _Value:
        left = self._unary()
        while op := self._accept("*", "/"):
            right = self._unary()
            expr = left.expr * right.expr if op == "*" else left.expr / right.expr
            left = _Value(expr, left.has_power or right.has_power)
        return left

    def _unary(self) -> _Value:
        # Every level of nesting passes through here: bounding the depth
        # bounds the recursion, so hostile input never reaches RecursionError.
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise ExpressionError(f"expression nested too deeply (more than {MAX_DEPTH} levels)")
        if op := self._accept("+", "-"):
            operand = self._unary()
            value = operand if op == "+" else _Value(-operand.expr, operand.has_power)
        else:
            value = self._power()
        self._depth -= 1
        return value

    def _power(self) -> _Value:
        base = self._primary()
        if self._accept("**") is None:
            return base
        exponent = self._unary()
        if exponent.has_power:
            raise ExpressionError("exponent towers are not accepted (a ** inside an exponent)")
        return _Value(_checked_power(base.expr, exponent.expr), True)

    def _primary(self) -> _Value:
        token = self._take()
        if token.kind == "number":
            return _Value(_number(token))
        if token.kind == "name":
            return self._name(token)
        if token.kind == "op" and token.text == "(":
            value = self._expression()
            self._expect_close()
            return value
        raise ExpressionError(_describe(token))

    def _name(self, token: _Token) -> _Value:
        name = token.text
        if self._accept("("):
            if name not in FUNCTIONS:
                raise ExpressionError(f"function {name!r} is not allowed (allowed: {' '.join(FUNCTIONS)})")
            argument = self._expression()
            self._expect_close()
            if name == "exp":
                # exp(x) is a power: exp of a power, or a power of exp, is a tower
                if argument.has_power:
                    raise ExpressionError("exponent towers are not accepted (a ** or exp inside exp)")
                return _Value(_checked_function(name, argument.expr), True)
            return _Value(_checked_function(name, argument.expr), argument.has_power)
        if name in FUNCTIONS:
            raise ExpressionError(f"function {name!r} needs an argument in parentheses")
        if keyword.iskeyword(name):
            raise ExpressionError(f"Python keyword {name!r} is not accepted")
        if name == "pi":
            return _Value(sympy.pi)
        if name not in self._names:
            known = ", ".join(sorted(self._names)) or "none besides pi"
            raise ExpressionError(f"unknown name {name!r} (known: {known})")
        return _Value(self._names[name])


#: Largest |argument| of a function of a number: beyond it a double carries no digit of
#: sin, cos or tan, and exp overflows (e^709.78 is the largest double).
MAX_ARGUMENT = {"sin": 1e6, "cos": 1e6, "tan": 1e6, "exp": 700.0, "sqrt": 1e300}


def _checked_function(name: str, argument: sympy.Expr) -> sympy.Expr:
    """``name(argument)``, refused when the argument is a number too large to evaluate."""
    if not argument.free_symbols:
        _check_argument(name, argument)
    return FUNCTIONS[name](argument)


def _check_argument(name: str, argument: sympy.Expr) -> None:
    value = abs(complex(sympy.N(argument, 30)))
    if not value <= MAX_ARGUMENT[name]:
        raise ExpressionError(f"argument of {name} too large ({value:.3g}; at most {MAX_ARGUMENT[name]:g})")


def check_arguments(expr: sympy.Expr) -> None:
    """Refuse a function of a number too large to evaluate anywhere in ``expr``.

    For expressions whose parameters have been replaced by their values
    (a parameter can carry a large number into ``sin(x)``).
    """
    for name, function in FUNCTIONS.items():
        if name == "sqrt":
            continue  # sympy writes sqrt as a power; its argument is bounded by the digit limits
        for call in expr.atoms(function):
            if not call.args[0].free_symbols:
                _check_argument(name, call.args[0])


def _checked_power(base: sympy.Expr, exponent: sympy.Expr) -> sympy.Expr:
    """``base**exponent``, refused when sympy would build a huge number."""
    if exponent.is_Rational:
        # The digits of the numbers in the result are about |exponent| times
        # the digits of the rational numbers in the base (sympy distributes
        # integer powers over products).
        height = sum(math.log10(max(abs(r.p), abs(r.q))) for r in base.atoms(sympy.Rational))
        if abs(float(exponent)) * height > MAX_DIGITS:
            raise ExpressionError(f"number too large: a power with more than {MAX_DIGITS} digits")
        if base.free_symbols and abs(exponent) > MAX_SYMBOLIC_EXPONENT:
            raise ExpressionError(f"exponent too large ({exponent}; at most {MAX_SYMBOLIC_EXPONENT} on a symbol)")
    return base**exponent
