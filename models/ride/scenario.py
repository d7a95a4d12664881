"""Scenario format ``"mountopt.ride/1"`` for the 10-DOF ride model: validation and cases.

A scenario is a JSON object (SI units; positions in m from the named CG, x forward,
y left)::

    {
      "format": "mountopt.ride/1",
      "name": "...", "notes": ["free text: every parameter choice"],
      "vehicle": {
        "body":   {"mass": kg, "pitch_inertia": kg m^2, "roll_inertia": kg m^2},
        "engine": {"mass": kg, "pitch_inertia": kg m^2, "roll_inertia": kg m^2,
                   "cg": [x, y]   (engine CG from the body CG)},
        "axles":  {"a": m (CG to front axle), "b": m (CG to rear axle),
                   "front_half_track": m, "rear_half_track": m},
        "unsprung_mass": [FL, FR, RL, RR] kg,
        "suspension": {"k": [4] N/m, "c": [4] N s/m},
        "tyre":       {"k": [4] N/m, "c": [4] N s/m}
      },
      "mounts": [ mount, ... ]  or  "NAME" of an entry of "mount_sets",
      "mount_sets": {"NAME": [mount, ...], ...}                      (optional)
         mount = {"name": str, "position": [x, y] from the engine CG, "kind": "rubber",
                  "k": N/m, "c": N s/m, "c_added": N s/m (optional, seed 002)}
               | {"name", "position", "kind": "hydraulic", "k_r", "c_r", "k_h1", "k_h2",
                  "inertia_track": {"m": kg, "c": N s/m}, "decoupler": {"m": kg, "c": N s/m}}
      "engine_excitation": {"enabled": bool, "reciprocating_mass": kg, "crank_radius": m,
                   "rod_ratio": -, "pitch_arm": m (l_r), "roll_fluctuation": - (1.3),
                   "torque_coefficients": [c2, c1, c0] (M_e = c2 rpm^2 + c1 rpm + c0, N m),
                   "order": harmonic order of the force and moments (2; 1 = seed 001's f = ne/60)},
      "drivetrain": {"wheel_radius": m, "final_drive": -, "gears": [i_1, ...]},
      "operating": {"rpm": rpm, "gear": 1-based index}  or  {"rpm": rpm, "speed_kmh": km/h},
      "road": null  or  {"class": "A".."H" (or "gd0": m^3), "method": "harmonic"|"white_noise",
               "seed": int, "coherence": 0..1 (left/right, default 0), "dx": m (0.02),
               "n_cut": cycles/m (white noise, 0.0011), "band": [n_lo, n_hi] (harmonic,
               [0.011, 2.83])},
      "simulation": {"duration": s, "fs": Hz (1000), "warmup": s (5: simulated before t = 0
               and dropped, road and engine running), "discard": s (0), "hydraulic_mode":
               "auto"|"inertia_track"|"decoupler", "switch_hz": Hz (50)},
      "outputs": {"psd": bool, "psd_fmax_hz": Hz, "time_histories": bool, "decimate": int},
      "cases": [ {"name": str, "set": {"dotted.path": value, ...}}, ... ]   (optional)
    }

``cases`` run the base scenario once per entry with the listed fields replaced (a dotted
path into the scenario, e.g. ``"operating.rpm"``, ``"mounts"`` with a set name, or
``"mounts.0.c_added"``).  Errors are collected and raised together as
:class:`ScenarioError` with ``errors``, a list of ``"path: reason"`` strings.
"""

from __future__ import annotations

import copy
import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable

FORMAT = "mountopt.ride/1"

# Hostile sizes are refused before any array is allocated (every run is fixed-step).
MAX_CASES = 64
#: Of any number (SI units). A mount of 1e20 N/m beside tyres of 2e5 N/m leaves the state
#: matrix's exponential at round-off, and the weighted r.m.s. comes out wrong with no error.
MAX_MAGNITUDE = 1e12
MAX_MOUNTS = 16
MAX_RPM = 20_000.0
MAX_SPEED_KMH = 500.0
MAX_FS = 50_000.0
MAX_DURATION_S = 3600.0
MAX_WARMUP_S = 600.0
MAX_STEPS_PER_CASE = 5_000_000  #: (warmup + duration) * fs
MAX_ROAD_SAMPLES = 20_000_000  #: road length / dx, per track

DEFAULTS: dict[str, dict[str, Any]] = {
    "simulation": {
        "duration": 20.0,
        "fs": 1000.0,
        "discard": 0.0,
        "warmup": 5.0,
        "hydraulic_mode": "auto",
        "switch_hz": 50.0,
    },
    "road": {"method": "white_noise", "seed": 0, "coherence": 0.0, "dx": 0.02, "n_cut": 0.0011, "band": [0.011, 2.83]},
    "outputs": {"psd": False, "time_histories": False},
}


class ScenarioError(ValueError):
    """A scenario was refused; ``errors`` lists ``"path: reason"`` strings."""

    def __init__(self, errors):
        self.errors = list(errors)
        super().__init__("invalid ride scenario:\n  " + "\n  ".join(self.errors))


class FieldChecker:
    """Collects ``"path: reason"`` strings while checking fields of parsed JSON."""

    def __init__(self, errors: list[str] | None = None):
        self.errors = [] if errors is None else errors

    def err(self, path, reason):
        self.errors.append(f"{path}: {reason}")

    def get(self, obj, key, path, kind=dict, required=True):
        if not isinstance(obj, dict):
            return None
        if key not in obj:
            if required:
                self.err(f"{path}.{key}".lstrip("."), "field required")
            return None
        val = obj[key]
        if kind is not None and not isinstance(val, kind):
            self.err(f"{path}.{key}".lstrip("."), f"must be {_kind_name(kind)}")
            return None
        return val

    def num(self, obj, key, path, lo=None, hi=None, strict_lo=False, required=True):
        if not isinstance(obj, dict):
            return None
        p = f"{path}.{key}".lstrip(".")
        if key not in obj:
            if required:
                self.err(p, "field required")
            return None
        v = obj[key]
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            self.err(p, "must be a finite number")
            return None
        if lo is not None and (v <= lo if strict_lo else v < lo):
            self.err(p, f"must be {'>' if strict_lo else '>='} {lo} (got {v})")
        elif hi is not None and v > hi:  # one reason a field
            self.err(p, f"must be <= {hi} (got {v})")
        elif abs(v) > MAX_MAGNITUDE:
            self.err(p, f"must be at most {MAX_MAGNITUDE:g} in magnitude, in SI units (got {v:g})")
        return v

    def vec(self, obj, key, path, length, lo=None, strict_lo=False):
        p = f"{path}.{key}".lstrip(".")
        v = self.get(obj, key, path, list)
        if v is None:
            return None
        if len(v) != length:
            self.err(p, f"must have {length} entries (got {len(v)})")
            return None
        for i, x in enumerate(v):
            self.num({i: x}, i, p, lo=lo, strict_lo=strict_lo)
        return v


def _kind_name(kind):
    return {dict: "an object", list: "a list", str: "a string"}.get(kind, str(kind))


def _check_mount(v: FieldChecker, m, path):
    if not isinstance(m, dict):
        v.err(path, "must be an object")
        return
    v.get(m, "name", path, str)
    v.vec(m, "position", path, 2)
    kind = v.get(m, "kind", path, str)
    if kind == "rubber":
        v.num(m, "k", path, 0, strict_lo=True)
        v.num(m, "c", path, 0)
        v.num(m, "c_added", path, 0, required=False)
    elif kind == "hydraulic":
        for key in ("k_r", "k_h1", "k_h2"):
            v.num(m, key, path, 0, strict_lo=True)
        v.num(m, "c_r", path, 0)
        for sub in ("inertia_track", "decoupler"):
            s = v.get(m, sub, path)
            v.num(s, "m", f"{path}.{sub}", 0, strict_lo=True)
            v.num(s, "c", f"{path}.{sub}", 0)
    elif kind is not None:
        v.err(f"{path}.kind", f"must be 'rubber' or 'hydraulic' (got {kind!r})")


def validate(sc) -> dict:
    """Check a single-case scenario (``cases`` already expanded); return it with defaults
    filled in.  Raises :class:`ScenarioError` listing every problem."""
    v = FieldChecker()
    if not isinstance(sc, dict):
        raise ScenarioError(["(root): must be an object"])
    sc = copy.deepcopy(sc)
    if sc.get("format") != FORMAT:
        v.err("format", f"must be {FORMAT!r} (got {sc.get('format')!r})")
    veh = v.get(sc, "vehicle", "")
    if veh is not None:
        for body in ("body", "engine"):
            b = v.get(veh, body, "vehicle")
            for key in ("mass", "pitch_inertia", "roll_inertia"):
                v.num(b, key, f"vehicle.{body}", 0, strict_lo=True)
        v.vec(veh.get("engine") if isinstance(veh.get("engine"), dict) else None, "cg", "vehicle.engine", 2)
        axl = v.get(veh, "axles", "vehicle")
        for key in ("a", "b", "front_half_track", "rear_half_track"):
            v.num(axl, key, "vehicle.axles", 0, strict_lo=True)
        v.vec(veh, "unsprung_mass", "vehicle", 4, lo=0, strict_lo=True)
        for part in ("suspension", "tyre"):
            p = v.get(veh, part, "vehicle")
            v.vec(p, "k", f"vehicle.{part}", 4, lo=0, strict_lo=True)
            v.vec(p, "c", f"vehicle.{part}", 4, lo=0)
    mounts = sc.get("mounts")
    if isinstance(mounts, str):
        sets = sc.get("mount_sets", {})
        if not isinstance(sets, dict) or mounts not in sets:
            v.err("mounts", f"names mount set {mounts!r}, which mount_sets does not define")
            mounts = None
        else:
            mounts = sc["mounts"] = copy.deepcopy(sets[mounts])
    if mounts is None and "mounts" not in sc:
        v.err("mounts", "field required")
    elif isinstance(mounts, list):
        if not mounts:
            v.err("mounts", "must list at least one mount")
        elif len(mounts) > MAX_MOUNTS:
            v.err("mounts", f"at most {MAX_MOUNTS} mounts (got {len(mounts)})")
            mounts = []
        for i, m in enumerate(mounts):
            _check_mount(v, m, f"mounts[{i}]")
    elif mounts is not None:
        v.err("mounts", "must be a list of mounts or the name of a mount set")
    exc = v.get(sc, "engine_excitation", "")
    if exc is not None:
        for key in ("reciprocating_mass", "crank_radius", "rod_ratio", "pitch_arm", "roll_fluctuation"):
            v.num(exc, key, "engine_excitation", 0)
        v.vec(exc, "torque_coefficients", "engine_excitation", 3)
        if "order" in exc and exc["order"] not in (1, 2):
            v.err("engine_excitation.order", f"must be 1 or 2 (got {exc['order']!r})")
        if "enabled" in exc and not isinstance(exc["enabled"], bool):
            v.err("engine_excitation.enabled", "must be true or false")
    op = v.get(sc, "operating", "")
    if op is not None:
        v.num(op, "rpm", "operating", 0, MAX_RPM, strict_lo=True)
        if op.get("speed_kmh") is not None:
            v.num(op, "speed_kmh", "operating", 0, MAX_SPEED_KMH)
        else:
            dtr = v.get(sc, "drivetrain", "")
            if dtr is not None:
                v.num(dtr, "wheel_radius", "drivetrain", 0, strict_lo=True)
                v.num(dtr, "final_drive", "drivetrain", 0, strict_lo=True)
                gears = v.get(dtr, "gears", "drivetrain", list)
                g = op.get("gear")
                if isinstance(gears, list):
                    for i, x in enumerate(gears):
                        v.num({i: x}, i, "drivetrain.gears", 0, strict_lo=True)
                if isinstance(g, bool) or not isinstance(g, int):
                    v.err("operating.gear", "field required (1-based gear index) unless speed_kmh is given")
                elif isinstance(gears, list) and not 1 <= g <= len(gears):
                    v.err("operating.gear", f"must be between 1 and {len(gears)} (got {g})")
    rd = sc.get("road", None)
    if rd is not None:
        if not isinstance(rd, dict):
            v.err("road", "must be an object or null")
        else:
            rd = sc["road"] = {**DEFAULTS["road"], **rd}
            if rd.get("gd0") is not None:
                v.num(rd, "gd0", "road", 0, strict_lo=True)
            elif rd.get("class") not in list("ABCDEFGH"):
                v.err("road.class", f"must be one of A..H (ISO 8608) (got {rd.get('class')!r})")
            if rd["method"] not in ("harmonic", "white_noise"):
                v.err("road.method", f"must be 'harmonic' or 'white_noise' (got {rd['method']!r})")
            if isinstance(rd["seed"], bool) or not isinstance(rd["seed"], int) or rd["seed"] < 0:
                v.err("road.seed", "must be a non-negative integer")
            v.num(rd, "coherence", "road", 0, 1)
            v.num(rd, "dx", "road", 0, 0.5, strict_lo=True)
            v.num(rd, "n_cut", "road", 0, strict_lo=True)
            band = v.vec(rd, "band", "road", 2, lo=0, strict_lo=True)
            if band and band[0] >= band[1]:
                v.err("road.band", "lower limit must be below the upper one")
    sim = sc["simulation"] = {**DEFAULTS["simulation"], **(sc.get("simulation") or {})}
    v.num(sim, "duration", "simulation", 0, MAX_DURATION_S, strict_lo=True)
    fs = v.num(sim, "fs", "simulation", 0, MAX_FS, strict_lo=True)
    if fs is not None and fs < 250:
        v.err("simulation.fs", f"must be >= 250 Hz to resolve the weightings up to 100 Hz (got {fs})")
    disc = v.num(sim, "discard", "simulation", 0)
    v.num(sim, "warmup", "simulation", 0, MAX_WARMUP_S)
    dur = sim.get("duration")
    if isinstance(disc, numbers.Real) and isinstance(dur, numbers.Real) and disc >= dur:
        v.err("simulation.discard", "must be shorter than simulation.duration")
    if sim["hydraulic_mode"] not in ("auto", "inertia_track", "decoupler"):
        v.err("simulation.hydraulic_mode", "must be 'auto', 'inertia_track' or 'decoupler'")
    v.num(sim, "switch_hz", "simulation", 0, strict_lo=True)
    sc["outputs"] = {**DEFAULTS["outputs"], **(sc.get("outputs") or {})}
    if not v.errors:
        _check_sizes(v, sc)
    if v.errors:
        raise ScenarioError(v.errors)
    return sc


def _check_sizes(v: FieldChecker, sc: dict) -> None:
    """Refuse runs whose arrays would be hostile in size, and an engine order the time step
    cannot represent (above the Nyquist frequency it would alias into the band)."""
    from .full_vehicle import speed_kmh
    from .road import ISO_BAND

    sim, op = sc["simulation"], sc["operating"]
    steps = (sim["warmup"] + sim["duration"]) * sim["fs"]
    if steps > MAX_STEPS_PER_CASE:
        v.err(
            "simulation.duration",
            f"(warmup + duration) * fs = {steps:.3g} time steps, more than "
            f"{MAX_STEPS_PER_CASE:.3g}: shorten the run or lower fs",
        )
    order = sc["engine_excitation"].get("order", 2)
    f_engine = order * op["rpm"] / 60.0
    if sc["engine_excitation"].get("enabled", True) and f_engine >= sim["fs"] / 2:
        v.err(
            "simulation.fs",
            f"the engine's order-{order} frequency {f_engine:.4g} Hz at operating.rpm = "
            f"{op['rpm']:g} is not below fs/2 = {sim['fs'] / 2:g} Hz: raise fs",
        )
    road = sc.get("road")
    if road is None:
        return
    if op.get("speed_kmh") is not None:
        v_kmh = op["speed_kmh"]
    else:
        dtr = sc["drivetrain"]
        v_kmh = speed_kmh(op["rpm"], dtr["wheel_radius"], dtr["final_drive"], dtr["gears"][op["gear"] - 1])
        if v_kmh > MAX_SPEED_KMH:
            v.err("operating.gear", f"gives {v_kmh:.4g} km/h at operating.rpm = {op['rpm']:g}, above {MAX_SPEED_KMH:g}")
            return
    axles = sc["vehicle"]["axles"]
    length = max(v_kmh / 3.6 * (sim["duration"] + sim["warmup"]) + axles["a"] + axles["b"] + 20.0, 4.0 / ISO_BAND[0])
    samples = length / road["dx"]
    if samples > MAX_ROAD_SAMPLES:
        v.err(
            "road.dx",
            f"a road of {length:.4g} m at dx = {road['dx']:g} m is {samples:.3g} samples per track, "
            f"more than {MAX_ROAD_SAMPLES:.3g}: raise dx or shorten the run",
        )


def _refuse_other_formats(scenario) -> None:
    from models.spec_errors import other_format_error

    if (wrong := other_format_error(scenario, FORMAT)) is not None:
        raise ScenarioError([wrong])


@dataclass(frozen=True)
class PreparedScenario:
    """A validated ride scenario: its cost and the run it stands for.

    ``steps`` is the number of integration time steps summed over its cases, the cost
    measure the API's ``max_ride_steps`` limits (full vehicle: (warmup + duration) * fs per
    case; quarter car: :func:`models.ride.quarter_car.time_steps`)."""

    steps: int
    _run: Callable[[Callable[[str], None] | None], dict]

    def run(self, progress: Callable[[str], None] | None = None) -> dict:
        """The results of :func:`run_scenario`; ``progress(message)`` as there."""
        return self._run(progress)


def prepare(scenario) -> PreparedScenario:  # noqa: ANN001
    """Validate any ride scenario once, dispatching on its ``model`` field: ``"full_vehicle"``
    (the default, also when ``model`` is absent: the 10-DOF model of seeds 001/002,
    :mod:`models.ride.full_vehicle`) or ``"quarter_car"`` (seed 000,
    :mod:`models.ride.quarter_car`).  Raises :class:`ScenarioError` listing every problem."""
    _refuse_other_formats(scenario)
    if not isinstance(scenario, dict):
        raise ScenarioError(["(root): must be an object"])
    from .fields import unknown_fields

    if unknown := unknown_fields(scenario):
        raise ScenarioError(unknown)
    model = scenario.get("model", "full_vehicle")
    if model == "quarter_car":
        from . import quarter_car

        sc = quarter_car.validate(scenario)
        return PreparedScenario(quarter_car.time_steps(sc), lambda progress: quarter_car.run_validated(sc, progress))
    if model != "full_vehicle":
        raise ScenarioError([f"model: must be 'full_vehicle' or 'quarter_car' (got {model!r})"])
    from .full_vehicle import run_cases

    cases = expand_cases({k: v for k, v in scenario.items() if k != "model"})
    steps = int(
        sum(round((c["simulation"]["warmup"] + c["simulation"]["duration"]) * c["simulation"]["fs"]) for c in cases)
    )
    return PreparedScenario(steps, lambda progress: run_cases(cases, scenario.get("name", ""), progress))


def time_steps(scenario) -> int:  # noqa: ANN001
    """Validate a scenario (:class:`ScenarioError` if invalid) and count its integration time
    steps (:attr:`PreparedScenario.steps`)."""
    return prepare(scenario).steps


def _set_path(obj, dotted: str, value, where: str):
    keys = dotted.split(".")
    cur = obj
    for k in keys[:-1]:
        if isinstance(cur, list):
            if not k.isdigit() or int(k) >= len(cur):
                raise ScenarioError([f"{where}: path {dotted!r} has no list item {k!r}"])
            cur = cur[int(k)]
        else:
            if not isinstance(cur, dict):
                raise ScenarioError([f"{where}: path {dotted!r} does not lead to an object"])
            cur = cur.setdefault(k, {})
    last = keys[-1]
    if isinstance(cur, list):
        if not last.isdigit() or int(last) >= len(cur):
            raise ScenarioError([f"{where}: path {dotted!r} has no list item {last!r}"])
        cur[int(last)] = copy.deepcopy(value)
    else:
        cur[last] = copy.deepcopy(value)


def expand_cases(sc) -> list[dict]:
    """Validated single-case scenarios: one per entry of ``cases`` (or the scenario itself).

    Mount-set names are resolved before the ``set`` paths apply, so ``"mounts.0.c_added"``
    reaches into the chosen set.
    """
    if not isinstance(sc, dict):
        raise ScenarioError(["(root): must be an object"])
    cases = sc.get("cases")
    if cases is None:
        return [validate(sc)]
    if not isinstance(cases, list) or not cases:
        raise ScenarioError(["cases: must be a non-empty list"])
    if len(cases) > MAX_CASES:
        raise ScenarioError([f"cases: at most {MAX_CASES} cases (got {len(cases)})"])
    base = {k: v for k, v in sc.items() if k != "cases"}
    out, errors = [], []
    for i, case in enumerate(cases):
        where = f"cases[{i}]"
        if not isinstance(case, dict) or not isinstance(case.get("set", {}), dict):
            errors.append(f"{where}: must be an object with an optional 'set' object")
            continue
        c = copy.deepcopy(base)
        c["name"] = case.get("name", f"{base.get('name', 'case')}#{i}")
        sets = case.get("set", {})
        try:
            if "mounts" in sets:
                _set_path(c, "mounts", sets["mounts"], where)
            if (
                isinstance(c.get("mounts"), str)
                and isinstance(c.get("mount_sets"), dict)
                and c["mounts"] in c["mount_sets"]
            ):
                c["mounts"] = copy.deepcopy(c["mount_sets"][c["mounts"]])
            for path, value in sets.items():
                if path != "mounts":
                    _set_path(c, path, value, where)
            out.append(validate(c))
        except ScenarioError as e:
            errors.extend(f"{where}.{x}" if not x.startswith(where) else x for x in e.errors)
    if errors:
        raise ScenarioError(errors)
    return out


def run_scenario(scenario, progress=None) -> dict:  # noqa: ANN001 - progress: (str) -> None
    """Validate and run any ride scenario (:func:`prepare`): the full vehicle's results
    (:func:`models.ride.full_vehicle.run_scenario`) or the quarter car's
    (:func:`models.ride.quarter_car.run_scenario`).  ``progress(message)``, if given, hears
    of each case or integration before it runs.  Raises :class:`ScenarioError`."""
    return prepare(scenario).run(progress)
