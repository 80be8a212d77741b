"""The report's document: blocks of text, tables and figures, rendered as Markdown and as HTML.

It also holds the statuses of the paper comparison (agrees, differs, ...), which its tables show
as coloured cells.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

AGREES, DIFFERS, INCONCLUSIVE, NOT_COMPARABLE = (
    "agrees",
    "differs (significant)",
    "inconclusive",
    "not comparable",
)
DIFFERS_QUALITATIVE = "differs (qualitative)"  # a claim without a test (snake-4's gait)
NOT_MEASURED = "not measured"  # a claim this package cannot test (the claims table says why)
STATUSES = (AGREES, DIFFERS, DIFFERS_QUALITATIVE, INCONCLUSIVE, NOT_COMPARABLE, NOT_MEASURED)
RARE = (DIFFERS_QUALITATIVE, NOT_MEASURED)  # shown at a glance only where seen
STATUS_CLASS = {
    AGREES: "agrees",
    DIFFERS: "differs",
    DIFFERS_QUALITATIVE: "differs",
    INCONCLUSIVE: "inconclusive",
    NOT_COMPARABLE: "nc",
    NOT_MEASURED: "nc",
}
STATUS_COLOR = {
    AGREES: "#c8ecd0",
    DIFFERS: "#f6c6c9",
    DIFFERS_QUALITATIVE: "#f6c6c9",
    INCONCLUSIVE: "#fbe7b0",
    NOT_COMPARABLE: "#e2e3e5",
    NOT_MEASURED: "#e2e3e5",
}


def glance_counts(counts: dict) -> list[tuple[str, int]]:
    """(status, count) for the at-a-glance line: every status, the rare ones where seen."""
    return [(k, counts.get(k, 0)) for k in STATUSES if k not in RARE or k in counts]


@dataclass
class Status:
    text: str

    @property
    def css(self) -> str:
        return STATUS_CLASS.get(self.text, "nc")


@dataclass
class Doc:
    """The report's text: headings, paragraphs, notes, tables and figures, in order."""

    blocks: list = field(default_factory=list)

    def h2(self, text):
        self.blocks.append(("h2", text))

    def h3(self, text):
        self.blocks.append(("h3", text))

    def p(self, text):
        self.blocks.append(("p", text))

    def note(self, text):
        self.blocks.append(("note", text))

    def table(self, header, rows):
        self.blocks.append(("table", list(header), [list(r) for r in rows]))

    def fig(self, filename, caption):
        self.blocks.append(("fig", filename, caption))

    @property
    def figures(self) -> list[str]:
        """The figure files, in the order the text shows them."""
        return [b[1] for b in self.blocks if b[0] == "fig"]


class Section(Doc):
    """One section of the report: its heading, then its blocks; `summary`: what it adds to
    summary.json (key: value).
    """

    def __init__(self, title: str):
        super().__init__()
        self.title = title
        self.summary: dict = {}
        self.h2(title)


def _md_cell(v) -> str:
    text = v.text if isinstance(v, Status) else str(v)
    if isinstance(v, Status):
        text = f"**{text}**"
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(doc: Doc, title: str, intro: list[str]) -> str:
    out = [f"# {title}", ""]
    for paragraph in intro:
        out += [paragraph, ""]
    for b in doc.blocks:
        kind = b[0]
        if kind == "h2":
            out += [f"## {b[1]}", ""]
        elif kind == "h3":
            out += [f"### {b[1]}", ""]
        elif kind == "p":
            out += [b[1], ""]
        elif kind == "note":
            out += [f"> {b[1]}", ""]
        elif kind == "table":
            header, rows = b[1], b[2]
            out.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
            out.append("|" + "|".join("---" for _ in header) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
            out.append("")
        elif kind == "fig":
            out += [f"![{b[2]}]({b[1]})", "", f"*{b[2]}*", ""]
    return "\n".join(out).rstrip() + "\n"


def _inline_html(text: str) -> str:
    """Escape, then `code` spans and **bold**."""
    t = html.escape(str(text))
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #222;
       max-width: 1150px; margin: 2em auto; padding: 0 1.2em; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #bbb; padding-bottom: .15em; margin-top: 2.2em; }
h3 { margin-top: 1.5em; color: #333; }
table { border-collapse: collapse; margin: .8em 0 1.2em; font-size: 0.88em; }
th, td { border: 1px solid #ccc; padding: .25em .55em; text-align: left; vertical-align: top; }
th { background: #eef1f5; }
tr:nth-child(even) td { background: #fafafa; }
td.agrees { background: #c8ecd0 !important; font-weight: 600; }
td.differs { background: #f6c6c9 !important; font-weight: 600; }
td.inconclusive { background: #fbe7b0 !important; font-weight: 600; }
td.nc { background: #e2e3e5 !important; color: #555; }
figure { margin: 1em 0 1.6em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; margin-top: .3em; }
blockquote { margin: .8em 0; padding: .4em .9em; background: #fff8e1; border-left: 4px solid
             #e0a800; }
code { background: #f2f2f2; padding: 0 .25em; border-radius: 3px; }
nav ol { columns: 2; font-size: 0.95em; }
.glance span { display: inline-block; padding: .15em .6em; margin-right: .4em; border-radius: 4px; }
"""


def render_html(doc: Doc, title: str, intro: list[str], out_dir: Path, glance: dict) -> str:
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    parts += [f"<p>{_inline_html(t)}</p>" for t in intro]
    if glance:
        spans = "".join(
            f'<span class="{STATUS_CLASS[k]}" style="background:{STATUS_COLOR[k]}">'
            f"{html.escape(k)}: {n}</span>"
            for k, n in glance_counts(glance)
        )
        parts.append(f'<p class="glance">Paper comparison at a glance: {spans}</p>')
    toc = [b[1] for b in doc.blocks if b[0] == "h2"]
    parts.append(
        "<nav><ol>"
        + "".join(f'<li><a href="#s{i}">{html.escape(t)}</a></li>' for i, t in enumerate(toc))
        + "</ol></nav>"
    )
    n_h2 = 0
    for b in doc.blocks:
        kind = b[0]
        if kind == "h2":
            parts.append(f'<h2 id="s{n_h2}">{html.escape(b[1])}</h2>')
            n_h2 += 1
        elif kind == "h3":
            parts.append(f"<h3>{html.escape(b[1])}</h3>")
        elif kind == "p":
            parts.append(f"<p>{_inline_html(b[1])}</p>")
        elif kind == "note":
            parts.append(f"<blockquote>{_inline_html(b[1])}</blockquote>")
        elif kind == "table":
            header, rows = b[1], b[2]
            t = ["<table><thead><tr>"]
            t += [f"<th>{_inline_html(h)}</th>" for h in header]
            t.append("</tr></thead><tbody>")
            for r in rows:
                t.append("<tr>")
                for c in r:
                    if isinstance(c, Status):
                        t.append(f'<td class="{c.css}">{html.escape(c.text)}</td>')
                    else:
                        t.append(f"<td>{_inline_html(c)}</td>")
                t.append("</tr>")
            t.append("</tbody></table>")
            parts.append("".join(t))
        elif kind == "fig":
            data = base64.b64encode((out_dir / b[1]).read_bytes()).decode("ascii")
            parts.append(
                f'<figure><img alt="{html.escape(b[2])}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline_html(b[2])}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
