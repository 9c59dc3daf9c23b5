"""The layout map of ``fleet layout show``: every station's docked footprint, the ones not free
marked, so an imported drawing can be checked by eye before any planning."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import plotly.graph_objects as go
from numpy.typing import NDArray

from fleet.figures.layout_map import LayoutLike, footprint_trace, layout_map_figure

NOT_FREE_COLOR = "#C00000"


def layout_check_figure(
    layout: LayoutLike,
    footprints: Mapping[str, NDArray[np.float64]],
    problems: Mapping[str, str],
    *,
    title: str = "Layout",
    height: int = 720,
) -> go.Figure:
    """The floor with the docked footprint at every station; stations whose footprint is not
    free (``problems``: name -> why) drawn in red with a cross and the reason on hover.

    Parameters
    ----------
    layout : LayoutLike
        Floor, obstacles and stations.
    footprints : mapping of str to ndarray, shape (4, 2)
        The docked footprint corners (m) by station name.
    problems : mapping of str to str
        Why a station's footprint is not free, by station name.
    """
    free = [n for n in footprints if n not in problems]
    fig = layout_map_figure(layout, title=title, height=height)
    if free:
        fig.add_trace(
            footprint_trace([footprints[n] for n in free], name="docked footprints", hover=free)
        )
    bad = [n for n in footprints if n in problems]
    if bad:
        fig.add_trace(
            footprint_trace(
                [footprints[n] for n in bad],
                name="footprint not free",
                color=NOT_FREE_COLOR,
                fill="rgba(192, 0, 0, 0.25)",
                hover=[f"{n}: {problems[n]}" for n in bad],
            )
        )
        poses: Sequence[Sequence[float]] = [layout.stations[n].pose for n in bad]
        fig.add_trace(
            go.Scatter(
                x=[float(p[0]) for p in poses],
                y=[float(p[1]) for p in poses],
                mode="markers",
                name="station not free",
                marker={"symbol": "x", "size": 14, "color": NOT_FREE_COLOR},
                text=[f"{n}: {problems[n]}" for n in bad],
                hovertemplate="%{text}<extra></extra>",
            )
        )
    return fig
