"""The browser viewer in Debian's Chromium (headless, python playwright) against a real
server (uvicorn on a free port, temporary SQLite) holding a finished small study.

Without /usr/bin/chromium (or the playwright package) these tests skip, unless
MOUNTOPT_REQUIRE_BROWSER=1 (CI), when they fail. Screenshots go to docs/screenshots/ with MOUNTOPT_REGENERATE=1
(tests/artifacts.py), else to a temporary folder.
"""

from __future__ import annotations

import copy
import csv
import io
import json
from pathlib import Path

import pytest

from .artifacts import artifact_dir
from .browser_support import VIEWPORT, Console, browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import FakeStudy, run_small_study, serve_for_module, small_study, store_fake_study

ROOT = Path(__file__).resolve().parent.parent
SHOTS = artifact_dir("docs/screenshots")  # tracked copies: MOUNTOPT_REGENERATE=1 (tests/artifacts.py)


# ------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    for srv in serve_for_module(tmp_path_factory, "viewer"):
        srv.study_id = run_small_study(srv, population=16, generations=3, samples=6)
        yield srv


def open_study(page, server, study_id=None, state="ready"):
    page.goto(f"{server.url}/study.html?id={study_id or server.study_id}")
    page.wait_for_selector(f"body[data-{state}]", timeout=60_000)
    assert page.get_attribute("body", f"data-{state}") == "1", page.inner_text("#summary")


def trace(page, chart: str, name: str) -> dict:
    return page.evaluate(
        """([id, name]) => {
        const t = document.getElementById(id).data.find((d) => d.name === name);
        return t ? {type: t.type, x: Array.from(t.x || []), y: Array.from(t.y || []), text: t.text ? Array.from(t.text) : null} : null;
    }""",
        [chart, name],
    )


def flat(pairs) -> list[float]:
    return [v for pair in sorted(pairs) for v in pair]


def api_error(server, path: str) -> tuple[int, dict]:
    """The status and body of a refused GET."""
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(server.url + path, timeout=60):
            raise AssertionError(f"{path} answered")
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def stored_count(page) -> int:
    return len(trace(page, "scatter", "Feasible designs")["x"]) + len(trace(page, "scatter", "Infeasible designs")["x"])


def distinct_off_front(server, study_id) -> int:
    """Stored designs drawn as dots: each design once (however many generations it lived in),
    and none that a final Pareto design stands for; from the API, not the page."""
    pareto = server.get_json(f"/api/studies/{study_id}/pareto")
    paths = pareto["variable_paths"]
    front = {tuple(d["x"][p] for p in paths) for d in pareto["designs"]} if pareto["source"] == "final" else set()
    stored = set()
    for g in server.get_json(f"/api/studies/{study_id}/generations"):
        stored |= {tuple(x) for x in g["record"]["X"]}
    return len(stored - front)


def page_error(page) -> str:
    page.wait_for_selector("body[data-ready=error]", timeout=60_000)
    assert page.is_visible("#page-error")
    return page.inner_text("#page-error")


def axis_title(page, chart: str, axis: str) -> str:
    return page.evaluate("([id, a]) => document.getElementById(id).layout[a].title.text", [chart, axis])


def converged_cloud(detail: dict, title: str) -> tuple[str, list[float], list[float]]:
    """The cloud trace the design page should draw: its name, and LHSF_Z and RHSF_Z of the
    samples whose statics converged (the others are no samples of the design)."""
    values, n = detail["cloud"]["values"], detail["cloud"]["samples"]
    ok = [bool(c) for c in values["converged"]]
    name = f"{title}: {n} samples" if all(ok) else f"{title}: {sum(ok)} of {n} samples converged"
    return name, [v for v, c in zip(values["LHSF_Z"], ok) if c], [v for v, c in zip(values["RHSF_Z"], ok) if c]


def brush_y(page, frac: float) -> float:
    """A y offset in the parallel-coordinates canvas: frac 0 at the top of the axes, 1 at the bottom."""
    top, bottom = page.evaluate("[window.__viewer.parcoords.plotTop, window.__viewer.parcoords.plotBottom]")
    return top + frac * (bottom - top)


# --------------------------------------------------------------------------- tests


def test_pareto_scatter_draws_the_api_front(page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    open_study(page, server)
    t = trace(page, "scatter", "Pareto designs")
    assert len(pareto["designs"]) > 0
    assert len(t["x"]) == len(pareto["designs"])
    names = pareto["objective_names"]
    # Default axes: objectives 1 and 2 (tra_index MEAN and STDV: dimensionless, shown as is).
    want = [(d["objectives"][names[0]], d["objectives"][names[1]]) for d in pareto["designs"]]
    got = zip(t["x"], t["y"])
    assert flat(got) == pytest.approx(flat(want))
    assert " · nsga2 · " in page.inner_text("#summary")  # the search that made the front
    # The stored designs are drawn too, each once, and none under a Pareto diamond (so a
    # hover over a diamond is the Pareto design a click opens)
    study = server.get_json(f"/api/studies/{server.study_id}")
    assert stored_count(page) == distinct_off_front(server, server.study_id)
    assert stored_count(page) < study["population"] * study["generations_done"]  # NSGA-II keeps its elite
    distinct = page.evaluate("window.__viewer.data.distinctCount")
    assert f"{distinct} distinct designs ({study['population'] * study['generations_done']} stored" in page.inner_text(
        "#summary"
    )
    assert t["type"] == "scatter"  # SVG for a few points: no WebGL context to start (dom.markerType)
    page.screenshot(path=str(SHOTS / "study.png"), full_page=True)
    assert page.console.unexpected() == []


def test_a_tooltip_names_what_a_click_opens_with_every_objective_and_unit(page, server):
    open_study(page, server)
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    tips = trace(page, "scatter", "Pareto designs")["text"]
    assert [t.split(":")[0] for t in tips] == [f"<b>Pareto design #{d['k']}" for d in pareto["designs"]]
    labels = page.evaluate("window.__viewer.data.objectives.map((o) => o.label)")
    for tip in tips:
        assert all(f"{label}:" in tip for label in labels), tip
        assert " mJ" in tip and " dB re 1 m/s²" in tip and " N/mm" in tip  # objectives and variables in display units
    stored = trace(page, "scatter", "Feasible designs")["text"] + trace(page, "scatter", "Infeasible designs")["text"]
    assert stored and all(t.startswith("<b>generation ") for t in stored)
    # a design that lived in several generations is one dot that names them
    lived_on = page.evaluate(
        """(() => { const d = window.__viewer.data; let n = 0;
        for (const [i, g] of d.livedIn) if (new Set(g).size > 1 && !d.onFront[i]) n++; return n; })()"""
    )
    assert sum("(also in generation" in t for t in stored) == lived_on
    # hovering a diamond shows that diamond's own tooltip (no stored dot under it)
    _hover_pareto_point(page, 0)
    page.wait_for_selector(".hoverlayer .hovertext", timeout=10_000)
    shown = page.evaluate("document.querySelector('.hoverlayer').textContent")
    assert f"Pareto design #{pareto['designs'][0]['k']}" in shown, shown
    assert page.console.unexpected() == []


def _hover_pareto_point(page, index: int) -> None:
    xy = page.evaluate(
        """(i) => {
        const gd = document.getElementById('scatter');
        const n = gd.data.findIndex((d) => d.name === 'Pareto designs');
        const t = gd.data[n], L = gd._fullLayout, box = gd.getBoundingClientRect();
        return [box.left + L.xaxis._offset + L.xaxis.d2p(t.x[i]), box.top + L.yaxis._offset + L.yaxis.d2p(t.y[i])];
    }""",
        index,
    )
    page.mouse.move(xy[0], xy[1])


def test_axis_menus_redraw_with_the_chosen_objectives(page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    names = pareto["objective_names"]
    x_name, y_name = names[2], names[4]  # chassis_ke_rms.mean (mJ) and point_accel_db[LHSF.z].mean (dB)
    open_study(page, server)
    page.select_option("#x-objective", x_name)
    page.select_option("#y-objective", y_name)
    page.wait_for_function(
        "([id, t]) => document.getElementById(id).layout.yaxis.title.text.includes(t)", arg=["scatter", "Acceleration"]
    )
    assert "Chassis kinetic energy" in axis_title(page, "scatter", "xaxis") and "[mJ]" in axis_title(
        page, "scatter", "xaxis"
    )
    assert "dB re 1 m/s²" in axis_title(page, "scatter", "yaxis")
    t = trace(page, "scatter", "Pareto designs")
    want = [(1e3 * d["objectives"][x_name], d["objectives"][y_name]) for d in pareto["designs"]]
    assert flat(zip(t["x"], t["y"])) == pytest.approx(flat(want))
    assert page.console.unexpected() == []


def _click_pareto_point(page, index: int = 0) -> None:
    xy = page.evaluate(
        """(i) => {
        const gd = document.getElementById('scatter');
        const n = gd.data.findIndex((d) => d.name === 'Pareto designs');
        const t = gd.data[n], L = gd._fullLayout, box = gd.getBoundingClientRect();
        return [box.left + L.xaxis._offset + L.xaxis.d2p(t.x[i]), box.top + L.yaxis._offset + L.yaxis.d2p(t.y[i])];
    }""",
        index,
    )
    page.mouse.move(xy[0], xy[1])
    page.mouse.click(xy[0], xy[1])


def test_clicking_a_point_opens_its_detail_with_the_api_frequencies(page, server):
    open_study(page, server)
    with page.expect_navigation(url="**/design.html?**", timeout=30_000):
        _click_pareto_point(page, 0)
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    k = int(page.evaluate("new URLSearchParams(location.search).get('k')"))
    detail = server.get_json(f"/api/studies/{server.study_id}/designs/{k}")
    shown = page.eval_on_selector_all(
        ".modal-table td.freq", "tds => tds.map((td) => [Number(td.dataset.value), td.textContent])"
    )
    api_freqs = detail["evaluation"]["modes"]["frequencies_hz"]
    assert [v for v, _ in shown] == pytest.approx(api_freqs, rel=1e-12)
    assert [text for _, text in shown] == [f"{f:.2f}" for f in api_freqs]
    # The charts of the detail: layout with TRA, deflections with their limits, sweep, cloud, contributions.
    assert trace(page, "layout3d", "TRA") is not None
    assert trace(page, "loadcases", "lmax (force-law knee)") is not None
    name, x, y = converged_cloud(detail, f"Pareto design #{k}")
    cloud = trace(page, "cloud", name)
    assert cloud["x"] == pytest.approx(x) and cloud["y"] == pytest.approx(y)
    sweep = trace(page, "sweep", f"Pareto design #{k}")
    assert len(sweep["x"]) == len(detail["evaluation"]["response"]["sweep"]["rpm"])
    page.screenshot(path=str(SHOTS / "detail.png"), full_page=True)
    assert page.console.unexpected() == []


def test_any_stored_design_opens_with_its_full_detail(page, server):
    # A design of generation 1 that is not on the final front (or any: the detail is the same).
    url = f"{server.url}/design.html?study={server.study_id}&gen=1&i=3"
    page.goto(url)
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    detail = server.get_json(f"/api/studies/{server.study_id}/generations/1/designs/3")
    shown = page.eval_on_selector_all(".modal-table td.freq", "tds => tds.map((td) => Number(td.dataset.value))")
    assert shown == pytest.approx(detail["evaluation"]["modes"]["frequencies_hz"], rel=1e-12)
    name, x, y = converged_cloud(detail, "Design 3 of generation 1")
    cloud = trace(page, "cloud", name)
    assert cloud["x"] == pytest.approx(x) and cloud["y"] == pytest.approx(y)
    assert page.console.unexpected() == []


def test_two_designs_side_by_side(page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    if len(pareto["designs"]) < 2:
        pytest.skip("the test front has a single design")
    a, b = pareto["designs"][0]["k"], pareto["designs"][1]["k"]
    open_study(page, server)
    page.check(f'#pareto-table tr[data-k="{a}"] input[type=checkbox]')
    page.check(f'#pareto-table tr[data-k="{b}"] input[type=checkbox]')
    with page.expect_navigation(url="**/compare.html?**"):
        page.click("#compare")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.url.endswith(f"/compare.html?study={server.study_id}&designs=k{a},k{b}")
    # a design's column head: its colour, the link to its page (its name) and a remove button
    heads = page.eval_on_selector_all(
        ".summary-table thead th", "ths => ths.map((t) => (t.querySelector('a') || t).textContent)"
    )
    assert f"Pareto design #{a}" in heads and f"Pareto design #{b}" in heads
    # the design page still sets a second design of the front beside one (?vs=)
    page.goto(f"{server.url}/design.html?study={server.study_id}&k={a}&vs={b}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.locator(".modal-table").count() == 2
    # and opens the pair on the compare page
    assert page.get_attribute("#compare-page", "href") == f"/compare.html?study={server.study_id}&designs=k{a},k{b}"
    assert page.console.unexpected() == []


def test_the_front_of_a_cancelled_study_opens_as_its_generation_members(page, server):
    """A study that did not finish has no final Pareto designs: its front is the latest
    generation's rank-0 designs (GET .../pareto source latest_generation, k = the member's
    index), so the table, the scatter and Compare must open them as gen=G&i=k (k= was 404)."""
    fake = FakeStudy(server.storage, population=40, generations=3, seed=5)
    fake.record(1)
    fake.record(2)
    fake.end("cancelled")
    pareto = server.get_json(f"/api/studies/{fake.id}/pareto")
    assert pareto["source"] == "latest_generation" and pareto["generation"] == 2 and len(pareto["designs"]) >= 2
    a, b = pareto["designs"][0]["k"], pareto["designs"][1]["k"]
    open_study(page, server, fake.id)
    href = page.get_attribute(f'#pareto-table tr[data-k="{a}"] a', "href")
    assert href == f"/design.html?study={fake.id}&gen=2&i={a}"
    page.check(f'#pareto-table tr[data-k="{a}"] input[type=checkbox]')
    page.check(f'#pareto-table tr[data-k="{b}"] input[type=checkbox]')
    with page.expect_navigation(url="**/compare.html?**"):
        page.click("#compare")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("main")
    assert page.url.endswith(f"/compare.html?study={fake.id}&designs=g2i{a},g2i{b}")
    # a design's column head: its colour, the link to its page (its name) and a remove button
    heads = page.eval_on_selector_all(
        ".summary-table thead th", "ths => ths.map((t) => (t.querySelector('a') || t).textContent)"
    )
    assert f"Design {a} of generation 2" in heads and f"Design {b} of generation 2" in heads
    page.goto(f"{server.url}/design.html?study={fake.id}&gen=2&i={a}&vs={b}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    options = page.eval_on_selector_all("#compare-with option", "os => os.map((o) => o.textContent)")
    assert f"Design {b} of generation 2" in " ".join(options) and f"Design {a} of generation 2" not in " ".join(options)
    assert page.console.unexpected() == []


def test_a_running_study_says_when_it_cannot_update(page, server):
    """The study page of a running study polls the server; when the server cannot be
    reached it says so on the page (it had only logged to the console, leaving "running" on
    screen as if current), and the note goes once the server answers again."""
    fake = FakeStudy(server.storage, population=8, generations=3, seed=6)
    fake.record(1)
    open_study(page, server, fake.id)
    assert page.is_hidden("#stale")
    page.route(f"**/api/studies/{fake.id}", lambda route: route.abort())  # the server is gone
    page.wait_for_selector("#stale:not([hidden])", timeout=15_000)
    note = page.inner_text("#stale")
    assert (
        note.startswith("Could not update the study (could not reach the server (") and "trying again every 3 s" in note
    )
    page.unroute(f"**/api/studies/{fake.id}")
    page.wait_for_selector("#stale[hidden]", state="attached", timeout=15_000)
    fake.end("cancelled")
    assert [e for e in page.console.unexpected() if "ERR_FAILED" not in e] == []


def test_history_has_one_entry_per_generation(page, server):
    generations = server.get_json(f"/api/studies/{server.study_id}/generations?summary=true")
    open_study(page, server)
    hv = trace(page, "history", "hypervolume")
    assert hv["x"] == [g["generation"] for g in generations]
    assert hv["y"] == pytest.approx([g["hypervolume"] for g in generations])
    share = trace(page, "history", "feasible share")
    assert len(share["x"]) == len(generations)
    counts = page.evaluate(
        "document.getElementById('history').data.filter((d) => d.name === 'best' || d.name === 'median')"
        ".map((d) => d.x.length)"
    )
    assert counts and set(counts) == {len(generations)}
    # panel titles are the display names with their units (units.js: chassis_ke_rms is shown in mJ)
    titles = page.evaluate("document.getElementById('history').layout.annotations.map((a) => a.text)")
    assert "Chassis kinetic energy (RMS over sweep) MEAN [mJ]" in titles
    assert "Acceleration LHSF_Z MEAN [dB re 1 m/s²]" in titles
    assert page.console.unexpected() == []


def test_csv_download_matches_the_api(page, server):
    open_study(page, server)
    with page.expect_download() as info:
        page.click("#csv")
    downloaded = Path(info.value.path()).read_bytes().decode("utf-8")
    expected = server.get_text(f"/api/studies/{server.study_id}/export.csv")
    assert downloaded == expected
    rows = list(csv.reader(io.StringIO(downloaded)))
    assert len(rows) - 1 == page.locator("#pareto-table tbody tr").count()
    assert page.console.unexpected() == []


def test_table_sorts_from_the_keyboard(page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    name = pareto["objective_names"][0]
    open_study(page, server)
    button = page.locator(f'#pareto-table th button[data-key="f:{name}"]')
    button.focus()
    page.keyboard.press("Enter")
    page.wait_for_selector(f'#pareto-table th[aria-sort="ascending"] button[data-key="f:{name}"]')
    ks = [int(k) for k in page.eval_on_selector_all("#pareto-table tbody tr", "trs => trs.map((t) => t.dataset.k)")]
    want = [d["k"] for d in sorted(pareto["designs"], key=lambda d: d["objectives"][name])]
    assert ks == want
    page.keyboard.press("Space")  # the focus stays on the header button: descending now
    page.wait_for_selector(f'#pareto-table th[aria-sort="descending"] button[data-key="f:{name}"]')
    assert page.console.unexpected() == []


def test_brushing_the_parallel_coordinates_filters_the_other_charts(page, server):
    open_study(page, server)
    before = len(trace(page, "scatter", "Feasible designs")["x"]) + len(
        trace(page, "scatter", "Infeasible designs")["x"]
    )
    overlay = page.locator("#parcoords canvas.pc-overlay")
    overlay.scroll_into_view_if_needed()
    box = overlay.bounding_box()
    # Brush the upper half of the first axis (the first objective) with the mouse.
    x = box["x"] + 46
    page.mouse.move(x, box["y"] + brush_y(page, 0.01))
    page.mouse.down()
    page.mouse.move(x, box["y"] + brush_y(page, 0.27), steps=5)
    page.mouse.move(x, box["y"] + brush_y(page, 0.5), steps=5)
    page.mouse.up()
    page.wait_for_function("document.getElementById('brush-status').textContent.startsWith('brushed')")
    after = len(trace(page, "scatter", "Feasible designs")["x"]) + len(
        trace(page, "scatter", "Infeasible designs")["x"]
    )
    assert 0 < after < before
    page.click("#clear-brush")
    page.wait_for_function("document.getElementById('brush-status').textContent === ''")
    assert page.console.unexpected() == []


def test_invalid_study_shows_the_field_error_and_creates_nothing(page, server):
    before = server.get_json("/api/studies")["total"]
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready]")
    page.wait_for_selector("#example option[value='robust-study.json']", state="attached")
    page.screenshot(path=str(SHOTS / "studies.png"), full_page=True)
    bad = copy.deepcopy(small_study())
    bad["design_variables"][0]["path"] = "mounts.LHM.positon[0]"
    page.fill("#study-json", json.dumps(bad, indent=2))
    page.click("#submit")
    item = page.wait_for_selector('#form-errors li[data-path="design_variables[0].path"]', timeout=30_000)
    assert "positon" in item.inner_text()
    # the error's button selects the field and scrolls the editor to it
    page.evaluate("(() => { const t = document.getElementById('study-json'); t.scrollTop = t.scrollHeight; })()")
    page.click('#form-errors li[data-path="design_variables[0].path"] button')
    seen = page.evaluate("""(() => {
        const t = document.getElementById('study-json');
        const line = t.value.slice(0, t.selectionStart).split('\\n').length - 1;
        const y = line * parseFloat(getComputedStyle(t).lineHeight);
        return [t.value.slice(t.selectionStart, t.selectionEnd), t.scrollTop <= y && y < t.scrollTop + t.clientHeight];
    })()""")
    assert seen == ['"path"', True]
    assert page.get_attribute("#study-json", "aria-invalid") == "true"
    assert server.get_json("/api/studies")["total"] == before
    # The browser logs the refused request itself; nothing else may be logged as an error.
    assert page.console.unexpected(allowed_statuses=(422,)) == []


def test_the_editor_lists_every_problem_of_a_study_at_once(page, server):
    """A misspelt path and an impossible population: both lines after one submission."""
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready]")
    bad = copy.deepcopy(small_study())
    bad["algorithm"]["population"] = -5
    bad["design_variables"][0]["path"] = "mounts.LHM.positon[0]"
    page.fill("#study-json", json.dumps(bad, indent=2))
    page.click("#submit")
    page.wait_for_selector('#form-errors li[data-path="design_variables[0].path"]', timeout=30_000)
    paths = page.eval_on_selector_all("#form-errors li", "items => items.map(li => li.dataset.path)")
    assert paths == ["algorithm.population", "design_variables[0].path"], paths
    assert page.console.unexpected(allowed_statuses=(422,)) == []


def test_an_error_selects_its_own_field_not_a_same_named_one(page, server):
    """The error's button found the n-th "metric" of the whole text (an objective's for
    constraints[0].metric) and the top-level "design_variables" for design_variables[2]:
    it selects the field the path names (app/web/js/json-paths.js)."""
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready]")

    def selected_after_validate(edit, path: str) -> tuple[str, list]:
        bad = copy.deepcopy(small_study())
        edit(bad)
        text = json.dumps(bad, indent=2)
        page.fill("#study-json", text)
        page.click("#validate")
        page.wait_for_selector(f'#form-errors li[data-path="{path}"]', timeout=30_000)
        page.click(f'#form-errors li[data-path="{path}"] button')
        return text, page.evaluate(
            "(() => { const t = document.getElementById('study-json'); "
            "return [t.selectionStart, t.value.slice(t.selectionStart, t.selectionEnd)]; })()"
        )

    # where each field starts, found here from the text's own layout (indent 2)
    text, got = selected_after_validate(
        lambda d: d["constraints"][0].update(metric="bounce_hzz"), "constraints[0].metric"
    )
    assert got == [text.index('"metric"', text.index('\n  "constraints": [')), '"metric"']
    text, got = selected_after_validate(
        lambda d: d["design_variables"][2].update(lower=1.0, upper=0.0), "design_variables[2]"
    )
    third = text.index('\n  "design_variables": [')
    for _ in range(3):
        third = text.index("\n    {", third + 1)
    assert got == [third + len("\n    "), "{"]
    assert page.console.unexpected(allowed_statuses=(422,)) == []


def test_a_check_without_an_answer_says_so_instead_of_listing_a_problem(page, server):
    # the server down: "The server found 1 problem(s)" with a "(top level)" path to click
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready]")
    page.fill("#study-json", json.dumps(small_study(), indent=2))
    page.route("**/api/studies/validate", lambda route: route.abort())
    page.click("#validate")
    page.wait_for_function("document.getElementById('form-status').textContent.startsWith('Not checked: ')")
    assert page.inner_text("#form-status").startswith("Not checked: could not reach the server (")
    assert page.locator("#form-errors li").count() == 0
    page.unroute("**/api/studies/validate")
    bad = small_study()
    bad["system"] = "nope.json"
    page.fill("#study-json", json.dumps(bad, indent=2))
    page.click("#validate")
    page.wait_for_function("document.getElementById('form-status').textContent.startsWith('Not checked: the server')")
    assert page.inner_text("#form-status") == "Not checked: the server found 1 problem."
    assert page.locator('#form-errors li[data-path="system"] button').count() == 1
    assert [e for e in page.console.unexpected(allowed_statuses=(422,)) if "ERR_FAILED" not in e] == []


def test_example_loads_and_submits(page, server):
    before = server.get_json("/api/studies")["total"]
    page.goto(server.url + "/")
    page.wait_for_selector("#example option[value='robust-study.json']", state="attached")
    page.select_option("#example", "robust-study.json")
    page.click("#load-example")
    page.wait_for_function("document.getElementById('study-json').value.includes('mountopt.study/1')")
    doc = json.loads(page.input_value("#study-json"))
    doc["algorithm"].update(population=8, generations=1)
    doc["uncertainty"]["samples"] = 2
    page.fill("#study-json", json.dumps(doc))
    page.click("#validate")  # the server checks it (POST /api/studies/validate) and creates nothing
    page.wait_for_function("document.getElementById('form-status').textContent.startsWith('Valid: 30 variables')")
    assert server.get_json("/api/studies")["total"] == before
    page.click("#submit")
    page.wait_for_selector("#form-status a[href^='/study.html?id=']")
    page.wait_for_selector("#studies tbody tr[data-status='queued']")
    assert server.get_json("/api/studies")["total"] == before + 1
    assert page.console.unexpected() == []


def test_plotly_is_served_locally_with_a_long_cache(server):
    import urllib.request

    with urllib.request.urlopen(server.url + "/vendor/plotly.min.js") as r:
        assert r.status == 200
        assert "max-age=31536000" in r.headers["cache-control"]
        assert b"plotly" in r.read(2000).lower()
    for name in ("index.html", "study.html", "design.html"):
        html = (ROOT / "app" / "web" / name).read_text()
        assert "http://" not in html and "https://" not in html  # no CDN


def test_ten_thousand_designs_load_and_draw(browser, server):
    """The study page of 10,000 stored designs loads all of them into the scatter (WebGL).
    How fast it becomes interactive is measured by bench/viewer_load.py (docs/viewer.md)."""
    study_id = store_fake_study(server.storage, n_designs=10_000, generations=10)
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    console = Console(page)
    try:
        page.goto(f"{server.url}/study.html?id={study_id}")
        page.wait_for_selector("body[data-ready]", timeout=120_000)
        assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#summary")
        assert page.evaluate("window.__viewer.data.n") == 10_000
        feasible, infeasible = (trace(page, "scatter", name) for name in ("Feasible designs", "Infeasible designs"))
        assert len(feasible["x"]) + len(infeasible["x"]) == distinct_off_front(server, study_id)
        assert feasible["type"] == infeasible["type"] == "scattergl"
        timings = page.evaluate("window.__viewerTimings")
        stages = ["fetched", "paretoDrawn", "generationsLoaded", "interactive", "complete"]
        assert [s for s in stages if s in timings] == stages  # every stage reached, the bench reads them
        assert [timings[s] for s in stages] == sorted(timings[s] for s in stages)
        assert console.unexpected() == []
    finally:
        context.close()


def test_a_running_study_updates_in_place_and_keeps_the_readers_choices(page, server):
    fake = FakeStudy(server.storage, population=12, generations=3, seed=5)
    fake.record(1)
    open_study(page, server, fake.id)
    assert "1/3 generations" in page.inner_text("#summary") and "latest generation, running" in page.inner_text(
        "#summary"
    )
    assert stored_count(page) == 12
    names = server.get_json(f"/api/studies/{fake.id}/pareto")["objective_names"]
    # the reader's choices: an axis, a sort, a compare tick and a brushed range
    page.select_option("#x-objective", names[2])  # chassis_ke_rms.mean, in mJ
    page.click(f'#pareto-table th button[data-key="f:{names[0]}"]')
    page.wait_for_selector(f'#pareto-table th[aria-sort="ascending"] button[data-key="f:{names[0]}"]')
    page.check('#pareto-table tbody tr[data-k="0"] input[type=checkbox]')
    overlay = page.locator("#parcoords canvas.pc-overlay")
    overlay.scroll_into_view_if_needed()
    box = overlay.bounding_box()
    page.mouse.move(box["x"] + 46, box["y"] + brush_y(page, 0.01))
    page.mouse.down()
    page.mouse.move(box["x"] + 46, box["y"] + brush_y(page, 0.76), steps=8)
    page.mouse.up()
    page.wait_for_function("document.getElementById('brush-status').textContent.startsWith('brushed')")
    page.evaluate("window.__marker = 'still the same page'")
    fake.record(2)  # a new generation is stored
    page.wait_for_selector("body[data-updates='1']", timeout=30_000)
    page.wait_for_function("document.getElementById('summary').textContent.includes('2/3 generations')")
    assert page.evaluate("window.__marker") == "still the same page"  # not reloaded
    assert page.evaluate("window.__viewer.data.n") == 24
    assert page.input_value("#x-objective") == names[2]
    assert "Chassis kinetic energy" in axis_title(page, "scatter", "xaxis")
    brushed = set(page.evaluate("window.__viewer.table.rows.map((r) => window.__viewer.data.pareto.designs[r].k)"))
    assert trace(page, "scatter", "Pareto designs")["x"] == pytest.approx(
        [
            1e3 * d["objectives"][names[2]]
            for d in server.get_json(f"/api/studies/{fake.id}/pareto")["designs"]
            if d["k"] in brushed
        ]
    )
    assert page.locator(f'#pareto-table th[aria-sort="ascending"] button[data-key="f:{names[0]}"]').count() == 1
    shown = [int(k) for k in page.eval_on_selector_all("#pareto-table tbody tr", "trs => trs.map((t) => t.dataset.k)")]
    front = {d["k"]: d for d in server.get_json(f"/api/studies/{fake.id}/pareto")["designs"]}
    assert shown == sorted(shown, key=lambda k: front[k]["objectives"][names[0]])  # still sorted by that column
    assert page.evaluate("window.__viewer.table.chosen") == ([0] if 0 in front else [])
    if 0 in front and 0 in shown:
        assert page.is_checked('#pareto-table tbody tr[data-k="0"] input[type=checkbox]')
    assert page.evaluate("window.__viewer.brush.active") and page.evaluate("window.__viewer.parcoords.ranges.size") == 1
    assert page.inner_text("#brush-status").startswith("brushed") and page.inner_text("#brush-status").endswith(
        f"of 24 designs, {page.evaluate('window.__viewer.table.rows.length')} of {len(front)} Pareto designs"
    )
    # the end of the study: its final front, and no more updates
    fake.record(3)
    fake.finish()
    page.wait_for_function(
        "document.getElementById('summary').textContent.includes('final, re-evaluated')", timeout=30_000
    )
    assert page.evaluate("window.__marker") == "still the same page"
    assert page.input_value("#x-objective") == names[2]
    assert page.console.unexpected() == []


def test_a_queued_study_says_it_waits_and_follows_its_cancellation(page, server):
    status, body = server.post_json("/api/studies", small_study(population=8, generations=1, samples=2))
    assert status == 201, body
    open_study(page, server, body["id"])  # no worker in this module: it stays queued
    summary = page.inner_text("#summary")
    assert "status queued" in summary and "running" not in summary
    assert page.is_visible("#waiting")
    assert page.inner_text("#waiting").startswith("Waiting for the first generation (the study is queued)")
    server.post_json(f"/api/studies/{body['id']}/cancel", {})
    assert server.get_json(f"/api/studies/{body['id']}")["status"] == "cancelled"
    page.wait_for_function(
        "document.getElementById('summary').textContent.includes('status cancelled')", timeout=30_000
    )
    assert page.inner_text("#waiting").startswith("This study ended (cancelled) before its first generation")
    assert page.console.unexpected() == []


def test_a_cancelled_study_is_not_called_running(page, server):
    fake = FakeStudy(server.storage, population=12, generations=3, seed=6)
    fake.record(1)
    fake.end("cancelled")
    open_study(page, server, fake.id)
    pareto = server.get_json(f"/api/studies/{fake.id}/pareto")
    summary = page.inner_text("#summary")
    assert "status cancelled" in summary and "running" not in summary
    assert f"{len(pareto['designs'])} Pareto designs (latest generation)" in summary
    assert page.is_hidden("#waiting")
    assert page.console.unexpected() == []


@pytest.mark.parametrize(
    "query, message",
    [
        ("", "No study id in the address: open a study from the list."),
        ("?id=doesnotexist", '"doesnotexist" is not a study id: open a study from the list.'),
        ("?id=-1", '"-1" is not a study id: open a study from the list.'),
    ],
)
def test_a_study_address_without_a_study_id_says_so(page, server, query, message):
    page.goto(f"{server.url}/study.html{query}")
    assert page_error(page) == f"{message} Back to the list of studies"
    assert page.get_attribute("#page-error a", "href") == "/"
    assert page.is_hidden("#scatter") and page.is_hidden("#pareto-table")  # no empty cards
    assert page.console.unexpected() == []


def test_an_unknown_study_shows_the_servers_reason_instead_of_empty_cards(page, server):
    code, body = api_error(server, "/api/studies/999")
    assert code == 404
    page.goto(f"{server.url}/study.html?id=999")
    text = page_error(page)
    assert text == f"Could not load study 999: {body['detail']}. Back to the list of studies"
    assert "(top level)" not in text
    assert page.is_hidden("#scatter") and page.is_hidden("#csv")
    assert page.console.unexpected(allowed_statuses=(404,)) == []


def test_design_page_errors_name_the_problem_and_link_back(page, server):
    sid = server.study_id
    code, body = api_error(server, f"/api/studies/{sid}/designs/999")
    assert code == 404
    page.goto(f"{server.url}/design.html?study={sid}&k=999")
    assert page_error(page) == f"Could not load the design: {body['detail']}. Back to study {sid}"
    assert page.get_attribute("#page-error a", "href") == f"/study.html?id={sid}"
    assert page.get_attribute("#crumb-study", "href") == f"/study.html?id={sid}"
    assert page.is_hidden("#layout3d") and page.is_hidden("#modal")
    for query in (f"study={sid}", f"study={sid}&k=abc"):
        page.goto(f"{server.url}/design.html?{query}")
        assert page_error(page).startswith("No design in the address"), query
    page.goto(f"{server.url}/design.html?study={sid}&gen=0&i=1")
    assert page_error(page).startswith("Generations count from 1: gen=0 names no design.")
    # a study that does not exist: the way back is the list, not its (missing) page
    page.goto(f"{server.url}/design.html?study=999&k=0")
    assert page_error(page) == "Could not load the design: no study 999. Back to the list of studies"
    assert page.get_attribute("#page-error a", "href") == "/"
    page.goto(f"{server.url}/design.html?study=0999&k=0")  # the server says "no study 999"
    assert page_error(page).endswith("Back to the list of studies")
    # a comparison that cannot be loaded leaves the first design on screen
    code, body = api_error(server, f"/api/studies/{sid}/designs/998")
    page.goto(f"{server.url}/design.html?study={sid}&k=0&vs=998")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1"
    assert page.inner_text("#notice") == f"No comparison: could not load design 998 ({body['detail']})."
    assert page.locator(".modal-table").count() == 1
    assert page.console.unexpected(allowed_statuses=(404,)) == []


def test_error_status_lines_are_red(page, server):
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready]")
    page.fill("#study-json", "{ not json")
    page.click("#validate")
    page.wait_for_selector("#form-status.errors")
    bad = page.evaluate("getComputedStyle(document.documentElement).getPropertyValue('--bad').trim()")
    assert bad == "#b3261e"
    style = page.evaluate(
        "(() => { const s = getComputedStyle(document.getElementById('form-status'));"
        " return [s.color, s.paddingLeft]; })()"
    )
    assert style == ["rgb(179, 38, 30)", "0px"]


def test_studies_list_fits_at_1280(page, server):
    # a long name, as users give them
    spec = small_study(population=8, generations=1, samples=2)
    spec["name"] = "a study with a rather long name that describes its system, its budget and its purpose in full"
    status, body = server.post_json("/api/studies", spec)
    assert status == 201, body
    page.goto(server.url + "/")
    page.wait_for_selector(f"#studies tbody tr[data-id='{body['id']}']")
    box = page.evaluate("document.querySelector('#studies').parentElement.getBoundingClientRect().right")
    right = page.evaluate(
        f"document.querySelector(\"#studies tr[data-id='{body['id']}'] button\").getBoundingClientRect().right"
    )
    assert right <= box  # the Cancel button of the Actions column is on screen
    assert page.evaluate(
        "(() => { const s = document.querySelector('#studies').parentElement; return s.scrollWidth <= s.clientWidth; })()"
    )
    server.post_json(f"/api/studies/{body['id']}/cancel", {})


def test_history_legend_is_clear_of_the_panel_titles(page, server):
    open_study(page, server)
    # the legend is under the grid (charts/plot.js), below every panel's title
    legend = page.evaluate("document.querySelector('#history .legend').getBoundingClientRect().top")
    bottoms = page.evaluate(
        "Array.from(document.querySelectorAll('#history .annotation')).map((a) => a.getBoundingClientRect().bottom)"
    )
    assert bottoms and legend >= max(bottoms)


def test_no_page_scrolls_sideways_on_a_phone(browser, server):
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
    page = context.new_page()
    try:
        for path in (
            "/",
            f"/study.html?id={server.study_id}",
            f"/design.html?study={server.study_id}&k=0",
            "/ride.html",
            "/gap.html",
        ):
            page.goto(server.url + path)
            page.wait_for_selector(
                "body[data-ready], body[data-loaded]", timeout=60_000
            ) if path != "/gap.html" else page.wait_for_function(
                "document.querySelectorAll('#example option').length > 1", timeout=30_000
            )
            if path == "/":
                page.wait_for_selector("#example option[value='robust-study.json']", state="attached")
            width = page.evaluate("document.documentElement.scrollWidth")
            assert width <= 390, (path, width)
    finally:
        context.close()


def test_charts_on_a_phone_keep_their_plot_area(browser, server):
    """At 390 px the legends drawn over or beside the charts left the load-case bars 80 px of
    plot and the history's four panels overlapping titles: legends go under the chart (which
    grows by them) and subplot grids stack in one column (app/web/js/dom.js fitLegend, gridColumns)."""
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
    page = context.new_page()
    size = (
        "(id) => { const L = document.getElementById(id)._fullLayout; return [L._size.h, L._size.w, L.legend.yref]; }"
    )
    try:
        page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
        page.wait_for_selector("body[data-ready]", timeout=60_000)
        for chart in ("layout3d", "loadcases", "contrib-bars", "contrib-polar"):
            h, w, yref = page.evaluate(size, chart)
            assert yref == "container" and h >= 240 and w >= 200, (chart, h, w)
        page.goto(f"{server.url}/study.html?id={server.study_id}")
        page.wait_for_selector("body[data-ready]", timeout=60_000)
        assert page.evaluate("document.getElementById('history')._fullLayout.grid.columns") == 1
        assert page.evaluate("document.getElementById('robustness')._fullLayout.grid.columns") == 1
    finally:
        context.close()


# ------------------------------------------------- failed designs, system file, layout, labels


def generation_record(server, study_id: int, generation: int = 1) -> dict:
    return server.get_json(f"/api/studies/{study_id}/generations?offset={generation - 1}&limit=1")[0]["record"]


def figure(page, label: str) -> str:
    """The first design's cell of a key-figures row."""
    return page.evaluate(
        """(label) => {
        const row = Array.from(document.querySelectorAll('.summary-table tbody tr')).find((r) => r.cells[0].textContent === label);
        return row ? row.cells[1].textContent : null;
    }""",
        label,
    )


def test_a_design_without_a_valid_sample_shows_failed_not_penalties(page, server):
    sid = server.study_id
    record = generation_record(server, sid)
    # the solver's failed-sample share is the last constraint column: 1 = no sample evaluated
    i = next(i for i, g in enumerate(record["G"]) if g[-1] == 1.0)
    assert max(record["F"][i]) == 1e30  # the penalty the page must not show as a result
    detail = server.get_json(f"/api/studies/{sid}/generations/1/designs/{i}")
    assert detail["samples"] == {"total": 6, "valid": 0, "failed_share": 1.0}
    page.goto(f"{server.url}/design.html?study={sid}&gen=1&i={i}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.is_visible("#validity")
    assert page.inner_text("#validity").startswith(
        "No valid sample: the statics did not converge in any sample (0 of 6)."
    )
    assert "failed: no valid sample" in page.inner_text("#summary-line")
    text = page.inner_text("main")
    for penalty in ("e+30", "e+33", "1e30", "-0\t"):
        assert penalty not in text, penalty
    objectives = server.get_json(f"/api/studies/{sid}")["objective_names"]
    cells = [
        c
        for c in page.eval_on_selector_all(".summary-table td", "tds => tds.map((t) => t.textContent)")
        if c == "— (no valid sample)"
    ]
    assert len(cells) == len(objectives) == 6
    # load cases whose nominal statics did not converge: hatched grey, named, out of the maximum
    unconverged = [c for c, v in detail["evaluation"]["load_cases"].items() if not v["converged"]]
    assert unconverged and all(detail["evaluation"]["load_cases"][c]["newton_iterations"] == -1 for c in unconverged)
    bars = page.evaluate(
        "document.getElementById('loadcases').data.map((t) => [t.name, t.marker?.pattern?.shape || ''])"
    )
    for c in unconverged:
        assert [f"{c} (did not converge)", "/"] in bars and [c, ""] not in [b for b in bars]
    assert figure(page, "Max mount deflection") == f"— (did not converge: {', '.join(unconverged)})"
    assert f"Hatched grey: {', '.join(unconverged)}" in page.inner_text("#lc-note")
    # the cloud: only converged samples, with the counts in the labels
    name, x, _ = converged_cloud(detail, f"Design {i} of generation 1")
    converged = sum(bool(c) for c in detail["cloud"]["values"]["converged"])
    assert name == f"Design {i} of generation 1: {converged} of 200 samples converged"
    assert trace(page, "cloud", name)["x"] == pytest.approx(x)
    hidden = page.evaluate(
        "(n) => document.getElementById('cloud').data.find((t) => t.name === n)?.visible",
        f"Design {i} of generation 1: {200 - converged} of 200 not converged (no result)",
    )
    assert hidden == "legendonly"
    page.screenshot(path=str(SHOTS / "detail-failed.png"), full_page=True)
    assert page.console.unexpected() == []


def test_a_design_outside_the_model_says_so(page, server):
    """A working point past 10° of rotation (the small-rotation point map, docs/physics.md 2)
    is named on the design page with the evaluation's own warning text."""
    from app.worker import Worker

    data = small_study(population=4, generations=1, samples=2)
    data["name"] = "a 1e6 N·m first gear"
    data["system"] = json.loads((Path(__file__).resolve().parents[1] / "examples" / data["system"]).read_text())
    data["system"]["load_cases"][2]["torque"] = 1e6  # 17° at the nominal design
    status, body = server.post_json("/api/studies", data)
    assert status == 201, body
    Worker(server.storage, server.settings).serve(exit_when_idle=True)
    detail = server.get_json(f"/api/studies/{body['id']}/designs/0")
    warnings = detail["evaluation"]["warnings"]
    assert any(w.startswith("full load 1st gear: powertrain rotation ") for w in warnings), warnings
    page.goto(f"{server.url}/design.html?study={body['id']}&k=0")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    notice = page.inner_text("#notice")
    for w in warnings:
        assert f"Warning: {w}." in notice
    assert page.console.unexpected() == []


def test_one_valid_sample_has_a_mean_but_no_stdv(page, server):
    """STDV with ddof = 1 of one valid sample is stored as the penalty: shown as such."""
    fake = FakeStudy(server.storage, population=4, generations=1, seed=8)
    study = fake.study
    n_obj, n_con = len(study.objective_names), len(study.constraint_names)
    X = fake.lo + (fake.hi - fake.lo) * fake.rng.random((4, fake.lo.size))
    F = [[4.2 if "mean" in name else 1e30 for name in study.objective_names]] * 4
    G = [[-0.5] * n_con + [5 / 6]] * 4  # 5 of the 6 samples failed
    server.storage.record_generation(
        fake.id,
        fake.wid,
        {
            "generation": 1,
            "n_evals": 4,
            "n_systems": 24,
            "elapsed_s": 1.0,
            "hypervolume": 0.0,
            "feasible": 0,
            "population": 4,
            "redraws": 0,
            "X": X.tolist(),
            "F": F,
            "G": G,
            "rank": [0, 1, 2, 3],
        },
        None,
    )
    assert server.get_json(f"/api/studies/{fake.id}/generations/1/designs/0")["samples"]["valid"] == 1
    page.goto(f"{server.url}/design.html?study={fake.id}&gen=1&i=0")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.inner_text("#validity").startswith("1 of 6 samples valid")
    assert figure(page, "TRA decoupling index MEAN (optimisation)") == "4.2"
    assert figure(page, "TRA decoupling index STDV (optimisation)") == "— (one valid sample)"
    assert figure(page, "Chassis kinetic energy (RMS over sweep) STDV (optimisation)") == "— (one valid sample)"
    assert n_obj == 6 and "e+30" not in page.inner_text("#figures")
    fake.end("cancelled")
    assert page.console.unexpected() == []


def test_the_wheel_over_the_3d_layout_scrolls_the_page(page, server):
    page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    names = page.evaluate(
        "document.getElementById('layout3d').data.filter((t) => t.showlegend !== false).map((t) => t.name)"
    )
    assert {"mount u axes", "mount v axes", "mount w axes"} <= set(names)
    box = page.locator("#layout3d").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    eye = page.evaluate("JSON.stringify(document.getElementById('layout3d')._fullLayout.scene.camera.eye)")
    before = page.evaluate("window.scrollY")
    page.mouse.wheel(0, 300)
    page.wait_for_function("(y) => window.scrollY > y", arg=before, timeout=5_000)
    assert page.evaluate("window.scrollY") >= before + 100
    assert (
        page.evaluate("JSON.stringify(document.getElementById('layout3d')._fullLayout.scene.camera.eye)") == eye
    )  # no zoom
    assert page.console.unexpected() == []


def _system_file_designs(server, sid):
    """(address query, detail) of stored designs with and without a system file: the Pareto
    designs, then generation 1."""
    found = {}
    for d in server.get_json(f"/api/studies/{sid}/pareto")["designs"]:
        detail = server.get_json(f"/api/studies/{sid}/designs/{d['k']}")
        found.setdefault(not detail["system_file"]["errors"], (f"k={d['k']}", detail))
    for i in range(len(generation_record(server, sid)["X"])):
        if len(found) == 2:
            break
        detail = server.get_json(f"/api/studies/{sid}/generations/1/designs/{i}")
        found.setdefault(not detail["system_file"]["errors"], (f"gen=1&i={i}", detail))
    return found


def test_the_system_file_link_downloads_the_design(page, server):
    from models.system import parse_system

    sid = server.study_id
    found = _system_file_designs(server, sid)
    assert set(found) == {True, False}  # the study has designs of both kinds
    query, detail = found[True]
    page.goto(f"{server.url}/design.html?study={sid}&{query}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.is_visible("#system-file") and page.inner_text("#system-file") == "Download system file"
    assert page.get_attribute("#system-file", "href") == detail["system_file"]["path"]
    with page.expect_download() as info:
        page.click("#system-file")
    assert info.value.suggested_filename == detail["system_file"]["filename"]
    document = json.loads(Path(info.value.path()).read_text())
    assert document["format"] == "mountopt.system/1"
    system = parse_system(document)
    mounts = {m.name: m for m in system.mounts}
    assert (
        mounts["LHM"].k0[2] == detail["x"]["mounts.LHM.k0[2]"] and mounts["LTR"].lmax == detail["x"]["mounts.LTR.lmax"]
    )
    assert mounts["RHM"].position[1] == detail["x"]["mounts.RHM.position[1]"]
    # a design no system file may hold (a load case without equilibrium): the reason instead of the link
    query, detail = found[False]
    page.goto(f"{server.url}/design.html?study={sid}&{query}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.is_hidden("#system-file")
    note = page.inner_text("#system-file-note")
    assert note.startswith("No system file: this design cannot be written as a mountopt.system/1 file (")
    assert detail["system_file"]["errors"][0] in note and "did not converge" in note
    assert page.console.unexpected() == []


def test_load_cases_show_lmax_as_the_knee_and_the_deflection_constraint(page, server):
    page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    limit = trace(page, "loadcases", "constraint: max deflection MEAN ≤ 12.0 mm")  # the study's 0.012 m
    assert limit is not None and limit["y"] == [12.0, 12.0]
    assert (
        trace(page, "loadcases", "limit lmax") is None and trace(page, "loadcases", "lmax (force-law knee)") is not None
    )
    assert figure(page, "Worst deflection / lmax") is None and figure(
        page, "Worst deflection / lmax (force-law knee)"
    ).endswith(" %")
    detail = server.get_json(f"/api/studies/{server.study_id}/designs/0")
    assert (
        figure(page, "Max mount deflection / study constraint")
        == f"{100 * detail['evaluation']['max_mount_deflection_m'] / 0.012:.0f} %"
    )
    assert page.console.unexpected() == []


def test_parallel_coordinates_labels_fit_and_name_their_axis(page, server):
    open_study(page, server)
    boxes = page.evaluate("""(() => {
        const pc = window.__viewer.parcoords, s = Math.SQRT1_2;
        return pc.dims.map((d, j) => {
            const x0 = pc.x(j) - 2, y0 = pc.top - 22;  // the label's start, at 45°
            return {shown: d.shown, full: d.full, left: x0, right: x0 + d.shownWidth * s, top: y0 - d.shownWidth * s - 11,
                    width: pc.width, spacing: pc.dims.length > 1 ? pc.x(1) - pc.x(0) : 0};
        });
    })()""")
    assert len(boxes) == 36  # 6 objectives, 30 variables
    assert all(b["top"] >= 0 and b["right"] <= b["width"] for b in boxes)  # on the canvas, none cut at the top
    # parallel labels at 45° stand apart by spacing·sin 45°: more than a line of text
    assert boxes[0]["spacing"] * 0.7071 >= 14
    shown = [b["shown"] for b in boxes[:6]]
    assert shown[:3] == ["TRA index MEAN", "TRA index STDV", "chassis KE MEAN [mJ]"]
    assert shown[4] == "LHSF_Z accel MEAN [dB]" and not any(s.endswith("…") for s in shown)
    # the full name is the tooltip of the label
    overlay = page.locator("#parcoords canvas.pc-overlay")
    overlay.scroll_into_view_if_needed()
    box = overlay.bounding_box()
    # 40 px along the fifth label from its start, 4 px into its glyphs (across the 45° baseline)
    page.mouse.move(
        box["x"] + boxes[4]["left"] + 25.5, box["y"] + page.evaluate("window.__viewer.parcoords.top") - 22 - 31.1
    )
    assert (
        page.get_attribute("#parcoords canvas.pc-overlay", "title")
        == "Acceleration LHSF_Z MEAN [dB re 1 m/s²] (point_accel_db[LHSF.z].mean)"
    )
    assert page.console.unexpected() == []


def test_the_list_keeps_the_keyboard_focus_and_its_live_region_quiet_across_polls(page, server):
    """The list is rebuilt every 2 s while a study runs: the focused control (reached with
    Tab) stays focused, and the live region is not rewritten when nothing changed (a screen
    reader announces every rewrite; the poll's time sits outside it)."""
    fake = FakeStudy(server.storage, population=12, generations=3, seed=10)
    fake.record(1)
    page.goto(server.url + "/")
    page.wait_for_selector(f"#studies tbody tr[data-id='{fake.id}'] button[aria-label='Cancel study {fake.id}']")
    page.focus(f"button[aria-label='Cancel study {fake.id}']")
    page.evaluate("""() => { window.__liveWrites = 0;
        new MutationObserver(() => window.__liveWrites++).observe(document.getElementById('list-status'),
            {childList: true, characterData: true, subtree: true}); }""")
    first = page.inner_text("#list-time")
    page.wait_for_function("(t) => document.getElementById('list-time').textContent !== t", arg=first, timeout=10_000)
    page.wait_for_function(
        "(t) => document.getElementById('list-time').textContent !== t",
        arg=page.inner_text("#list-time"),
        timeout=10_000,
    )  # two polls later
    assert page.evaluate("document.activeElement.getAttribute('aria-label')") == f"Cancel study {fake.id}"
    assert page.evaluate("window.__liveWrites") == 0
    fake.end("cancelled")
    assert page.console.unexpected() == []


def test_the_list_shows_the_eta_of_a_running_study_and_deletes_a_study(page, server):
    fake = FakeStudy(server.storage, population=12, generations=3, seed=9)
    fake.record(1)
    items = {s["id"]: s for s in server.get_json("/api/studies?limit=1000")["items"]}
    assert items[fake.id]["status"] == "running" and items[fake.id]["eta_s"] >= 0
    assert items[server.study_id]["eta_s"] is None  # succeeded: no estimate
    page.goto(server.url + "/")
    row = page.wait_for_selector(f"#studies tbody tr[data-id='{fake.id}']")
    eta = row.query_selector(".eta").inner_text()
    assert eta.startswith(" · ETA ") and eta.split("ETA ")[1].split()[-1] in ("s", "min")
    assert row.query_selector("button[aria-label^='Delete']") is None  # running: cancel first
    fake.end("cancelled")
    page.click("#refresh")
    page.wait_for_selector(f"#studies tbody tr[data-id='{fake.id}'][data-status='cancelled']")
    page.once("dialog", lambda d: d.accept() if d.message.startswith(f"Delete study {fake.id} ") else d.dismiss())
    page.click(f"#studies tbody tr[data-id='{fake.id}'] button[aria-label='Delete study {fake.id}']")
    page.wait_for_selector(f"#studies tbody tr[data-id='{fake.id}']", state="detached")
    assert api_error(server, f"/api/studies/{fake.id}")[0] == 404
    assert page.console.unexpected() == []


# ------------------------------------------------------------------------------ one vocabulary


def test_table_headers_and_tooltips_use_the_display_names(page, server):
    """The menus, the table, the tooltips and the axis titles name a quantity alike
    (units.js): "TRA decoupling index MEAN", never "tra_index MEAN"; the code name is the
    header's tooltip, for the API and the stored CSV."""
    open_study(page, server)
    menu = page.eval_on_selector_all("#x-objective option", "os => os.map((o) => o.textContent)")
    heads = page.eval_on_selector_all("#pareto-table thead th button", "bs => bs.map((b) => b.textContent)")
    for label in menu:
        assert any(h.startswith(label.split(" [")[0]) for h in heads), (label, heads)
    codes = ("tra_index", "chassis_ke_rms", "point_accel_db", "[", ".mean", ".std")
    assert not any(c in h for h in heads for c in codes), heads
    tip = page.get_attribute('#pareto-table th button[data-key="f:tra_index.mean"]', "title")
    assert tip == "TRA decoupling index MEAN [–]: tra_index.mean in the API and the stored CSV"
    page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert axis_title(page, "cloud", "xaxis") == "Acceleration LHSF_Z [dB re 1 m/s²]"
    assert "Acceleration RHSF_Z" in page.evaluate("document.getElementById('cloud').data[0].hovertemplate")


def test_negative_kinetic_energy_shares_are_explained(page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    for d in pareto["designs"]:
        shares = server.get_json(f"/api/studies/{server.study_id}/designs/{d['k']}")["evaluation"]["modes"]
        lowest = min(min(row) for row in shares["energy_fraction"])
        page.goto(f"{server.url}/design.html?study={server.study_id}&k={d['k']}")
        page.wait_for_selector("body[data-ready]", timeout=60_000)
        note = page.locator("#modal .modal-negative")
        if lowest >= 0:
            assert note.count() == 0
            continue
        text = note.inner_text()
        assert text.startswith(f"Negative shares (down to {100 * lowest:.1f} %)") and "products of inertia" in text
        title = page.get_attribute("#modal td.heat.negative", "title")
        assert "negative: see the note under the table" in title
        return
    pytest.skip("no design of the test front has a negative share")
