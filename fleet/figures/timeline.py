"""The AGV timeline: true state shares per time bucket zoomed out, exact intervals zoomed in.

:func:`timeline_figure` draws the whole run: a row per AGV, and in each time bucket a column
stacked by state, each state as tall as its share of the bucket (so the colours are in true
proportion at any zoom), drawn as one filled path of rectangles per state.
:func:`timeline_script` is the page's script: when the view spans at most ``exact_span_s`` it
replaces the buckets by one bar per state interval (hover: request, part, stations, payload; a
traffic wait: where it waits and the AGVs it yields to), and
restores them when the view widens again; it also writes the time axis as ``h:mm`` at every zoom.
Times on the axis, in the hover and in the captions read ``h:mm:ss``.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np
import plotly.graph_objects as go

from fleet.figures.style import base_layout, state_color

if TYPE_CHECKING:
    from fleet.dashboard.timeline import TimelineData

HOUR_S = 3600.0
ROW_HEIGHT = 0.8
"""Height of an AGV's row in y units (rows are 1 apart)."""
TICK_STEPS_S = (60, 120, 300, 600, 900, 1800, 3600, 7200, 10800, 21600, 43200, 86400)


def clock(seconds: float) -> str:
    """Simulated time as ``h:mm:ss``."""
    s = round(float(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def clock_ticks(lo_s: float, hi_s: float, *, most: int = 12) -> tuple[list[float], list[str]]:
    """Tick positions (h) and ``h:mm`` labels for a view of [lo_s, hi_s] (s): the smallest step of
    :data:`TICK_STEPS_S` giving at most ``most`` ticks (the page's script uses the same rule)."""
    span = max(hi_s - lo_s, 1.0)
    step = next((s for s in TICK_STEPS_S if span / s <= most), TICK_STEPS_S[-1])
    first = np.ceil(lo_s / step) * step
    ticks = np.arange(first, hi_s + 1e-9, step)
    return [float(t / HOUR_S) for t in ticks], [clock(t)[:-3] for t in ticks]


def row_positions(agvs: tuple[str, ...]) -> dict[str, float]:
    """y of each AGV's row: the first AGV on top."""
    return {agv: float(len(agvs) - 1 - i) for i, agv in enumerate(agvs)}


def timeline_figure(data: TimelineData, *, warmup_s: float | None = None) -> go.Figure:
    """The whole-run timeline of :class:`fleet.dashboard.timeline.TimelineData` (see the module
    docstring); time on the x axis in hours, labelled ``h:mm``."""
    fig = go.Figure()
    n = len(data.agvs)
    fig.update_layout(**base_layout("AGV timeline", height=max(260, 110 + 46 * n)))
    rows = row_positions(data.agvs)
    buckets = data.buckets.copy()
    width = (buckets["end_s"] - buckets["start_s"]).to_numpy(float)
    buckets["share"] = buckets["seconds"].to_numpy(float) / np.where(width > 0, width, 1.0)
    state_rank = {s: i for i, s in enumerate(data.states)}
    buckets["rank"] = [state_rank.get(str(s), len(state_rank)) for s in buckets["state"]]
    buckets = buckets.sort_values(["agv", "bucket", "rank"], kind="stable")
    below = buckets.groupby(["agv", "bucket"])["share"].cumsum() - buckets["share"]
    buckets["base"] = [rows[str(a)] - ROW_HEIGHT / 2 for a in buckets["agv"]]
    buckets["base"] += below * ROW_HEIGHT
    for state in data.states:
        part = buckets[buckets["state"] == state]
        x0 = part["start_s"].to_numpy(float) / HOUR_S
        x1 = part["end_s"].to_numpy(float) / HOUR_S
        y0 = part["base"].to_numpy(float)
        y1 = y0 + part["share"].to_numpy(float) * ROW_HEIGHT
        gap = np.full_like(x0, np.nan)
        # one closed rectangle per (AGV, bucket), NaN between them: one path per state draws
        # thousands of rectangles at the cost of one (bars cost one element each)
        xs = np.column_stack([x0, x1, x1, x0, x0, gap]).ravel()
        ys = np.column_stack([y0, y0, y1, y1, y0, gap]).ravel()
        fig.add_trace(
            go.Scatter(
                name=state,
                x=xs.astype(np.float32),
                y=ys.astype(np.float32),
                mode="lines",
                fill="toself",
                fillcolor=state_color(state),
                line={"width": 0, "color": state_color(state)},
                hoveron="fills",
                hoverinfo="name",
                legendgroup=state,
            )
        )
    run_end = float(data.edges[-1]) if len(data.edges) else 0.0
    tick_vals, tick_text = clock_ticks(0.0, run_end)
    fig.update_xaxes(
        title_text="simulated time (h:mm)",
        range=[0.0, run_end / HOUR_S],
        tickmode="array",
        tickvals=tick_vals,
        ticktext=tick_text,
    )
    fig.update_yaxes(
        tickmode="array",
        tickvals=list(rows.values()),
        ticktext=list(rows),
        range=[-0.6, n - 0.4],
        showgrid=False,
        zeroline=False,
        fixedrange=True,
        title_text="",
    )
    if warmup_s:
        fig.add_vrect(
            x0=0,
            x1=warmup_s / HOUR_S,
            fillcolor="#888",
            opacity=0.12,
            line_width=0,
            annotation_text="warm-up",
            annotation_position="top left",
        )
    return fig


_SCRIPT = """
(function () {
  const div = document.getElementById(%(div)s);
  const data = JSON.parse(document.getElementById(%(data_id)s).textContent);
  const END = %(end_s)s, EXACT_S = %(exact_span_s)s, ROW = %(row)s, STEPS = %(steps)s;
  const colors = %(colors)s;
  const n = data.agvs.length;
  let buckets = null, mode = 'buckets', shown = null, busy = false;
  const pad = v => String(v).padStart(2, '0');
  const clock = s => { s = Math.round(s);
    return Math.floor(s / 3600) + ':' + pad(Math.floor(s %% 3600 / 60)) + ':' + pad(s %% 60); };
  function ticks(lo, hi) {
    const span = Math.max(hi - lo, 1);
    const step = STEPS.find(s => span / s <= 12) || STEPS[STEPS.length - 1];
    const vals = [], text = [];
    for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9; t += step) {
      vals.push(t / 3600); text.push(clock(t).slice(0, -3));
    }
    return {'xaxis.tickvals': vals, 'xaxis.ticktext': text};
  }
  function exactTraces(lo, hi) {
    const byState = data.states.map(() => ({y: [], base: [], x: [], text: []}));
    const nm = data.exact.names, e = data.exact;
    for (let i = 0; i < e.start.length; i++) {
      if (e.end[i] < lo || e.start[i] > hi || e.state[i] < 0) continue;
      const t = byState[e.state[i]], agv = data.agvs[e.agv[i]];
      t.y.push(n - 1 - e.agv[i]); t.base.push(e.start[i] / 3600);
      t.x.push((e.end[i] - e.start[i]) / 3600);
      const waits = e.waits ? nm[e.waits[i]] : '';
      const where = waits ? '<br>waits at ' + nm[e.from[i]] + ' to drive to ' + nm[e.to[i]] +
        '<br>yields to ' + waits : '<br>from ' + nm[e.from[i]] + ' to ' + nm[e.to[i]];
      t.text.push(agv + ' ' + data.states[e.state[i]] + '<br>' + clock(e.start[i]) + ' to ' +
        clock(e.end[i]) + '<br>request ' + nm[e.request[i]] + ', part ' + nm[e.part[i]] +
        where + '<br>payload ' + e.payload[i] + ' kg');
    }
    return data.states.map((s, k) => ({type: 'bar', orientation: 'h', name: s, legendgroup: s,
      y: byState[k].y, base: byState[k].base, x: byState[k].x, width: ROW,
      hovertext: byState[k].text, hoverinfo: 'text',
      marker: {color: colors[k], line: {width: 0}}}));
  }
  async function show(lo, hi) {
    if (busy) return;
    busy = true;
    try {
      if (buckets === null) buckets = div.data.map(t => Object.assign({}, t));
      const want = (hi - lo) <= EXACT_S ? 'exact' : 'buckets';
      const span = hi - lo;
      if (want === 'exact' && (mode !== 'exact' || lo < shown[0] || hi > shown[1])) {
        shown = [lo - span, hi + span];
        await Plotly.react(div, exactTraces(shown[0], shown[1]), div.layout);
      } else if (want === 'buckets' && mode !== 'buckets') {
        await Plotly.react(div, buckets, div.layout);
      }
      mode = want;
      div.dataset.mode = mode;
      await Plotly.relayout(div, ticks(lo, hi));
    } finally { busy = false; }
  }
  div.dataset.mode = mode;
  div.on('plotly_relayout', ev => {
    if (busy) return;
    let lo, hi;
    if (ev['xaxis.range[0]'] !== undefined) {
      lo = ev['xaxis.range[0]']; hi = ev['xaxis.range[1]'];
    }
    else if (ev['xaxis.range'] !== undefined) { [lo, hi] = ev['xaxis.range']; }
    else if (ev['xaxis.autorange']) {
      Plotly.relayout(div, {'xaxis.range': [0, END / 3600]}); return;
    } else return;
    show(lo * 3600, hi * 3600);
  });
  div.timelineShow = (lo_s, hi_s) =>
    Plotly.relayout(div, {'xaxis.range': [lo_s / 3600, hi_s / 3600]}).then(() => show(lo_s, hi_s));
})();
"""


def timeline_script(
    data: TimelineData, div_id: str, *, exact_span_s: float = 3 * HOUR_S
) -> tuple[str, str]:
    """The page's part of the timeline: a JSON block with the exact intervals and the script that
    swaps buckets and intervals on zoom (see the module docstring).

    Returns
    -------
    (str, str)
        The HTML of the JSON block, and the script's text (without ``<script>`` tags).
    """
    data_id = f"{div_id}-intervals"
    payload = {"agvs": list(data.agvs), "states": list(data.states), "exact": data.exact}
    text = json.dumps(payload, separators=(",", ":")).replace("</", "<\\/")
    block = f'<script type="application/json" id="{data_id}">{text}</script>'
    script = _SCRIPT % {
        "div": json.dumps(div_id),
        "data_id": json.dumps(data_id),
        "exact_span_s": json.dumps(float(exact_span_s)),
        "end_s": json.dumps(float(data.edges[-1]) if len(data.edges) else 0.0),
        "row": json.dumps(ROW_HEIGHT),
        "steps": json.dumps(list(TICK_STEPS_S)),
        "colors": json.dumps([state_color(s) for s in data.states]),
    }
    return block, script
