"""Shared look of every figure: colours, the limit line, the base layout."""

from __future__ import annotations

from typing import Any

# A colour-blind-safe qualitative palette (Okabe-Ito, without black).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442")

# One colour per AGV state of the simulation results contract.
STATE_COLORS: dict[str, str] = {
    "idle": "#c7c7c7",
    "travel_empty": "#56B4E9",
    "loading": "#E69F00",
    "travel_loaded": "#0072B2",
    "unloading": "#D55E00",
    "parking": "#999999",
    "blocked": "#CC0000",
    "charging": "#009E73",
}
STATE_ORDER = tuple(STATE_COLORS)

LIMIT_LINE: dict[str, Any] = {"color": "#444", "dash": "dash", "width": 1.5}

OBSTACLE_FILL = "rgba(90, 90, 90, 0.55)"
OBSTACLE_LINE = "#333"
ZONE_FILL = "rgba(255, 190, 60, 0.22)"
ZONE_LINE = "rgba(220, 140, 0, 0.9)"
FLOOR_LINE = "#222"


def template() -> dict[str, Any]:
    """A light template after plotly's ``plotly_white``, small enough to cost nothing to validate.

    (Naming ``"plotly_white"`` costs about 0.1-0.3 s of validation per figure.)
    """
    axis = {
        "gridcolor": "#EBF0F8",
        "linecolor": "#EBF0F8",
        "zerolinecolor": "#EBF0F8",
        "zerolinewidth": 2,
        "ticks": "",
        "automargin": True,
    }
    return {
        "layout": {
            "paper_bgcolor": "white",
            "plot_bgcolor": "white",
            "font": {"color": "#2a3f5f"},
            "colorway": list(PALETTE),
            "xaxis": dict(axis),
            "yaxis": dict(axis),
            "hoverlabel": {"align": "left"},
        }
    }


def base_layout(title: str, *, height: int = 360) -> dict[str, Any]:
    """Keyword arguments for ``Figure.update_layout`` shared by every figure."""
    return {
        "title": {"text": title, "x": 0.01, "xanchor": "left"},
        "height": height,
        "template": template(),
        "margin": {"l": 60, "r": 20, "t": 50, "b": 50},
        "legend": {"orientation": "h", "yanchor": "bottom", "y": 1.02, "xanchor": "right", "x": 1},
        "hovermode": "closest",
    }


def state_color(state: str) -> str:
    """The colour of an AGV state (grey for a state the contract does not list)."""
    return STATE_COLORS.get(state, "#7f7f7f")
