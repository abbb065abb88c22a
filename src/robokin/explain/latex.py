"""Render an explanation's blocks as a LaTeX fragment (needs amsmath and amssymb)."""

from __future__ import annotations

import re
from typing import Any

from robokin.explain.document import Block, Heading, Label, Line, Numbers, Table
from robokin.explain.numbers import DECIMALS, load_sympy

_TEX_CHARS = {
    "π": r"$\pi$", "φ": r"$\phi$", "θ": r"$\theta$", "α": r"$\alpha$", "ε": r"$\epsilon$", "ψ": r"$\psi$",
    "σ": r"$\sigma$", "ρ": r"$\rho$", "γ": r"$\gamma$", "β": r"$\beta$", "δ": r"$\delta$",
    "→": r"$\to$", "≤": r"$\le$", "≥": r"$\ge$", "·": r"$\cdot$", "×": r"$\times$", "°": r"$^\circ$",
    "✓": r"$\checkmark$", "✗": r"$\times$", "±": r"$\pm$", "…": r"\ldots{}",
}  # fmt: skip
_TEX_CHARS |= {chr(0x2080 + k): f"$_{k}$" for k in range(10)}
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_"}
_TEX_SPECIAL |= {"{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def tex_text(s: str) -> str:
    """Plain text as LaTeX: specials escaped, the Unicode this module writes as math."""
    out = "".join(_TEX_SPECIAL.get(ch, _TEX_CHARS.get(ch, ch)) for ch in s)
    return re.sub(r"`([^`]*)`", r"\\texttt{\1}", out)


def _tex(obj: Any) -> str:
    sp = load_sympy()
    if isinstance(obj, Label):
        return obj.latex
    if isinstance(obj, Numbers):
        rows = [" & ".join(f"{0.0 if abs(v) < 0.5 * 10**-DECIMALS else v:.{DECIMALS}f}" for v in r) for r in obj.values]
        return r"\begin{bmatrix}" + r" \\ ".join(rows) + r"\end{bmatrix}"
    return str(
        sp.latex(obj, symbol_names={sp.Symbol("pitch"): r"\mathrm{pitch}", sp.Symbol("pitch_0"): r"\mathrm{pitch}_0"})
    )


def render_latex(blocks: list[Block]) -> str:
    out = ["% robokin explain (LaTeX fragment; needs amsmath and amssymb)"]
    for b in blocks:
        if isinstance(b, Heading):
            out.append(rf"\subsection*{{{tex_text(b.title)}}}")
        elif isinstance(b, Line):
            out.append("".join(tex_text(p) if isinstance(p, str) else f"${_tex(p)}$" for p in b.parts) + r"\\")
        elif isinstance(b, Table):
            out.append(r"\begin{tabular}{" + "l" * len(b.header) + "}")
            out.append(" & ".join(f"${c.latex}$" for c in b.header) + r" \\ \hline")
            out += [" & ".join(f"${c.latex}$" for c in r) + r" \\" for r in b.rows]
            out.append(r"\end{tabular}\\")
        else:
            eq = " = ".join([_tex(b.lhs), *(_tex(r) for r in b.rhs)])
            note = rf" \quad \text{{({tex_text(b.note)})}}" if b.note else ""
            out.append(rf"\[ {eq}{note} \]")
    return "\n".join(out) + "\n"
