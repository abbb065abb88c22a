"""The blocks an explanation is made of (headings, running text, equations, tables, numeric matrices):
what :mod:`~robokin.explain.sections` writes and :mod:`~robokin.explain.text` /
:mod:`~robokin.explain.latex` render.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from robokin.geometry import Array


class Label(NamedTuple):
    """A name written differently in text and LaTeX."""

    text: str
    latex: str


@dataclass(frozen=True)
class Heading:
    title: str


@dataclass(frozen=True)
class Line:
    """Running text mixing strings and sympy expressions (printed inline)."""

    parts: tuple[Any, ...]


@dataclass(frozen=True)
class Math:
    """A displayed equation ``lhs = rhs[0] = rhs[1] ...``, then ``note``."""

    lhs: Any
    rhs: tuple[Any, ...]
    note: str = ""


@dataclass(frozen=True)
class Table:
    header: tuple[Label, ...]
    rows: tuple[tuple[Label, ...], ...]


@dataclass(frozen=True)
class Numbers:
    """A numeric matrix, printed with DECIMALS decimals."""

    values: Array


Block = Heading | Line | Math | Table
