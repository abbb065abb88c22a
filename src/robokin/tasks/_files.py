"""Reading the text files of tasks (teach files, polyline files): UTF-8, bounded in size, lines
numbered as an editor numbers them, and names shown so that a message stays one line."""

from __future__ import annotations

import codecs
import os
from pathlib import Path

from robokin import validate
from robokin.errors import InputError


def file_name(path: str | Path) -> str:
    """``path`` as messages show it: as it is, or quoted with escapes when it holds a line break
    or another character that is not printable (a message stays one line)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def read_text_file(path: object, what: str, limit: int) -> tuple[Path, str]:
    """``(path, text)`` of a UTF-8 text file of at most ``limit`` bytes (a byte-order mark is
    dropped); InputError saying why it cannot be read, with the line of a byte that is not UTF-8.
    Lines are numbered by ``\\n`` only, as editors number them (see :func:`text_lines`)."""
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"the {what} must be a path (str or pathlib.Path), got {validate.shown(path)}")
    try:
        p = Path(path)
    except TypeError:  # a PathLike whose __fspath__ gives bytes
        raise InputError(f"the {what} must be a path (str or pathlib.Path), got {validate.shown(path)}") from None
    try:
        with p.open("rb") as f:
            raw = f.read(limit + 1)
    except OSError as e:
        raise InputError(f"cannot read the {what} {str(p)!r}: {e.strerror or e}") from None
    except ValueError as e:  # a NUL in the name
        raise InputError(f"cannot read the {what} {str(p)!r}: {e}") from None
    if len(raw) > limit:
        raise InputError(f"{file_name(p)}: the {what} is larger than {limit} bytes, the most a {what} may be")
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8) :]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(
            f"{file_name(p)} line {line}: byte 0x{raw[e.start]:02x} is not UTF-8 text; the {what} must be UTF-8 text"
        ) from None
    return p, text


def text_lines(text: str) -> list[str]:
    """The lines of ``text``, split at ``\\n`` (a ``\\r`` before it dropped) and nowhere else, so
    that line numbers match an editor's (``str.splitlines`` also splits at form feeds, ``\\x85``,
    U+2028, ...)."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [line[:-1] if line.endswith("\r") else line for line in lines]
