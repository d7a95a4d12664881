"""The study page's CSV export gives what the Pareto table shows: its rows (brushed, in its
sort order, optionally only the designs ticked for compare) and its columns in its order, in
display units with the table's labels and units as the header, or with "SI units" the stored
values under the stored paths. Headless Chromium against a real server holding a finished
small study (tests/viewer_server.py); the downloads are saved into tmp_path.
"""

from __future__ import annotations

import csv
import io

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import run_small_study, serve_for_module

K0 = "mounts.LHM.k0[0]"  # N/m stored, N/mm shown
KE = "chassis_ke_rms.mean"  # J stored, mJ shown
# The stored unit of each kind of column: what the SI export names in its header.
SI_UNITS = {"position": "m", "k0": "N/m", "lmax": "m", "fmax": "N"}
SI_OBJECTIVE_UNITS = {"tra_index": "–", "chassis_ke_rms": "J", "point_accel_db": "dB re 1 m/s²"}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    for srv in serve_for_module(tmp_path_factory, "viewer-export"):
        srv.study_id = run_small_study(srv, population=16, generations=3, samples=6)
        yield srv


@pytest.fixture(scope="module")
def front(server) -> dict:
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    assert pareto["source"] == "final" and len(pareto["designs"]) >= 4, "too small a front to filter and sort"
    return pareto


def open_study(page, server):
    page.goto(f"{server.url}/study.html?id={server.study_id}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#summary")


def export(page, tmp_path, *, si: bool = False, ticked: bool | None = None) -> tuple[str, list[list[str]]]:
    """Click the page's Export (with its options set so) and read the CSV it downloads."""
    page.set_checked("#export-si", si)
    if ticked is not None:
        page.set_checked("#export-ticked", ticked)
    with page.expect_download() as info:
        page.click("#export")
    download = info.value
    target = tmp_path / download.suggested_filename
    download.save_as(target)
    text = target.read_bytes().decode("utf-8")
    assert "\r\n" in text and text.endswith("\r\n")
    return download.suggested_filename, list(csv.reader(io.StringIO(text)))


def table_ks(page) -> list[int]:
    return [int(k) for k in page.eval_on_selector_all("#pareto-table tbody tr", "trs => trs.map((t) => t.dataset.k)")]


def table_headers(page) -> list[tuple[str, str]]:
    """(label, unit) of the table's columns after "Compare", as the page shows them."""
    return page.eval_on_selector_all(
        "#pareto-table thead th",
        """ths => ths.slice(1).map((th) => [th.querySelector('button').textContent.replace(/ [▲▼]$/, ''),
                                            th.querySelector('.unit')?.textContent ?? ''])""",
    )


def si_unit(name: str) -> str:
    if name.startswith("mounts."):
        return SI_UNITS[name.split(".")[2].split("[")[0]]
    return SI_OBJECTIVE_UNITS[name.removeprefix("reevaluated:").split(".")[0].split("[")[0]]


def cell(value) -> str:
    return "" if value is None else repr(float(value))


# --------------------------------------------------------------------------- tests


def test_the_export_is_the_sorted_table_in_display_units(page, server, front, tmp_path):
    by_k = {d["k"]: d for d in front["designs"]}
    open_study(page, server)
    assert page.inner_text("#csv") == "all designs, SI, as stored"  # the server's CSV stays a link
    assert page.get_attribute("#csv", "href") == f"/api/studies/{server.study_id}/export.csv"
    # sort by chassis KE MEAN, descending (two clicks on its header)
    for direction in ("ascending", "descending"):
        page.click(f'#pareto-table th button[data-key="f:{KE}"]')
        page.wait_for_selector(f'#pareto-table th[aria-sort="{direction}"] button[data-key="f:{KE}"]')
    filename, rows = export(page, tmp_path)
    assert filename == f"study-{server.study_id}-pareto.csv"
    head, body = rows[0], rows[1:]
    # the rows: the table's, in its order, which is the API's front by chassis KE, descending
    ks = [int(r[0]) for r in body]
    assert ks == table_ks(page)
    assert ks == sorted(by_k, key=lambda k: -by_k[k]["objectives"][KE])
    # the columns: the table's, in its order, each "label [unit]" as the table heads them
    shown = table_headers(page)
    assert len(head) == len(shown) == 2 + 2 * len(front["objective_names"]) + len(front["variable_paths"])
    for text, (label, unit) in zip(head, shown):
        assert text == (f"{label} [{unit or '–'}]" if label not in ("Design", "Feasible") else label)
    assert head[:2] == ["Design", "Feasible"]
    assert (
        "LHM k0 u [N/mm]" in head
        and "Chassis kinetic energy (RMS over sweep) MEAN [mJ]" in head
        and "TRA decoupling index MEAN [–]" in head
    )
    assert "Chassis kinetic energy (RMS over sweep) MEAN (re-eval.) [mJ]" in head
    # the values: display units at full precision (not the table's four digits)
    k0, ke, re_ke = (
        head.index("LHM k0 u [N/mm]"),
        head.index("Chassis kinetic energy (RMS over sweep) MEAN [mJ]"),
        head.index("Chassis kinetic energy (RMS over sweep) MEAN (re-eval.) [mJ]"),
    )
    for r in body:
        d = by_k[int(r[0])]
        assert r[1] == ("yes" if d["feasible"] else "no")
        assert float(r[k0]) == d["x"][K0] * 1e-3
        assert float(r[ke]) == d["objectives"][KE] * 1e3
        assert float(r[re_ke]) == d["reevaluated"][KE] * 1e3
    assert any(len(r[k0].replace(".", "").lstrip("0")) > 4 for r in body)  # more digits than the table's
    assert page.inner_text("#export-status") == f"{filename}: {len(body)} Pareto designs, display units"
    assert page.console.unexpected() == []


def test_the_export_holds_only_the_brushed_rows(page, server, front, tmp_path):
    values = sorted(d["x"][K0] * 1e-3 for d in front["designs"])
    half = len(values) // 2
    lo, hi = values[0] * 0.999, (values[half - 1] + values[half]) / 2  # the lower half, in N/mm
    want = {d["k"] for d in front["designs"] if lo <= d["x"][K0] * 1e-3 <= hi}
    assert 0 < len(want) < len(front["designs"])
    open_study(page, server)
    page.click(f'#pareto-table th button[data-key="x:{K0}"]')
    page.wait_for_selector(f'#pareto-table th[aria-sort="ascending"] button[data-key="x:{K0}"]')
    # brush the parallel coordinates' LHM k0 u axis (its API, in display units)
    page.evaluate("([key, lo, hi]) => window.__viewer.parcoords.setRange(key, lo, hi)", [f"x:{K0}", lo, hi])
    page.wait_for_function(
        "n => document.querySelectorAll('#pareto-table tbody tr').length === n", arg=len(want), timeout=10_000
    )
    assert page.inner_text("#brush-status").startswith("brushed")
    _, rows = export(page, tmp_path)
    ks = [int(r[0]) for r in rows[1:]]
    assert set(ks) == want and ks == table_ks(page)
    k0 = rows[0].index("LHM k0 u [N/mm]")
    assert [float(r[k0]) for r in rows[1:]] == sorted(float(r[k0]) for r in rows[1:])  # the table's sort
    assert page.inner_text("#export-status").endswith(f": {len(want)} brushed designs, display units")
    # with designs ticked for compare, "ticked designs only": those of the brushed rows
    assert page.is_hidden("#export-ticked")
    first, last = ks[0], ks[-1]
    for k in (last, first):
        page.check(f'#pareto-table tbody tr[data-k="{k}"] input[type=checkbox]')
    assert page.is_visible("#export-ticked")
    _, rows = export(page, tmp_path, ticked=True)
    assert [int(r[0]) for r in rows[1:]] == [first, last]  # in the table's order, not the ticking's
    _, rows = export(page, tmp_path, ticked=False)
    assert [int(r[0]) for r in rows[1:]] == ks
    # no tick, no option
    for k in (first, last):
        page.uncheck(f'#pareto-table tbody tr[data-k="{k}"] input[type=checkbox]')
    assert page.is_hidden("#export-ticked") and not page.is_checked("#export-ticked")
    assert page.console.unexpected() == []


def test_the_si_export_has_the_stored_paths_and_values(page, server, front, tmp_path):
    by_k = {d["k"]: d for d in front["designs"]}
    objectives, paths = front["objective_names"], front["variable_paths"]
    open_study(page, server)
    page.click(f'#pareto-table th button[data-key="f:{objectives[0]}"]')
    page.wait_for_selector(f'#pareto-table th[aria-sort="ascending"] button[data-key="f:{objectives[0]}"]')
    filename, rows = export(page, tmp_path, si=True)
    assert filename == f"study-{server.study_id}-pareto-si.csv"
    head, body = rows[0], rows[1:]
    names = ["k", "feasible", *objectives, *[f"reevaluated:{n}" for n in objectives], *paths]
    assert head == ["k", "feasible", *[f"{n} [{si_unit(n)}]" for n in names[2:]]]
    assert f"{K0} [N/m]" in head and f"{KE} [J]" in head
    # the same names as the server's CSV of the stored front
    server_head = next(csv.reader(io.StringIO(server.get_text(f"/api/studies/{server.study_id}/export.csv"))))
    assert set(names) <= set(server_head)
    # the table's order, the API's values exactly
    assert [int(r[0]) for r in body] == table_ks(page)
    for r in body:
        d = by_k[int(r[0])]
        want = [
            str(d["k"]),
            str(int(d["feasible"])),
            *[cell(d["objectives"][n]) for n in objectives],
            *[cell(d["reevaluated"][n]) for n in objectives],
            *[cell(d["x"][p]) for p in paths],
        ]
        got = [r[0], r[1], *[repr(float(v)) if v else "" for v in r[2:]]]
        assert got == want
    assert page.console.unexpected() == []
