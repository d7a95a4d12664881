"""The full vehicle's scenario (``"format": "mountopt.ride/1"``, ``"model": "full_vehicle"``):
its pydantic models, validation and cases.

A scenario is a JSON object (SI units; positions in m from the named CG, x forward,
y left); every field is described in its model below and in docs/ride-scenario.md::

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
``"mounts.0.c_added"``): :func:`expand_cases` gives one checked single-case scenario per
case, :func:`validate` checks one.  Errors are collected and raised together as
:class:`~models.ride.fields.ScenarioError` with ``errors``, a list of ``"path: reason"``
strings.  The checked scenario is returned as the dict it was (its numbers as written,
the defaults of ``simulation``, ``road`` and ``outputs`` filled in), which the runner of
:mod:`models.ride.full_vehicle` reads.
"""

from __future__ import annotations

import copy
import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from models.spec_fields import case as schema_case
from models.spec_fields import schema_rules
from models.text import JsonSchema

from .fields import (
    FINITE,
    UNKNOWN_PATH,
    Corners,
    CornersNonNegative,
    Flag,
    NonNegative,
    Positive,
    Real,
    RideModel,
    ScenarioError,
    Vector2,
    a_list,
    defaults_of,
    entries,
    error_lines,
    fail,
    none_is_default,
    one_of,
    path_problem,
    raise_at,
    whole,
)
from .road import CLASSES, ISO_BAND

# Hostile sizes are refused before any array is allocated (every run is fixed-step).
MAX_CASES = 64
MAX_MOUNTS = 16
MAX_RPM = 20_000.0
MAX_SPEED_KMH = 500.0
MAX_FS = 50_000.0
MIN_FS = 250.0  #: resolves the ISO 2631-1 weightings up to 100 Hz
MAX_DURATION_S = 3600.0
MAX_WARMUP_S = 600.0
MAX_STEPS_PER_CASE = 5_000_000  #: (warmup + duration) * fs
MAX_ROAD_SAMPLES = 20_000_000  #: road length / dx, per track

#: The kinds of mount, the tags of the :data:`Mount` union.
MOUNT_KINDS = ("rubber", "hydraulic")


def speed_kmh(rpm: float, wheel_radius: float, final_drive: float, gear_ratio: float) -> float:
    """Vehicle speed (km/h) from engine speed (rpm), seed 001 eq. 17; inf when the ratios are
    so small that their product is 0 (5e-324 · 0.5), which the speed limit then refuses."""
    ratio = final_drive * gear_ratio
    return 0.377 * wheel_radius * rpm / ratio if ratio > 0 else math.inf


# ----------------------------------------------------------------------------- vehicle


class Body(RideModel):
    """The sprung body, a rigid body in bounce, pitch and roll."""

    mass: Positive = Field(description="Sprung body mass, kg (> 0).")
    pitch_inertia: Positive = Field(description="Body pitch inertia about its CG, kg m^2 (> 0).")
    roll_inertia: Positive = Field(description="Body roll inertia about its CG, kg m^2 (> 0).")


class Engine(RideModel):
    """The engine (powertrain), a rigid body in bounce, pitch and roll on its mounts."""

    mass: Positive = Field(description="Engine (powertrain) mass, kg (> 0).")
    pitch_inertia: Positive = Field(description="Engine pitch inertia about its CG, kg m^2 (> 0).")
    roll_inertia: Positive = Field(description="Engine roll inertia about its CG, kg m^2 (> 0).")
    cg: Vector2 = Field(description="Engine CG [x, y] from the body CG, m (x forward, y left).")


class Axles(RideModel):
    """Where the wheels are, from the body CG."""

    a: Positive = Field(description="Body CG to the front axle, m (> 0).")
    b: Positive = Field(description="Body CG to the rear axle, m (> 0).")
    front_half_track: Positive = Field(description="Half the front track, m (> 0).")
    rear_half_track: Positive = Field(description="Half the rear track, m (> 0).")


class Corners4(RideModel):
    """A spring and a damper at each corner, in the order FL, FR, RL, RR."""

    k: Corners = Field(description="Stiffness per corner FL, FR, RL, RR, N/m (each > 0).")
    c: CornersNonNegative = Field(description="Damping per corner FL, FR, RL, RR, N s/m (each >= 0).")


class Vehicle(RideModel):
    """The car without its engine mounts (seed 001 Table 1)."""

    body: Body = Field(description="The sprung body: mass and inertias.")
    engine: Engine = Field(description="The engine: mass, inertias and CG.")
    axles: Axles = Field(description="Axle positions and half tracks.")
    unsprung_mass: Corners = Field(description="Wheel (unsprung) masses FL, FR, RL, RR, kg (each > 0).")
    suspension: Corners4 = Field(description="Suspension spring rates (N/m) and damper rates (N s/m) per corner.")
    tyre: Corners4 = Field(description="Tyre radial stiffness (N/m) and damping (N s/m) per corner.")


# ----------------------------------------------------------------------------- mounts


class FluidPath(RideModel):
    """One fluid path of a hydraulic mount: the effective fluid mass and its damping."""

    m: Positive = Field(description="Effective fluid mass of the path, kg (> 0).")
    c: NonNegative = Field(description="Damping of the path, N s/m (>= 0).")


class RubberMount(RideModel):
    """A rubber mount (REM, seed 001 eq. 8): a vertical spring and damper."""

    name: str = Field(description="The mount's name.")
    position: Vector2 = Field(description="Mount position [x, y] from the engine CG, m.")
    kind: Literal["rubber"] = Field(description="Mount kind: rubber (selects the fields k, c, c_added).")
    k: Positive = Field(description="Rubber stiffness, N/m (> 0).")
    c: NonNegative = Field(description="Rubber damping, N s/m (>= 0).")
    c_added: NonNegative = Field(0.0, description="Added damping (seed 002), in parallel with c, N s/m (>= 0).")


class HydraulicMount(RideModel):
    """A hydraulic mount (HEM, seed 001 eqs. 4-7): a rubber path in parallel with a fluid
    path through the inertia track (low frequency) or the decoupler (high frequency)."""

    name: str = Field(description="The mount's name.")
    position: Vector2 = Field(description="Mount position [x, y] from the engine CG, m.")
    kind: Literal["hydraulic"] = Field(description="Mount kind: hydraulic (selects the fields k_r ... decoupler).")
    k_r: Positive = Field(description="The rubber's stiffness, N/m (> 0).")
    c_r: NonNegative = Field(description="The rubber's damping, N s/m (>= 0).")
    k_h1: Positive = Field(description="Upper chamber's volumetric stiffness, N/m (> 0).")
    k_h2: Positive = Field(description="Lower chamber's volumetric stiffness, N/m (> 0).")
    inertia_track: FluidPath = Field(description="The fluid path through the inertia track (low frequency).")
    decoupler: FluidPath = Field(description="The fluid path through the free decoupler (high frequency).")


Mount = Annotated[RubberMount | HydraulicMount, Field(discriminator="kind")]


def _mount_list(value: object) -> object:
    if isinstance(value, str):  # a defined name was replaced by its set before validation
        raise fail(f"names mount set {value!r}, which mount_sets does not define")
    if not isinstance(value, list):
        raise fail("must be a list of mounts or the name of a mount set")
    if not value:
        raise fail("must list at least one mount")
    if len(value) > MAX_MOUNTS:
        raise fail(f"at most {MAX_MOUNTS} mounts (got {len(value)})")
    return value


def _or_mount_set_name(schema: dict[str, Any]) -> None:
    """The published schema of ``mounts``: a list of mounts, or a string naming a mount set."""
    listed = {k: schema.pop(k) for k in list(schema) if k not in ("description", "title")}
    schema["anyOf"] = [listed, {"type": "string", "description": "the name of an entry of mount_sets"}]


MountList = Annotated[list[Mount], Field(min_length=1, max_length=MAX_MOUNTS), BeforeValidator(_mount_list)]


# ----------------------------------------------------------------------------- excitation


class EngineExcitation(RideModel):
    """The engine's vertical force and its pitch and roll moments (seed 001 eqs. 14-16):
    ``F_z = 4 m_p r lam w^2 cos(k w t)``, ``M_y = F_z l_r``,
    ``M_x = M_e (1 + roll_fluctuation sin(k w t))``, crank speed ``w = 2 pi rpm/60``."""

    enabled: Flag = Field(True, description="False: the road alone excites the car.")
    reciprocating_mass: NonNegative = Field(description="Reciprocating mass per cylinder m_p, kg (>= 0).")
    crank_radius: NonNegative = Field(description="Crank radius r, m (>= 0).")
    rod_ratio: NonNegative = Field(description="Crank radius over connecting-rod length lam, dimensionless (>= 0).")
    pitch_arm: NonNegative = Field(description="Lever arm l_r of the pitch moment, m (>= 0).")
    roll_fluctuation: NonNegative = Field(
        description="Fluctuation factor of the roll moment, dimensionless (>= 0; 1.3 in seed 001)."
    )
    torque_coefficients: Annotated[list[Real], Field(min_length=3, max_length=3), entries(3)] = Field(
        description="[c2, c1, c0] of the mean engine torque M_e = c2 rpm^2 + c1 rpm + c0, N m."
    )
    order: Annotated[Literal[1, 2], whole("must be 1 or 2")] = Field(
        2,
        description="Harmonic order k of the force and moments (1 or 2; 1 is seed 001's f = ne/60 reading); "
        "its frequency k rpm/60 must lie below fs/2.",
    )


class Drivetrain(RideModel):
    """The gear ratios that turn engine speed into road speed (seed 001 eq. 17)."""

    wheel_radius: Positive = Field(description="Rolling radius of the wheels, m (> 0).")
    final_drive: Positive = Field(description="Final drive ratio i0, dimensionless (> 0).")
    gears: Annotated[list[Positive], Field(min_length=1), a_list()] = Field(
        description="Gear ratios, first gear first, dimensionless (each > 0)."
    )


def _gear_or_speed(schema: dict) -> dict:
    """The schema's rule of Operating._gear_or_speed."""
    return {"anyOf": [schema_case(schema, given=["gear"]), schema_case(schema, given=["speed_kmh"])]}


def _class_or_gd0(schema: dict) -> dict:
    """The schema's rule of Road._class_and_band (lower < upper of the band aside)."""
    return {"anyOf": [schema_case(schema, given=["class"]), schema_case(schema, given=["gd0"])]}


def _drivetrain_or_speed(schema: dict) -> dict:
    """The schema's rule of FullVehicleScenario._runnable: a drivetrain unless the road speed is given."""
    # a constraint on operating, whose own schema makes it a closed object
    speed = {"properties": {"speed_kmh": {"type": "number"}}, "required": ["speed_kmh"]}
    return {"anyOf": [schema_case(schema, given=["drivetrain"]), {"properties": {"operating": speed}}]}


class Operating(RideModel):
    """The operating point: engine speed and either the gear or the road speed."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_gear_or_speed))

    rpm: Annotated[float, Field(gt=0, le=MAX_RPM), FINITE] = Field(description="Engine speed, rpm (> 0, <= 20000).")
    gear: Annotated[int, Field(ge=1), whole("must be an integer, the 1-based gear index")] | None = Field(
        None,
        description="The gear, 1-based (1 to the number of drivetrain.gears): the speed is 0.377 r rpm/(i0 i_gear) "
        "km/h (seed 001 eq. 17), at most 500 km/h; required unless speed_kmh is given.",
    )
    speed_kmh: Annotated[float, Field(ge=0, le=MAX_SPEED_KMH), FINITE] | None = Field(
        None, description="The road speed directly, km/h (0-500); then drivetrain and gear are not needed."
    )

    @model_validator(mode="after")
    def _gear_or_speed(self) -> Operating:
        if self.speed_kmh is None and self.gear is None:
            raise_at([(("gear",), "field required (1-based gear index) unless speed_kmh is given")])
        return self


class Road(RideModel):
    """An ISO 8608 random road, the same profile under both wheels of an axle up to
    ``coherence``, the rear wheels on the front track delayed by the wheelbase."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_class_or_gd0))

    class_: (
        Annotated[
            Literal["A", "B", "C", "D", "E", "F", "G", "H"], one_of(tuple(CLASSES), "must be one of A..H (ISO 8608)")
        ]
        | None
    ) = Field(None, alias="class", description="ISO 8608 road class A-H; sets Gd(n0). Required unless gd0.")
    gd0: Positive | None = Field(
        None,
        description="Gd(n0) at n0 = 0.1 cycles/m directly, m^3 (> 0), instead of a class (used when both are given).",
    )
    method: Literal["harmonic", "white_noise"] = Field(
        "white_noise",
        description="white_noise: filtered white noise in distance (seed 001 eq. 12); harmonic: a sum of harmonics over band.",
    )
    seed: Annotated[int, Field(ge=0), whole("must be a non-negative integer")] = Field(
        0, description="Seed of the random profile, a non-negative integer."
    )
    coherence: Annotated[float, Field(ge=0, le=1), FINITE] = Field(
        0.0, description="Left/right correlation of the two tracks, dimensionless (0-1)."
    )
    dx: Annotated[float, Field(gt=0, le=0.5), FINITE] = Field(
        0.02, description="Spatial step of the profile, m (> 0, <= 0.5)."
    )
    n_cut: Positive = Field(0.0011, description="Corner of the white-noise filter, cycles/m (> 0).")
    band: Annotated[list[Positive], Field(min_length=2, max_length=2), entries(2)] = Field(
        [0.011, 2.83], description="Band [n_lo, n_hi] of the harmonic method, cycles/m (each > 0, lower < upper)."
    )

    @model_validator(mode="after")
    def _class_and_band(self) -> Road:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        if self.gd0 is None and self.class_ is None:
            problems.append((("class",), "must be one of A..H (ISO 8608) (got None)"))
        if self.band[0] >= self.band[1]:
            problems.append((("band",), "lower limit must be below the upper one"))
        raise_at(problems)
        return self


def _fs_resolves_weightings(fs: float) -> float:
    if fs < MIN_FS:
        raise fail(f"must be >= {MIN_FS:g} Hz to resolve the weightings up to 100 Hz (got {fs:g})")
    return fs


class Simulation(RideModel):
    """The fixed-step integration: its length, time step and hydraulic mount mode."""

    duration: Annotated[float, Field(gt=0, le=MAX_DURATION_S), FINITE] = Field(
        20.0, description="Length of the recorded run, s (> 0, <= 3600)."
    )
    fs: Annotated[
        float, Field(gt=0, le=MAX_FS), FINITE, AfterValidator(_fs_resolves_weightings), JsonSchema(minimum=MIN_FS)
    ] = Field(
        1000.0,
        description="Sampling rate of the fixed-step integration, Hz (250-50000: >= 250 Hz resolves the weightings "
        "up to 100 Hz).",
    )
    discard: NonNegative = Field(
        0.0, description="Further start of the record left out of the statistics, s (>= 0, below duration)."
    )
    warmup: Annotated[float, Field(ge=0, le=MAX_WARMUP_S), FINITE] = Field(
        5.0, description="Simulated before t = 0 with road and engine running, then dropped, s (0-600)."
    )
    hydraulic_mode: Literal["auto", "inertia_track", "decoupler"] = Field(
        "auto", description="Which fluid path a hydraulic mount uses; auto switches at switch_hz."
    )
    switch_hz: Positive = Field(
        50.0, description="auto: the decoupler above this engine frequency, the inertia track below, Hz (> 0)."
    )

    @model_validator(mode="after")
    def _discard_in_record(self) -> Simulation:
        if self.discard >= self.duration:
            raise_at([(("discard",), "must be shorter than simulation.duration")])
        return self


class Outputs(RideModel):
    """What the results hold besides the weighted r.m.s. values."""

    psd: Flag = Field(False, description="Add the weighted acceleration PSDs (Welch).")
    psd_fmax_hz: Positive = Field(100.0, description="Highest frequency of the PSDs returned, Hz (> 0).")
    time_histories: Flag = Field(False, description="Add the time histories.")
    decimate: Annotated[int, Field(ge=1), whole("must be an integer")] = Field(
        1, description="Keep every n-th sample of the time histories, an integer (>= 1)."
    )


# ----------------------------------------------------------------------------- cases


class Case(RideModel):
    """One run of the base scenario with fields replaced."""

    name: str | None = Field(
        None, description="The case's name; NAME#i (the scenario's name, the case's index) if absent."
    )
    set: dict[str, Any] = Field(
        default_factory=dict,
        description='Fields to replace: dotted paths into the scenario and their values ("operating.rpm": 2000, '
        '"mounts": "HEM" (a mount set), "mounts.0.c_added": 500).',
    )

    @field_validator("set")
    @classmethod
    def _paths_name_fields(cls, paths: dict[str, Any]) -> dict[str, Any]:
        problems = []
        for dotted in paths:
            if dotted.split(".")[0] == "cases":
                problems.append(((dotted,), "unknown field 'cases' in the path"))
            elif (reason := path_problem(FullVehicleScenario, dotted)) is not None:
                problems.append(((dotted,), reason))
        raise_at(problems, UNKNOWN_PATH)
        return paths


# ----------------------------------------------------------------------------- scenario


class FullVehicleScenario(RideModel):
    """A ride scenario of the 10-DOF full vehicle (seeds 001, 002) on an ISO 8608 road with
    ISO 2631-1 weighting."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_drivetrain_or_speed))

    format: Literal["mountopt.ride/1"] = Field(description="The format and its version: mountopt.ride/1.")
    model: Literal["full_vehicle"] = Field(
        "full_vehicle", description="Which ride model: full_vehicle (the default) or quarter_car."
    )
    name: str = Field("", description="The scenario's name; cases without a name are called NAME#i.")
    notes: list[str] | None = Field(None, description="Free text: every parameter choice and its source.")
    vehicle: Vehicle = Field(description="Body, engine, axles, unsprung masses, suspension and tyres.")
    mounts: MountList = Field(
        description="The engine mounts (1-16), or the name of an entry of mount_sets.",
        json_schema_extra=_or_mount_set_name,
    )
    mount_sets: dict[str, Annotated[list[Mount], Field(min_length=1, max_length=MAX_MOUNTS), a_list()]] | None = Field(
        None, description='Named mount sets that mounts and a case\'s set can pick ("REM", "HEM").'
    )
    engine_excitation: EngineExcitation = Field(description="The engine's forces and moments.")
    drivetrain: Drivetrain | None = Field(
        None, description="Gear ratios that give the road speed; required unless operating.speed_kmh is given."
    )
    operating: Operating = Field(description="Engine speed, and the gear or the road speed.")
    road: Road | None = Field(None, description="The ISO 8608 road profile; null (the default): no road input.")
    simulation: Annotated[Simulation, BeforeValidator(none_is_default)] = Field(
        default_factory=Simulation, description="Time step, length and hydraulic mount mode (all have defaults)."
    )
    outputs: Annotated[Outputs, BeforeValidator(none_is_default)] = Field(
        default_factory=Outputs, description="What the results hold besides the weighted r.m.s. (all have defaults)."
    )
    cases: Annotated[list[Case], Field(min_length=1, max_length=MAX_CASES)] | None = Field(
        None, description="Runs of the base scenario with fields replaced (1-64); none: one run."
    )

    @field_validator("operating")
    @classmethod
    def _gear_in_gearbox(cls, op: Operating, info: ValidationInfo) -> Operating:
        dtr = info.data.get("drivetrain")  # absent when the drivetrain itself was refused
        if op.speed_kmh is None and dtr is not None and op.gear is not None and not 1 <= op.gear <= len(dtr.gears):
            raise_at([(("gear",), f"must be between 1 and {len(dtr.gears)} (got {op.gear})")])
        return op

    @model_validator(mode="after")
    def _runnable(self) -> FullVehicleScenario:
        """Refuse runs whose arrays would be hostile in size, and an engine order the time step
        cannot represent (above the Nyquist frequency it would alias into the band)."""
        if self.operating.speed_kmh is None and self.drivetrain is None:
            raise_at([(("drivetrain",), "field required")])
        problems: list[tuple[tuple[str | int, ...], str]] = []
        sim, op, exc = self.simulation, self.operating, self.engine_excitation
        steps = (sim.warmup + sim.duration) * sim.fs
        if steps > MAX_STEPS_PER_CASE:
            problems.append(
                (
                    ("simulation", "duration"),
                    f"(warmup + duration) * fs = {steps:.3g} time steps, more than "
                    f"{MAX_STEPS_PER_CASE:.3g}: shorten the run or lower fs",
                )
            )
        f_engine = exc.order * op.rpm / 60.0
        if exc.enabled and f_engine >= sim.fs / 2:
            problems.append(
                (
                    ("simulation", "fs"),
                    f"the engine's order-{exc.order} frequency {f_engine:.4g} Hz at operating.rpm = "
                    f"{op.rpm:g} is not below fs/2 = {sim.fs / 2:g} Hz: raise fs",
                )
            )
        if self.road is not None:
            if op.speed_kmh is not None:
                v_kmh = op.speed_kmh
            else:
                assert self.drivetrain is not None and op.gear is not None  # checked above
                dtr = self.drivetrain
                v_kmh = speed_kmh(op.rpm, dtr.wheel_radius, dtr.final_drive, dtr.gears[op.gear - 1])
            if v_kmh > MAX_SPEED_KMH:
                problems.append(
                    (
                        ("operating", "gear"),
                        f"gives {v_kmh:.4g} km/h at operating.rpm = {op.rpm:g}, above {MAX_SPEED_KMH:g}",
                    )
                )
            else:
                axles = self.vehicle.axles
                length = max(v_kmh / 3.6 * (sim.duration + sim.warmup) + axles.a + axles.b + 20.0, 4.0 / ISO_BAND[0])
                samples = length / self.road.dx
                if samples > MAX_ROAD_SAMPLES:
                    problems.append(
                        (
                            ("road", "dx"),
                            f"a road of {length:.4g} m at dx = {self.road.dx:g} m is {samples:.3g} samples per "
                            f"track, more than {MAX_ROAD_SAMPLES:.3g}: raise dx or shorten the run",
                        )
                    )
        raise_at(problems)
        return self


#: The defaults :func:`validate` fills in (the declared defaults of the models).
DEFAULTS: dict[str, dict[str, Any]] = {
    "simulation": defaults_of(Simulation),
    "road": defaults_of(Road),
    "outputs": defaults_of(Outputs),
}


def validate(sc: Any) -> dict:
    """Check a single-case scenario (``cases`` already expanded); return it with defaults
    filled in.  Raises :class:`ScenarioError` listing every problem.

    A ``mounts`` string is replaced by the mount set it names.  ``mount_sets`` are not
    checked here (a set's mounts are, once ``mounts`` names it): the cases of a scenario
    would report a bad set once each."""
    if not isinstance(sc, dict):
        raise ScenarioError(["(root): must be an object"])
    sc = copy.deepcopy(sc)
    mounts, sets = sc.get("mounts"), sc.get("mount_sets")
    if isinstance(mounts, str) and isinstance(sets, dict) and mounts in sets:
        sc["mounts"] = copy.deepcopy(sets[mounts])
    try:
        FullVehicleScenario.model_validate({k: v for k, v in sc.items() if k != "mount_sets"})
    except ValidationError as exc:
        raise ScenarioError(error_lines(exc, tags=MOUNT_KINDS)) from None
    for section in ("simulation", "outputs"):
        sc[section] = {**copy.deepcopy(DEFAULTS[section]), **(sc.get(section) or {})}
    if sc.get("road") is not None:
        sc["road"] = {**copy.deepcopy(DEFAULTS["road"]), **sc["road"]}
    return sc


def _set_path(obj, dotted: str, value, where: str):  # noqa: ANN001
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


def expand_cases(sc: Any) -> list[dict]:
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
        # null as absent, as the Case model (and the published schema) has it
        c["name"] = case["name"] if case.get("name") is not None else f"{base.get('name', 'case')}#{i}"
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
