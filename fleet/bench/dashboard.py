"""``fleet bench dashboard``: how big the dashboards are and how fast Chromium draws them.

For a run's results folder (default ``results/fmc-default``, after ``fleet run
experiments/default.yaml``) and a study's (default ``results/fleet-size``, when present), the
dashboard is written again into a temporary folder (the time of writing it is reported), then
opened in headless Chromium (Debian's ``chromium`` through Playwright) ``--repeats`` times: the
time from navigation until every figure is drawn, median over the repeats, beside the same time
for a page holding plotly.js and one small figure (the baseline, measured in the same browser,
so the ratio is what the dashboard adds to loading plotly.js). For the run dashboard also the
AGV timeline's zoom into one hour (exact intervals) and back out to the whole run (buckets).
Target: every figure of the default experiment's run dashboard drawn within 5 s.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from fleet.errors import FleetError

TARGET_S = 5.0
LAUNCH_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
DRAWN_JS = """() => {
    const all = Array.from(document.querySelectorAll('.js-plotly-plot'));
    const drawn = d => d._fullLayout !== undefined && d.querySelector('.main-svg');
    return all.length > 0 && all.every(drawn) ? performance.now() : null;
}"""
BASELINE_PAGE = """<!DOCTYPE html><html><head><meta charset="utf-8">
<script src="plotly.min.js"></script></head><body><div id="fig-one"></div>
<script>Plotly.newPlot('fig-one', [{y: [1, 3, 2]}]);</script></body></html>"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--results",
        type=Path,
        default=Path("results") / "fmc-default",
        help="a run's results folder (default results/fmc-default)",
    )
    parser.add_argument(
        "--study",
        type=Path,
        default=Path("results") / "fleet-size",
        help="a study's results folder (default results/fleet-size; skipped when missing)",
    )
    parser.add_argument("--repeats", type=int, default=3, help="page loads per page (median)")
    parser.add_argument(
        "--chromium", type=Path, default=None, help="Chromium binary (default: chromium on PATH)"
    )


def _chromium(given: Path | None) -> str:
    import importlib.util

    path = str(given) if given is not None else shutil.which("chromium")
    if path is None or not Path(path).is_file():
        raise FleetError("fleet bench dashboard needs Chromium (apt-get install chromium)")
    if importlib.util.find_spec("playwright") is None:
        raise FleetError("fleet bench dashboard needs playwright (pip install -e '.[test]')")
    return path


def _draw_s(browser: Any, page_path: Path) -> float:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    try:
        page.goto(page_path.resolve().as_uri(), wait_until="load", timeout=300_000)
        handle = page.wait_for_function(DRAWN_JS, timeout=300_000, polling="raf")
        return float(handle.json_value()) / 1000.0
    finally:
        page.close()


def _zoom_s(browser: Any, page_path: Path, lo_s: float, hi_s: float) -> tuple[float, float]:
    """Seconds to zoom the timeline into [lo_s, hi_s] (exact intervals) and back out."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    try:
        page.goto(page_path.resolve().as_uri(), wait_until="load", timeout=300_000)
        page.wait_for_function(DRAWN_JS, timeout=300_000, polling="raf")
        zoom_in = page.evaluate(
            f"""async () => {{ const d = document.getElementById('fig-timeline');
                const t0 = performance.now(); await d.timelineShow({lo_s}, {hi_s});
                return (performance.now() - t0) / 1000; }}"""
        )
        zoom_out = page.evaluate(
            """async () => { const d = document.getElementById('fig-timeline');
                const t0 = performance.now();
                await Plotly.relayout(d, {'xaxis.autorange': true});
                while (d.dataset.mode !== 'buckets') await new Promise(r => setTimeout(r, 5));
                return (performance.now() - t0) / 1000; }"""
        )
        return float(zoom_in), float(zoom_out)
    finally:
        page.close()


def run(args: argparse.Namespace) -> int:
    from playwright.sync_api import sync_playwright

    from fleet.dashboard.run_dashboard import read_run_folder, write_run_dashboard
    from fleet.dashboard.study_dashboard import write_study_dashboard
    from fleet.figures.html import write_plotlyjs

    chromium = _chromium(args.chromium)
    if not (args.results / "kpis.csv").is_file():
        raise FleetError(
            f"{args.results}: no results folder (run `fleet run experiments/default.yaml` first)"
        )
    repeats = max(1, int(args.repeats))
    rows: list[list[str]] = []
    with (
        tempfile.TemporaryDirectory(prefix="fleet-bench-dashboard-") as tmp,
        sync_playwright() as pw,
    ):
        browser = pw.chromium.launch(executable_path=chromium, args=LAUNCH_ARGS)
        base_dir = Path(tmp) / "baseline"
        js = write_plotlyjs(base_dir)
        (base_dir / "baseline.html").write_text(BASELINE_PAGE, encoding="utf-8")
        baseline = statistics.median(
            _draw_s(browser, base_dir / "baseline.html") for _ in range(repeats)
        )
        rows.append(
            [
                "plotly.js alone (baseline)",
                "0.00",
                f"{js.stat().st_size / 1e6:.2f}",
                "–",
                f"{baseline:.2f}",
                "1.00",
                "–",
                "–",
            ]
        )

        started = time.perf_counter()
        run_page = write_run_dashboard(args.results, out=Path(tmp) / "run" / "dashboard.html")
        write_s = time.perf_counter() - started
        drawn = statistics.median(_draw_s(browser, run_page) for _ in range(repeats))
        intervals = read_run_folder(args.results).intervals
        end = float(intervals["end_s"].max())
        lo = 0.5 * end
        zooms = [_zoom_s(browser, run_page, lo, min(end, lo + 3600.0)) for _ in range(repeats)]
        rows.append(
            [
                f"run: {args.results}",
                f"{run_page.stat().st_size / 1e6:.2f}",
                f"{(run_page.parent / 'plotly.min.js').stat().st_size / 1e6:.2f}",
                f"{write_s:.1f}",
                f"{drawn:.2f}"
                + (" (target ≤ 5 s)" if drawn <= TARGET_S else " (target 5 s missed)"),
                f"{drawn / baseline:.2f}",
                f"{statistics.median(z[0] for z in zooms):.2f}",
                f"{statistics.median(z[1] for z in zooms):.2f}",
            ]
        )
        if (args.study / "summary.csv").is_file() or (args.study / "summary.parquet").is_file():
            started = time.perf_counter()
            study_page = write_study_dashboard(
                args.study, out=Path(tmp) / "study" / "dashboard.html"
            )
            write_s = time.perf_counter() - started
            drawn = statistics.median(_draw_s(browser, study_page) for _ in range(repeats))
            rows.append(
                [
                    f"study: {args.study}",
                    f"{study_page.stat().st_size / 1e6:.2f}",
                    f"{(study_page.parent / 'plotly.min.js').stat().st_size / 1e6:.2f}",
                    f"{write_s:.1f}",
                    f"{drawn:.2f}",
                    f"{drawn / baseline:.2f}",
                    "–",
                    "–",
                ]
            )
        browser.close()
    header = [
        "page",
        "HTML MB",
        "plotly.js MB",
        "write s",
        "drawn s",
        "÷ baseline",
        "zoom in s",
        "whole run s",
    ]
    print(f"dashboards in headless Chromium, median of {repeats} loads each")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    return 0
