"""Self-contained HTML pages holding several Plotly figures.

Each page inlines plotly.js exactly once (in the ``<head>``), so it opens offline and from any
folder; each figure is a ``<div>`` with a stable id (``fig-<key>``) that tests and readers can find.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from plotly.offline import get_plotlyjs

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 0 auto;
       max-width: 1400px; padding: 0 1.5rem 3rem; color: #222; background: #fff; }
h1 { font-size: 1.6rem; margin: 1.2rem 0 0.2rem; }
h2 { font-size: 1.15rem; margin: 1.8rem 0 0.3rem; border-bottom: 1px solid #ddd; }
p.subtitle { color: #555; margin: 0 0 1rem; }
p.note { color: #555; font-size: 0.9rem; margin: 0.2rem 0 0.4rem; }
nav { font-size: 0.9rem; margin: 0.5rem 0 1rem; }
nav a { margin-right: 0.9rem; color: #1f5fa8; text-decoration: none; }
table.kv { border-collapse: collapse; font-size: 0.9rem; }
table.kv td, table.kv th { border: 1px solid #ddd; padding: 0.2rem 0.6rem; text-align: right; }
table.kv th { background: #f4f4f4; text-align: left; }
table.kv td:first-child { text-align: left; }
ul.warning { color: #a00; font-size: 0.95rem; }
details { margin: 0.5rem 0; font-size: 0.9rem; }
summary { cursor: pointer; color: #1f5fa8; }
"""

DEFAULT_CONFIG: dict[str, Any] = {"displaylogo": False, "responsive": True}


@dataclass(frozen=True)
class PageSection:
    """One section of a page: a heading with a figure and/or a block of HTML.

    Parameters
    ----------
    key : str
        Short identifier (letters, digits, dashes); the figure's div id is ``fig-<key>`` and the
        section's anchor is ``sec-<key>``.
    heading : str
        Section heading (plain text, escaped).
    figure : plotly.graph_objects.Figure or None
        The figure shown in the section.
    note : str
        A short explanatory line under the heading (plain text, escaped).
    html : str
        Trusted HTML inserted after the figure (for example a table built with :func:`html_table`).
    auto_play : bool
        Whether an animated figure starts playing on load.
    config : dict
        Plotly config of the figure (merged over :data:`DEFAULT_CONFIG`).
    script : str
        Trusted JavaScript run after the section's figure and HTML (without ``<script>`` tags).
    frames : sequence of dict
        Animation frames of the figure as plain dictionaries (plotly's frame form), written as
        they are (without plotly's graph objects: see
        :func:`fleet.figures.run.floor_figure_and_frames`).
    """

    key: str
    heading: str
    figure: go.Figure | None = None
    note: str = ""
    html: str = ""
    auto_play: bool = False
    config: dict[str, Any] = field(default_factory=dict)
    script: str = ""
    frames: Sequence[dict[str, Any]] = ()

    @property
    def div_id(self) -> str:
        """The id of the figure's ``<div>``."""
        return f"fig-{self.key}"


def render_page(
    title: str,
    sections: Sequence[PageSection],
    *,
    subtitle: str = "",
    navigation: bool = True,
    plotlyjs_src: str | None = None,
) -> str:
    """Render a complete, self-contained HTML document.

    Parameters
    ----------
    title : str
        Page title and top heading (escaped).
    sections : sequence of PageSection
        The sections in display order; keys must be unique.
    subtitle : str
        A line under the title (escaped).
    navigation : bool
        Whether to add a table of contents linking to each section.
    plotlyjs_src : str, optional
        Load plotly.js from this (relative) URL instead of inlining it, for families of pages that
        share one copy (see :func:`write_plotlyjs`); the page is then not self-contained.

    Returns
    -------
    str
        The HTML document, with plotly.js inlined once (unless ``plotlyjs_src`` is given).
    """
    keys = [s.key for s in sections]
    if len(set(keys)) != len(keys):
        raise ValueError(f"section keys must be unique, got {keys}")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{_CSS}</style>",
        (
            f'<script type="text/javascript">{get_plotlyjs()}</script>'
            if plotlyjs_src is None
            else f'<script type="text/javascript" src="{html.escape(plotlyjs_src)}"></script>'
        ),
        "</head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if subtitle:
        parts.append(f'<p class="subtitle">{html.escape(subtitle)}</p>')
    if navigation and len(sections) > 1:
        links = " ".join(
            f'<a href="#sec-{html.escape(s.key)}">{html.escape(s.heading)}</a>' for s in sections
        )
        parts.append(f"<nav>{links}</nav>")
    for section in sections:
        parts.append(f'<section id="sec-{html.escape(section.key)}">')
        parts.append(f"<h2>{html.escape(section.heading)}</h2>")
        if section.note:
            parts.append(f'<p class="note">{html.escape(section.note)}</p>')
        if section.figure is not None:
            parts.append(_figure_html(section))
        if section.html:
            parts.append(section.html)
        if section.script:
            parts.append(f'<script type="text/javascript">{section.script}</script>')
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def _figure_html(section: PageSection) -> str:
    """The section's figure as a div, with its plain-dictionary frames when it has any."""
    assert section.figure is not None
    options: dict[str, Any] = {
        "full_html": False,
        "include_plotlyjs": False,
        "div_id": section.div_id,
        "auto_play": section.auto_play,
        "config": {**DEFAULT_CONFIG, **section.config},
    }
    if not section.frames:
        return str(section.figure.to_html(**options))
    spec = section.figure.to_dict()  # (its arrays already in plotly.js's typed-array form)
    spec["frames"] = [_typed_arrays(frame) for frame in section.frames]
    return str(pio.to_html(spec, validate=False, **options))


def _typed_arrays(value: Any) -> Any:
    """``value`` with its float arrays in plotly.js's typed-array form (base64 of the bytes), as
    plotly writes the arrays of its graph objects; other values as they are."""
    if isinstance(value, dict):
        return {key: _typed_arrays(v) for key, v in value.items()}
    if isinstance(value, list | tuple):
        return [_typed_arrays(v) for v in value]
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.ndim == 1:
        data = np.ascontiguousarray(value)
        return {"dtype": "f8", "bdata": base64.b64encode(data.tobytes()).decode("ascii")}
    return value


def write_page(path: Path, title: str, sections: Sequence[PageSection], **kwargs: Any) -> Path:
    """Render a page with :func:`render_page` and write it (UTF-8), creating parent folders.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_page(title, sections, **kwargs), encoding="utf-8")
    return path


def write_plotlyjs(folder: Path, name: str = "plotly.min.js") -> Path:
    """Write plotly.js into ``folder`` (for pages rendered with ``plotlyjs_src=name``)."""
    path = Path(folder) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(get_plotlyjs(), encoding="utf-8")
    return path


def html_table(rows: Sequence[Sequence[object]], header: Sequence[str]) -> str:
    """A small HTML table (cells escaped) for key figures shown beside the plots."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f'<table class="kv"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'
