"""The ride-comfort page (app/web/ride.html) in Debian's Chromium (headless, python playwright)
against a real server (tests/viewer_server.py: uvicorn on a free port, temporary SQLite).

Without /usr/bin/chromium (or the playwright package) these tests skip, unless
MOUNTOPT_REQUIRE_BROWSER=1 (CI), when they fail. The screenshot goes to docs/screenshots/ride.png with
MOUNTOPT_REGENERATE=1 (tests/artifacts.py), else to a temporary folder.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from .artifacts import artifact_dir
from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import serve_for_module

ROOT = Path(__file__).resolve().parent.parent
SHOTS = artifact_dir("docs/screenshots")  # tracked copies: MOUNTOPT_REGENERATE=1 (tests/artifacts.py)
EXAMPLES = ROOT / "examples"
REM_HEM = "ride-seed001-rem-vs-hem.json"


# ------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "ride-viewer")


@pytest.fixture(scope="module")
def rem_hem_api(server):
    """The API's own answer for the shipped REM-vs-HEM example (a direct POST /api/ride)."""
    status, body = server.post_json("/api/ride", {"example": REM_HEM})
    assert status == 200, body
    return body


def open_ride(page, server):
    page.goto(f"{server.url}/ride.html")
    page.wait_for_selector("body[data-loaded]", timeout=30_000)


def run_and_wait(page, timeout=60_000):
    page.click("#run")
    page.wait_for_selector("body[data-state=done], body[data-state=error]", timeout=timeout)
    return page.get_attribute("body", "data-state")


def traces(page, chart: str) -> list[dict]:
    return page.evaluate(
        """(id) => (document.getElementById(id).data || []).map((t) => ({
        name: t.name, visible: t.visible, x: Array.from(t.x || []), y: Array.from(t.y || [])}))""",
        chart,
    )


def drawn_lines(page, chart: str) -> int:
    """The curves Plotly has actually drawn in the chart's SVG (not its data: that is set
    even when nothing is drawn)."""
    return page.evaluate("(id) => document.querySelectorAll(`#${id} .scatterlayer .trace path.js-line`).length", chart)


def axis(page, chart: str, name: str) -> dict:
    return page.evaluate(
        "([id, a]) => { const ax = document.getElementById(id).layout[a];"
        " return {type: ax.type, title: ax.title.text, range: ax.range}; }",
        [chart, name],
    )


# --------------------------------------------------------------------------- tests


def test_page_loads_lists_the_ride_examples_and_is_linked(page, server):
    page.goto(server.url + "/")
    link = page.wait_for_selector("header.top a[href='/ride.html']")
    assert "Ride" in link.inner_text()
    open_ride(page, server)
    shipped = sorted(p.name for p in EXAMPLES.glob("ride-*.json"))
    options = page.eval_on_selector_all("#example option", "os => os.map((o) => o.value)")
    assert options == shipped
    assert page.is_hidden("#results")
    assert page.console.unexpected() == []


def test_rem_vs_hem_shows_the_api_values_side_by_side(page, server, rem_hem_api):
    open_ride(page, server)
    page.select_option("#example", REM_HEM)
    page.click("#load-example")
    page.wait_for_function("document.getElementById('scenario-json').value.includes('mountopt.ride/1')")
    assert run_and_wait(page) == "done", page.inner_text("#run-errors")

    cases = rem_hem_api["cases"]
    names = [c["name"] for c in cases]
    assert len(cases) == 2
    # The table: one column per case, awb/awphi/awteta (and unweighted) equal to the API's.
    heads = page.eval_on_selector_all("#rms-table th.case", "ths => ths.map((th) => th.textContent.trim())")
    assert heads == names
    for key in ("awb", "awphi", "awteta", "ab", "aphi", "ateta"):
        cells = page.eval_on_selector_all(
            f'#rms-table td.value[data-measure="{key}"]',
            "tds => tds.map((td) => [Number(td.dataset.value), td.firstChild.textContent])",
        )
        api = [row[key] for row in rem_hem_api["table"]]
        assert [v for v, _ in cells] == api, key  # the very floats of the API (JSON round trip)
        assert [float(text) for _, text in cells] == pytest.approx(api, rel=5e-4), key  # shown to 4 figures
    units = page.eval_on_selector_all(
        "#rms-table tbody tr[data-measure]", "trs => trs.map((tr) => [tr.dataset.measure, tr.children[2].textContent])"
    )
    assert dict(units) == {
        "awb": "m/s²",
        "awphi": "rad/s²",
        "awteta": "rad/s²",
        "ab": "m/s²",
        "aphi": "rad/s²",
        "ateta": "rad/s²",
    }
    # Seed 001's claim, visible in the table: HEM is lower than REM in awb.
    assert cases[1]["rms"]["awb"] < cases[0]["rms"]["awb"]
    assert "−" in page.inner_text('#rms-table td.value[data-measure="awb"][data-case="1"] .delta')

    # PSDs: log-log, one trace per case, the API's (decimated) spectrum at f > 0.
    psd = traces(page, "psd")
    assert [t["name"] for t in psd] == names
    assert axis(page, "psd", "xaxis")["type"] == "log" and axis(page, "psd", "yaxis")["type"] == "log"
    assert "(m/s²)²/Hz" in axis(page, "psd", "yaxis")["title"]
    for t, c in zip(psd, cases):
        want = [(f, p) for f, p in zip(c["psd"]["f_hz"], c["psd"]["z"]) if f > 0 and p > 0]
        assert t["x"] == pytest.approx([f for f, _ in want]) and t["y"] == pytest.approx([p for _, p in want])
    # ten decades under the highest PSD (below it a case shows round-off, as low as 1e-36)
    top = max(p for c in cases for f, p in zip(c["psd"]["f_hz"], c["psd"]["z"]) if f > 0 and p > 0)
    assert axis(page, "psd", "yaxis")["range"] == pytest.approx([math.log10(top) - 10, math.log10(top) + 0.3])
    # Time histories: one trace per case (the page asks for them; they change no r.m.s. value).
    th = traces(page, "time")
    assert [t["name"] for t in th] == names
    assert all(len(t["x"]) == len(t["y"]) > 1000 for t in th)
    assert axis(page, "time", "xaxis")["title"] == "Time [s]"
    assert "aliased" in page.inner_text("#time-note")  # decimated series are said to be decimated

    page.mouse.move(0, 0)  # no hover highlight in the picture
    page.screenshot(path=str(SHOTS / "ride.png"), full_page=True)

    # Keyboard: the signal menus and the case check-boxes redraw the charts.
    page.focus("#psd-signal")
    page.keyboard.press("ArrowDown")  # pitch
    page.wait_for_function("document.getElementById('psd').layout.yaxis.title.text.includes('rad/s²')")
    assert [t["name"] for t in traces(page, "psd")] == names
    assert "(rad/s²)²/Hz" in axis(page, "psd", "yaxis")["title"]
    assert drawn_lines(page, "psd") == 2 and drawn_lines(page, "time") == 2  # redrawn, not blank
    page.focus("#show-case-1")
    page.keyboard.press("Space")
    page.wait_for_function("document.getElementById('time').data[1].visible === false")
    assert [t["visible"] for t in traces(page, "psd")] == [True, False]
    assert drawn_lines(page, "psd") == 1 and drawn_lines(page, "time") == 1
    # a second run draws both charts again, every case shown
    assert run_and_wait(page) == "done"
    assert [t["visible"] for t in traces(page, "psd")] == [True, True]
    assert drawn_lines(page, "psd") == 2 and drawn_lines(page, "time") == 2
    assert page.console.unexpected() == []


def test_invalid_scenario_shows_the_field_error(page, server):
    bad = json.loads((EXAMPLES / REM_HEM).read_text())
    bad["mount_sets"]["HEM"][0]["k_r"] = -1.0
    status, body = server.post_json("/api/ride", bad)
    assert status == 422
    open_ride(page, server)
    page.fill("#scenario-json", json.dumps(bad, indent=2))
    assert run_and_wait(page) == "error"
    paths = page.eval_on_selector_all("#run-errors li", "lis => lis.map((li) => li.dataset.path)")
    assert paths == [e.split(": ", 1)[0] for e in body["errors"]]
    assert "cases[1].mounts[0].k_r" in paths
    item = page.inner_text('#run-errors li[data-path="cases[1].mounts[0].k_r"]')
    assert "must be > 0" in item
    assert page.get_attribute("#scenario-json", "aria-invalid") == "true"
    assert page.is_hidden("#results")
    # Enter on the error's button puts the caret on that field in the editor.
    page.focus('#run-errors li[data-path="cases[1].mounts[0].k_r"] button')
    page.keyboard.press("Enter")
    selected = page.evaluate(
        "(() => { const t = document.getElementById('scenario-json');"
        " return t.value.slice(t.selectionStart, t.selectionEnd); })()"
    )
    assert selected == '"k_r"'
    # Broken JSON is refused in the page, without a request.
    page.fill("#scenario-json", "{ not json")
    assert run_and_wait(page) == "error"
    assert page.get_attribute("#run-errors li", "data-path") == "(top level)"
    assert "invalid JSON" in page.inner_text("#run-errors")
    # The browser logs the refused request itself; nothing else may be logged as an error.
    assert page.console.unexpected(allowed_statuses=(422,)) == []


def test_quarter_car_shows_displacement_against_frequency(page, server):
    qc = json.loads((EXAMPLES / "ride-seed000-quarter-car.json").read_text())
    qc = copy.deepcopy(qc)
    qc["excitation"] = {"amplitudes_m": [0.0001, 0.002], "omega_rad_s": {"start": 5.0, "stop": 100.0, "step": 5.0}}
    status, api = server.post_json("/api/ride", qc)
    assert status == 200, api
    open_ride(page, server)
    page.fill("#scenario-json", json.dumps(qc))
    page.focus("#scenario-json")
    page.keyboard.press("Control+Enter")  # runs from the editor
    page.wait_for_selector("body[data-state=done]", timeout=60_000)
    assert page.is_hidden("#full-vehicle") and page.is_visible("#quarter-car")
    names = [c["name"] for c in api["cases"]]
    for j, a in enumerate(api["amplitudes_m"]):
        cells = page.eval_on_selector_all(
            f'#qc-table td.value[data-amplitude="{a}"]', "tds => tds.map((td) => Number(td.dataset.value))"
        )
        assert cells == [c["by_amplitude"][j]["first_mode"]["x_s_max_m"] for c in api["cases"]]
    disp = traces(page, "qc-displacement")
    assert [t["name"] for t in disp] == names
    assert disp[0]["x"] == pytest.approx([w / (2 * math.pi) for w in api["omega_rad_s"]])
    assert disp[0]["y"] == pytest.approx([1e3 * v for v in api["cases"][0]["by_amplitude"][0]["x_s_max_m"]])
    assert "[mm]" in axis(page, "qc-displacement", "yaxis")["title"]
    page.select_option("#qc-amplitude", "1")
    page.wait_for_function("document.getElementById('qc-displacement').layout.yaxis.title.text.includes('α = 2 mm')")
    disp = traces(page, "qc-displacement")
    assert disp[2]["y"] == pytest.approx([1e3 * v for v in api["cases"][2]["by_amplitude"][1]["x_s_max_m"]])
    mount = traces(page, "qc-mount")
    assert [t["name"] for t in mount] == names
    assert mount[0]["y"] == pytest.approx([1e-3 * k for k in api["cases"][0]["k_m_n_per_m"]])
    assert page.console.unexpected() == []
