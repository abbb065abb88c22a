"""Render an explanation's blocks as terminal text (Unicode, sympy's pretty printer, wrapped to WIDTH)."""

from __future__ import annotations

import textwrap
from functools import lru_cache
from typing import Any

from robokin.explain.document import Block, Heading, Label, Line, Numbers, Table
from robokin.explain.numbers import DECIMALS, load_sympy
from robokin.geometry import Array

#: symbolic expressions wider than this (characters) are wrapped
WIDTH = 110


@lru_cache(maxsize=1)
def _inline_printer() -> Any:
    sp = load_sympy()
    from sympy.printing.str import StrPrinter

    class Inline(StrPrinter):  # type: ignore[misc]
        """One-line printing with Unicode symbol names (q₁, φ, π)."""

        def _print_Symbol(self, s: Any) -> str:
            return str(sp.pretty(s, use_unicode=True))

        def _print_Pi(self, e: Any) -> str:
            return "π"

    return Inline({"order": "none"})


def inline(expr: Any) -> str:
    text = str(_inline_printer().doprint(expr))
    return text.replace("**", "^").replace("*", "·")


def _pretty(obj: Any) -> Any:
    """A sympy stringPict of ``obj`` (an expression, a Label, a string or Numbers)."""
    from sympy.printing.pretty.pretty import PrettyPrinter
    from sympy.printing.pretty.stringpict import prettyForm, stringPict

    if isinstance(obj, Label):
        return prettyForm(obj.text)
    if isinstance(obj, str):
        return prettyForm(obj)
    if isinstance(obj, Numbers):
        lines = _number_rows(obj.values)
        return stringPict("\n".join(lines), baseline=(len(lines) - 1) // 2)
    sp = load_sympy()
    pict = PrettyPrinter({"use_unicode": True, "wrap_line": False})._print(obj)
    if isinstance(obj, sp.MatrixBase) and all(_pretty(e).height() == 1 for e in obj):
        rows = [line for line in pict.picture if line.strip(" ⎢⎥")]  # drop the blank lines between rows
        return stringPict("\n".join(rows), baseline=(len(rows) - 1) // 2)
    return pict


def pretty_width(expr: Any) -> int:
    return int(_pretty(expr).width())


def _number_rows(A: Array) -> list[str]:
    cells = [[f"{0.0 if abs(v) < 0.5 * 10**-DECIMALS else v:.{DECIMALS}f}" for v in row] for row in A]
    w = max(len(c) for row in cells for c in row)
    body = ["  ".join(c.rjust(w) for c in row) for row in cells]
    if len(body) == 1:
        return [f"[{body[0]}]"]
    return [
        ("⎡" if k == 0 else "⎣" if k == len(body) - 1 else "⎢")
        + b
        + ("⎤" if k == 0 else "⎦" if k == len(body) - 1 else "⎥")
        for k, b in enumerate(body)
    ]


def _wrap_terms(line: str, indent: int) -> list[str]:
    """A one-line equation broken before top-level ``+`` / ``-`` signs to fit in WIDTH."""
    if len(line) <= WIDTH:
        return [line]
    cuts: list[int] = []
    depth = 0
    for i, ch in enumerate(line):
        depth += (ch in "([") - (ch in ")]")
        if depth == 0 and ch in "+-" and line[i - 1 : i] == " " and line[i + 1 : i + 2] == " " and i > indent:
            cuts.append(i)
    out: list[str] = []
    start = last = 0
    for cut in [*cuts, len(line)]:
        if cut - start > WIDTH - (indent if out else 0) and last > start:
            out.append(line[start:last])
            start = last
        last = cut
    out.append(line[start:])
    return [out[0]] + [" " * indent + piece for piece in out[1:]]


def _equation_lines(pict: Any, indent: int, note: str) -> list[str]:
    """An equation's lines, with its note after it when that fits in WIDTH, else below it."""
    from sympy.printing.pretty.stringpict import prettyForm, stringPict

    tail = f"    ({note})" if note else ""
    if pict.height() == 1:
        lines = _wrap_terms(pict.picture[0], indent)
        if len(lines[-1]) + len(tail) <= WIDTH:
            lines[-1], tail = lines[-1] + tail, ""
    else:
        if pict.width() + len(tail) <= WIDTH:
            pict, tail = prettyForm(*stringPict.next(pict, tail)), ""
        lines = pict.render(wrap_line=True, num_columns=WIDTH, use_unicode=True).split("\n")
    return [line.rstrip() for line in lines] + ([tail] if tail else [])


def render_text(blocks: list[Block]) -> str:
    from sympy.printing.pretty.stringpict import prettyForm, stringPict

    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += ["", b.title, "─" * len(b.title)]
        elif isinstance(b, Line):
            text = "".join(p if isinstance(p, str) else inline(p) for p in b.parts)
            indent = " " * (len(text) - len(text.lstrip(" ")))
            out += textwrap.wrap(text, WIDTH, subsequent_indent=indent + "  ") or [""]
        elif isinstance(b, Table):
            cols = list(zip(b.header, *b.rows, strict=True))
            widths = [max(len(c.text) for c in col) for col in cols]
            for row in (b.header, *b.rows):
                out.append("  " + "  ".join(c.text.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        else:
            parts: list[Any] = [_pretty(b.lhs)]
            for r in b.rhs:
                parts += [" = ", _pretty(r)]
            out += _equation_lines(prettyForm(*stringPict.next(*parts)), parts[0].width() + 3, b.note)
    return "\n".join(out).strip("\n") + "\n"
