"""Validation of the mountopt.system/1 file (models/system.py)."""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from models.mount_specs import RodMount, RubberMount
from models.system import SystemFileError, SystemSpec, load_system_file, parse_system

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "fwd-diesel-i4.json"


@pytest.fixture(scope="module")
def example() -> dict:
    return json.loads(EXAMPLE.read_text())


def refused(data: dict) -> list[str]:
    with pytest.raises(SystemFileError) as info:
        parse_system(data)
    return info.value.errors


def assert_error(errors: list[str], path: str, word: str) -> None:
    """Some line is exactly at ``path`` and its reason mentions ``word``."""
    hits = [e for e in errors if e.split(": ", 1)[0] == path]
    assert hits, f"no error at {path!r} in {errors}"
    assert any(word.lower() in e.lower() for e in hits), f"{word!r} not in {hits}"


def edited(example: dict, edit) -> dict:
    data = copy.deepcopy(example)
    edit(data)
    return data


# ---------------------------------------------------------------- the example


def test_example_parses(example):
    spec = parse_system(example)
    assert isinstance(spec, SystemSpec)
    assert spec.powertrain.mass == 172.0
    assert [m.name for m in spec.mounts] == ["LHM", "RHM", "LTR", "UTR"]
    assert isinstance(spec.mounts[0], RubberMount)
    assert isinstance(spec.mounts[2], RodMount)
    assert spec.mounts[0].n == (3.0, 3.0, 3.0)  # scalar n is broadcast to u, v, w
    assert spec.mounts[0].n3 == (3.0, 3.0, 3.0)
    assert spec.engine.cylinders == 4
    assert spec.effects == []
    assert len(spec.load_cases) == 7


def test_load_system_file(example):
    assert load_system_file(EXAMPLE) == parse_system(example)


def test_mount_by_name(example):
    spec = parse_system(example)
    assert spec.mount_by_name("UTR").kind == "rod"
    with pytest.raises(KeyError):
        spec.mount_by_name("nope")


def test_rotation_and_unit_axis(example):
    spec = parse_system(edited(example, lambda d: d["mounts"][0]["axes"].update(u=[2, 0, 0], w=[0, 0, 3])))
    r = spec.mount_by_name("LHM").rotation()
    np.testing.assert_allclose(r, np.eye(3))  # v = w x u = +y
    a = spec.mount_by_name("LTR").unit_axis()
    assert math.isclose(np.linalg.norm(a), 1.0)
    assert a[0] < 0


def test_rubber_n_as_list(example):
    spec = parse_system(edited(example, lambda d: d["mounts"][0].update(n=[1, 2.5, 3])))
    assert spec.mounts[0].n == (1.0, 2.5, 3.0)


# ---------------------------------------------------------------- docs/design.md cases


def test_negative_mass(example):
    errors = refused(edited(example, lambda d: d["powertrain"].update(mass=-172.0)))
    assert_error(errors, "powertrain.mass", "> 0")


def test_implausible_coordinates(example):
    """Coordinates beyond ±1000 m are refused at the field: from about 1e155 m the squares in
    the stiffness matrix overflow and the eigen-solver would fail with a 500."""

    def edit(d):
        d["powertrain"]["cg"] = [1e300, 0.0, 0.5]
        d["mounts"][1]["position"][2] = -1000.5

    errors = refused(edited(example, edit))
    assert_error(errors, "powertrain.cg[0]", "±1000")
    assert_error(errors, "mounts[1].position[2]", "got -1000.5")
    parse_system(edited(example, lambda d: d["chassis"].update(cg=[-1000.0, 0.0, 0.5])))  # the limit itself is allowed


def test_zero_chassis_mass(example):
    errors = refused(edited(example, lambda d: d["chassis"].update(mass=0)))
    assert_error(errors, "chassis.mass", "> 0")


def test_inertia_not_positive_definite(example):
    bad = [[6.1, 0.0, 0.0], [0.0, -3.05, 0.0], [0.0, 0.0, 7.4]]
    errors = refused(edited(example, lambda d: d["powertrain"].update(inertia=bad)))
    assert_error(errors, "powertrain.inertia", "positive definite")


def test_inertia_not_symmetric(example):
    bad = [[6.1, 0.85, -0.62], [0.5, 3.05, 0.21], [-0.62, 0.21, 7.4]]
    errors = refused(edited(example, lambda d: d["powertrain"].update(inertia=bad)))
    assert_error(errors, "powertrain.inertia", "symmetric")


def test_inertia_triangle_inequality(example):
    bad = [[100.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 250.0]]
    errors = refused(edited(example, lambda d: d["chassis"].update(inertia=bad)))
    assert_error(errors, "chassis.inertia", "triangle")


def test_inertia_triangle_equality_allowed(example):
    # A thin plate has J_zz = J_xx + J_yy exactly: that is a real body.
    plate = [[100.0, 0.0, 0.0], [0.0, 150.0, 0.0], [0.0, 0.0, 250.0]]
    parse_system(edited(example, lambda d: d["chassis"].update(inertia=plate)))


def test_parallel_u_and_w(example):
    errors = refused(edited(example, lambda d: d["mounts"][1]["axes"].update(w=[-2, 0, 0])))
    assert_error(errors, "mounts[1].axes", "parallel")


def test_u_and_w_not_perpendicular(example):
    errors = refused(edited(example, lambda d: d["mounts"][0]["axes"].update(w=[0.1, 0, 1])))
    assert_error(errors, "mounts[0].axes", "deg")


def test_softening_rubber(example):
    errors = refused(edited(example, lambda d: d["mounts"][0]["fmax"].__setitem__(2, 1000.0)))
    assert errors == [
        "mounts[0].fmax[2]: fmax < k0*lmax gives a softening law (a < 0): fmax = 1000 N but "
        'k0*lmax = 1480 N; raise fmax or lower k0 or lmax, or set "softening": true if it is meant'
    ]


def test_a_meant_softening_law_is_accepted_and_evaluated(example):
    # docs/design.md refuses fmax < k0*lmax "when a softening curve was not meant": the flag says it is.
    # The tangent of f(l) = k0 l + a sign(l)|l|^n, a = (fmax - k0 lmax)/lmax^n < 0, is
    # k_t = k0 + n a |l|^(n-1), which the static solution must show (docs/physics.md, 1).
    data = edited(
        example, lambda d: d["mounts"][0].update(softening=True) or d["mounts"][0]["fmax"].__setitem__(2, 1000.0)
    )
    spec = parse_system(data)
    assert spec.mounts[0].softening is True
    from models.evaluate import evaluate
    from models.layout import batch_from_spec

    ev = evaluate(batch_from_spec(spec))
    m = spec.mounts[0]
    k0, lmax, fmax, n = m.k0[2], m.lmax[2], 1000.0, m.n3[2]
    a = (fmax - k0 * lmax) / lmax**n
    w = abs(ev.idle.deflection[0, 0, 0, 2])
    assert ev.idle.converged[0, 0] and w > 0
    assert ev.idle.tangent[0, 0, 0, 2] == pytest.approx(k0 + n * a * w ** (n - 1), rel=1e-9)
    assert ev.idle.tangent[0, 0, 0, 2] < k0  # it softens
    with pytest.raises(SystemFileError):
        parse_system(edited(example, lambda d: d["mounts"][0].update(softening="yes")))  # strictly a boolean


def test_softening_rod(example):
    errors = refused(edited(example, lambda d: d["mounts"][3].update(fmax=100.0)))
    assert_error(errors, "mounts[3].fmax", "softening")


def test_linear_law_allowed(example):
    # fmax == k0*lmax is the linear law (a = 0).
    parse_system(edited(example, lambda d: d["mounts"][2].update(fmax=90000.0 * 0.008)))


# ---------------------------------------------------------------- malformed input


def test_unknown_key(example):
    errors = refused(edited(example, lambda d: d["mounts"][0].update(stifness=1.0)))
    assert errors == ["mounts[0].stifness: unknown field"]


def test_unknown_top_level_key(example):
    errors = refused(edited(example, lambda d: d.update(extra=1)))
    assert_error(errors, "extra", "unknown field")


def test_nan(example):
    errors = refused(edited(example, lambda d: d["mounts"][1]["k0"].__setitem__(0, float("nan"))))
    assert_error(errors, "mounts[1].k0[0]", "finite")


def test_inf(example):
    errors = refused(edited(example, lambda d: d["load_cases"][2].update(torque=float("inf"))))
    assert_error(errors, "load_cases[2].torque", "finite")


def test_inf_accel_g(example):
    errors = refused(edited(example, lambda d: d["load_cases"][0]["accel_g"].__setitem__(2, -math.inf)))
    assert_error(errors, "load_cases[0].accel_g[2]", "finite")


def test_boolean_for_number(example):
    errors = refused(edited(example, lambda d: d["powertrain"].update(mass=True)))
    assert_error(errors, "powertrain.mass", "number")


def test_string_for_number(example):
    errors = refused(edited(example, lambda d: d["chassis"].update(mass="1180")))
    assert_error(errors, "chassis.mass", "number")


def test_missing_field(example):
    errors = refused(edited(example, lambda d: d["engine"].pop("idle_rpm")))
    assert errors == ["engine.idle_rpm: field required"]


def test_an_engine_speed_beyond_the_evaluate_sweep_limit(example):
    # 1e9 rpm was accepted and evaluated as a 33 MHz idle response
    errors = refused(edited(example, lambda d: d["engine"].update(idle_rpm=1e9)))
    assert errors == ["engine.idle_rpm: must be <= 100000 (got 1000000000.0)"]


def test_missing_mount_kind(example):
    errors = refused(edited(example, lambda d: d["mounts"][2].pop("kind")))
    assert_error(errors, "mounts[2].kind", "required")


def test_unknown_mount_kind(example):
    errors = refused(edited(example, lambda d: d["mounts"][2].update(kind="hydro")))
    assert_error(errors, "mounts[2].kind", "rubber")


def test_wrong_vector_length(example):
    errors = refused(edited(example, lambda d: d["mounts"][0].update(k0=[1.0, 2.0])))
    assert_error(errors, "mounts[0].k0", "3 numbers")


def test_wrong_n_length(example):
    errors = refused(edited(example, lambda d: d["mounts"][0].update(n=[3, 3])))
    assert_error(errors, "mounts[0].n", "3 numbers")


def test_n_below_one(example):
    errors = refused(edited(example, lambda d: d["mounts"][0].update(n=[3, 0.5, 3])))
    assert_error(errors, "mounts[0].n[1]", ">= 1")


def test_duplicate_mount_name(example):
    errors = refused(edited(example, lambda d: d["mounts"][3].update(name="LHM")))
    assert_error(errors, "mounts[3].name", "duplicate")


def test_duplicate_point_and_load_case_names(example):
    def edit(d):
        d["points"][1]["name"] = "LHSF"
        d["load_cases"][6]["name"] = "static"

    errors = refused(edited(example, edit))
    assert_error(errors, "points[1].name", "duplicate")
    assert_error(errors, "load_cases[6].name", "duplicate")


def test_wrong_format(example):
    errors = refused(edited(example, lambda d: d.update(format="mountopt.system/2")))
    assert_error(errors, "format", "mountopt.system/1")


def test_too_many_mounts(example):
    def edit(d):
        d["mounts"] = [dict(d["mounts"][2], name=f"R{i}") for i in range(65)]

    errors = refused(edited(example, edit))
    assert errors == ["mounts: too many mounts: 65 (at most 64)"]


def test_no_mounts(example):
    errors = refused(edited(example, lambda d: d.update(mounts=[])))
    assert_error(errors, "mounts", "at least one")


def test_bad_name_characters(example):
    errors = refused(edited(example, lambda d: d["mounts"][0].update(name="L.HM")))
    assert_error(errors, "mounts[0].name", "'.'")


def test_empty_and_long_names(example):
    def edit(d):
        d["points"][0]["name"] = ""
        d["points"][1]["name"] = "x" * 201

    errors = refused(edited(example, edit))
    assert_error(errors, "points[0].name", "empty")
    assert_error(errors, "points[1].name", "too long")


def test_zero_crank_axis(example):
    errors = refused(edited(example, lambda d: d["powertrain"].update(crank_axis=[0, 0, 0])))
    assert_error(errors, "powertrain.crank_axis", "non-zero")


def test_zero_rod_axis(example):
    errors = refused(edited(example, lambda d: d["mounts"][2].update(axis=[0.0, 0.0, 1e-12])))
    assert_error(errors, "mounts[2].axis", "non-zero")


def test_loss_angle_90(example):
    errors = refused(edited(example, lambda d: d["mounts"][0].update(loss_angle_deg=90)))
    assert_error(errors, "mounts[0].loss_angle_deg", "< 90")


def test_cylinders_6(example):
    errors = refused(edited(example, lambda d: d["engine"].update(cylinders=6)))
    assert_error(errors, "engine.cylinders", "in-line four")


def test_rod_ratio_range(example):
    errors = refused(edited(example, lambda d: d["engine"].update(rod_ratio=1.0)))
    assert_error(errors, "engine.rod_ratio", "< 1")


def test_negative_suspension_damping(example):
    errors = refused(edited(example, lambda d: d["suspension"][2]["c"].__setitem__(2, -1.0)))
    assert_error(errors, "suspension[2].c[2]", ">= 0")


def test_bad_point_body(example):
    errors = refused(edited(example, lambda d: d["points"][0].update(body="ground")))
    assert_error(errors, "points[0].body", "chassis")


def test_not_an_object():
    with pytest.raises(SystemFileError) as info:
        parse_system([1, 2, 3])
    assert info.value.errors[0].startswith("(top level): ")


def test_several_errors_reported_at_once(example):
    def edit(d):
        d["powertrain"]["mass"] = -1.0
        d["chassis"]["inertia"][1][1] = -5.0
        d["mounts"][0]["axes"]["w"] = [1, 0, 0]
        d["mounts"][2]["fmax"] = 1.0
        d["mounts"][3]["stifness"] = 1.0
        d["engine"]["cylinders"] = 6
        del d["load_cases"][1]["torque"]

    errors = refused(edited(example, edit))
    assert_error(errors, "powertrain.mass", "> 0")
    assert_error(errors, "chassis.inertia", "positive definite")
    assert_error(errors, "mounts[0].axes", "parallel")
    assert_error(errors, "mounts[2].fmax", "softening")
    assert_error(errors, "mounts[3].stifness", "unknown field")
    assert_error(errors, "engine.cylinders", "4")
    assert_error(errors, "load_cases[1].torque", "required")
    assert len(errors) == 7
    assert all("\n" not in e for e in errors)


def test_error_message_lists_errors(example):
    with pytest.raises(SystemFileError) as info:
        parse_system(edited(example, lambda d: d["powertrain"].update(mass=-1)))
    assert isinstance(info.value, ValueError)
    assert "powertrain.mass" in str(info.value)


# ---------------------------------------------------------------- the file


def test_load_missing_file(tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(SystemFileError) as info:
        load_system_file(missing)
    assert info.value.errors[0].startswith(f"{missing}: could not read")


def test_load_broken_json(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{\n  "format": "mountopt.system/1",\n  "name": \n}\n')
    with pytest.raises(SystemFileError) as info:
        load_system_file(path)
    assert info.value.errors[0].startswith("line 4 column 1: invalid JSON")


def test_load_nan_token(tmp_path, example):
    # Python's json accepts the NaN token; the validator must still refuse it.
    text = EXAMPLE.read_text().replace('"mass": 172.0', '"mass": NaN')
    path = tmp_path / "nan.json"
    path.write_text(text)
    with pytest.raises(SystemFileError) as info:
        load_system_file(path)
    assert_error(info.value.errors, "powertrain.mass", "finite")


def test_a_body_mode_cannot_move_a_powertrain_point(example):
    # The response adds a chassis mode's shape to the points it names, and a channel only on the
    # chassis; a powertrain point in it gave 26.64 dB at idle against 25.87 dB as a channel.
    def edit(data):
        data["points"].append({"name": "PT", "body": "powertrain", "position": [0.1, 0.0, 0.6]})
        data["effects"] = [
            {
                "type": "body_mode",
                "frequency_hz": 40.0,
                "damping_ratio": 0.02,
                "participation": {"PT": [0.0, 0.0, 0.1], "LHSF": [0.0, 0.0, 0.1]},
            }
        ]

    errors = refused(edited(example, edit))
    assert errors == ["effects[0].participation.PT: is a powertrain point: a chassis mode moves chassis points only"], (
        errors
    )


def test_rubber_law_effects_on_a_fitted_axis_are_refused():
    # On a fitted axis the lab curve K(w) + iwC(w) replaces beta k_t (1 + i tan phi): a scale of
    # 2.0 on LHM w changed the sweep by exactly 0.0. Refused where every axis it names is fitted.
    data = json.loads((EXAMPLE.parent / "fwd-diesel-i4-fitted.json").read_text())
    data["effects"] = [
        {"type": "mount_stiffness_scale", "mount": "LHM", "axis": "w", "scale": 2.0},
        {"type": "mount_stiffness_scale", "mount": "LHM", "axis": "all", "scale": 2.0},
    ]
    errors = refused(data)
    assert errors == [
        "effects[0].mount: mount LHM is fitted on axis w: its lab curve K(ω) + iωC(ω) replaces the "
        "rubber law there, so mount_stiffness_scale would do nothing"
    ], errors


def test_the_gap_library_offers_no_rubber_law_effect_on_a_fitted_axis():
    from solver.gap.candidates import build_candidates

    spec = parse_system(json.loads((EXAMPLE.parent / "fwd-diesel-i4-fitted.json").read_text()))
    names = {c.label for c in build_candidates(spec, (20.0, 40.0))}
    assert "mount_stiffness_scale LHM w" not in names
    # u, v and "all" still act on the rubber axes u and v; the rubber RHM keeps its w
    assert {
        "mount_stiffness_scale LHM u",
        "mount_stiffness_scale LHM all",
        "damping LHM loss angle",
        "mount_stiffness_scale RHM w",
    } <= names
