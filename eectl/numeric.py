"""The one place where sympy expressions become numpy functions."""

from __future__ import annotations

import numpy as np
import sympy

from eectl.trigform import normalized


def lambdify(exprs, args):
    """Compile a list of sympy expressions (or matrices) into one numpy function.

    Parameters
    ----------
    exprs : list of sympy.Expr or sympy.Matrix
    args : sequence of sympy.Symbol
        Positional arguments of the compiled function.

    Returns
    -------
    callable
        ``f(*values)`` returning a list with one float array per expression,
        broadcast against the arguments (a constant expression gives a full
        array, not a scalar), matrices as arrays of shape ``(rows, cols, ...)``;
        ``f.at(*floats)`` the same at one point, faster.
    """
    flat, shapes = [], []
    for expr in exprs:
        if isinstance(expr, sympy.MatrixBase):
            shapes.append(expr.shape)
            flat.extend(expr)
        else:
            shapes.append(None)
            flat.append(sympy.sympify(expr))
    compiled = sympy.lambdify(list(args), flat, modules="numpy", cse=True)
    scalar = []  # the math-module version, compiled on first use

    def at(*values):
        """The same at one point of floats, as arrays of the shapes above: without numpy's
        per-call overhead (the right-hand sides of the simulations call it thousands of times)."""
        if not scalar:
            scalar.append(sympy.lambdify(list(args), flat, modules="math", cse=True))
        try:
            out = scalar[0](*values)
        except (ValueError, ZeroDivisionError, OverflowError):  # math raises where numpy gives inf/nan
            return evaluate(*values)
        result, i = [], 0
        for s in shapes:
            size = 1 if s is None else s[0] * s[1]
            part = np.array(out[i : i + size], dtype=float)
            result.append(part[0] if s is None else part.reshape(s))
            i += size
        return result

    def evaluate(*values):
        values = [np.asarray(v, dtype=float) for v in values]
        shape = np.broadcast_shapes(*(v.shape for v in values)) if values else ()
        with np.errstate(all="ignore"):
            out = compiled(*values)
        out = [np.broadcast_to(np.asarray(x, dtype=float), shape) for x in out]
        result, i = [], 0
        for s in shapes:
            if s is None:
                result.append(out[i])
                i += 1
            else:
                size = s[0] * s[1]
                result.append(np.stack(out[i : i + size]).reshape(s + shape))
                i += size
        return result

    evaluate.at = at
    return evaluate


class GridFunction:
    """A quotient N/D of expressions in some coordinates, evaluated on tensor grids.

    A part that is a trigonometric polynomial with numeric coefficients,
    sum_k c_k exp(i k.q), is evaluated as Re(E_1 C E_2^T ...) with
    E_j[n, p] = exp(i k_p q_j[n]): a product of small matrices per grid, so its
    cost grows with the number of grid points times the number of distinct
    frequencies of one coordinate.  Any other part goes through ``lambdify``.

    Attributes
    ----------
    scale_num, scale_den : float
        Bounds of |N| and |D| (the l1 norm of the Fourier coefficients, or the
        largest value on a coarse grid): a value below 1e-9 times the scale is zero.
    """

    def __init__(self, expr, coords, ranges):
        num, den = sympy.fraction(normalized(expr))
        self.num, self.den = num, den
        self.coords = list(coords)
        self._num = _grid_part(num, self.coords)
        self._den = _grid_part(den, self.coords)
        coarse = [np.linspace(lo, hi, 33) for lo, hi in ranges]
        self.scale_num = self._num.scale(coarse)
        self.scale_den = self._den.scale(coarse)

    def numerator(self, axes):
        """N on the tensor grid of the 1-D arrays ``axes``, shape (len(a) for a in axes)."""
        return self._num(axes)

    def denominator(self, axes):
        return self._den(axes)


def _grid_part(expr, coords):
    try:
        return _FourierPart(expr, coords)
    except ValueError:
        return _LambdaPart(expr, coords)


class _FourierPart:
    def __init__(self, expr, coords):
        terms = {}
        for term in sympy.Add.make_args(sympy.expand(expr)):
            coeff, rest = term.as_independent(*coords, as_Add=False)
            if not coeff.is_number:
                raise ValueError("symbolic coefficient")
            if rest == 1:
                k, c = (0,) * len(coords), complex(coeff)
            elif isinstance(rest, (sympy.cos, sympy.sin)):
                k = _frequencies(rest.args[0], coords)
                # a cos(t) + b sin(t) = Re((a - i b) e^{i t})
                c = complex(coeff) if isinstance(rest, sympy.cos) else -1j * complex(coeff)
            else:
                raise ValueError("not a Fourier term")
            terms[k] = terms.get(k, 0) + c
        self.freqs = [sorted({k[d] for k in terms}) for d in range(len(coords))]
        index = [{f: i for i, f in enumerate(fs)} for fs in self.freqs]
        self.C = np.zeros([len(fs) for fs in self.freqs] or [1], dtype=complex)
        for k, c in terms.items():
            self.C[tuple(index[d][k[d]] for d in range(len(coords)))] += c

    def scale(self, coarse):
        return float(np.abs(self.C).sum())

    def __call__(self, axes):
        if not axes:
            return np.asarray(self.C.real.sum())
        E = [np.exp(1j * np.outer(axis, fs)) for axis, fs in zip(axes, self.freqs)]  # (points, freqs)
        out = self.C
        for Ed in E[:-1]:
            out = np.tensordot(out, Ed, axes=([0], [1]))  # leading frequency index -> points
        # out: (K_last, N_1, ..., N_{d-1}); the last, largest product in real arithmetic:
        # Re(A B) = [Re A, Im A] [Re B; -Im B]
        A = np.moveaxis(out, 0, -1)
        lead = A.shape[:-1]
        A = A.reshape(-1, A.shape[-1])
        B = E[-1].T
        real = np.hstack([A.real, A.imag]) @ np.vstack([B.real, -B.imag])
        return real.reshape(lead + (len(axes[-1]),))


def _frequencies(angle, coords):
    k = []
    for q in coords:
        c = angle.coeff(q)
        if not c.is_Integer:
            raise ValueError("non-integer frequency")
        k.append(int(c))
    if sympy.expand(angle - sum(ki * q for ki, q in zip(k, coords))) != 0:
        raise ValueError("angle with an offset or other symbols")
    return tuple(k)


class _LambdaPart:
    def __init__(self, expr, coords):
        self._f = lambdify([expr], coords)

    def __call__(self, axes):
        mesh = np.meshgrid(*axes, indexing="ij", sparse=True)
        shape = tuple(len(a) for a in axes)
        return np.broadcast_to(self._f(*mesh)[0], shape)

    def scale(self, coarse):
        values = np.abs(self(coarse))
        finite = values[np.isfinite(values)]
        return float(finite.max()) if finite.size else 1.0
