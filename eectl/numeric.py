"""The one place where sympy expressions become numpy functions."""

from __future__ import annotations

import numpy as np
import sympy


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
        array, not a scalar), matrices as arrays of shape ``(rows, cols, ...)``.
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

    return evaluate
