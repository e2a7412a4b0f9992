"""Code generation: kernel descriptions, expression printers and the one template renderer.

Kernels are described once (:class:`Kernel`) and emitted per backend from ``templates/``.
Output is run through ``ruff format`` so that generated code reads like written code, and it
carries no dates or tool versions, so regeneration is byte-stable.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = ROOT / "templates"


@dataclass(frozen=True)
class Kernel:
    """One generated function: named vector inputs and outputs of symbolic expressions.

    An input or output with a single entry is a plain array of shape ``(...)``; one with ``n``
    entries has shape ``(..., n)`` in NumPy and ``(n, 1)`` in CasADi.
    """

    name: str
    doc: str
    source: str
    inputs: list[tuple[str, list[sp.Symbol]]]
    outputs: list[tuple[str, list[sp.Expr]]]
    constants: dict[str, object] = field(default_factory=dict)

    def check_free_symbols(self) -> None:
        """Fail early when an output uses a symbol that is not a kernel argument."""
        allowed = {s for _, syms in self.inputs for s in syms}
        for name, exprs in self.outputs:
            for e in exprs:
                extra = sp.sympify(e).free_symbols - allowed
                if extra:
                    raise ValueError(f"{self.name}.{name} uses non-argument symbols {extra}")


class BackendPrinter(PythonCodePrinter):
    """Prints SymPy expressions for a module that provides sin, cos, sqrt and an abs."""

    def __init__(self, module: str, abs_name: str) -> None:
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})
        self.module = module
        self.abs_name = abs_name

    def _print_sin(self, expr):  # noqa: N802 (SymPy printer protocol)
        return f"{self.module}.sin({self._print(expr.args[0])})"

    def _print_cos(self, expr):  # noqa: N802
        return f"{self.module}.cos({self._print(expr.args[0])})"

    def _print_Function(self, expr):  # noqa: N802
        raise ValueError(f"no printer rule for function {type(expr).__name__}")

    def _print_Abs(self, expr):  # noqa: N802
        return f"{self.module}.{self.abs_name}({self._print(expr.args[0])})"

    def _print_Pow(self, expr, rational=False):  # noqa: N802
        base, exp = expr.as_base_exp()
        b = self.parenthesize(base, 100)
        if exp == sp.Rational(1, 2):
            return f"{self.module}.sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"1 / {self.module}.sqrt({self._print(base)})"
        if exp == -1:
            return f"1 / {b}"
        if exp.is_Integer and exp < 0:
            return f"1 / {b} ** {-int(exp)}"
        if exp.is_Integer:
            return f"{b} ** {int(exp)}"
        if exp.is_Rational:
            return f"{b} ** ({float(exp)!r})"
        raise ValueError(f"no printer rule for power {expr}")

    def _print_Rational(self, expr):  # noqa: N802
        return f"({int(expr.p)} / {int(expr.q)})"


class CPrinter(C99CodePrinter):
    """Prints SymPy expressions as C99 on doubles (``<math.h>``): small integer powers as
    products, rationals as double quotients, nothing else beyond sin, cos, fabs and sqrt."""

    def _print_Pow(self, expr):  # noqa: N802 (SymPy printer protocol)
        base, exp = expr.as_base_exp()
        b = self.parenthesize(base, 100)
        if exp == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0 / sqrt({self._print(base)}))"
        if exp.is_Integer and 1 <= abs(int(exp)) <= 4:
            product = "*".join([b] * abs(int(exp)))
            return f"({product})" if exp > 0 else f"(1.0 / ({product}))"
        if exp.is_Rational:
            return f"pow({self._print(base)}, {float(exp)!r})"
        raise ValueError(f"no printer rule for power {expr}")

    def _print_Rational(self, expr):  # noqa: N802
        return f"({float(expr.p)!r} / {float(expr.q)!r})"

    def _print_Integer(self, expr):  # noqa: N802
        return f"{float(expr)!r}"

    def _print_Function(self, expr):  # noqa: N802
        if type(expr).__name__ not in ("sin", "cos"):
            raise ValueError(f"no printer rule for function {type(expr).__name__}")
        return super()._print_Function(expr)


PRINTERS = {
    "numpy": BackendPrinter("np", "abs"),
    "casadi": BackendPrinter("ca", "fabs"),
    "scalar": BackendPrinter("np", "abs"),  # NumPy's scalar functions: numba compiles them
    "c": CPrinter(),  # the compiled core's header files (templates/c)
}


@dataclass
class RenderedKernel:
    """A kernel after common-subexpression elimination, printed for one backend."""

    kernel: Kernel
    intermediates: list[tuple[str, str]]
    outputs: list[tuple[str, list[str]]]


_CSE: dict[int, tuple[Kernel, list, list]] = {}  # id(kernel) -> (kernel, replacements, reduced)


def _cse(kernel: Kernel) -> tuple[list, list]:
    """The common-subexpression elimination of a kernel's outputs, once per kernel (the same
    for every backend)."""
    cached = _CSE.get(id(kernel))
    if cached is None or cached[0] is not kernel:
        kernel.check_free_symbols()
        flat = [sp.sympify(e) for _, exprs in kernel.outputs for e in exprs]
        replacements, reduced = sp.cse(
            flat, symbols=sp.numbered_symbols("_tmp"), order="canonical", optimizations="basic"
        )
        cached = _CSE[id(kernel)] = (kernel, replacements, reduced)
    return cached[1], cached[2]


def lower(kernel: Kernel, backend: str) -> RenderedKernel:
    """CSE the outputs of ``kernel`` and print them with the backend's printer."""
    replacements, reduced = _cse(kernel)
    printer = PRINTERS[backend]
    intermediates = [(str(s), printer.doprint(e)) for s, e in replacements]
    outputs, pos = [], 0
    for name, exprs in kernel.outputs:
        outputs.append((name, [printer.doprint(e) for e in reduced[pos : pos + len(exprs)]]))
        pos += len(exprs)
    return RenderedKernel(kernel, intermediates, outputs)


def render_template(template_path: str, **context: object) -> str:
    """Render ``templates/<template_path>`` (StrictUndefined); Python is formatted with ruff."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    text = env.get_template(template_path).render(**context)
    return ruff_format(text) if template_path.endswith(".py.jinja") else text


def ruff_format(text: str) -> str:
    """Format Python source with the project's ruff settings (pinned in the derive extra)."""
    done = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--config", str(ROOT / "pyproject.toml"), "-"],
        input=text,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"ruff format failed on generated code:\n{done.stderr}")
    return done.stdout
