"""The candidate effects: every library effect type × plausible targets, with bounded
parameters and sensible starts (docs/system-file.md ``effects[]``; models/effect_specs.py docstrings).

Each candidate is an ``effects[]`` entry template plus the parameters the fit varies (their
layout keys inside the entry, bounds, log or linear scale) and one or more start vectors.
A *group* (type + target: a mount, a group of mounts, or none) is one physical explanation;
the variants of a group are listed simplest first. The families, their parameters, bounds,
targets and physical reasons are tabulated in docs/model-gap.md ("Effect families").
"""

from __future__ import annotations

import copy
import itertools
import re
from dataclasses import dataclass, field

import numpy as np

from models.layout import batch_from_spec
from models.statics import idle_point
from models.mount_specs import AXES_OF, LOCAL_AXES, RodMount, RubberMount
from models.system import SystemSpec

from .deformation import measured_chassis_locations

_INDEX = re.compile(r"^(.*)\[(\d)\]$")


#: Units of the library's fitted parameters (effects[] fields, models/effect_specs.py).
PARAMETER_UNITS = {
    "exponent": "",
    "strength": "",
    "order": "",
    "scale": "",
    "damping_ratio": "",
    "mass_scale": "",
    "inertia_scale": "",
    "second_moment_scales": "",
    "gas_torque_scale": "",
    "extra_force_ratio": "",
    "reference_hz": "Hz",
    "relaxation_hz": "Hz",
    "frequency_hz": "Hz",
    "loss_angle_delta_deg": "°",
    "loss_angle_deg": "°",
    "chamber_loss_angle_deg": "°",
    "gas_phase_delta_deg": "°",
    "stiffness": "N/m",
    "chamber_stiffness": "N/m",
    "lower_chamber_stiffness": "N/m",
    "k": "N/m",
    "fluid_mass": "kg",
    "mass": "kg",
    "track_damping": "N·s/m",
    "participation": "m",
    "cg_offset": "m",
    "position": "m",
    "principal_axes_rotation_deg": "°",
}


#: A stiffness scale's starts: as modelled, and a supplier's compound far softer or harder.
#: From 1.0 alone a screen of two steps does not reach a scale of 1.8: the resonances move
#: past the measured orders, and the misfit is not convex in the scale that far.
SCALE_STARTS = np.array([[1.0], [0.6], [1.7]])


@dataclass
class Param:
    name: str
    keys: list[str]
    lower: float
    upper: float
    log: bool = False

    @property
    def unit(self) -> str:
        """The SI unit of the value ("" for a ratio): by the name, before any index."""
        return PARAMETER_UNITS[self.name.split(".")[0].split("[")[0]]

    def to_internal(self, v):
        return np.log(v) if self.log else np.asarray(v, dtype=float)

    def to_physical(self, t):
        return np.exp(t) if self.log else t


@dataclass
class Candidate:
    type: str
    label: str
    effect: dict
    params: list[Param]
    starts: np.ndarray  # (S, p) physical values
    main: str
    mount: str | None = None
    axis: str | None = None
    variant: str | None = None
    mounts: list[str] | None = None  # a group of mounts sharing one compound
    context: dict = field(default_factory=dict)  # what a derived main quantity needs (band, nominal inertia)
    # the best screened starts refined; a candidate whose starts lie in separate basins (a
    # hydromount's column resonance, below, in or above the band) refines them all
    refine_starts: int = 2
    group: str = field(init=False)

    def __post_init__(self):
        # candidates of one group are the same physical explanation (type and target)
        self.group = self.type + (f" {self.target}" if self.target else "")

    @property
    def target(self) -> str | None:
        """The mount, or the group's members joined by '+' ("LHM+RHM"), or None."""
        return self.mount if self.mount else ("+".join(self.mounts) if self.mounts else None)

    @property
    def p(self) -> int:
        return len(self.params)

    def bounds_internal(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([float(q.to_internal(q.lower)) for q in self.params])
        hi = np.array([float(q.to_internal(q.upper)) for q in self.params])
        return lo, hi

    def starts_internal(self) -> np.ndarray:
        lo, hi = self.bounds_internal()
        t = np.array([[float(q.to_internal(v)) for q, v in zip(self.params, row)] for row in self.starts])
        return np.clip(t, lo, hi)

    def physical(self, theta: np.ndarray) -> dict[str, float]:
        return {q.name: float(q.to_physical(t)) for q, t in zip(self.params, theta)}

    def effect_with(self, values: dict[str, float]) -> dict:
        """The effects[] entry with the fitted values filled in."""
        out = copy.deepcopy(self.effect)
        for q in self.params:
            for key in q.keys:
                _set(out, key, values[q.name])
        return out

    def main_value(self, theta: np.ndarray, cov: np.ndarray | None) -> tuple[str, float, float]:
        """(name, value, 1-sigma) of the main parameter (derived for hydraulic mounts)."""
        names = [q.name for q in self.params]
        if self.main == "resonance_hz":  # sqrt((k_c + k_2)/m)/2π; k_c and m log, k_2 linear
            im, ik, i2 = (names.index(n) for n in ("fluid_mass", "chamber_stiffness", "lower_chamber_stiffness"))
            kc, k2 = float(np.exp(theta[ik])), float(theta[i2])
            f = float(np.sqrt((kc + k2) / np.exp(theta[im])) / (2 * np.pi))
            s = 0.0
            if cov is not None:
                g = np.zeros(len(theta))  # d ln f / dθ
                g[ik], g[im], g[i2] = 0.5 * kc / (kc + k2), -0.5, 0.5 / (kc + k2)
                s = f * float(np.sqrt(max(g @ cov @ g, 0.0)))
            return "resonance_hz", f, s
        if self.main in DERIVED_MAINS:
            return self.main, *self._derived(theta, cov)
        if self.main in names:
            i = names.index(self.main)
        else:  # a vector parameter: its component largest in magnitude
            comps = [k for k, n in enumerate(names) if n.startswith(self.main + "[")]
            i = max(comps, key=lambda k: abs(float(self.params[k].to_physical(theta[k]))))
        q = self.params[i]
        v = float(q.to_physical(theta[i]))
        s = float(np.sqrt(max(cov[i, i], 0.0))) if cov is not None else 0.0
        return q.name, v, (v * s if q.log else s)

    def _derived(self, theta: np.ndarray, cov: np.ndarray | None) -> tuple[float, float]:
        """A derived main quantity and its 1-σ by the delta method (central differences in
        the internal coordinates)."""
        rule = DERIVED_MAINS[self.main]
        value = lambda t: float(rule(self.physical(t), self.context))
        v = value(theta)
        if cov is None:
            return v, 0.0
        g = np.zeros(len(theta))
        for i in range(len(theta)):
            h = 1e-6 * max(1.0, abs(float(theta[i])))
            up, down = theta.copy(), theta.copy()
            up[i] += h
            down[i] -= h
            g[i] = (value(up) - value(down)) / (2 * h)
        return v, float(np.sqrt(max(g @ cov @ g, 0.0)))


def _stiffening_ratio(values: dict[str, float], context: dict) -> float:
    """|k(f_hi)|/|k(f_lo)| over the measured band of a stiffening law."""
    f_lo, f_hi = context["band_hz"]
    if "exponent" in values:
        return float((f_hi / f_lo) ** values["exponent"])
    z = lambda f: (
        (1 + values["strength"] * (1j * f / values["relaxation_hz"]) ** values["order"])
        / (1 + (1j * f / values["relaxation_hz"]) ** values["order"])
    )
    return float(abs(z(f_hi)) / abs(z(f_lo)))


def _min_stiffness(values: dict[str, float], context: dict) -> float:
    """The bracket's smallest local-axis stiffness, N/m."""
    return min(v for k, v in values.items() if k.startswith("stiffness"))


def _inertia_ratio(values: dict[str, float], context: dict) -> float:
    """Of the ratios ``e_iᵀ J' e_i / λ_i`` along the nominal principal axes, the one farthest
    from 1 (in log)."""
    from models.effects import corrected_inertia

    inertia = np.asarray(context["inertia"], dtype=float)
    scales = np.array([[values.get(f"second_moment_scales[{i}]", 1.0) for i in range(3)]])
    turn = np.array([[values.get(f"principal_axes_rotation_deg[{i}]", 0.0) for i in range(3)]])
    corrected = corrected_inertia(inertia[None], scales, turn, np.array([values.get("inertia_scale", 1.0)]))[0]
    lam, vec = np.linalg.eigh(inertia)
    ratios = np.einsum("ji,jk,ki->i", vec, corrected, vec) / lam
    return float(ratios[np.argmax(np.abs(np.log(ratios)))])


#: Main quantities derived from a candidate's parameters: comparable across variants.
DERIVED_MAINS = {
    "stiffening_ratio": _stiffening_ratio,
    "min_stiffness": _min_stiffness,
    "inertia_ratio": _inertia_ratio,
}


def _set(effect: dict, key: str, value: float) -> None:
    parts = key.split(".")
    node = effect
    for part in parts[:-1]:
        node = node[part]
    last = parts[-1]
    m = _INDEX.match(last)
    if m:
        name, i = m.group(1), int(m.group(2))
        vec = list(node[name])
        vec[i] = value
        node[name] = vec
    else:
        node[last] = value


def mount_dynamic_stiffness(spec: SystemSpec) -> np.ndarray:
    """β·k_t per mount and local axis at the idle working point (m, 3), N/m."""
    batch = batch_from_spec(spec.model_copy(update={"effects": []}))
    tangent = idle_point(batch).tangent[0, 0]
    return batch.beta[0] * tangent


def build_candidates(spec: SystemSpec, band_hz: tuple[float, float]) -> list[Candidate]:
    """All candidates for a system (its current effects[] are the base)."""
    kd = mount_dynamic_stiffness(spec)
    f_lo, f_hi = band_hz
    f_mid = float(np.sqrt(f_lo * f_hi))
    out: list[Candidate] = []
    for j, m in enumerate(spec.mounts):
        rod = isinstance(m, RodMount)
        # a fitted axis's lab curve replaces the rubber law: these effects would do nothing there
        fitted = {f.axis for f in getattr(m, "fits", [])}
        axes = ["axial"] if rod else [a for a, on in AXES_OF.items() if not set(on) <= fitted]
        rubber_law = rod or fitted != set(LOCAL_AXES)
        if rubber_law:
            out.append(
                Candidate(
                    "frequency_stiffening",
                    f"frequency_stiffening {m.name}",
                    {"type": "frequency_stiffening", "mount": m.name, "exponent": 0.0, "reference_hz": 10.0},
                    [Param("exponent", ["exponent"], 0.0, 1.0)],
                    np.array([[0.0]]),
                    "stiffening_ratio",
                    m.name,
                    variant="power_law",
                )
            )
            out.append(
                Candidate(
                    "frequency_stiffening",
                    f"frequency_stiffening {m.name} fractional zener",
                    {
                        "type": "frequency_stiffening",
                        "mount": m.name,
                        "model": "fractional_zener",
                        "reference_hz": 10.0,
                        "strength": 1.0,
                        "relaxation_hz": 100.0,
                        "order": 1.0,
                    },
                    [
                        Param("strength", ["strength"], 1.0, 10.0, log=True),
                        Param("relaxation_hz", ["relaxation_hz"], 1.0, 1e4, log=True),
                        Param("order", ["order"], 0.05, 1.0),
                    ],
                    np.array([[1.3, f_lo, 0.5], [1.3, f_hi * 2, 0.5], [1.3, f_mid, 1.0]]),
                    "stiffening_ratio",
                    m.name,
                    variant="fractional_zener",
                )
            )
        for ax in axes:
            for static in (False, True):  # the dynamic stiffness only, or the whole force law
                out.append(
                    Candidate(
                        "mount_stiffness_scale",
                        f"mount_stiffness_scale {m.name} {ax}{' static' if static else ''}",
                        {"type": "mount_stiffness_scale", "mount": m.name, "axis": ax, "scale": 1.0, "static": static},
                        [Param("scale", ["scale"], 0.2, 5.0, log=True)],
                        SCALE_STARTS,
                        "scale",
                        m.name,
                        ax,
                        variant="force law" if static else "dynamic",
                    )
                )
        if rubber_law:
            out.append(
                Candidate(
                    "damping",
                    f"damping {m.name} loss angle",
                    {"type": "damping", "mount": m.name, "loss_angle_delta_deg": 0.0},
                    [Param("loss_angle_delta_deg", ["loss_angle_delta_deg"], -m.loss_angle_deg + 0.05, 40.0)],
                    np.array([[0.0]]),
                    "loss_angle_delta_deg",
                    m.name,
                    variant="hysteretic",
                )
            )
            out.append(
                Candidate(
                    "damping",
                    f"damping {m.name} viscous",
                    {"type": "damping", "mount": m.name, "model": "viscous", "reference_hz": f_mid},
                    [Param("reference_hz", ["reference_hz"], 1.0, 1000.0, log=True)],
                    np.array([[f_mid], [f_lo], [f_hi]]),
                    "reference_hz",
                    m.name,
                    variant="viscous",
                )
            )
        if rubber_law:
            # the model's stiffness may be right at none of the band's frequencies: a
            # stiffening law with its magnitude at the band's centre fitted too, or a
            # relaxation whose anchor is fitted
            out.append(_stiffening(m.name, None, f_mid, "power_law"))
            if not rod:
                out.append(_stiffening(m.name, None, f_mid, "fractional_zener"))
        kmax = float(np.max(kd[j, :1] if rod else kd[j]))
        for sensors, suffix in (("body", ""), ("bracket", " (sensors on the bracket)")):
            # a mass in the template switches the node terms on
            out.append(
                Candidate(
                    "bracket_compliance",
                    f"bracket_compliance {m.name}{suffix}",
                    {
                        "type": "bracket_compliance",
                        "mount": m.name,
                        "stiffness": [1e9, 1e9, 1e9],
                        "loss_angle_deg": 0.0,
                        "mass": 0.5,
                        "body_side_sensors": sensors,
                    },
                    [
                        Param(
                            "stiffness",
                            ["stiffness[0]", "stiffness[1]", "stiffness[2]"],
                            0.05 * kmax,
                            1e4 * kmax,
                            log=True,
                        ),
                        Param("loss_angle_deg", ["loss_angle_deg"], 0.0, 30.0),
                        Param("mass", ["mass"], 0.0, 10.0),
                    ],
                    np.array([[3 * kmax, 1.0, 0.5], [10 * kmax, 1.0, 0.5], [50 * kmax, 1.0, 0.5]]),
                    "min_stiffness",
                    m.name,
                    variant=f"sensors on the {sensors}",
                )
            )
        # a cast or pressed metal bracket: a series spring of negligible loss whose node
        # resonance lies far above the band, so its stiffness is all the data can fix
        out.append(
            Candidate(
                "bracket_compliance",
                f"bracket_compliance {m.name} lossless",
                {
                    "type": "bracket_compliance",
                    "mount": m.name,
                    "stiffness": [1e9, 1e9, 1e9],
                    "loss_angle_deg": 0.0,
                    "mass": 0.0,
                    "body_side_sensors": "body",
                },
                [
                    Param(
                        "stiffness", ["stiffness[0]", "stiffness[1]", "stiffness[2]"], 0.05 * kmax, 1e4 * kmax, log=True
                    )
                ],
                np.array([[3 * kmax], [10 * kmax], [50 * kmax]]),
                "min_stiffness",
                m.name,
                variant="lossless, massless",
            )
        )
        if not rod:  # a bracket is often stiffer along one axis than across it
            out.append(
                Candidate(
                    "bracket_compliance",
                    f"bracket_compliance {m.name} per axis",
                    {
                        "type": "bracket_compliance",
                        "mount": m.name,
                        "stiffness": [1e9, 1e9, 1e9],
                        "loss_angle_deg": 0.0,
                        "mass": 0.5,
                        "body_side_sensors": "body",
                    },
                    [Param(f"stiffness[{a}]", [f"stiffness[{a}]"], 0.05 * kmax, 1e4 * kmax, log=True) for a in range(3)]
                    + [Param("loss_angle_deg", ["loss_angle_deg"], 0.0, 30.0), Param("mass", ["mass"], 0.0, 10.0)],
                    np.array([[3 * kmax] * 3 + [1.0, 0.5], [10 * kmax] * 3 + [1.0, 0.5], [50 * kmax] * 3 + [1.0, 0.5]]),
                    "min_stiffness",
                    m.name,
                    variant="per axis, sensors on the body",
                )
            )
        if not rod:
            for a, ax in enumerate("uvw"):
                kc = 0.5 * kd[j, a]
                starts = []
                for fn in (15.0, 25.0, 38.0, 60.0):
                    mass = kc / (2 * np.pi * fn) ** 2
                    starts.append([mass, 2 * 0.3 * np.sqrt(kc * mass), kc, 0.01 * kd[j, a], 1.0])
                out.append(
                    Candidate(
                        "hydraulic_mount",
                        f"hydraulic_mount {m.name} {ax}",
                        {
                            "type": "hydraulic_mount",
                            "mount": m.name,
                            "axis": ax,
                            "fluid_mass": 1.0,
                            "track_damping": 1.0,
                            "chamber_stiffness": 1.0,
                            "lower_chamber_stiffness": 0.0,
                            "chamber_loss_angle_deg": 0.0,
                        },
                        [
                            Param("fluid_mass", ["fluid_mass"], 0.01, 5000.0, log=True),
                            Param("track_damping", ["track_damping"], 0.1, 1e6, log=True),
                            Param("chamber_stiffness", ["chamber_stiffness"], 1e2, 1e9, log=True),
                            Param("lower_chamber_stiffness", ["lower_chamber_stiffness"], 0.0, float(kd[j, a])),
                            Param("chamber_loss_angle_deg", ["chamber_loss_angle_deg"], 0.0, 30.0),
                        ],
                        np.array(starts),
                        "resonance_hz",
                        m.name,
                        ax,
                        refine_starts=len(starts),
                    )
                )
    out.extend(_compound_candidates(spec, f_mid))
    # body mode: x, y, z participation at every mount's chassis side, chassis point and
    # suspension corner (where the corner springs and dampers act on the mode)
    located = measured_chassis_locations(spec)
    tied = _tied_to_mounts(spec, located)
    where = [w for w in located if w not in tied]
    corners = [c.name for c in spec.suspension]
    params = [
        Param("frequency_hz", ["frequency_hz"], 8.0, 120.0, log=True),
        Param("damping_ratio", ["damping_ratio"], 0.003, 0.5, log=True),
    ]
    params += [
        Param(
            f"participation.{w}[{a}]",
            [f"participation.{x}[{a}]" for x in [w, *(t for t, m in tied.items() if m == w)]],
            -0.3,
            0.3,
        )
        for w in where
        for a in range(3)
    ]
    params += [
        Param(f"participation.{c}[{a}]", [f"participation.{c}[{a}]"], -0.3, 0.3) for c in corners for a in range(3)
    ]
    shape_start = [0.0, 0.0, 0.01] * len(where) + [0.0] * 3 * len(corners)
    # four starts in the band, one above it and one below: a mode outside the band still acts
    # in it (as residual flexibility above, as a mass below), and a second body mode is often there
    starts = [[f, 0.04] + shape_start for f in [f_lo * 0.75, *np.geomspace(f_lo * 1.05, f_hi * 0.95, 4), f_hi * 1.8]]
    out.append(
        Candidate(
            "body_mode",
            "body_mode",
            {
                "type": "body_mode",
                "frequency_hz": f_mid,
                "damping_ratio": 0.04,
                "participation": {w: [0.0, 0.0, 0.0] for w in [*located, *corners]},
            },
            params,
            np.array(starts),
            "frequency_hz",
        )
    )
    out.append(
        Candidate(
            "powertrain_inertia",
            "powertrain_inertia",
            {"type": "powertrain_inertia", "mass_scale": 1.0, "inertia_scale": 1.0, "cg_offset": [0.0, 0.0, 0.0]},
            [
                Param("mass_scale", ["mass_scale"], 0.5, 2.0, log=True),
                Param("inertia_scale", ["inertia_scale"], 0.5, 2.0, log=True),
            ]
            + [Param(f"cg_offset[{i}]", [f"cg_offset[{i}]"], -0.15, 0.15) for i in range(3)],
            np.array([[1.0, 1.0, 0.0, 0.0, 0.0]]),
            "inertia_ratio",
        )
    )
    # the tensor corrected per principal axis (its second moments scaled: always a physical body)
    out.append(
        Candidate(
            "powertrain_inertia",
            "powertrain_inertia per principal axis",
            {
                "type": "powertrain_inertia",
                "mass_scale": 1.0,
                "second_moment_scales": [1.0, 1.0, 1.0],
                "principal_axes_rotation_deg": [0.0, 0.0, 0.0],
                "cg_offset": [0.0, 0.0, 0.0],
            },
            [Param("mass_scale", ["mass_scale"], 0.5, 2.0, log=True)]
            + [
                Param(f"second_moment_scales[{i}]", [f"second_moment_scales[{i}]"], 0.3, 3.0, log=True)
                for i in range(3)
            ]
            + [
                Param(f"principal_axes_rotation_deg[{i}]", [f"principal_axes_rotation_deg[{i}]"], -15.0, 15.0)
                for i in range(3)
            ]
            + [Param(f"cg_offset[{i}]", [f"cg_offset[{i}]"], -0.15, 0.15) for i in range(3)],
            np.array([[1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]),
            "inertia_ratio",
            variant="per principal axis",
        )
    )
    out.append(
        Candidate(
            "excitation",
            "excitation gas torque",
            {"type": "excitation", "gas_torque_scale": 1.0, "gas_phase_delta_deg": 0.0},
            [
                Param("gas_torque_scale", ["gas_torque_scale"], 0.0, 5.0),
                Param("gas_phase_delta_deg", ["gas_phase_delta_deg"], -180.0, 180.0),
            ],
            np.array([[1.0, 0.0]]),
            "gas_torque_scale",
            variant="gas",
        )
    )
    out.append(
        Candidate(
            "excitation",
            "excitation extra force",
            {"type": "excitation", "extra_force_ratio": [0.0, 0.0, 0.0]},
            [Param(f"extra_force_ratio[{i}]", [f"extra_force_ratio[{i}]"], -2.0, 2.0) for i in range(3)],
            np.array([[0.0, 0.0, 0.0]]),
            "extra_force_ratio",
            variant="force",
        )
    )
    cg = np.asarray(spec.powertrain.cg)
    box = np.array([0.8, 0.8, 0.5])
    params = [Param(f"position[{i}]", [f"position[{i}]"], cg[i] - box[i], cg[i] + box[i]) for i in range(3)]
    params += [Param(f"k[{i}]", [f"k[{i}]"], 0.0, 3e6) for i in range(3)]
    params += [Param("loss_angle_deg", ["loss_angle_deg"], 0.0, 30.0)]
    starts = [
        list(cg + np.array(d) * box * 0.6) + [2e4, 2e4, 2e4, 3.0]
        for d in ((-1, 0, -0.5), (-1, 0.8, 0.3), (0.2, -1, -0.6), (0.8, 0.6, -0.6))
    ]
    out.append(
        Candidate(
            "extra_path",
            "extra_path",
            {
                "type": "extra_path",
                "name": "GAP_PATH",
                "position": list(cg),
                "k": [0.0, 0.0, 0.0],
                "loss_angle_deg": 0.0,
            },
            params,
            np.array(starts),
            "k",
        )
    )
    context = {"band_hz": (float(f_lo), float(f_hi)), "inertia": np.asarray(spec.powertrain.inertia, dtype=float)}
    for cand in out:
        cand.context = context
    return out


#: A chassis point this close to a mount's elastic centre (an accelerometer placed beside the
#: mount) moves with the mount's chassis side in a body mode: a body-in-white mode's shape does
#: not change over a few centimetres, and a free participation there would let the mode bend
#: the body between the sensor and the mount.
TIE_DISTANCE_M = 0.1


def _tied_to_mounts(spec: SystemSpec, located: dict[str, tuple[float, float, float]]) -> dict[str, str]:
    """Chassis points within TIE_DISTANCE_M of a mount: point name → mount name."""
    mounts = {m.name: np.asarray(m.position, dtype=float) for m in spec.mounts}
    out = {}
    for name, pos in located.items():
        if name in mounts:
            continue
        dist = {m: float(np.linalg.norm(np.asarray(pos) - p)) for m, p in mounts.items()}
        nearest = min(dist, key=lambda m: dist[m])
        if dist[nearest] < TIE_DISTANCE_M:
            out[name] = nearest
    return out


def _stiffening(mount: str | None, mounts: list[str] | None, f_mid: float, model: str) -> Candidate:
    """A stiffening law with its magnitude at the band's centre fitted (``scale``), on one
    mount or on a group (one compound)."""
    target = {"mount": mount} if mount is not None else {"mounts": list(mounts or [])}
    name = mount if mount is not None else "+".join(mounts or [])
    scale = Param("scale", ["scale"], 0.2, 5.0, log=True)
    if model == "power_law":
        return Candidate(
            "frequency_stiffening",
            f"frequency_stiffening {name} power law, scale fitted",
            {"type": "frequency_stiffening", **target, "exponent": 0.0, "reference_hz": f_mid, "scale": 1.0},
            [Param("exponent", ["exponent"], 0.0, 1.0), scale],
            np.array([[0.05, 1.0], [0.2, 1.0]]),
            "stiffening_ratio",
            mount,
            variant="power law, scale fitted",
            mounts=mounts,
        )
    # the relaxation's phase matters as much as its magnitude: the law holds the mount's
    # complex stiffness at an anchor frequency that is fitted
    return Candidate(
        "frequency_stiffening",
        f"frequency_stiffening {name} fractional zener, anchor fitted",
        {
            "type": "frequency_stiffening",
            **target,
            "model": "fractional_zener",
            "reference_hz": f_mid,
            "strength": 1.0,
            "relaxation_hz": 100.0,
            "order": 1.0,
            "anchor": "complex",
        },
        [
            Param("strength", ["strength"], 1.0, 10.0, log=True),
            Param("relaxation_hz", ["relaxation_hz"], 1.0, 1e4, log=True),
            Param("order", ["order"], 0.05, 1.0),
            Param("reference_hz", ["reference_hz"], 1.0, 1000.0, log=True),
        ],
        # relaxation below, in and above the band, anchors below, in and above it
        np.array(
            [
                [s, f, a, r]
                for s, f, a, r in (
                    (1.5, f_mid, 0.5, 10.0),
                    (2.0, f_mid / 3, 0.5, f_mid),
                    (2.0, f_mid * 3, 0.5, f_mid),
                    (1.3, f_mid, 1.0, f_mid),
                    (2.5, f_mid, 0.4, 60.0),
                    (1.5, 100.0, 0.6, 10.0),
                )
            ]
        ),
        "stiffening_ratio",
        mount,
        variant="fractional zener, anchor fitted",
        mounts=mounts,
    )


def compound_groups(spec: SystemSpec) -> list[list[str]]:
    """Groups of mounts that may share a compound: all rubber mounts, and with three or four,
    every pair and triple of them as well (the mounts of one supplier); and, where there are
    rods, every mount (a rod's bushings are rubber too, often of the same supplier)."""
    rubber = [m.name for m in spec.mounts if isinstance(m, RubberMount)]
    every = [m.name for m in spec.mounts]
    groups = [rubber] if len(rubber) >= 2 else []
    if 2 <= len(rubber) <= 4:
        groups += [list(g) for size in range(2, len(rubber)) for g in itertools.combinations(rubber, size)]
    if len(every) > len(rubber) and len(every) >= 2:
        groups.append(every)
    return groups


def _compound_candidates(spec: SystemSpec, f_mid: float) -> list[Candidate]:
    """Effects of one rubber compound on a group of mounts: the same stiffening law, the same
    loss-angle error or the same stiffness factor on every member."""
    out = []
    for group in compound_groups(spec):
        name = "+".join(group)
        phi = min(m.loss_angle_deg for m in spec.mounts if m.name in group)
        out.append(_stiffening(None, group, f_mid, "power_law"))
        out.append(_stiffening(None, group, f_mid, "fractional_zener"))
        out.append(
            Candidate(
                "damping",
                f"damping {name} loss angle",
                {"type": "damping", "mounts": group, "loss_angle_delta_deg": 0.0},
                [Param("loss_angle_delta_deg", ["loss_angle_delta_deg"], -phi + 0.05, 40.0)],
                np.array([[0.0]]),
                "loss_angle_delta_deg",
                variant="hysteretic",
                mounts=group,
            )
        )
        members = [m for m in spec.mounts if m.name in group]
        # one local axis of every member too (a compound's stiffness error often differs
        # between the compression and the shear directions); not on a rod, whose one axis is
        # axial, nor on an axis that a member's lab curve already describes
        axes = ["all"]
        if all(isinstance(m, RubberMount) for m in members):
            fitted = {f.axis for m in members for f in getattr(m, "fits", [])}
            axes += [a for a in LOCAL_AXES if a not in fitted]
        for axis in axes:
            for static in (False, True):
                out.append(
                    Candidate(
                        "mount_stiffness_scale",
                        f"mount_stiffness_scale {name} {axis}{' static' if static else ''}",
                        {
                            "type": "mount_stiffness_scale",
                            "mounts": group,
                            "axis": axis,
                            "scale": 1.0,
                            "static": static,
                        },
                        [Param("scale", ["scale"], 0.2, 5.0, log=True)],
                        SCALE_STARTS,
                        "scale",
                        axis=axis,
                        variant="force law" if static else "dynamic",
                        mounts=group,
                    )
                )
    return out
