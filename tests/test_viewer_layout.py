"""No legend or mode bar covers data: on the study, design and compare pages, the ride page
and the model-gap page, at a desktop's 1440×900 and a phone's 390×844, every Plotly chart's
legend and mode bar lie outside its plot areas (each cartesian subplot's drag rectangle, a
polar chart's background), and the legend clear of the mode bar (app/web/js/charts/plot.js).
The design page's sensitivity chart is measured once its job has run; the what-if panel draws
a table, no chart.

Playwright headless Chromium against a real server (tests/viewer_server.py) with a worker
thread for the pages' jobs; skips without the browser unless MOUNTOPT_REQUIRE_BROWSER=1
(tests/browser_support.py).
"""

from __future__ import annotations

import copy
import json

import pytest

from .browser_support import browser, pytestmark, serve_small_study, sized_page  # noqa: F401 (fixtures)
from .viewer_boxes import assert_clear
from .viewer_server import EXAMPLES, finished_gap_run

# The charts drawn through charts/plot.js on each page (the 3D layout is a scene, not a plot area).
STUDY_CHARTS = ("scatter", "history", "robustness")
DESIGN_CHARTS = ("loadcases", "sweep", "cloud", "contrib-bars", "contrib-polar")
COMPARE_CHARTS = ("compare-sweep", "compare-cloud", "compare-loadcases", "compare-contrib")
RIDE_CHARTS = ("psd", "time")
QUARTER_CAR_CHARTS = ("qc-displacement", "qc-mount")
REM_HEM = "ride-seed001-rem-vs-hem.json"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_small_study(tmp_path_factory, "viewer-layout", worker=True)


@pytest.fixture(scope="module")
def gap_run(server) -> str:
    """A finished model-gap run (its overlays have a phase panel under the magnitude): its id."""
    return finished_gap_run(server, "compact-inertia", timeout_s=180)[0]


def test_study_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    sized_page.goto(f"{server.url}/study.html?id={server.study_id}")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert_clear(sized_page, STUDY_CHARTS)


def test_design_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    sized_page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert sized_page.get_attribute("body", "data-ready") == "1"
    assert_clear(sized_page, DESIGN_CHARTS)


def test_the_sensitivity_chart_keeps_its_legend_and_mode_bar_clear(sized_page, server):
    sized_page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    sized_page.click("#sensitivity-run")
    sized_page.wait_for_selector("#sensitivity[data-state=done]", timeout=180_000)
    assert_clear(sized_page, ("sensitivity-chart",))
    # another metric and level: the chart is drawn again, with other bars
    sized_page.select_option("#sensitivity-level", "parameter")
    sized_page.wait_for_timeout(500)  # the chart measures its room after drawing
    assert_clear(sized_page, ("sensitivity-chart",))
    assert sized_page.errors == []


def test_compare_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    ks = [d["k"] for d in pareto["designs"][:3]]
    designs = ",".join([*(f"k{k}" for k in ks), "g1i2"])
    sized_page.goto(f"{server.url}/compare.html?study={server.study_id}&designs={designs}")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert sized_page.get_attribute("body", "data-ready") == "1", sized_page.inner_text("main")
    assert_clear(sized_page, COMPARE_CHARTS)


def run_ride(page, server, scenario: dict) -> None:
    page.goto(f"{server.url}/ride.html")
    page.wait_for_selector("body[data-loaded]", timeout=30_000)
    page.fill("#scenario-json", json.dumps(scenario))
    page.click("#run")
    page.wait_for_selector("body[data-state=done], body[data-state=error]", timeout=90_000)
    assert page.get_attribute("body", "data-state") == "done", page.inner_text("#run-errors")


def test_ride_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    run_ride(sized_page, server, json.loads((EXAMPLES / REM_HEM).read_text()))
    assert_clear(sized_page, RIDE_CHARTS)
    # another signal redraws both charts
    sized_page.select_option("#psd-signal", index=1)
    sized_page.select_option("#time-signal", index=1)
    sized_page.wait_for_timeout(500)
    assert_clear(sized_page, RIDE_CHARTS)
    assert sized_page.errors == []


def test_quarter_car_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    qc = copy.deepcopy(json.loads((EXAMPLES / "ride-seed000-quarter-car.json").read_text()))
    qc["excitation"] = {"amplitudes_m": [0.0001, 0.002], "omega_rad_s": {"start": 5.0, "stop": 100.0, "step": 5.0}}
    run_ride(sized_page, server, qc)
    assert_clear(sized_page, QUARTER_CAR_CHARTS)
    assert sized_page.errors == []


def test_gap_overlay_legend_and_mode_bar_are_clear_of_the_plots(sized_page, server, gap_run):
    sized_page.goto(f"{server.url}/gap.html?run={gap_run}")
    sized_page.wait_for_function("document.getElementById('overlay').data?.length > 0", timeout=60_000)
    sized_page.wait_for_timeout(500)  # the chart measures its room after drawing
    assert_clear(sized_page, ("overlay",))
    assert len(sized_page.evaluate("document.getElementById('overlay')._fullLayout._subplots.cartesian")) == 2
    # another channel and the frequency axis: drawn again
    sized_page.select_option("#overlay-channel", "0")
    sized_page.select_option("#overlay-x", "frequency_hz")
    sized_page.wait_for_function("document.getElementById('overlay')._fullLayout.xaxis.title.text === 'frequency [Hz]'")
    sized_page.wait_for_timeout(500)
    assert_clear(sized_page, ("overlay",))
    assert sized_page.errors == []
