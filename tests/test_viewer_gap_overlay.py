"""The model-gap page's overlays (app/web/js/gap/overlay.js) in headless Chromium against a real
server (tests/viewer_server.py), on a desktop (1440×900) and a phone (390×844): one Plotly
chart across the result card, drawn from GET /api/gap/{id}/overlays (measured, model before,
model after; magnitude and phase), with hover and zoom, names and units as js/units.js
GAP_OVERLAY gives them.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from .browser_support import SIZES, browser, pytestmark, sized_page  # noqa: F401 (fixtures)
from .viewer_server import EXAMPLES, finished_gap_run, serve_for_module


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "gap-overlay", workers=1, worker_poll_s=0.1)


@pytest.fixture(scope="module")
def hydraulic(server):
    """A finished run of the hydraulic example (38 channels, phases known): (id, overlays)."""
    run_id, _ = finished_gap_run(server, "hydraulic", timeout_s=180)
    return run_id, server.get_json(f"/api/gap/{run_id}/overlays")


@pytest.fixture(scope="module")
def magnitude_only(server):
    """A finished run of the compact-inertia example whose first channel has no phase: its id."""
    body = json.loads((EXAMPLES / "measurement-compact-inertia.json").read_text())
    first = body["channels"][0]
    first["magnitude"] = np.abs(np.array(first.pop("re")) + 1j * np.array(first.pop("im"))).tolist()
    status, answer = server.post_json("/api/gap", body)
    assert status == 202, answer
    deadline = time.time() + 120
    while (job := server.get_json(f"/api/gap/{answer['id']}"))["status"] not in ("done", "failed"):
        assert time.time() < deadline, "the run did not finish"
        time.sleep(0.3)
    assert job["status"] == "done", job
    return answer["id"]


def open_overlay(page, server, run_id: str) -> None:
    page.goto(f"{server.url}/gap.html?run={run_id}")
    page.wait_for_function("document.getElementById('overlay').data?.length > 0", timeout=60_000)


def chart(page) -> dict:
    """The chart's traces (name, x, y, axis) and axis titles, as Plotly holds them."""
    return page.evaluate(
        """(() => {
        const gd = document.getElementById('overlay'), L = gd._fullLayout;
        return {
          channel: gd.dataset.channel,
          traces: gd.data.map((t) => ({name: t.name, x: Array.from(t.x), y: Array.from(t.y), yaxis: t.yaxis || 'y'})),
          titles: {x: L.xaxis.title.text, y: L.yaxis.title.text, y2: L.yaxis2 ? L.yaxis2.title.text : null},
          xrange: L.xaxis.range.slice(),
        };
    })()"""
    )


def series(c: dict, name: str) -> list[float]:
    return next(t for t in c["traces"] if t["name"] == name)["y"]


def test_the_overlay_is_a_full_width_chart_of_the_apis_data(sized_page, server, hydraulic):
    page = sized_page
    run_id, data = hydraulic
    open_overlay(page, server, run_id)
    # the menu lists every channel, in the measurement's order; the first shown is the one
    # the nominal model fitted worst (largest χ²/dof before)
    options = page.eval_on_selector_all("#overlay-channel option", "os => os.map((o) => o.textContent)")
    assert [o.split(":")[0] for o in options] == [c["channel"] for c in data["channels"]]
    report = server.get_json(f"/api/gap/{run_id}")["report"]
    worst = max(report["before"]["table"]["channels"], key=lambda r: r["chi2_per_dof"])["channel"]
    c = chart(page)
    assert c["channel"] == worst
    ch = next(x for x in data["channels"] if x["channel"] == worst)
    assert ch["quantity"] == "mount_force"
    # measured, model before and after: magnitude and phase, on one engine-speed axis
    assert series(c, "measured ±2σ") == pytest.approx(ch["measured"]["magnitude"], rel=1e-12)
    assert series(c, "model before") == pytest.approx(ch["before"]["magnitude"], rel=1e-12)
    assert series(c, "model after the fix") == pytest.approx(ch["after"]["magnitude"], rel=1e-12)
    assert series(c, "measured ±2σ phase") == pytest.approx(ch["measured"]["phase_deg"], rel=1e-12)
    after_phase = [v for v in series(c, "model after the fix phase") if v is not None]  # gaps at the ±180° wraps
    assert after_phase == pytest.approx(ch["after"]["phase_deg"], rel=1e-12)
    assert all(t["x"][0] == data["rpm"][0] for t in c["traces"])
    assert c["titles"] == {"x": "engine speed [rpm]", "y": "|mount force| [N]", "y2": "phase [°]"}
    # as wide as the result card's content (it was two thirds of it, as images)
    width, card = page.evaluate(
        "[document.getElementById('overlay').getBoundingClientRect().width,"
        " document.getElementById('result').clientWidth - 28]"  # the card's padding, 14 px a side
    )
    assert width >= 0.99 * card
    assert (
        page.evaluate("document.documentElement.scrollWidth") <= SIZES["desktop" if width > 600 else "phone"]["width"]
    )
    assert page.errors == []


def test_hovering_shows_the_values_and_dragging_zooms_both_panels(sized_page, server, hydraulic):
    page = sized_page
    run_id, data = hydraulic
    open_overlay(page, server, run_id)
    c = chart(page)
    ch = next(x for x in data["channels"] if x["channel"] == c["channel"])
    i = len(data["rpm"]) // 2
    page.evaluate("document.getElementById('overlay').scrollIntoView({block: 'center'})")

    def at(rpm: float, frac_y: float, axis: str = "yaxis") -> tuple[float, float]:
        return page.evaluate(
            """([rpm, f, a]) => { const gd = document.getElementById('overlay'), L = gd._fullLayout,
            b = gd.getBoundingClientRect();
            return [b.left + L.xaxis._offset + L.xaxis.l2p(rpm), b.top + L[a]._offset + f * L[a]._length]; }""",
            [rpm, frac_y, axis],
        )

    x, y = at(data["rpm"][i], 0.5)
    page.mouse.move(x, y)
    page.wait_for_selector(".hoverlayer .legend, .hoverlayer .hovertext", timeout=10_000)
    hover = page.evaluate("document.querySelector('#overlay .hoverlayer').textContent")
    assert f"measured: {ch['measured']['magnitude'][i]:.4g}" in hover.replace("\u2212", "-")
    assert "model before" in hover and "model after the fix" in hover and " N" in hover
    # a drag across the middle third of the magnitude panel zooms the engine speed of both panels
    lo, hi = data["rpm"][len(data["rpm"]) // 3], data["rpm"][2 * len(data["rpm"]) // 3]
    x0, y0 = at(lo, 0.3)
    x1, _ = at(hi, 0.3)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, y0 + 40, steps=4)
    page.mouse.move(x1, y0 + 80, steps=4)
    page.mouse.up()
    page.wait_for_function(
        f"Math.abs(document.getElementById('overlay')._fullLayout.xaxis.range[0] - {lo}) < 15", timeout=10_000
    )
    zoomed = chart(page)["xrange"]
    assert zoomed == pytest.approx([lo, hi], abs=15)
    assert page.errors == []


def test_the_menu_and_the_gap_table_pick_the_channel_and_the_axis(sized_page, server, hydraulic):
    page = sized_page
    run_id, data = hydraulic
    open_overlay(page, server, run_id)
    first = data["channels"][0]
    page.select_option("#overlay-channel", "0")
    page.wait_for_function(f"document.getElementById('overlay').dataset.channel === '{first['channel']}'")
    c = chart(page)
    assert series(c, "measured ±2σ") == pytest.approx(first["measured"]["magnitude"], rel=1e-12)
    assert c["titles"]["y"] == "|acceleration| [m/s²]"
    # against frequency: the order's frequency, in Hz
    page.select_option("#overlay-x", "frequency_hz")
    page.wait_for_function("document.getElementById('overlay')._fullLayout.xaxis.title.text === 'frequency [Hz]'")
    c = chart(page)
    assert c["traces"][0]["x"] == pytest.approx(data["frequency_hz"], rel=1e-12)
    # a channel's name in the gap table shows its overlay
    last = data["channels"][-1]["channel"]
    page.click(f"#gap-table button:text-is('{last}')")
    page.wait_for_function(f"document.getElementById('overlay').dataset.channel === '{last}'")
    assert page.input_value("#overlay-channel") == str(len(data["channels"]) - 1)
    assert page.errors == []


def test_a_magnitude_only_channel_has_no_phase_panel(sized_page, server, magnitude_only):
    page = sized_page
    data = server.get_json(f"/api/gap/{magnitude_only}/overlays")
    open_overlay(page, server, magnitude_only)
    first = data["channels"][0]
    assert first["magnitude_only"]
    option = page.eval_on_selector("#overlay-channel option", "o => o.textContent")
    assert option.startswith(f"{first['channel']}: ") and ", magnitude only (χ²/dof" in option
    page.select_option("#overlay-channel", "0")
    page.wait_for_function(f"document.getElementById('overlay').dataset.channel === '{first['channel']}'")
    c = chart(page)
    assert [t["name"] for t in c["traces"]] == ["measured ±2σ", "model before", "model after the fix"]
    assert c["titles"]["y2"] is None
    assert series(c, "model after the fix") == pytest.approx(first["after"]["magnitude"], rel=1e-12)
    # a channel with phases, in the same run, has its phase panel
    page.select_option("#overlay-channel", "1")
    page.wait_for_function(f"document.getElementById('overlay').dataset.channel === '{data['channels'][1]['channel']}'")
    assert chart(page)["titles"]["y2"] == "phase [°]"
    assert page.errors == []
