"""One vocabulary on the study page's charts: the history's panel titles, the parallel
coordinates' axis labels and tooltips, the scatter matrix's titles and its label, and the
MEAN/STDV charts' axis titles name every objective as app/web/js/units.js does, at a
desktop's 1440×900 and a phone's 390×844: its display name with the unit ("TRA decoupling
index MEAN [–]") or, where room is tight, units.js's short display name ("chassis KE MEAN
[mJ]"), never a code name ("tra_index MEAN", "point_accel_db[LHSF.z] STDV").

Playwright headless Chromium against a real server (tests/viewer_server.py); skips without
the browser unless MOUNTOPT_REQUIRE_BROWSER=1 (tests/browser_support.py).
"""

from __future__ import annotations

import re

from .browser_support import browser, pytestmark, sized_page  # noqa: F401 (fixtures)
from .browser_support import study_server as server  # noqa: F401 (fixture)

# The robust example's objectives (examples/robust-study.json): display name with unit, short form.
NAMES = {
    "tra_index.mean": ("TRA decoupling index MEAN [–]", "TRA index MEAN"),
    "tra_index.std": ("TRA decoupling index STDV [–]", "TRA index STDV"),
    "chassis_ke_rms.mean": ("Chassis kinetic energy (RMS over sweep) MEAN [mJ]", "chassis KE MEAN [mJ]"),
    "chassis_ke_rms.std": ("Chassis kinetic energy (RMS over sweep) STDV [mJ]", "chassis KE STDV [mJ]"),
    "point_accel_db[LHSF.z].mean": ("Acceleration LHSF_Z MEAN [dB re 1 m/s²]", "LHSF_Z accel MEAN [dB]"),
    "point_accel_db[LHSF.z].std": ("Acceleration LHSF_Z STDV [dB re 1 m/s²]", "LHSF_Z accel STDV [dB]"),
}
# A code name, or a piece of one: a snake_case metric, a bracketed point, a stored statistic,
# a variable's path.
CODE = re.compile(r"[a-z0-9]+_[a-z0-9_]+|\[[A-Za-z0-9]+\.[a-z]\]|\.(mean|std)\b|\b(mean|std)\b|\bmounts\.")
NUMBER = re.compile(r"^[−\-+]?[\d.]+(e[−\-+]?\d+)?$")

READ = """() => {
  const annotations = document.getElementById('history').layout.annotations.map((a) => a.text);
  const pc = window.__viewer.parcoords.dims.map((d) => ({name: d.name, shown: d.shown, full: d.full}));
  const canvas = document.querySelector('#splom canvas');
  const rob = document.getElementById('robustness').layout;
  const titles = Object.keys(rob).filter((k) => /^[xy]axis\\d*$/.test(k)).map((k) => rob[k].title.text);
  return {annotations, pc, splom: canvas.labelBoxes.map((b) => b.text), splomLabel: canvas.getAttribute('aria-label'),
          robustness: titles};
}"""


def no_code_name(texts) -> None:  # noqa: ANN001
    for text in texts:
        assert not CODE.search(text), f"a code name in {text!r}"


def one_of_the_names(text: str, allowed) -> bool:  # noqa: ANN001
    """The text is one of the names, or the start of one cut with "…"."""
    return text in allowed or (text.endswith("…") and any(a.startswith(text[:-1]) for a in allowed))


def test_the_study_pages_chart_labels_are_display_names(sized_page, server):
    page = sized_page
    page.goto(f"{server.url}/study.html?id={server.study_id}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1"
    got = page.evaluate(READ)
    objectives = server.get_json(f"/api/studies/{server.study_id}/pareto")["objective_names"]
    assert sorted(objectives) == sorted(NAMES)
    names = [NAMES[o] for o in objectives]
    every = {n for pair in names for n in pair}

    # the history: one panel per objective, titled by its display name where it fits (always
    # on a desktop), else by its short one; then the two totals
    history = got["annotations"]
    assert history[len(names) :] == ["Hypervolume (normalised)", "Feasible share [%]"]
    for text, (full, short) in zip(history, names, strict=False):
        assert text in (full, short), text
    if page.viewport_size["width"] >= 1000:  # a desktop's panels have room for the display names
        assert history[: len(names)] == [full for full, _ in names]

    # the parallel coordinates: the short names on the axes, the display names as tooltips
    pc = got["pc"][: len(names)]
    assert [d["name"] for d in pc] == objectives
    assert [d["full"] for d in pc] == [full for full, _ in names]
    for d, (_, short) in zip(pc, names, strict=True):
        assert one_of_the_names(d["shown"], (short,)), d
    variables = got["pc"][len(names) :]
    assert variables and all(re.fullmatch(r"[A-Z]{3} [a-z0-9]+( [uvwxyz])? \[[^\]]+\]", d["shown"]) for d in variables)

    # the scatter matrix: each title a display name or a short one (cut to its cell at most);
    # its label names every objective by its display name
    titles = [t for t in got["splom"] if not NUMBER.match(t)]
    assert titles, got["splom"]
    for text in titles:
        assert one_of_the_names(text, every), text
    for full, _ in names:
        assert full in got["splomLabel"]

    # the MEAN/STDV charts
    for text in got["robustness"]:
        assert text.startswith("STDV") or one_of_the_names(text, every | {f.replace(" [–]", "") for f, _ in names})

    no_code_name(
        [*history, *(d["shown"] for d in got["pc"]), *(d["full"] for d in got["pc"]), *titles, *got["robustness"]]
    )
    no_code_name([got["splomLabel"].split(": ", 1)[1]])
    assert page.errors == []
