"""Reports of a run: ``report.md``, a self-contained ``report.html`` and ``results.json``.

A report is built from :class:`Comparison` rows (the paper's figure, the paper's algorithm on the
simulated rig, and ilcrot on the same rig, with whether ilcrot meets the bar), free-form
sections of text, and figures. The same rows go into
``results.json`` under ``"comparisons"``, so every number the report quotes can be read back
by a machine. The HTML embeds its PNG figures as base64, so the file can be mailed alone.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ilcrot._internal.atomic import atomic_write


__all__ = ["ILCROT_COLUMN", "PAPER_ALGORITHM_COLUMN", "Comparison", "write_json", "write_report"]

#: Headings of the two simulated columns of every comparison table.
PAPER_ALGORITHM_COLUMN = "paper's algorithm on the rig"
ILCROT_COLUMN = "ilcrot on the rig"


@dataclasses.dataclass(frozen=True)
class Comparison:
    """ilcrot's number beside the paper's, and beside the paper's algorithm run on the same rig.

    Attributes
    ----------
    quantity
        What is measured, e.g. ``"kinematic ILC: RMS tip error after 4 iterations"``.
    paper
        The paper's figure as the paper states it (text, e.g. ``"~25 µm"``).
    ours
        ilcrot's measured value on the simulated rig, in ``unit``.
    unit
        Unit of ``ours``.
    target
        The bar ``ours`` is judged against (in ``unit``), or None for context-only rows.
    lower_is_better
        True when ``ours <= target`` meets the bar (errors), False when ``ours >= target`` does.
    paper_algorithm
        The paper's algorithm on the same rig, in ``unit`` (None: not a property of an algorithm).
    """

    quantity: str
    paper: str
    ours: float
    unit: str
    target: float | None = None
    lower_is_better: bool = True
    paper_algorithm: float | None = None

    def __post_init__(self) -> None:
        for name in ("ours", "target", "paper_algorithm"):
            value = getattr(self, name)
            if value is None and name in ("target", "paper_algorithm"):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"{name}: expected a real number, got {value!r}")
        if self.target is not None and not math.isfinite(self.target):
            raise ValueError(f"target: expected a finite bar, got {self.target!r}")

    @property
    def met(self) -> bool | None:
        """Whether ``ours`` meets ``target`` (None when there is no target)."""
        if self.target is None or not math.isfinite(self.ours):
            return None if self.target is None else False
        return self.ours <= self.target if self.lower_is_better else self.ours >= self.target

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values, with ``met``."""
        return {**dataclasses.asdict(self), "met": self.met}


def _fmt(value: float) -> str:
    if not math.isfinite(value):
        return str(value)
    if value == 0:
        return "0"
    mag = abs(value)
    if mag >= 100:
        return f"{value:.0f}"
    if mag >= 1:
        return f"{value:.2f}".rstrip("0").rstrip(".")
    return f"{value:.3g}"


def _value(value: float | None, unit: str) -> str:
    return "—" if value is None else f"{_fmt(value)} {unit}"


def _verdict(row: Comparison) -> str:
    return {True: "met", False: "NOT met", None: ""}[row.met]


def _target(row: Comparison) -> str:
    if row.target is None:
        return ""
    return f"{'≤' if row.lower_is_better else '≥'} {_fmt(row.target)} {row.unit}"


def _html_blocks(text: str) -> list[str]:
    """A section's text as HTML: blank-line separated blocks of prose, ``- `` list items and
    markdown tables (``| a | b |`` lines, the second one the ``|---|`` rule)."""
    esc = html.escape
    out: list[str] = []
    for block in [b for b in text.strip().split("\n\n") if b.strip()]:
        lines = block.strip().splitlines()
        if all(ln.strip().startswith("|") for ln in lines) and len(lines) >= 2:
            cells = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines]
            head, body = cells[0], [r for r in cells[2:]]
            out.append("<table><tr>" + "".join(f"<th>{esc(c)}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in body) + "</table>")
            continue
        items = [ln[2:] for ln in lines if ln.startswith("- ")]
        prose = " ".join(ln for ln in lines if not ln.startswith("- "))
        if prose:
            out.append(f"<p>{esc(prose)}</p>")
        if items:
            out.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in items) + "</ul>")
    return out


def _in_paper_order(
    figures: Sequence[tuple[str, str | Path] | tuple[str, str | Path, str | None]],
) -> list[tuple[str, Path, str | None]]:
    """(title, path, caption) of every figure: ``fig<N>`` files by N first (the paper's order),
    then the rest as given; a missing caption is looked up by file name."""
    from ilcrot.experiments.figures import caption as default_caption

    rows: list[tuple[str, Path, str | None]] = []
    for entry in figures:
        if not isinstance(entry, tuple) or len(entry) not in (2, 3):
            raise TypeError(f"figures: expected (title, path) or (title, path, caption) tuples, got {entry!r}")
        path = Path(entry[1])
        given = entry[2] if len(entry) == 3 else None
        rows.append((str(entry[0]), path, given if given is not None else default_caption(path)))

    def key(item: tuple[int, tuple[str, Path, str | None]]) -> tuple[int, int]:
        m = re.match(r"fig(\d+)", item[1][1].name)
        return (0, int(m.group(1))) if m else (1, item[0])

    return [row for _, row in sorted(enumerate(rows), key=key)]


def _markdown(out: Path, title: str, comparisons: Sequence[Comparison], sections: Sequence[tuple[str, str]],
              shown: list[tuple[str, Path, str | None]]) -> str:
    """report.md's text: the table, the sections, the figures (linked relative to ``out``)."""
    md: list[str] = [f"# {title}", ""]
    md += [f"| quantity | paper | {PAPER_ALGORITHM_COLUMN} | {ILCROT_COLUMN} | bar | |", "|---|---|---|---|---|---|"]
    for row in comparisons:
        md.append(f"| {row.quantity} | {row.paper} | {_value(row.paper_algorithm, row.unit)} | {_value(row.ours, row.unit)} "
                  f"| {_target(row)} | {_verdict(row)} |")
    md.append("")
    for heading, text in sections:
        md += [f"## {heading}", "", text.strip(), ""]
    for heading, fig, caption in shown:
        rel = os.path.relpath(Path(fig), out)
        md += [f"### {heading}", "", f"![{heading}]({rel})", ""] + ([f"*{caption}*", ""] if caption else [])
    return "\n".join(md)


def write_json(path: str | Path, data: Mapping[str, Any]) -> Path:
    """Write ``data`` as indented JSON (keys in insertion order, NaN refused) atomically."""
    p = Path(path)
    if not isinstance(data, Mapping):
        raise TypeError(f"data: expected a mapping, got {type(data).__name__}")
    try:
        text = json.dumps(data, indent=2, allow_nan=False, default=_json_default)
    except ValueError as exc:  # NaN or infinity: JSON has no such numbers
        raise ValueError(f"data: {exc}; record a missing value as null") from exc
    except TypeError as exc:
        raise TypeError(f"data: {exc}") from exc
    atomic_write(p, (text + "\n").encode("utf-8"))
    return p


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def write_report(
    out_dir: str | Path,
    *,
    title: str,
    comparisons: Sequence[Comparison],
    sections: Sequence[tuple[str, str]] = (),
    figures: Sequence[tuple[str, str | Path] | tuple[str, str | Path, str | None]] = (),
) -> tuple[Path, Path]:
    """Write ``report.md`` and a self-contained ``report.html`` into ``out_dir``.

    Parameters
    ----------
    title
        The report's title.
    comparisons
        Our numbers beside the paper's, shown as one table.
    sections
        (heading, markdown-free paragraph text) pairs shown after the table; lines starting
        with ``- `` become list items.
    figures
        (title, PNG path) or (title, PNG path, caption) entries; the caption is one sentence
        saying what to see (default: :data:`ilcrot.experiments.figures.CAPTIONS` by file
        name). They are shown in the paper's order: files named ``fig<N>...`` by N first, then
        the others as given. The markdown links them relative to ``out_dir``, the HTML embeds
        them.

    Returns
    -------
    (report.md path, report.html path)
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shown = _in_paper_order(figures)
    md_path = out / "report.md"
    atomic_write(md_path, _markdown(out, title, comparisons, sections, shown).encode("utf-8"))

    esc = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(title)}</title>",
        "<style>body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 8px;text-align:left}"
        "th{background:#eee}.met{color:#1a7f37;font-weight:600}.not{color:#b42318;font-weight:600}"
        "img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}figcaption{font-weight:600}"
        ".caption{margin:.3em 0;color:#444}</style>",
        "</head><body>",
        f"<h1>{esc(title)}</h1>",
        f"<table><tr><th>quantity</th><th>paper</th><th>{esc(PAPER_ALGORITHM_COLUMN)}</th><th>{esc(ILCROT_COLUMN)}</th>"
        "<th>bar</th><th></th></tr>",
    ]
    for row in comparisons:
        cls = {True: "met", False: "not", None: ""}[row.met]
        parts.append(
            f"<tr><td>{esc(row.quantity)}</td><td>{esc(row.paper)}</td><td>{esc(_value(row.paper_algorithm, row.unit))}</td>"
            f"<td>{esc(_value(row.ours, row.unit))}</td><td>{esc(_target(row))}</td><td class=\"{cls}\">{esc(_verdict(row))}</td></tr>"
        )
    parts.append("</table>")
    for heading, text in sections:
        parts.append(f"<h2>{esc(heading)}</h2>")
        parts += _html_blocks(text)
    for heading, fig, caption in shown:
        data = base64.b64encode(Path(fig).read_bytes()).decode("ascii")
        note = f'<p class="caption">{esc(caption)}</p>' if caption else ""
        parts.append(
            f'<figure id="{esc(Path(fig).stem)}"><figcaption>{esc(heading)}</figcaption><img alt="{esc(heading)}" '
            f'src="data:image/png;base64,{data}">{note}</figure>'
        )
    parts.append("</body></html>")
    html_path = out / "report.html"
    atomic_write(html_path, "\n".join(parts).encode("utf-8"))
    return md_path, html_path
