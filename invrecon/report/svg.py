"""Matplotlib figures as SVG to inline in an HTML page, with hover tooltips.

A figure is written by matplotlib's SVG backend with its text as SVG text (not glyph paths: smaller,
and searchable in the page), without the file's prolog, with every id prefixed by the figure's name
(so that several figures share one page without clashing), and with the root element sized by the
page's CSS. An artist registered with :meth:`Tooltips.add` gets an SVG ``<title>``: the browser shows
it when the pointer rests on the artist, with no script.
"""

from __future__ import annotations

import io
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from markupsafe import escape
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.text import Annotation


class Tooltips:
    """The hover texts of a figure's artists, by the group id each artist is given."""

    def __init__(self) -> None:
        self.texts: dict[str, str] = {}

    def add(self, artist: Artist, text: str) -> Artist:
        """Give ``artist`` the tooltip ``text`` (plain text; it is escaped when written). An arrow
        (an :class:`~matplotlib.text.Annotation` with an arrow) takes it on the arrow itself, which is
        drawn apart from the annotation's text."""
        gid = f"tip{len(self.texts)}"
        arrow = artist.arrow_patch if isinstance(artist, Annotation) else None
        (arrow if arrow is not None else artist).set_gid(gid)
        self.texts[gid] = text
        return artist


def figure_svg(figure: Figure, name: str, tooltips: Tooltips | None = None, label: str = "") -> str:
    """The SVG markup of ``figure`` for a page, then close the figure.

    Parameters
    ----------
    figure : the matplotlib figure.
    name : a prefix for the figure's ids, unique on the page (letters, digits, hyphens).
    tooltips : the hover texts of its artists, if any.
    label : the figure's accessible name (``aria-label``), plain text.
    """
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9-]*", name):
        raise ValueError(f"figure name {name!r}: use letters, digits and hyphens, starting with a letter")
    buffer = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": name}):
        figure.savefig(buffer, format="svg", metadata={"Date": None}, bbox_inches="tight")
    plt.close(figure)
    text = buffer.getvalue()
    text = text[text.index("<svg") :]
    for gid, tip in (tooltips.texts if tooltips is not None else {}).items():
        text = text.replace(f'<g id="{gid}">', f'<g id="{gid}"><title>{escape(tip)}</title>', 1)
    text = re.sub(r'\bid="([^"]+)"', rf'id="{name}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{name}-\1)", text)
    text = re.sub(r'xlink:href="#([^"]+)"', rf'xlink:href="#{name}-\1"', text)
    root_end = text.index(">")
    root = re.sub(r'\s(width|height)="[^"]*"', "", text[:root_end])
    root += f' class="figure" role="img" aria-label="{escape(label)}"'
    return root + text[root_end:]
