"""Numbers written as text, and how a message shows what a user typed: no NumPy here, so that a
command that reads a few numbers (``robokin fk``) starts without it. :mod:`robokin.validate`
re-exports these names; its checks of arrays need NumPy."""

from __future__ import annotations

import math
import re

from robokin.errors import InputError


def shown(x: object, limit: int = 60) -> str:
    """``repr(x)`` on one line, cut to about ``limit`` characters, for messages: every message
    that echoes what a user typed or passed shows it through here (a 5000-digit number stays short)."""
    text = " ".join(repr(x).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: a number as robokin reads it from text (command lines, teach and polyline files): ASCII digits,
#: an optional sign, point and exponent. float() also takes "1_0" and digits of other scripts
#: ("١٢" is 12), which YAML and most people read as text: those are refused everywhere.
NUMBER_TEXT = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


def text_number(text: str, what: str) -> float:
    """One finite number written as text (surrounding spaces ignored), by the one rule of
    :data:`NUMBER_TEXT`; InputError "``what`` must be a number, got 'abc'" (the text cut by
    :func:`shown`) or "... must be a finite number" otherwise."""
    word = text.strip()
    try:
        x: float | None = float(word)
    except ValueError:
        x = None
    if x is None or (math.isfinite(x) and NUMBER_TEXT.fullmatch(word) is None):
        how = "ASCII digits 0-9 and no underscores, " if x is not None else ""
        raise InputError(f"{what} must be a number, got {shown(word)} ({how}like 12.5 or -1e-3)")
    if not math.isfinite(x):
        raise InputError(f"{what} must be a finite number, got {shown(word)}")
    return x
