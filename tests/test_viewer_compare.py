"""The compare page (app/web/compare.html, js/compare/): up to eight designs of a study,
final Pareto designs and stored generation designs alike, picked on the study page (ticks in
the Pareto table, shift-clicks on the scatter), in one table (objectives and variables in
display units) and in overlaid charts with one colour per design and a legend.

Playwright headless Chromium against a real server (tests/viewer_server.py); skips without
the browser unless MOUNTOPT_REQUIRE_BROWSER=1 (tests/browser_support.py).
"""

from __future__ import annotations

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .browser_support import study_server as server  # noqa: F401 (fixture)

KE = "chassis_ke_rms.mean"  # J stored, mJ shown
K0 = "mounts.LHM.k0[0]"  # N/m stored, N/mm shown
CHARTS = ("compare-sweep", "compare-cloud", "compare-loadcases", "compare-contrib")


@pytest.fixture(scope="module")
def front(server) -> dict:
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    assert pareto["source"] == "final" and len(pareto["designs"]) >= 3, "too small a front to compare"
    return pareto


def open_study(page, server) -> None:
    page.goto(f"{server.url}/study.html?id={server.study_id}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#summary")


def lonely_stored_dot(page) -> dict:
    """A drawn dot of a generation-1 design (no final Pareto design), the one farthest from
    every other point of the scatter: its page position and its generation and index."""
    return page.evaluate(
        """() => {
        const gd = document.getElementById('scatter'), L = gd._fullLayout, box = gd.getBoundingClientRect();
        const v = window.__viewer, pts = [];
        gd.data.slice(0, 3).forEach((t, c) => Array.from(t.x).forEach((x, p) => pts.push({
            c, p, px: box.left + L.xaxis._offset + L.xaxis.d2p(x), py: box.top + L.yaxis._offset + L.yaxis.d2p(t.y[p])})));
        const inside = pts.filter((a) => Number.isFinite(a.px) && Number.isFinite(a.py)
            && a.px > box.left + L.xaxis._offset && a.py > box.top + L.yaxis._offset);
        let best = null;
        for (const a of inside) {
          const hit = v.scatter.maps[a.c][a.p];
          if (hit.kind !== 'design' || v.data.cols.gen[hit.i] !== 1) continue;
          const gap = Math.min(...inside.filter((b) => b !== a).map((b) => Math.hypot(a.px - b.px, a.py - b.py)));
          if (!best || gap > best.gap) best = {...a, gap, gen: 1, i: v.data.cols.idx[hit.i]};
        }
        return best;
    }"""
    )


def heads(page) -> list[str]:
    """The designs heading the table's columns, as their links name them."""
    return page.eval_on_selector_all(".compare-table thead th[data-design] a", "as => as.map((a) => a.textContent)")


def legend_colours(page, chart: str) -> dict[str, str]:
    """Trace name -> colour of the traces of a chart that have a legend entry."""
    return page.evaluate(
        """(id) => Object.fromEntries(document.getElementById(id)._fullData.filter((t) => t.showlegend)
            .map((t) => [t.name, (t.marker && t.type !== 'scatter' ? t.marker.color : (t.line || t.marker).color)]))""",
        chart,
    )


def test_pareto_and_stored_designs_are_compared_in_one_table_and_overlaid_charts(page, server, front):
    ks = [d["k"] for d in front["designs"][:3]]
    open_study(page, server)
    for k in ks:
        page.check(f'#pareto-table tr[data-k="{k}"] input[type=checkbox]')
    # a design of generation 1, off the front, joins by a shift-click on its dot
    dot = lonely_stored_dot(page)
    assert dot and dot["gap"] > 3, dot
    page.keyboard.down("Shift")
    page.mouse.click(dot["px"], dot["py"])
    page.keyboard.up("Shift")
    assert page.evaluate("window.__viewer.picked.map((p) => p.ref)") == [{"gen": 1, "i": dot["i"]}]
    assert "(4 of at most 8)" in page.inner_text("#table-status")
    # each chosen design is squared in the scatter, the shift-clicked one on its dot
    squares = page.evaluate(
        """() => { const t = document.getElementById('scatter').data.find((d) => d.name === 'Chosen for comparison');
            return {x: Array.from(t.x), y: Array.from(t.y)}; }"""
    )
    assert len(squares["x"]) == 4
    drawn = page.evaluate("(c) => document.getElementById('scatter').data[c.c].x[c.p]", dot)
    assert squares["x"][-1] == pytest.approx(drawn)
    assert page.url.endswith(f"/study.html?id={server.study_id}")  # the shift-click opened nothing
    tokens = ",".join([*(f"k{k}" for k in ks), f"g1i{dot['i']}"])
    with page.expect_navigation(url="**/compare.html?**"):
        page.click("#compare")
    assert page.url.endswith(f"/compare.html?study={server.study_id}&designs={tokens}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("main")
    titles = [*(f"Pareto design #{k}" for k in ks), f"Design {dot['i']} of generation 1"]
    assert heads(page) == titles
    # the table: display names and units, the API's values scaled to them
    rows = page.evaluate(
        """() => Object.fromEntries(Array.from(document.querySelectorAll('.compare-table tbody tr'))
            .map((r) => [r.cells[0].textContent, Array.from(r.cells).slice(1).map((c) => c.textContent)]))"""
    )
    ke = rows["Chassis kinetic energy (RMS over sweep) MEAN (optimisation)"]
    assert ke[-1] == "mJ"
    stored = server.get_json(f"/api/studies/{server.study_id}/generations/1/designs/{dot['i']}")
    want = [d["objectives"][KE] * 1e3 for d in front["designs"][:3]] + [stored["objectives"][KE] * 1e3]
    assert [float(v) for v in ke[:-1]] == pytest.approx(want, rel=1e-3)
    k0 = rows["LHM k0 u"]
    assert k0[-1] == "N/mm"
    want = [d["x"][K0] * 1e-3 for d in front["designs"][:3]] + [stored["x"][K0] * 1e-3]
    assert [float(v) for v in k0[:-1]] == pytest.approx(want, rel=1e-3)
    # the charts: one trace per design, in one colour per design, named in the legend
    colours = {}
    for chart in ("compare-sweep", "compare-loadcases"):
        shown = legend_colours(page, chart)
        assert set(titles) <= set(shown), (chart, shown)
        for t in titles:
            assert colours.setdefault(t, shown[t]) == shown[t], (chart, t)
    assert len(set(colours.values())) == len(titles)
    cloud = legend_colours(page, "compare-cloud")
    for t in titles:
        name = next(n for n in cloud if n.startswith(f"{t}: "))
        assert cloud[name] == colours[t]
    bars = legend_colours(page, "compare-contrib")
    assert set(bars) <= set(titles) and len(bars) >= 3 and all(bars[t] == colours[t] for t in bars)
    # the load-case bars are each design's largest deflection over its converged load cases
    detail = server.get_json(f"/api/studies/{server.study_id}/designs/{ks[0]}")
    lc = detail["evaluation"]["load_cases"]
    first = page.evaluate(
        "(name) => Array.from(document.getElementById('compare-loadcases').data.find((t) => t.name === name).y)",
        titles[0],
    )
    mount = detail["geometry"]["mounts"][0]["name"]
    biggest = max(abs(c["mount_deflection_m"][mount][0]) for c in lc.values() if c.get("converged", True) is not False)
    assert first[0] == pytest.approx(biggest * 1e3, rel=1e-9)
    assert page.console.unexpected() == []


def test_a_design_leaves_the_comparison_by_the_button_in_its_column_head(page, server, front):
    """Each column head has a remove button named after its design: it takes the design out of
    the address (replaced, no new history entry), the table and every chart; the last design
    stays."""
    ks = [d["k"] for d in front["designs"][:3]]
    tokens = [*(f"k{k}" for k in ks), "g1i2"]
    page.goto(f"{server.url}/compare.html?study={server.study_id}&designs={','.join(tokens)}")
    page.wait_for_selector('body[data-ready="1"]', timeout=60_000)
    titles = heads(page)
    assert titles == [*(f"Pareto design #{k}" for k in ks), "Design 2 of generation 1"]
    before = page.evaluate("history.length")
    gone = titles[1]
    page.get_by_role("button", name=f"Remove {gone} from the comparison").click()
    page.wait_for_function("document.querySelectorAll('.compare-table thead th[data-design]').length === 3")
    page.wait_for_selector('body[data-ready="1"]', timeout=60_000)
    kept = [t for t in titles if t != gone]
    assert heads(page) == kept
    assert page.url.endswith(f"/compare.html?study={server.study_id}&designs={tokens[0]},{tokens[2]},{tokens[3]}")
    assert page.evaluate("history.length") == before
    assert page.inner_text("#title") == "Comparison of 3 designs"
    # every chart is drawn again without it, each design in the colour its column shows
    for chart in CHARTS:
        names = page.evaluate("(id) => document.getElementById(id).data.map((t) => t.name)", chart)
        assert not any(n == gone or n.startswith(f"{gone}: ") for n in names), (chart, names)
    swatches = page.eval_on_selector_all(
        ".compare-table thead th[data-design] .swatch", "ss => ss.map((s) => s.getAttribute('style').split(':')[1])"
    )
    for chart in ("compare-sweep", "compare-loadcases"):
        shown = legend_colours(page, chart)
        assert [shown[t] for t in kept] == swatches, chart
    # the keyboard stays in the table, on the next design's button
    assert page.evaluate("document.activeElement.getAttribute('aria-label')") == f"Remove {kept[1]} from the comparison"
    # the address holds the comparison: a reload shows the same three
    page.reload()
    page.wait_for_selector('body[data-ready="1"]', timeout=60_000)
    assert heads(page) == kept
    # down to one design: it has no remove button
    for title in kept[:2]:
        page.get_by_role("button", name=f"Remove {title} from the comparison").click()
        page.wait_for_selector('body[data-ready="1"]', timeout=60_000)
    page.wait_for_function("document.querySelectorAll('.compare-table thead th[data-design]').length === 1")
    assert heads(page) == kept[2:]
    assert page.locator(".compare-table button.remove-design").count() == 0
    assert page.inner_text(".compare-table thead th[data-design]").strip() == kept[2]  # the swatch and the link alone
    assert page.url.endswith(f"designs={tokens[3]}")
    assert page.console.unexpected() == []


def test_eight_designs_at_most_and_a_bad_entry_is_named(page, server, front):
    base = f"{server.url}/compare.html?study={server.study_id}&designs="
    page.goto(base + "k0,x7")
    page.wait_for_selector("body[data-ready=error]", timeout=60_000)
    assert '"x7" names no design' in page.inner_text("#page-error")
    page.goto(base + ",".join(f"g1i{i}" for i in range(9)))
    page.wait_for_selector("body[data-ready=error]", timeout=60_000)
    assert "at most 8" in page.inner_text("#page-error")
    # a design that does not exist is named; the others are shown
    page.goto(base + f"k{front['designs'][0]['k']},k999,g2i1")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1"
    assert "Not shown: k999" in page.inner_text("#notice")
    assert page.eval_on_selector_all(".compare-table thead th[data-design]", "ths => ths.length") == 2
    # "Add a design" checks its entry and adds it to the address
    page.fill("#add-design", "k 3")
    page.click("#add")
    assert '"k 3" names no design' in page.inner_text("#add-status")
    page.fill("#add-design", "g1i5")
    with page.expect_navigation(url="**/compare.html?**"):
        page.click("#add")
    assert page.url.endswith(f"designs=k{front['designs'][0]['k']},k999,g2i1,g1i5")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.eval_on_selector_all(".compare-table thead th[data-design]", "ths => ths.length") == 3
    assert page.console.unexpected(allowed_statuses=(404,)) == []


def test_every_ticked_design_of_the_table_is_compared(page, server, front):
    """Ticks no longer stop at two: the button takes every ticked design (up to eight)."""
    open_study(page, server)
    ks = [d["k"] for d in front["designs"]][:8]
    page.check(f'#pareto-table tr[data-k="{ks[0]}"] input[type=checkbox]')
    assert page.is_disabled("#compare")  # one design is no comparison
    for k in ks[1:]:
        page.check(f'#pareto-table tr[data-k="{k}"] input[type=checkbox]')
    assert page.is_enabled("#compare")
    assert page.evaluate("window.__viewer.table.chosen") == ks
    with page.expect_navigation(url="**/compare.html?**"):
        page.click("#compare")
    assert page.url.endswith("designs=" + ",".join(f"k{k}" for k in ks))


def test_the_compare_page_fits_a_phone(browser, server, front):
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
    page = context.new_page()
    try:
        tokens = ",".join(f"k{d['k']}" for d in front["designs"][:4])
        page.goto(f"{server.url}/compare.html?study={server.study_id}&designs={tokens}")
        page.wait_for_selector("body[data-ready]", timeout=60_000)
        assert page.evaluate("document.documentElement.scrollWidth") <= 390
        for chart in CHARTS:
            width = page.evaluate("(id) => document.getElementById(id)._fullLayout._size.w", chart)
            assert width >= 200, (chart, width)
    finally:
        context.close()


def test_the_chosen_designs_system_files_download_in_one_archive(page, server, front):
    """Ticked Pareto designs and a shift-clicked stored design: one ZIP of their system files
    (GET /api/studies/{id}/systems.zip), each a system file the CLI accepts."""
    import io
    import json
    import zipfile

    from models.system import parse_system

    open_study(page, server)
    assert page.is_hidden("#systems-zip")  # nothing chosen yet
    ks = [d["k"] for d in front["designs"][:2]]
    for k in ks:
        page.check(f'#pareto-table tr[data-k="{k}"] input[type=checkbox]')
    dot = lonely_stored_dot(page)
    page.keyboard.down("Shift")
    page.mouse.click(dot["px"], dot["py"])
    page.keyboard.up("Shift")
    page.wait_for_function("document.getElementById('systems-zip').href.includes(',g1i')")
    with page.expect_download() as download:
        page.click("#systems-zip")
    data = download.value.path().read_bytes()
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        names = archive.namelist()
        assert names == [
            *(f"study-{server.study_id}-design-{k}-system.json" for k in ks),
            f"study-{server.study_id}-gen-1-design-{dot['i']}-system.json",
        ]
        for name in names:
            parse_system(json.loads(archive.read(name)))  # raises if not a valid system file
    assert page.console.unexpected() == []


def test_an_archive_of_no_design_or_an_unknown_one_is_refused(server, front):
    import json
    import urllib.error
    import urllib.request

    def status(query: str) -> tuple[int, str]:
        try:
            with urllib.request.urlopen(f"{server.url}/api/studies/{server.study_id}/systems.zip?{query}") as r:
                return r.status, ""
        except urllib.error.HTTPError as exc:
            return exc.code, json.dumps(json.loads(exc.read()))

    code, body = status("designs=k0,zz")
    assert code == 422 and "designs" in body
    code, body = status(f"designs=k{len(front['designs']) + 5}")
    assert code == 404, body
