"""Cross-check the project's `mountopt evaluate --json` against the independent reference.

The reference (tests/reference/design_md.py) is a plain per-design implementation of
the physics definitions 1-7 of docs/physics.md that shares no code with `models`, `solver` or `app`.  For the
shipped example and every system in tests/data/systems/ the CLI is run as a subprocess and each
reported quantity is compared with the reference within the tolerances below.
"""

from __future__ import annotations

import functools
import glob
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.reference.design_md import reference_evaluate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SYSTEM_FILES = [os.path.join(ROOT, "examples", "fwd-diesel-i4.json")] + sorted(
    glob.glob(os.path.join(ROOT, "tests", "data", "systems", "*.json"))
)

# Both sides solve the same definitions in double precision; they agreed to 2e-13 on every
# quantity. Tolerances near round-off let a definition slip fail: with the reference's g at
# 9.81 instead of 9.80665, tolerances of 0.1-0.5 % would pass everything but the statics, and
# so would η = φ instead of tan φ (KE 4.5e-3 against 5e-3).
FREQ_RTOL = 1e-9
FRACTION_ATOL = 1e-9
TRA_INDEX_RTOL = 1e-9
TRA_DIRECTION_ATOL = 1e-9
KE_RTOL = 1e-9
ACCEL_DB_ATOL = 1e-8
STATIC_RTOL, STATIC_ATOL = 1e-9, 1e-12
MAX_RTOL = 1e-9


@functools.lru_cache(maxsize=None)
def _system(path: str) -> dict:
    with open(path) as fh:
        return json.load(fh)


@functools.lru_cache(maxsize=None)
def _cli(path: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "evaluate", path, "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if proc.returncode != 0:
        pytest.fail(f"`mountopt evaluate {path} --json` exited with {proc.returncode}:\n{proc.stderr[-4000:]}")
    try:
        return json.loads(proc.stdout)
    except json.JSONDecodeError as exc:
        pytest.fail(f"CLI stdout is not JSON ({exc}):\n{proc.stdout[:2000]}")


@functools.lru_cache(maxsize=None)
def _ref(path: str) -> dict:
    return reference_evaluate(_system(path))


params = pytest.mark.parametrize("path", SYSTEM_FILES, ids=os.path.basename)


@params
def test_frequencies(path):
    cli, ref = _cli(path)["modes"], _ref(path)["modes"]
    np.testing.assert_allclose(cli["frequencies_hz"], ref["frequencies_hz"], rtol=FREQ_RTOL)
    assert cli["bounce_hz"] == pytest.approx(ref["bounce_hz"], rel=FREQ_RTOL)


@params
def test_energy_fractions(path):
    cli, ref = _cli(path)["modes"], _ref(path)["modes"]
    got = np.asarray(cli["energy_fraction"], dtype=float)
    assert got.shape == (6, 6)
    np.testing.assert_allclose(got, ref["energy_fraction"], rtol=0, atol=FRACTION_ATOL)


@params
def test_tra(path):
    cli, ref = _cli(path)["tra"], _ref(path)["tra"]
    assert cli["index"] == pytest.approx(ref["index"], rel=TRA_INDEX_RTOL)
    got = np.asarray(cli["direction"], dtype=float)
    want = np.asarray(ref["direction"], dtype=float)
    err = min(np.max(np.abs(got - want)), np.max(np.abs(got + want)))  # either sign accepted
    assert err <= TRA_DIRECTION_ATOL, f"TRA direction {got} vs reference {want}"


@params
def test_chassis_ke_rms(path):
    cli, ref = _cli(path)["response"], _ref(path)["response"]
    assert cli["chassis_ke_rms"] == pytest.approx(ref["chassis_ke_rms"], rel=KE_RTOL)


@params
def test_point_accel_db(path):
    cli, ref = _cli(path)["response"]["points"], _ref(path)["response"]["points"]
    assert set(cli) >= set(ref), f"missing points: {set(ref) - set(cli)}"
    for name, want in ref.items():
        for axis in ("x", "y", "z"):
            got = cli[name]["accel_db"][axis]
            assert got == pytest.approx(want["accel_db"][axis], abs=ACCEL_DB_ATOL), f"{name}.{axis}"


@params
def test_load_cases(path):
    system = _system(path)
    kinds = {m["name"]: m["kind"] for m in system["mounts"]}
    cli, ref = _cli(path)["load_cases"], _ref(path)["load_cases"]
    assert set(cli) >= set(ref), f"missing load cases: {set(ref) - set(cli)}"
    for case, want in ref.items():
        got = cli[case]
        for key in ("rotation_rad", "translation_m"):
            np.testing.assert_allclose(
                got[key], want[key], rtol=STATIC_RTOL, atol=STATIC_ATOL, err_msg=f"{case}: {key}"
            )
        for mount, defl in want["mount_deflection_m"].items():
            count = 1 if kinds[mount] == "rod" else 3  # rods: only the axial component counts
            np.testing.assert_allclose(
                np.asarray(got["mount_deflection_m"][mount], dtype=float)[:count],
                np.asarray(defl)[:count],
                rtol=STATIC_RTOL,
                atol=STATIC_ATOL,
                err_msg=f"{case}: {mount} deflection",
            )


@params
def test_max_deflection_and_rotation(path):
    cli, ref = _cli(path), _ref(path)
    assert cli["max_mount_deflection_m"] == pytest.approx(ref["max_mount_deflection_m"], rel=MAX_RTOL)
    assert cli["max_rotation_deg"] == pytest.approx(ref["max_rotation_deg"], rel=MAX_RTOL)
