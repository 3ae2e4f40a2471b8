"""A small, safe expression language: numbers in files and Function terms.

Fuzzy files hold formulas in two places: MATLAB ``.fis`` numbers are MATLAB
expressions in real files (``Range=[-pi/4 pi/4]``), and FuzzyLite's
``Function`` term and jFuzzyLogic's ``FUNCTION`` membership are formulas in
``x`` (FuzzyLite: also in other variables, which pipetrack rejects). This
module tokenizes such text, parses it by recursive descent into a tree of
:class:`Node` values and evaluates the tree with NumPy, element-wise over
arrays. Nothing is ever passed to ``eval`` or ``exec``: a name that is not a
known function, constant or allowed variable is a
:class:`~pipetrack.errors.FuzzyError`, and so is any other character.

Grammar, loosest binding first (FuzzyLite's precedence, ``pyfuzzylite``
``factory.FunctionFactory``; jFuzzyLogic's ``Fcl.g`` ``fun_math`` has the
same arithmetic levels)::

    or      := and ("or" and)*
    and     := sum ("and" sum)*
    sum     := product (("+" | "-") product)*
    product := unary (("*" | "/" | "%") unary)*
    unary   := ("-" | "+") unary | power
    power   := prefix (("^" | "**") unary)?       (right-associative)
    prefix  := ("!" | "~") prefix | atom
    atom    := number | name | name "(" [or ("," or)*] ")" | "(" or ")"

so ``-x^2`` is ``-(x^2)`` and ``2^-1`` is 0.5. ``and``/``or`` are logical
(1.0 or 0.0, non-zero is true), as FuzzyLite's ``np.logical_and``;
``!`` is logical NOT, ``~`` negation.

Function sets (:data:`FUNCTION_SETS`):

``"arithmetic"``
    Numbers, ``pi``, ``Inf``/``inf``, ``NaN``/``nan``, ``eps``, unary ``+ -``,
    ``+ - * / ^`` and parentheses: the safe subset of MATLAB numbers.
``"fuzzylite"``
    FuzzyLite 8's built-ins: ``abs acos acosh asin asinh atan atan2 atanh
    ceil cos cosh eq exp fabs floor fmod ge gt le log log10 log1p lt max min
    neq pow round sin sinh sqrt tan tanh`` and the constants ``pi`` and ``e``.
``"jfuzzylogic"``
    jFuzzyLogic's ``FUNCTION`` functions: ``exp ln log sin cos tan abs``
    (``ln`` natural, ``log`` base 10, as ``FuncLn``/``FuncLog``), in any
    case (``SIN``: ``MembershipFunctionFuncion`` compares them ignoring case);
    its ``%`` is Java's, the sign of the dividend (``np.fmod``), where the
    other sets' is the sign of the divisor (``np.remainder``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipetrack.errors import FuzzyError

__all__ = [
    "FUNCTION_SETS",
    "MAX_DEPTH",
    "MAX_LENGTH",
    "Binary",
    "Call",
    "Expression",
    "Name",
    "Node",
    "Num",
    "Unary",
    "affine",
    "bind_names",
    "parse",
    "parse_number",
    "to_fuzzylite",
]

FloatArray = npt.NDArray[np.float64]

MAX_LENGTH = 10_000
"""Longest expression text accepted (characters)."""

MAX_DEPTH = 100
"""Deepest nesting accepted (parentheses, unary operators, calls)."""


def _np1(fn: Callable[..., object]) -> Callable[..., FloatArray]:
    def call(*args: FloatArray) -> FloatArray:
        with np.errstate(all="ignore"):
            return np.asarray(fn(*args), dtype=np.float64)

    return call


def _cmp(fn: Callable[[FloatArray, FloatArray], object]) -> Callable[..., FloatArray]:
    def call(a: FloatArray, b: FloatArray) -> FloatArray:
        with np.errstate(all="ignore"):
            return np.asarray(fn(a, b), dtype=np.float64)

    return call


_FUZZYLITE: dict[str, tuple[int, Callable[..., FloatArray]]] = {
    "abs": (1, _np1(np.fabs)),
    "fabs": (1, _np1(np.fabs)),
    "acos": (1, _np1(np.arccos)),
    "acosh": (1, _np1(np.arccosh)),
    "asin": (1, _np1(np.arcsin)),
    "asinh": (1, _np1(np.arcsinh)),
    "atan": (1, _np1(np.arctan)),
    "atanh": (1, _np1(np.arctanh)),
    "atan2": (2, _np1(np.arctan2)),
    "ceil": (1, _np1(np.ceil)),
    "floor": (1, _np1(np.floor)),
    "round": (1, _np1(np.round)),
    "cos": (1, _np1(np.cos)),
    "cosh": (1, _np1(np.cosh)),
    "sin": (1, _np1(np.sin)),
    "sinh": (1, _np1(np.sinh)),
    "tan": (1, _np1(np.tan)),
    "tanh": (1, _np1(np.tanh)),
    "exp": (1, _np1(np.exp)),
    "log": (1, _np1(np.log)),
    "log10": (1, _np1(np.log10)),
    "log1p": (1, _np1(np.log1p)),
    "sqrt": (1, _np1(np.sqrt)),
    "pow": (2, _np1(np.float_power)),
    "fmod": (2, _np1(np.fmod)),
    "min": (2, _np1(np.minimum)),
    "max": (2, _np1(np.maximum)),
    "eq": (2, _cmp(np.equal)),
    "neq": (2, _cmp(np.not_equal)),
    "gt": (2, _cmp(np.greater)),
    "ge": (2, _cmp(np.greater_equal)),
    "lt": (2, _cmp(np.less)),
    "le": (2, _cmp(np.less_equal)),
}
_JFUZZYLOGIC: dict[str, tuple[int, Callable[..., FloatArray]]] = {
    "exp": (1, _np1(np.exp)),
    "ln": (1, _np1(np.log)),
    "log": (1, _np1(np.log10)),
    "sin": (1, _np1(np.sin)),
    "cos": (1, _np1(np.cos)),
    "tan": (1, _np1(np.tan)),
    "abs": (1, _np1(np.fabs)),
}
_ARITH_CONSTANTS = {
    "pi": math.pi,
    "inf": math.inf,
    "Inf": math.inf,
    "nan": math.nan,
    "NaN": math.nan,
    "eps": 2.220446049250313e-16,
}

FUNCTION_SETS: dict[str, tuple[dict[str, tuple[int, Callable[..., FloatArray]]], dict[str, float]]]
FUNCTION_SETS = {
    "arithmetic": ({}, _ARITH_CONSTANTS),
    "fuzzylite": (_FUZZYLITE, {"pi": math.pi, "e": math.e}),
    "jfuzzylogic": (_JFUZZYLOGIC, {"pi": math.pi, "e": math.e}),
}
"""Name -> (functions by name with their arity, constants by name)."""


# ---------------------------------------------------------------------------
# the tree


@dataclass(frozen=True)
class Node:
    """A node of an expression tree."""


@dataclass(frozen=True)
class Num(Node):
    """A number (a literal or a constant)."""

    value: float


@dataclass(frozen=True)
class Name(Node):
    """A variable, looked up in the evaluation's environment."""

    name: str


@dataclass(frozen=True)
class Unary(Node):
    """``-a``, ``+a``, ``!a`` (logical not) or ``~a`` (negation)."""

    op: str
    arg: Node


@dataclass(frozen=True)
class Binary(Node):
    """``a op b`` for ``+ - * / % ^ and or``."""

    op: str
    left: Node
    right: Node


@dataclass(frozen=True)
class Call(Node):
    """A function call."""

    fn: str
    args: tuple[Node, ...]


_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_.]*)"
    r"|(?P<op>\*\*|[-+*/%^(),!~]))"
)


def _tokens(text: str) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    pos = 0
    n = len(text)
    while pos < n:
        if text[pos].isspace():
            pos += 1
            continue
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise FuzzyError(
                f"expression {_show(text)}: unexpected character {text[pos]!r} at column "
                f"{pos + 1}; expected a number, a name, an operator or a parenthesis"
            )
        kind = m.lastgroup or "op"
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


def _show(text: str) -> str:
    return repr(text if len(text) <= 60 else text[:40] + "...")


_BINARY = {
    "+": np.add,
    "-": np.subtract,
    "*": np.multiply,
    "/": np.true_divide,
    "%": np.remainder,
    "^": np.float_power,
}
# jFuzzyLogic's % is Java's (MffModulus: x1 % x2), the sign of the dividend: fmod
_BINARY_SETS = {"jfuzzylogic": {**_BINARY, "%": np.fmod}}


class _Parser:
    def __init__(
        self,
        text: str,
        functions: dict[str, tuple[int, Callable[..., FloatArray]]],
        constants: dict[str, float],
        variables: frozenset[str] | None,
        logical: bool,
        fold_case: bool = False,
    ) -> None:
        self.text = text
        self.toks = _tokens(text)
        self.pos = 0
        self.functions = functions
        self.constants = constants
        self.variables = variables
        self.logical = logical
        self.fold_case = fold_case  # jFuzzyLogic: SIN, Sin and sin are one function
        self.depth = 0
        self.names: set[str] = set()
        # MATLAB's % starts a comment: no modulo in its arithmetic subset
        self.multiplicative = ("*", "/", "%") if functions else ("*", "/")

    def fail(self, what: str) -> FuzzyError:
        at = self.toks[self.pos][1] if self.pos < len(self.toks) else "the end"
        return FuzzyError(f"expression {_show(self.text)}: found {at!r}; expected {what}")

    def peek(self) -> tuple[str, str] | None:
        return self.toks[self.pos] if self.pos < len(self.toks) else None

    def take(self, value: str) -> bool:
        t = self.peek()
        if t is not None and t[1] == value and (t[0] == "op" or self.logical):
            self.pos += 1
            return True
        return False

    def deeper(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise FuzzyError(
                f"expression {_show(self.text)}: nested more than {MAX_DEPTH} levels deep"
            )

    def parse(self) -> Node:
        if not self.toks:
            raise FuzzyError("expression is empty; expected a number or a formula")
        node = self.or_()
        if self.pos != len(self.toks):
            raise self.fail("an operator or the end of the expression")
        return node

    def or_(self) -> Node:
        node = self.and_()
        while self.logical and self.take("or"):
            node = Binary("or", node, self.and_())
        return node

    def and_(self) -> Node:
        node = self.sum_()
        while self.logical and self.take("and"):
            node = Binary("and", node, self.sum_())
        return node

    def sum_(self) -> Node:
        node = self.product()
        while True:
            t = self.peek()
            if t is not None and t[0] == "op" and t[1] in "+-":
                self.pos += 1
                node = Binary(t[1], node, self.product())
            else:
                return node

    def product(self) -> Node:
        node = self.unary()
        while True:
            t = self.peek()
            if t is not None and t[0] == "op" and t[1] in self.multiplicative:
                self.pos += 1
                node = Binary(t[1], node, self.unary())
            else:
                return node

    def unary(self) -> Node:
        t = self.peek()
        if t is not None and t[0] == "op" and t[1] in "+-":
            self.pos += 1
            self.deeper()
            arg = self.unary()
            self.depth -= 1
            return Unary(t[1], arg)
        return self.power()

    def power(self) -> Node:
        base = self.prefix()
        if self.take("^") or self.take("**"):
            self.deeper()
            exponent = self.unary()
            self.depth -= 1
            return Binary("^", base, exponent)
        return base

    def prefix(self) -> Node:
        t = self.peek()
        if self.logical and t is not None and t[0] == "op" and t[1] in "!~":
            self.pos += 1
            self.deeper()
            arg = self.prefix()
            self.depth -= 1
            return Unary(t[1], arg)
        return self.atom()

    def atom(self) -> Node:
        t = self.peek()
        if t is None:
            raise self.fail("a number, a name or '('")
        kind, value = t
        if kind == "num":
            self.pos += 1
            return Num(float(value))
        if kind == "op" and value == "(":
            self.pos += 1
            self.deeper()
            node = self.or_()
            self.depth -= 1
            if not self.take(")"):
                raise self.fail("')'")
            return node
        if kind == "name":
            self.pos += 1
            nxt = self.peek()
            if nxt is not None and nxt == ("op", "("):
                return self.call(value)
            if value in self.constants:
                return Num(self.constants[value])
            if self.variables is not None and value in self.variables:
                self.names.add(value)
                return Name(value)
            allowed = sorted(self.constants) + sorted(self.variables or ())
            raise FuzzyError(
                f"expression {_show(self.text)}: unknown name {value!r}; expected "
                + (", ".join(allowed) if allowed else "no names")
            )
        raise self.fail("a number, a name or '('")

    def call(self, fn: str) -> Node:
        if self.fold_case:
            fn = fn.lower()
        if fn not in self.functions:
            known = ", ".join(sorted(self.functions)) or "none here"
            raise FuzzyError(
                f"expression {_show(self.text)}: unknown function {fn!r}; expected one of {known}"
            )
        self.pos += 1  # "("
        self.deeper()
        args: list[Node] = []
        if not self.take(")"):
            args.append(self.or_())
            while self.take(","):
                args.append(self.or_())
            if not self.take(")"):
                raise self.fail("',' or ')'")
        self.depth -= 1
        arity = self.functions[fn][0]
        if len(args) != arity:
            raise FuzzyError(
                f"expression {_show(self.text)}: {fn}() takes {arity} argument"
                f"{'s' if arity != 1 else ''}, got {len(args)}"
            )
        return Call(fn, tuple(args))


@dataclass(frozen=True)
class Expression:
    """A parsed formula.

    Attributes
    ----------
    text
        The source text.
    tree
        The root node.
    names
        The variables it uses.
    function_set
        The key of :data:`FUNCTION_SETS` it was parsed with.
    """

    text: str
    tree: Node
    names: frozenset[str]
    function_set: str

    def evaluate(self, env: Mapping[str, npt.ArrayLike] | None = None) -> FloatArray:
        """Evaluate element-wise.

        Parameters
        ----------
        env
            Values of the variables (arrays broadcast together).

        Returns
        -------
        numpy.ndarray
            The result, float64 (NaN/inf where the arithmetic gives them).

        Raises
        ------
        FuzzyError
            A variable missing from ``env``.
        """
        values = {k: np.asarray(v, dtype=np.float64) for k, v in (env or {}).items()}
        missing = self.names - set(values)
        if missing:
            raise FuzzyError(
                f"expression {_show(self.text)}: no value for {', '.join(sorted(missing))}"
            )
        functions = FUNCTION_SETS[self.function_set][0]
        with np.errstate(all="ignore"):
            binary = _BINARY_SETS.get(self.function_set, _BINARY)
            return np.asarray(_eval(self.tree, values, functions, binary), dtype=np.float64)


def _eval(
    node: Node,
    env: Mapping[str, FloatArray],
    functions: dict[str, tuple[int, Callable[..., FloatArray]]],
    binary: Mapping[str, Callable[..., object]] = _BINARY,
) -> FloatArray:
    if isinstance(node, Num):
        return np.asarray(node.value)
    if isinstance(node, Name):
        return env[node.name]
    if isinstance(node, Unary):
        a = _eval(node.arg, env, functions, binary)
        if node.op in ("-", "~"):
            return np.negative(a)
        if node.op == "!":
            return np.asarray(np.logical_not(a), dtype=np.float64)
        return a
    if isinstance(node, Binary):
        a = _eval(node.left, env, functions, binary)
        b = _eval(node.right, env, functions, binary)
        if node.op == "and":
            return np.asarray(np.logical_and(a, b), dtype=np.float64)
        if node.op == "or":
            return np.asarray(np.logical_or(a, b), dtype=np.float64)
        return np.asarray(binary[node.op](a, b), dtype=np.float64)
    assert isinstance(node, Call)
    args = [_eval(a, env, functions, binary) for a in node.args]
    return functions[node.fn][1](*args)


def affine(expr: Expression, names: tuple[str, ...]) -> tuple[tuple[float, ...], float] | None:
    """The formula as ``p . v + c`` over ``names``, if it is affine in them; else None.

    Decided on the tree, exactly: numbers and ``names`` are affine; ``+``,
    ``-``, negation keep it; ``*`` needs a constant side, ``/`` a constant
    divisor; any other operator or function needs constant arguments (it is
    then evaluated). jFuzzyLogic's ``FUNCTION`` singletons whose position is
    affine in the inputs are Sugeno ``linear`` outputs this way.

    Parameters
    ----------
    expr
        The parsed formula.
    names
        The variables, in the order of the coefficients.

    Returns
    -------
    tuple or None
        ``(p, c)``, or None when the formula is not affine (or uses a name
        not in ``names``).
    """
    if not expr.names <= set(names):
        return None
    functions = FUNCTION_SETS[expr.function_set][0]
    index = {n: k for k, n in enumerate(names)}
    zero = (0.0,) * len(names)

    def const(node: Node) -> float:
        with np.errstate(all="ignore"):
            return float(_eval(node, {}, functions, _BINARY_SETS.get(expr.function_set, _BINARY)))

    def walk(node: Node) -> tuple[tuple[float, ...], float] | None:
        if isinstance(node, Num):
            return zero, node.value
        if isinstance(node, Name):
            unit = [0.0] * len(names)
            unit[index[node.name]] = 1.0
            return tuple(unit), 0.0
        if isinstance(node, Unary) and node.op in ("-", "~", "+"):
            a = walk(node.arg)
            if a is None or node.op == "+":
                return a
            return tuple(-v for v in a[0]), -a[1]
        if isinstance(node, Binary) and node.op in ("+", "-", "*", "/"):
            left, right = walk(node.left), walk(node.right)
            if left is None or right is None:
                return None
            (pl, cl), (pr, cr) = left, right
            if node.op in ("+", "-"):
                sign = 1.0 if node.op == "+" else -1.0
                return tuple(a + sign * b for a, b in zip(pl, pr, strict=True)), cl + sign * cr
            if node.op == "*" and not any(pl):
                return tuple(cl * b for b in pr), cl * cr
            if node.op == "*" and not any(pr):
                return tuple(cr * a for a in pl), cl * cr
            if node.op == "/" and not any(pr) and cr != 0.0:
                return tuple(a / cr for a in pl), cl / cr
            return None
        # any other operator or a call: affine only as a constant
        parts = (
            [node.arg]
            if isinstance(node, Unary)
            else [node.left, node.right]
            if isinstance(node, Binary)
            else list(node.args)
            if isinstance(node, Call)
            else []
        )
        for part in parts:
            w = walk(part)
            if w is None or any(w[0]):
                return None
        return zero, const(node)

    return walk(expr.tree)


# jFuzzyLogic's functions under FuzzyLite's names (its log is natural, log10 base 10)
_JFL_TO_FUZZYLITE = {"ln": "log", "log": "log10"}


def to_fuzzylite(expr: Expression) -> str:
    """A jFuzzyLogic formula as FuzzyLite text with the same values (``.fll``'s ``Function``).

    Every operation is parenthesised; ``ln`` becomes ``log``, ``log``
    ``log10`` and Java's ``a % b`` ``fmod(a, b)``, so the text parsed with
    ``function_set="fuzzylite"`` evaluates as ``expr`` does.

    Parameters
    ----------
    expr
        A formula parsed with ``function_set="jfuzzylogic"``.

    Returns
    -------
    str
        The text.

    Raises
    ------
    FuzzyError
        ``expr`` is of another function set, or holds a number FuzzyLite
        cannot write (infinite or NaN).
    """
    return _render(expr, fuzzylite=True, values={})


def bind_names(expr: Expression, values: Mapping[str, float]) -> str:
    """A jFuzzyLogic formula's text with some of its names replaced by numbers.

    Parameters
    ----------
    expr
        A formula parsed with ``function_set="jfuzzylogic"``.
    values
        The names to replace and their values (finite).

    Returns
    -------
    str
        The text (every operation parenthesised), for ``parse`` with the same
        function set and the remaining names.

    Raises
    ------
    FuzzyError
        ``expr`` is of another function set, or a number is not finite.
    """
    return _render(expr, fuzzylite=False, values=values)


def _render(expr: Expression, *, fuzzylite: bool, values: Mapping[str, float]) -> str:
    if expr.function_set != "jfuzzylogic":
        raise FuzzyError(
            f"expression {_show(expr.text)} is of function set {expr.function_set!r}; "
            "expected 'jfuzzylogic'"
        )

    def num(v: float) -> str:
        if not math.isfinite(v):
            raise FuzzyError(f"expression {_show(expr.text)}: {v} cannot be written as a number")
        return repr(v) if v >= 0 else f"(-{-v!r})"

    def text(node: Node) -> str:
        if isinstance(node, Num):
            return num(node.value)
        if isinstance(node, Name):
            return num(float(values[node.name])) if node.name in values else node.name
        if isinstance(node, Unary):
            return text(node.arg) if node.op == "+" else f"({node.op}{text(node.arg)})"
        if isinstance(node, Binary):
            if node.op == "%" and fuzzylite:
                return f"fmod({text(node.left)}, {text(node.right)})"
            return f"({text(node.left)} {node.op} {text(node.right)})"
        assert isinstance(node, Call)
        fn = _JFL_TO_FUZZYLITE.get(node.fn, node.fn) if fuzzylite else node.fn
        return f"{fn}({', '.join(text(a) for a in node.args)})"

    return text(expr.tree)


def parse(
    text: str,
    *,
    function_set: str = "fuzzylite",
    variables: frozenset[str] | set[str] | tuple[str, ...] = ("x",),
) -> Expression:
    """Parse a formula into an :class:`Expression` (never evaluated as code).

    Parameters
    ----------
    text
        The formula, e.g. ``"exp(-(x - 2)^2)"``.
    function_set
        ``"fuzzylite"``, ``"jfuzzylogic"`` or ``"arithmetic"``
        (:data:`FUNCTION_SETS`).
    variables
        Names the formula may use.

    Returns
    -------
    Expression
        The parsed formula.

    Raises
    ------
    FuzzyError
        Empty, too long (:data:`MAX_LENGTH`), too deep (:data:`MAX_DEPTH`),
        an unknown character, name or function, a wrong argument count or
        unbalanced parentheses; the message names the construct.
    """
    if function_set not in FUNCTION_SETS:
        raise FuzzyError(
            f"function set {function_set!r} is unknown; expected one of {', '.join(FUNCTION_SETS)}"
        )
    if not isinstance(text, str):
        raise FuzzyError(f"expression {text!r} is not text")
    if len(text) > MAX_LENGTH:
        raise FuzzyError(
            f"expression of {len(text)} characters is too long; expected at most {MAX_LENGTH}"
        )
    functions, constants = FUNCTION_SETS[function_set]
    p = _Parser(
        text,
        functions,
        constants,
        frozenset(variables),
        logical=function_set == "fuzzylite",
        fold_case=function_set == "jfuzzylogic",
    )
    tree = p.parse()
    return Expression(text, tree, frozenset(p.names), function_set)


_PLAIN = re.compile(r"^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?$")


def parse_number(text: str) -> float:
    """A number written as a MATLAB arithmetic expression (``-pi/4``, ``1e-3``, ``Inf``).

    Parameters
    ----------
    text
        The text: numbers, ``pi``, ``Inf``, ``NaN``, ``eps``, unary ``+ -``,
        ``+ - * / ^`` and parentheses.

    Returns
    -------
    float
        Its value.

    Raises
    ------
    FuzzyError
        Anything else (a name, a function call, a character outside the
        subset).
    """
    t = text.strip()
    if _PLAIN.match(t):  # the common case, without building a tree
        return float(t)
    expr = parse(t, function_set="arithmetic", variables=())
    return float(expr.evaluate())
