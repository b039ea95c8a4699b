"""Profile expressions in scene files (e.g. a spontaneous curvature profile ``C(s)``).

A config value such as ``"0.5 * tanh((s - 1.2) / 0.1) + 1"`` is parsed by Python's
:mod:`ast` and checked against a whitelist before anything is evaluated; it is never
passed to ``eval``. Allowed:

* numbers (int, float; not bool, complex or strings), ``pi`` and ``e``;
* the variable names the caller declares (e.g. ``s``, ``r``, ``z``);
* ``+ - * / **``, unary ``-`` and ``+``, parentheses;
* the functions ``tanh exp sin cos sqrt abs log min max`` (``min``/``max`` take two or
  more arguments and act elementwise).

Anything else (attribute access, subscripts, calls of other names or of expressions,
keyword arguments, lambdas, comprehensions, comparisons, strings, ...) raises
:class:`~phasefield_vesicle.errors.ConfigError`. The checked tree is compiled to a plain
Python closure over numpy functions, so the result is vectorized: arrays in, an array
of their broadcast shape out.

    >>> f = compile_expression("1 + 0.5 * tanh((s - 1) / 0.1)", ["s"])
    >>> f(s=np.array([0.0, 1.0]))  # array([0.5, 1. ])
"""

from __future__ import annotations

import ast
import math
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

#: Longest expression text accepted (a config value, not a program).
MAX_LENGTH = 2000
#: Deepest nesting of the syntax tree accepted. (All arithmetic is in floats, so
#: ``9 ** 9 ** 9`` overflows to inf at once instead of building a huge integer.)
MAX_DEPTH = 200

FUNCTIONS: dict[str, tuple[Callable, tuple[int, int | None]]] = {
    # name: (numpy function, (least, most) number of arguments; None = no upper bound)
    "tanh": (np.tanh, (1, 1)),
    "exp": (np.exp, (1, 1)),
    "sin": (np.sin, (1, 1)),
    "cos": (np.cos, (1, 1)),
    "sqrt": (np.sqrt, (1, 1)),
    "abs": (np.abs, (1, 1)),
    "log": (np.log, (1, 1)),
    "min": (None, (2, None)),
    "max": (None, (2, None)),
}
CONSTANTS = {"pi": math.pi, "e": math.e}

_BINARY = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.true_divide,
    ast.Pow: np.power,
}
_UNARY = {ast.USub: np.negative, ast.UAdd: np.positive}


def _elementwise(fn):
    def reduce(*args):
        out = args[0]
        for a in args[1:]:
            out = fn(out, a)
        return out

    return reduce


_REDUCERS = {"min": _elementwise(np.minimum), "max": _elementwise(np.maximum)}


@dataclass(frozen=True)
class Expression:
    """A checked expression: ``expr(**values)`` or ``expr(*values)`` in declared order."""

    text: str
    variables: tuple[str, ...]
    _fn: Callable

    def __call__(self, *args, **kwargs) -> np.ndarray | float:
        if len(args) > len(self.variables):
            raise TypeError(f"{self.text!r} takes {len(self.variables)} variables")
        values = dict(zip(self.variables, args, strict=False))
        for k, v in kwargs.items():
            if k not in self.variables or k in values:
                raise TypeError(f"{self.text!r}: unexpected or repeated variable {k!r}")
            values[k] = v
        missing = [v for v in self.variables if v not in values]
        if missing:
            raise TypeError(f"{self.text!r}: missing variable(s) {', '.join(missing)}")
        arrays = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        with np.errstate(all="ignore"):
            out = self._fn(arrays)
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values())) if arrays else ()
        return np.broadcast_to(np.asarray(out, dtype=float), shape).copy() if shape else \
            float(out)


def compile_expression(text: str, variables: Iterable[str], source: str = "<expression>",
                       key: str | None = None) -> Expression:
    """Parse and check ``text``; return a vectorized callable of ``variables``.

    Raises :class:`ConfigError` (``source: key: message``, one line) for anything that
    is not an arithmetic expression of the declared variables and whitelisted functions.
    """
    variables = tuple(variables)
    for v in variables:
        if not v.isidentifier() or v in FUNCTIONS or v in CONSTANTS:
            raise ValueError(f"bad variable name {v!r}")

    def fail(message: str):
        allowed = ", ".join(variables) if variables else "none"
        raise ConfigError(source, key, f"{message} in expression {_short(text)}; allowed: "
                          f"numbers, variables ({allowed}), pi, e, + - * / **, "
                          f"{', '.join(FUNCTIONS)}")

    if not isinstance(text, str):
        raise ConfigError(source, key, f"expected an expression string, got {text!r}")
    if len(text) > MAX_LENGTH:
        fail(f"longer than {MAX_LENGTH} characters")
    if not text.strip():
        fail("empty")
    try:
        with warnings.catch_warnings():  # e.g. invalid escapes in string literals
            warnings.simplefilter("ignore")
            tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError) as err:  # ValueError: null bytes
        fail(f"syntax error ({getattr(err, 'msg', err)})")
    except RecursionError:
        fail("nested too deeply")

    def build(node: ast.AST, depth: int) -> Callable[[dict], object]:
        if depth > MAX_DEPTH:
            fail("nested too deeply")
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool) or not isinstance(value, int | float):
                fail(f"literal {value!r} is not a real number")
            try:
                value = float(value)
            except OverflowError:  # an integer literal beyond the float range
                value = math.inf
            if not math.isfinite(value):
                fail("non-finite literal")
            return lambda env: value
        if isinstance(node, ast.Name):
            name = node.id
            if name in variables:
                return lambda env: env[name]
            if name in CONSTANTS:
                value = CONSTANTS[name]
                return lambda env: value
            if name in FUNCTIONS:
                fail(f"function '{name}' used without a call")
            fail(f"unknown name '{name}'")
        if isinstance(node, ast.BinOp):
            op = _BINARY.get(type(node.op))
            if op is None:
                fail(f"operator '{type(node.op).__name__}' not allowed")
            left, right = build(node.left, depth + 1), build(node.right, depth + 1)
            return lambda env: op(left(env), right(env))
        if isinstance(node, ast.UnaryOp):
            op = _UNARY.get(type(node.op))
            if op is None:
                fail(f"operator '{type(node.op).__name__}' not allowed")
            operand = build(node.operand, depth + 1)
            return lambda env: op(operand(env))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                fail("only the listed functions may be called")
            name = node.func.id
            if name not in FUNCTIONS:
                fail(f"function '{name}' not allowed")
            if node.keywords:
                fail(f"keyword arguments to '{name}' not allowed")
            if any(isinstance(a, ast.Starred) for a in node.args):
                fail(f"starred arguments to '{name}' not allowed")
            fn, (least, most) = FUNCTIONS[name]
            n = len(node.args)
            if n < least or (most is not None and n > most):
                want = str(least) if least == most else f"at least {least}"
                fail(f"'{name}' takes {want} argument(s), got {n}")
            args = [build(a, depth + 1) for a in node.args]
            if fn is None:
                reduce = _REDUCERS[name]
                return lambda env: reduce(*(a(env) for a in args))
            (arg,) = args
            return lambda env: fn(arg(env))
        fail(f"'{type(node).__name__}' not allowed")

    fn = build(tree.body, 0)
    return Expression(text, variables, fn)


def _short(text: object, n: int = 60) -> str:
    s = repr(text)
    return s if len(s) <= n else s[: n - 4] + "...'"


__all__ = ["CONSTANTS", "FUNCTIONS", "Expression", "compile_expression"]
