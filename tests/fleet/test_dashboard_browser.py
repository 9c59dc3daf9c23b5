"""The dashboards in a real headless Chromium (Debian's ``chromium``, driven by Playwright).

Each page must load without console errors, every figure must render plot elements, a screenshot
is saved, and a number read from a figure's data in the browser must equal the same KPI in the
results tables. The run and the study are real: the simulator runs a small line cell
(``fleet run``), the study sweeps its fleet size (``fleet study``), the route page comes from
``fleet plan``.

Without chromium (or the ``playwright`` package) the tests skip, except in CI (``CI=true``),
where they fail. Screenshots go to ``$FLEET_SCREENSHOT_DIR`` (default: a pytest temporary
folder). With ``FLEET_RUN_RESULTS=DIR`` the run dashboard of that results folder is tested too
(for example ``results/fmc-default`` after ``fleet run experiments/default.yaml``), with
``FLEET_STUDY_RESULTS=DIR`` the study dashboard of a study folder (for example
``results/fleet-size`` after ``fleet study experiments/fleet-size.yaml``); with
``FLEET_DOCS_DIR=docs`` the screenshots for the README are written there
(``run-dashboard.png``, ``study-dashboard.png``, ``route-page.png``), taken from the given
folders when set, else from the small cases::

    FLEET_RUN_RESULTS=results/fmc-default FLEET_STUDY_RESULTS=results/fleet-size \
    FLEET_DOCS_DIR=docs .venv/bin/pytest -m browser tests/fleet/test_dashboard_browser.py
"""

from __future__ import annotations

import importlib.util
import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, write_case

from fleet.cli import main

pytestmark = pytest.mark.browser

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
LAUNCH_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
# Plotly sends numpy arrays base64-encoded ({dtype, bdata}); decode them to plain arrays.
DECODE_JS = """() => { window.__dec = function (v) {
    if (v && v.bdata !== undefined) {
        const bin = atob(v.bdata), buf = new ArrayBuffer(bin.length), u8 = new Uint8Array(buf);
        for (let i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
        const T = {f8: Float64Array, f4: Float32Array, i1: Int8Array, u1: Uint8Array,
                   i2: Int16Array, u2: Uint16Array, i4: Int32Array, u4: Uint32Array}[v.dtype];
        return Array.from(new T(buf));
    }
    return Array.from(v);
}; }"""
# Plot elements per trace type: scatter/bar/heatmap trace groups, table cells.
PLOT_ELEMENTS = ".main-svg g.trace, .main-svg g.hm image, .main-svg g.table"


def _missing() -> str | None:
    if not Path(CHROMIUM).is_file():
        return f"chromium not found (looked for {CHROMIUM}; apt-get install chromium)"
    if importlib.util.find_spec("playwright") is None:
        return "the Python package playwright is not installed (pip install playwright)"
    return None


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    reason = _missing()
    if reason is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"browser tests must run in CI: {reason}")
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=CHROMIUM, args=LAUNCH_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def shots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    where = os.environ.get("FLEET_SCREENSHOT_DIR")
    path = Path(where) if where else tmp_path_factory.mktemp("screenshots")
    path.mkdir(parents=True, exist_ok=True)
    return path


def _open(browser: Any, html: Path) -> tuple[Any, list[str]]:
    """Open a page, collect console errors and page errors, wait for every figure."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(html.resolve().as_uri(), wait_until="load")
    page.wait_for_function(
        "() => Array.from(document.querySelectorAll('.js-plotly-plot'))"
        ".every(d => d._fullLayout !== undefined)",
        timeout=60_000,
    )
    page.evaluate(DECODE_JS)
    return page, errors


def _check_figures(page: Any, expected: list[str]) -> dict[str, int]:
    """Every figure div has an SVG and plot elements; returns the element count per div."""
    counts: dict[str, int] = page.evaluate(
        """(selector) => Object.fromEntries(
            Array.from(document.querySelectorAll('.js-plotly-plot')).map(
                d => [d.id, d.querySelector('.main-svg')
                            ? d.querySelectorAll(selector).length : -1]))""",
        PLOT_ELEMENTS,
    )
    assert sorted(counts) == sorted(f"fig-{k}" for k in expected)
    empty = {k: v for k, v in counts.items() if v <= 0}
    assert not empty, f"figures without plot elements: {empty}"
    return counts


def _screenshot(page: Any, shots: Path, name: str, *, docs_copy: bool = True) -> Path:
    path = shots / name
    page.screenshot(path=str(path), full_page=True)
    assert path.stat().st_size > 10_000
    docs = os.environ.get("FLEET_DOCS_DIR")
    if docs and docs_copy:
        Path(docs).mkdir(parents=True, exist_ok=True)
        # the top of the page, as wide as the dashboard's column
        page.screenshot(
            path=str(Path(docs) / name),
            full_page=True,
            clip={"x": 0, "y": 0, "width": 1400, "height": 1900},
        )
    return path


RUN_FIGURES = [
    "timeline",
    "floor",
    "utilisation",
    "machines",
    "throughput",
    "queues",
    "route-times",
]


@pytest.fixture(scope="module")
def line_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 4-hour run of the line cell through ``fleet run`` (dashboard included); M2 breaks
    down every 30 minutes for 5 minutes."""
    folder = tmp_path_factory.mktemp("line")
    machines = {**LINE_SCENARIO["machines"]}
    machines["M2"] = {**machines["M2"], "breakdowns": {"uptime": 1800, "repair": 300}}
    scenario = write_case(folder, LINE_SCENARIO, LINE_LAYOUT, machines=machines)
    out = folder / "results"
    args = ["--out", str(out), "--quiet", "--workers", "1", "--cache", str(folder / "c.sqlite")]
    code = main(["run", str(scenario), *args])
    assert code == 0
    return out


def _clock_s(text: str) -> float:
    """``h:mm:ss`` -> seconds."""
    h, m, s = (int(p) for p in text.split(":"))
    return 3600.0 * h + 60.0 * m + s


DRAWN_AT_JS = """() => {
    const all = Array.from(document.querySelectorAll('.js-plotly-plot'));
    const drawn = d => d._fullLayout !== undefined && d.querySelector('.main-svg');
    return all.length > 0 && all.every(drawn) ? performance.now() : null;
}"""


def _draw_time_s(browser: Any, html: Path) -> float:
    """Seconds from navigation to every figure drawn (recorded, never asserted: wall time)."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    try:
        page.goto(html.resolve().as_uri(), wait_until="load")
        handle = page.wait_for_function(DRAWN_AT_JS, timeout=120_000, polling="raf")
        return float(handle.json_value()) / 1000.0
    finally:
        page.close()


def _timeline_shares(page: Any, lo_s: float, hi_s: float) -> dict[str, float]:
    """Each state's share of [lo_s, hi_s] x the AGVs as drawn: the areas of the bucket rectangles
    (zoomed out) or the bar lengths clipped to the window (zoomed in)."""
    from fleet.figures.timeline import ROW_HEIGHT

    drawn = page.evaluate(
        """() => document.getElementById('fig-timeline').data.map(t => [t.name, t.type,
            __dec(t.x), t.y ? __dec(t.y) : [], t.base ? __dec(t.base) : []])"""
    )
    n_agv = len(
        page.evaluate("() => document.getElementById('fig-timeline').layout.yaxis.tickvals")
    )
    lo, hi = lo_s / 3600.0, hi_s / 3600.0
    shares: dict[str, float] = {}
    for state, kind, xs, ys, bases in drawn:
        area = 0.0
        if kind == "bar":  # exact: one bar per interval (base = start, x = duration, in h)
            for start, length in zip(bases, xs, strict=True):
                area += max(0.0, min(start + length, hi) - max(start, lo)) * ROW_HEIGHT
        else:  # buckets: closed rectangles of 5 corners and a gap
            for k in range(0, len(xs), 6):
                x0, x1, y0, y1 = xs[k], xs[k + 1], ys[k], ys[k + 2]
                if x0 >= lo - 1e-6 and x1 <= hi + 1e-6:
                    area += (x1 - x0) * (y1 - y0)
        shares[state] = area / (ROW_HEIGHT * (hi - lo) * n_agv)
    return shares


def _click_every_control(page: Any) -> int:
    """Click every play/pause/speed button, the slider, each legend entry (twice) and the
    zoom-reset buttons of every figure; returns how many controls were clicked."""
    clicked = 0
    for button in page.query_selector_all(".updatemenu-button"):
        button.click()
        page.wait_for_timeout(300)
        clicked += 1
    for rail in page.query_selector_all(".slider-rail-rect"):
        box = rail.bounding_box()
        for fraction in (0.3, 0.9):
            page.mouse.click(box["x"] + fraction * box["width"], box["y"] + box["height"] / 2)
            page.wait_for_timeout(100)
            clicked += 1
    for toggle in page.query_selector_all(".legend .traces .legendtoggle")[:40]:
        toggle.click()  # hide, then (after the double-click delay) show again
        page.wait_for_timeout(350)
        toggle.click()
        page.wait_for_timeout(350)
        clicked += 1
    for reset in page.query_selector_all('.modebar-btn[data-title="Reset axes"]'):
        reset.click()
        clicked += 1
    page.wait_for_timeout(300)
    return clicked


def _check_kpi_table(page: Any, kpis: pd.Series) -> None:
    """The key-figure table writes counts as integers, shares in %, durations in s/min/h:mm:ss,
    every stored unit kept, and no e-notation."""
    rows = page.evaluate(
        """() => Array.from(document.querySelectorAll('#kpi-table tbody tr')).map(
            r => Array.from(r.cells).map(c => c.textContent))"""
    )
    by_name = {name: (label, value, unit) for label, value, unit, name in rows}
    assert set(by_name) == {k for k in kpis.index if "." not in k}
    for name, (label, value, unit) in by_name.items():
        assert "e+" not in value and "e-" not in value, (name, value)
        assert label and label != name
        v = float(kpis[name])
        if not math.isfinite(v):
            assert value == "–"
            continue
        if name in ("requests", "parts_exited", "parts_released", "requests_unserved"):
            assert value == str(round(v)) and "." not in value
        elif name in ("agv_utilisation", "empty_travel_share"):
            assert unit == "%" and float(value) == pytest.approx(100 * v, abs=0.051)
        elif name.endswith("_s"):
            scale = {"s": 1.0, "min": 60.0}.get(unit)
            if scale is None:
                assert unit == "h:mm:ss"
                h, m, sec = (int(p) for p in value.split(":"))
                assert 3600 * h + 60 * m + sec == round(v)
            else:
                assert float(value) * scale == pytest.approx(v, rel=5e-3)
    if "traction_power_mean_kw" in by_name and math.isfinite(kpis["traction_power_mean_kw"]):
        assert by_name["traction_power_mean_kw"][2] == "kW"
        assert by_name["traction_energy_per_part_kj"][2] == "kJ/part"
    assert by_name["throughput_per_h"][2] == "parts/h"


def _check_timeline(page: Any, results: Path, kpis: pd.Series) -> None:
    meta = yaml.safe_load((results / "run.json").read_text(encoding="utf-8"))
    warmup, horizon = float(meta["warmup_s"]), float(meta["horizon_s"])
    # the whole run, as opened: the drawn shares of the KPI window are agv_state_share
    assert page.evaluate("() => document.getElementById('fig-timeline').dataset.mode") == "buckets"
    shares = _timeline_shares(page, warmup, horizon)
    for state, share in shares.items():
        assert share == pytest.approx(kpis[f"agv_state_share.{state}"], abs=2e-5), state
    # zoomed into an hour: a bar per interval, their clipped lengths the intervals' own
    intervals = pd.read_parquet(results / "agv_intervals.parquet")
    lo = warmup + 0.25 * (horizon - warmup)
    hi = min(lo + 3600.0, horizon)
    page.evaluate(f"() => document.getElementById('fig-timeline').timelineShow({lo}, {hi})")
    page.wait_for_function("() => document.getElementById('fig-timeline').dataset.mode === 'exact'")
    zoomed = _timeline_shares(page, lo, hi)
    clipped = intervals["end_s"].clip(lo, hi) - intervals["start_s"].clip(lo, hi)
    expected = clipped.groupby(intervals["state"]).sum() / ((hi - lo) * intervals["agv"].nunique())
    for state, share in zoomed.items():
        assert share == pytest.approx(expected.get(state, 0.0), abs=1e-4), state
    # double-click: back to the whole run and its buckets
    page.evaluate(
        "() => Plotly.relayout(document.getElementById('fig-timeline'), {'xaxis.autorange': true})"
    )
    page.wait_for_function(
        "() => document.getElementById('fig-timeline').dataset.mode === 'buckets'"
    )


def _check_run_dashboard(
    browser: Any,
    results: Path,
    shots: Path,
    name: str,
    inputs: dict[str, str] | None = None,
    docs_copy: bool = True,
) -> None:
    drawn_s = _draw_time_s(browser, results / "dashboard.html")
    record = shots / "draw-times.txt"
    with record.open("a", encoding="utf-8") as out:  # a measurement, not a pass condition
        out.write(f"{results}: every figure drawn {drawn_s:.2f} s after navigation\n")
    print(f"run dashboard {results}: every figure drawn after {drawn_s:.2f} s")
    page, errors = _open(browser, results / "dashboard.html")
    try:
        _check_figures(page, RUN_FIGURES)
        assert errors == []
        kpis = pd.read_csv(results / "kpis.csv").set_index("kpi")["value"]
        _check_kpi_table(page, kpis)
        _check_timeline(page, results, kpis)
        assert errors == []
        # the fleet-mean bar of each state, read in the browser, against agv_state_share.STATE
        bars = page.evaluate(
            """() => document.getElementById('fig-utilisation').data.map(
                t => [t.name, __dec(t.x).at(-1), __dec(t.y).at(-1)])"""
        )
        assert bars, "no utilisation bars"
        for state, agv, percent in bars:
            assert agv == "mean"
            assert percent / 100.0 == pytest.approx(kpis[f"agv_state_share.{state}"], abs=1e-9)
        # machine state bars, read in the browser, against the machine_* KPIs
        machine_bars = page.evaluate(
            """() => document.getElementById('fig-machines').data.map(
                t => [t.name, __dec(t.x), __dec(t.y)])"""
        )
        kpi_of = {"processing": "utilisation", "blocked": "blocked", "down": "down"}
        for state, names, percents in machine_bars:
            for m, percent in zip(names, percents, strict=True):
                if state in kpi_of:
                    want = kpis.get(f"machine_{kpi_of[state]}.{m}", 0.0)
                    assert percent / 100.0 == pytest.approx(want, abs=1e-9), (state, m)
        # throughput bars: parts leaving after warm-up over the KPI window (hourly bins)
        meta = yaml.safe_load((results / "run.json").read_text(encoding="utf-8"))
        warmup, horizon = float(meta["warmup_s"]), float(meta["horizon_s"])
        bins = page.evaluate(
            """() => { const t = document.getElementById('fig-throughput').data[0];
                return [__dec(t.x), __dec(t.customdata)]; }"""
        )
        if warmup % 3600.0 == 0.0 and horizon % 3600.0 == 0.0:
            exits = sum(n for mid, n in zip(*bins, strict=True) if mid * 3600.0 > warmup)
            rate = exits / (horizon - warmup) * 3600.0
            assert rate == pytest.approx(kpis["throughput_per_h"], rel=1e-12)
        # the queue heat map, read in the browser: the bucket means inside the KPI window,
        # weighted by bucket width, are the input_queue_mean.M KPIs
        heat = page.evaluate(
            """() => { const t = document.getElementById('fig-queues').data[0];
                let z = t.z;
                if (z.bdata !== undefined) {  // a 2-d typed array: flat values and a shape
                    const flat = __dec(z), [rows, cols] = String(z.shape).split(',').map(Number);
                    z = Array.from({length: rows}, (_, r) => flat.slice(r * cols, (r + 1) * cols));
                } else { z = z.map(r => __dec(r)); }
                let c = t.customdata;
                return [t.y, __dec(t.x), z, c]; }"""
        )
        stations, _, z, labels = heat
        edges = [[_clock_s(p) for p in str(label).split("–")] for label in labels[0]]
        for station, machine in (inputs or {}).items():
            row = z[stations.index(station)]
            total = sum(
                v * (b - a) for v, (a, b) in zip(row, edges, strict=True) if warmup <= a < horizon
            )
            mean = total / (horizon - warmup)
            assert mean == pytest.approx(kpis[f"input_queue_mean.{machine}"], rel=1e-9)
        # the playback moves: jump to the last frame and the AGV markers follow its data
        moved = page.evaluate(
            """async () => {
                const d = document.getElementById('fig-floor');
                const frames = d._transitionData._frames;
                const last = frames[frames.length - 1];
                await Plotly.animate(d, [last.name], {
                    frame: {duration: 0, redraw: true}, transition: {duration: 0},
                    mode: 'immediate'});
                const idx = last.traces[1];
                return [frames.length, __dec(d.data[idx].x), __dec(last.data[1].x)];
            }"""
        )
        n_frames, shown_x, frame_x = moved
        assert 2 <= n_frames <= 600
        assert shown_x == pytest.approx(frame_x)
        # the playback's state legend, then every control of the page, without an error
        legend = page.evaluate(
            """() => document.getElementById('fig-floor').data
                .filter(t => t.legend === 'legend2').map(t => t.name)"""
        )
        assert legend and all(n.startswith("AGV ") for n in legend)
        _screenshot(page, shots, name, docs_copy=docs_copy)
        assert _click_every_control(page) >= 5
        assert errors == []
    finally:
        page.close()


def test_run_dashboard_in_chromium(browser: Any, line_run: Path, shots: Path) -> None:
    inputs = {m["input_station"]: name for name, m in LINE_SCENARIO["machines"].items()}
    given = bool(os.environ.get("FLEET_RUN_RESULTS"))  # then the README shows that one
    _check_run_dashboard(browser, line_run, shots, "run-dashboard.png", inputs, docs_copy=not given)


@pytest.mark.skipif(not os.environ.get("FLEET_RUN_RESULTS"), reason="FLEET_RUN_RESULTS not set")
def test_given_results_dashboard_in_chromium(browser: Any, shots: Path) -> None:
    results = Path(os.environ["FLEET_RUN_RESULTS"])
    assert (results / "dashboard.html").is_file(), f"no dashboard.html in {results}"
    _check_run_dashboard(browser, results, shots, "run-dashboard.png")


def test_study_dashboard_in_chromium(
    browser: Any, tmp_path_factory: pytest.TempPathFactory, shots: Path
) -> None:
    folder = tmp_path_factory.mktemp("study")
    write_case(folder, LINE_SCENARIO, LINE_LAYOUT, horizon_s=7200, warmup_s=1800)
    study = {
        "study": {
            "name": "line-fleet",
            "scenario": "scenario.yaml",
            "sweep": {"fleet.agvs.rbk": [1, 2, 3]},
            "replications": 2,
            "seed": 5,
        }
    }
    (folder / "study.yaml").write_text(yaml.safe_dump(study), encoding="utf-8")
    results = folder / "results"
    args = ["study", str(folder / "study.yaml"), "--serial", "--no-progress"]
    assert main([*args, "--results", str(results), "--cache", str(folder / "c.sqlite")]) == 0
    out = results / "line-fleet"
    given = bool(os.environ.get("FLEET_STUDY_RESULTS"))
    _check_study_dashboard(browser, out, shots, fleet_key="fleet.agvs.rbk", docs_copy=not given)


@pytest.mark.skipif(not os.environ.get("FLEET_STUDY_RESULTS"), reason="FLEET_STUDY_RESULTS not set")
def test_given_study_dashboard_in_chromium(browser: Any, shots: Path) -> None:
    _check_study_dashboard(browser, Path(os.environ["FLEET_STUDY_RESULTS"]), shots)


def _growing(runs: pd.DataFrame) -> list[str]:
    """Labels whose growth of waiting requests is >= 1/h with a 95% Student t interval above 0."""
    from scipy import stats

    out = []
    for label, group in runs.groupby("label"):
        growth = group["requests_waiting_growth_per_h"].to_numpy(float)
        n = len(growth)
        if n >= 2:
            half = stats.t.ppf(0.975, n - 1) * growth.std(ddof=1) / math.sqrt(n)
            if growth.mean() >= 1.0 and growth.mean() - half > 0:
                out.append(str(label))
        elif growth.mean() >= 1.0:
            out.append(str(label))
    return sorted(out)


def _check_study_dashboard(
    browser: Any, out: Path, shots: Path, fleet_key: str | None = None, docs_copy: bool = True
) -> None:
    from fleet.dashboard.study_dashboard import MAIN_KPIS, sweep_keys
    from fleet.study.traffic_factor import traffic_sweep_keys

    assert main(["dashboard", str(out)]) == 0
    summary = pd.read_csv(out / "summary.csv")
    keys = sweep_keys(summary)
    present = set(summary["kpi"])
    expected_figs = [f"kpi-{k.replace('_', '-')}" for k in MAIN_KPIS if k in present]
    for key in keys:
        if key.startswith("fleet.agvs."):
            expected_figs += [
                f"curve-{k.replace('_', '-')}"
                for k in ("throughput_per_h", "wait_mean_s", "agv_utilisation")
                if k in present
            ]
        else:
            expected_figs.append(f"compare-{key.replace('.', '-').replace('_', '-')}")
    if traffic_sweep_keys(keys):
        expected_figs.append("traffic-factor")
    page, errors = _open(browser, out / "dashboard.html")
    try:
        _check_figures(page, expected_figs)
        assert errors == []
        runs = pd.read_csv(out / "runs.csv")
        # the steady-state warning names exactly the configurations whose waiting requests grow
        warned = page.evaluate(
            "() => Array.from(document.querySelectorAll('#unstable li')).map(li => li.textContent)"
        )
        assert sorted(w.split(": no steady state")[0] for w in warned) == _growing(runs)
        means = page.evaluate(
            """() => document.getElementById('fig-kpi-throughput-per-h').data
                .filter(t => t.name === 'mean, 95% CI').map(t => __dec(t.y))[0]"""
        )
        expected = runs.groupby("configuration")["throughput_per_h"].mean().tolist()
        assert means == pytest.approx(expected, rel=1e-12)
        if fleet_key is not None:
            curve = page.evaluate(
                """() => document.getElementById('fig-curve-throughput-per-h').data
                    .map(t => [t.name, __dec(t.x), __dec(t.y)])"""
            )
            assert any("analytic" in c[0] for c in curve)
        if fleet_key is not None:
            sim = next(c for c in curve if c[0].startswith("simulated"))
            sizes = runs.groupby("configuration")[fleet_key].first().tolist()
            assert sim[1] == sizes and sim[2] == pytest.approx(expected, rel=1e-12)
        _screenshot(page, shots, "study-dashboard.png", docs_copy=docs_copy)
    finally:
        page.close()


def test_traffic_factor_in_chromium(
    browser: Any, tmp_path_factory: pytest.TempPathFactory, shots: Path
) -> None:
    """A corridor study of fleet size x traffic on/off (traffic_study_cases): the traffic factor
    drawn in the browser is the ratio of mean throughputs of the runs table, with a line at 1."""
    from traffic_study_cases import write_corridor_study

    folder = tmp_path_factory.mktemp("traffic-study")
    study, cache = write_corridor_study(folder, sizes=(1, 3), replications=2, horizon_s=2400)
    results = folder / "results"
    args = ["study", str(study), "--serial", "--no-progress", "--results", str(results)]
    assert main([*args, "--cache", str(cache), "--no-dashboard"]) == 0
    out = results / "corridor-traffic"
    _check_study_dashboard(browser, out, shots, docs_copy=False)  # writes the dashboard
    page, errors = _open(browser, out / "dashboard.html")
    try:
        drawn = page.evaluate(
            """() => { const d = document.getElementById('fig-traffic-factor');
                return [d.data.map(t => [__dec(t.x), __dec(t.y)]),
                        d._fullLayout.shapes.map(s => [s.y0, s.y1]),
                        d.querySelectorAll('.main-svg g.errorbar').length]; }"""
        )
        (curve,), shapes, n_error_bars = drawn
        runs = pd.read_csv(out / "runs.csv")
        means = runs.groupby(["fleet.agvs.rbk", "traffic.enabled"])["throughput_per_h"].mean()
        assert curve[0] == [1, 3]
        expected = [means[(n, True)] / means[(n, False)] for n in (1, 3)]
        assert curve[1] == pytest.approx(expected, rel=1e-12)
        assert shapes == [[1.0, 1.0]] and n_error_bars == 2
        assert errors == []
        _screenshot(page, shots, "traffic-factor.png", docs_copy=False)
    finally:
        page.close()


def test_route_page_in_chromium(
    browser: Any, tmp_path_factory: pytest.TempPathFactory, shots: Path
) -> None:
    folder = tmp_path_factory.mktemp("plan")
    args = ["plan", "--start", "81.5,21.7,3.14", "--via", "72,22.5", "--via", "66,40"]
    args += ["--goal", "70,64.4", "--payload", "150"]
    assert main([*args, "--json", str(folder / "t.json"), "--html", str(folder / "t.html")]) == 0
    page, errors = _open(browser, folder / "t.html")
    try:
        _check_figures(page, ["path", "speed", "torque", "steering", "friction", "slip", "drive"])
        assert errors == []
        doc = yaml.safe_load((folder / "t.json").read_text(encoding="utf-8"))
        end = page.evaluate(
            "() => { const x = __dec(document.getElementById('fig-speed').data[0].x);"
            " return [x[0], x.at(-1)]; }"
        )
        assert end[0] == 0.0 and end[1] == pytest.approx(doc["total_time"], rel=1e-12)
        assert math.isfinite(end[1])
        _screenshot(page, shots, "route-page.png")
    finally:
        page.close()


def test_route_table_links_to_route_pages(
    browser: Any, tmp_path_factory: pytest.TempPathFactory
) -> None:
    from dashboard_cases import write_results

    folder = write_results(tmp_path_factory.mktemp("pages"))
    assert main(["dashboard", str(folder), "--route-pages"]) == 0
    page, errors = _open(browser, folder / "dashboard.html")
    try:
        hrefs = page.evaluate(
            "() => Array.from(document.querySelectorAll('#route-table a'))"
            ".map(a => a.getAttribute('href'))"
        )
        routes = len(yaml.safe_load((folder / "routes.json").read_text())["routes"])
        assert len(list((folder / "routes").glob("*.html"))) == routes
        assert len(set(hrefs)) == routes
        assert all((folder / h).is_file() for h in hrefs)
        target = sorted(set(hrefs))[0]
        page.goto((folder / target).resolve().as_uri(), wait_until="load")
        page.wait_for_function(
            "() => Array.from(document.querySelectorAll('.js-plotly-plot'))"
            ".every(d => d._fullLayout !== undefined)",
            timeout=60_000,
        )
        _check_figures(
            page, ["layout", "path", "speed", "torque", "steering", "friction", "slip", "drive"]
        )
        assert errors == []
    finally:
        page.close()


def test_battery_dashboard_in_chromium(browser: Any, tmp_path: Path) -> None:
    """A run with batteries: the state-of-charge lines, read in the browser, are battery.parquet."""
    import test_sim_battery as cases

    from fleet.analytic import estimate_fleet
    from fleet.commands.run import write_results
    from fleet.dashboard.run_dashboard import write_run_dashboard
    from fleet.scenario import load_scenario
    from fleet.sim import run_scenario

    sc = load_scenario(cases._case(tmp_path))
    table = cases._table_with_energies(tmp_path)
    result = run_scenario(sc, table, 0)
    out = tmp_path / "results"
    write_results(out, sc, table, result, estimate_fleet(sc, table), dashboard=False)
    html = write_run_dashboard(out, layout=sc.layout)
    page, errors = _open(browser, html)
    try:
        # the pair cell has no machines, so no machine-states figure
        _check_figures(page, [*(f for f in RUN_FIGURES if f != "machines"), "battery"])
        assert errors == []
        lines = page.evaluate(
            """() => document.getElementById('fig-battery').data.map(
                t => [t.name, __dec(t.x), __dec(t.y)])"""
        )
        log = pd.read_parquet(out / "battery.parquet")
        assert [name for name, _, _ in lines] == sorted(log["agv"].unique())
        for name, hours, percent in lines:
            own = log[log["agv"] == name]
            assert hours == pytest.approx(list(own["time_s"] / 3600.0), abs=1e-9)
            assert percent == pytest.approx(list(own["soc"] * 100.0), abs=1e-9)
    finally:
        page.close()
