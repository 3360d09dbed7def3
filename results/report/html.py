"""The one self-contained HTML page of a report.

Figures are embedded as base64 PNG (``data:`` URIs), the style sheet is inline, fonts are the
reader's own: the page references nothing outside itself (no ``<link>``, no scripts, no
``http(s)`` address), so it can be mailed, archived or opened offline.
"""

from __future__ import annotations

import base64
import re
from dataclasses import dataclass
from html import escape
from pathlib import Path

__all__ = ["Section", "render_page"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
       margin: 1.5em auto; max-width: 1250px; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; }
h2 { font-size: 1.15em; margin-top: 1.8em; border-bottom: 1px solid #ccc; }
p.meta { color: #555; margin-top: 0; }
nav a { margin-right: 0.9em; font-size: 0.9em; }
div.notes { background: #fff6e0; border: 1px solid #e5c07b; padding: 0.4em 1em;
            margin: 1em 0; }
div.notes li { margin: 0.15em 0; }
figure { margin: 0.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
code { font-size: 0.95em; background: #f3f3f3; padding: 0 0.2em; }
figcaption { font-size: 0.88em; color: #444; margin-top: 0.3em; }
p.skipped { color: #8a4b00; font-style: italic; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; }
td[data-value] { text-align: right; font-variant-numeric: tabular-nums; }
thead th { background: #f0f0f0; }
tr.team { background: #f6f6f6; font-weight: bold; }
td.bad { background: #fbd5d5; }
td.better { background: #d9f2d9; }
td.worse { background: #fbd5d5; }
table.facts th { text-align: left; background: #f6f6f6; }
"""


@dataclass
class Section:
    """One part of the page.

    Parameters
    ----------
    key : str
        Anchor id (and the PNG's stem for a figure).
    title : str
    caption : str
        What the part shows (plain text).
    png : pathlib.Path or None
        A figure to embed.
    table_html : str
        An HTML table to show (trusted: built by :mod:`results.report.tables`).
    note : str
        A remark from the figure (plain text).
    skipped : str
        Why the part could not be drawn (plain text); empty if it was.
    """

    key: str
    title: str
    caption: str = ""
    png: Path | None = None
    table_html: str = ""
    note: str = ""
    skipped: str = ""


def _text(text: str, capital: bool = True) -> str:
    """Plain text as HTML: escaped, ```name``` as code, the first letter capital if asked."""
    if capital:
        text = text[:1].upper() + text[1:]
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", escape(text))


def _img(png: Path, alt: str) -> str:
    data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
    return f'<img alt="{escape(alt)}" src="data:image/png;base64,{data}">'


def _section(s: Section) -> str:
    parts = [f'<section id="{escape(s.key)}"><h2>{escape(s.title)}</h2>']
    if s.skipped:
        parts.append(f'<p class="skipped">Not shown: {_text(s.skipped, False)}.</p>')
    else:
        if s.table_html:
            parts.append(s.table_html)
        if s.png is not None:
            caption = _text(s.caption) + (f" {_text(s.note)}" if s.note else "")
            caption += f" (Also saved as <code>{escape(s.png.name)}</code>.)"
            parts.append(f"<figure>{_img(s.png, s.title)}"
                         f"<figcaption>{caption}</figcaption></figure>")
        elif s.caption or s.note:
            parts.append(f"<p>{' '.join(_text(x) for x in (s.caption, s.note) if x)}</p>")
    parts.append("</section>")
    return "".join(parts)


def render_page(title: str, meta: str, notes: list[str], sections: list[Section]) -> str:
    """The whole page: heading, what is missing, a table of contents and every section."""
    nav = " ".join(f'<a href="#{escape(s.key)}">{escape(s.title)}</a>' for s in sections)
    notes_html = ""
    if notes:
        items = "".join(f"<li>{_text(n)}</li>" for n in notes)
        notes_html = (f'<div class="notes"><strong>Missing from this run</strong>'
                      f"<ul>{items}</ul></div>")
    body = "".join(_section(s) for s in sections)
    return ("<!DOCTYPE html>\n"
            f'<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>'
            f"<style>{_CSS}</style></head><body>"
            f"<h1>{escape(title)}</h1><p class=\"meta\">{escape(meta)}</p>"
            f"{notes_html}<nav>{nav}</nav>{body}</body></html>\n")
