"""Shared pieces of the code generators in this folder (development time only; sympy).

* :func:`python_printer` -- the sympy printer every generator uses: ``math`` calls
  through the names ``_sqrt``/``_exp`` (so one generated ``build`` works on floats and,
  given ``numpy.sqrt``/``numpy.exp``, on arrays), ``1.0/x`` for reciprocals.
* :func:`generator_digest` -- the hash a generated module records in its header: of the
  generator script *and* this module, so a change to either one shows as a stale
  generated file (the tests recompute it).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import sympy as sp

HERE = Path(__file__).resolve().parent


def generator_digest(generator: str | Path) -> str:
    """sha256 of the generator script's bytes followed by this module's bytes."""
    h = hashlib.sha256(Path(HERE / Path(generator).name).read_bytes())
    h.update((HERE / "_codegen.py").read_bytes())
    return h.hexdigest()


def python_printer(*, inverse_sqrt: bool = False, square_symbols: bool = False,
                   extra: dict | None = None):
    """A :class:`sympy.printing.pycode.PythonCodePrinter` for the generated modules.

    Parameters
    ----------
    inverse_sqrt : bool
        print ``x**(-1/2)`` as ``(1.0/_sqrt(x))``.
    square_symbols : bool
        print ``s**2`` of a symbol ``s`` as ``(s*s)``.
    extra : dict, optional
        more ``_print_<Class>`` methods (name -> function of ``(printer, expr)``), e.g.
        for a generator's own sympy functions.
    """
    from sympy.printing.pycode import PythonCodePrinter

    class Printer(PythonCodePrinter):
        def _print_Pow(self, expr, rational=False):
            if expr.exp == sp.Rational(1, 2):
                return f"_sqrt({self._print(expr.base)})"
            if inverse_sqrt and expr.exp == -sp.Rational(1, 2):
                return f"(1.0/_sqrt({self._print(expr.base)}))"
            if expr.exp == -1:
                return f"(1.0/{self.parenthesize(expr.base, 100)})"
            if square_symbols and expr.exp == 2 and expr.base.is_Symbol:
                return f"({expr.base}*{expr.base})"
            return super()._print_Pow(expr, rational)

        def _print_exp(self, expr):
            return f"_exp({self._print(expr.args[0])})"

    for name, fn in (extra or {}).items():
        setattr(Printer, name, fn)
    return Printer({"fully_qualified_modules": False, "standard": "python3"})
