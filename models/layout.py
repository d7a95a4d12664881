"""Flat parameter layout of a system: every scalar of the system file has a dotted path.

A design variable or an uncertain parameter is a column of a (N, P) parameter matrix.
``ParameterLayout.assemble`` turns such a matrix into a batched :class:`SystemBatch` in one
vectorised pass, so designs × samples never loop in Python.

Paths use names for list items: ``mounts.LHM.k0[2]``, ``mounts.LTR.k0``,
``powertrain.inertia[0][1]`` (one path for both symmetric entries),
``suspension.FL.k[2]``, ``points.LHSF.position[0]``, ``load_cases.idle.torque``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

import numpy as np

from .batch import CURVE_FORMS, CURVE_PARAMS, BatchNames, SystemBatch
from .effects import apply_effects
from .mount_specs import LOCAL_AXES, RodMount
from .system import SystemSpec

_VEC = ("[0]", "[1]", "[2]")
# Slots of a fitted curve's parameters in its fixed-length vector (see models.batch).
_CURVE_SLOTS = {"b1": 0, "b2": 1, "s1": 2, "s2": 3, "d1": 4, "d2": 10, "d3": 16, "d4": 22}
_SYM = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


_SEPARATORS = ".[]"
_TRAILING_INDEX = re.compile(r"\[\d+\]$")


def glob_match(pattern: str, path: str) -> bool:
    """True if the glob ``pattern`` names ``path``: ``*`` matches one path segment (no ``.``,
    ``[`` or ``]``), ``**`` any run of them, ``?`` one segment character, brackets are
    literal, and trailing indices of the path (``k0[2]``) may be left out.

    Notes
    -----
    Matched by dynamic programming over (pattern position, path position), so the cost is
    O(len(pattern) · len(path)) whatever the pattern: a regular expression of nested wildcards
    backtracks exponentially on a miss (nine ``**`` took seconds on one name).
    """
    tokens: list[str] = []
    i = 0
    while i < len(pattern):
        if pattern.startswith("**", i):
            j = i
            while j < len(pattern) and pattern[j] == "*":
                j += 1
            tokens.append("**")  # a run of three or more stars is still any run
            i = j
        else:
            tokens.append(pattern[i])
            i += 1
    candidates = [path]
    while _TRAILING_INDEX.search(candidates[-1]):
        candidates.append(_TRAILING_INDEX.sub("", candidates[-1]))
    return any(_match_tokens(tokens, c) for c in candidates)


def _match_tokens(tokens: list[str], text: str) -> bool:
    n = len(text)
    # reach[j]: the tokens so far can consume exactly text[:j]
    reach = [True] + [False] * n
    for tok in tokens:
        new = [False] * (n + 1)
        if tok == "**":
            seen = False
            for j in range(n + 1):
                seen = seen or reach[j]
                new[j] = seen
        elif tok == "*":
            for j in range(n + 1):
                new[j] = reach[j] or (j > 0 and new[j - 1] and text[j - 1] not in _SEPARATORS)
        elif tok == "?":
            for j in range(1, n + 1):
                new[j] = reach[j - 1] and text[j - 1] not in _SEPARATORS
        else:
            for j in range(1, n + 1):
                new[j] = reach[j - 1] and text[j - 1] == tok
        reach = new
        if not any(reach):
            return False
    return reach[n]


@dataclass
class ParameterLayout:
    """Paths and nominal values of every scalar parameter of one system file."""

    spec: SystemSpec
    paths: list[str] = field(default_factory=list)
    nominal: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _index: dict[str, int] = field(default_factory=dict)
    _groups: dict[str, np.ndarray] = field(default_factory=dict)
    curves: list[tuple[int, int, str, int, np.ndarray]] = field(default_factory=list)  # fitted mount curves

    @classmethod
    def from_spec(cls, spec: SystemSpec) -> "ParameterLayout":
        layout = cls(spec)
        values: list[float] = []

        def add(path: str, value: float) -> int:
            layout._index[path] = len(values)
            layout.paths.append(path)
            values.append(float(value))
            return len(values) - 1

        def vec(prefix: str, v) -> list[int]:
            return [add(prefix + s, x) for s, x in zip(_VEC, v)]

        def inertia(prefix: str, j) -> list[list[int]]:
            idx = {ij: add(f"{prefix}[{ij[0]}][{ij[1]}]", j[ij[0]][ij[1]]) for ij in _SYM}
            return [[idx[(min(a, b), max(a, b))] for b in range(3)] for a in range(3)]

        g = layout._groups
        pt, ch, en = spec.powertrain, spec.chassis, spec.engine
        g["pt_mass"] = np.array(add("powertrain.mass", pt.mass))
        g["pt_cg"] = np.array(vec("powertrain.cg", pt.cg))
        g["pt_inertia"] = np.array(inertia("powertrain.inertia", pt.inertia))
        g["crank_axis"] = np.array(vec("powertrain.crank_axis", pt.crank_axis))
        g["ch_mass"] = np.array(add("chassis.mass", ch.mass))
        g["ch_cg"] = np.array(vec("chassis.cg", ch.cg))
        g["ch_inertia"] = np.array(inertia("chassis.inertia", ch.inertia))

        m_keys = ["position", "axis_u", "axis_w", "k0", "lmax", "fmax", "n"]
        mg: dict[str, list] = {k: [] for k in m_keys + ["beta", "loss"]}
        for mount in spec.mounts:
            p = f"mounts.{mount.name}."
            mg["position"].append(vec(p + "position", mount.position))
            if isinstance(mount, RodMount):
                mg["axis_u"].append(vec(p + "axis", mount.axis))
                mg["axis_w"].append([-1, -1, -1])
                for key in ("k0", "lmax", "fmax", "n"):
                    mg[key].append([add(p + key, getattr(mount, key)), -1, -1])
            else:
                mg["axis_u"].append(vec(p + "axes.u", mount.axes.u))
                mg["axis_w"].append(vec(p + "axes.w", mount.axes.w))
                for key in ("k0", "lmax", "fmax"):
                    mg[key].append(vec(p + key, getattr(mount, key)))
                n = mount.n
                if isinstance(n, (int, float)):
                    mg["n"].append([add(p + "n", n)] * 3)
                else:
                    mg["n"].append(vec(p + "n", n))
            mg["beta"].append(add(p + "beta", mount.beta))
            mg["loss"].append(add(p + "loss_angle_deg", mount.loss_angle_deg))
            for i, fit in enumerate(getattr(mount, "fits", [])):
                axis = LOCAL_AXES.index(fit.axis)
                for part in ("stiffness", "damping"):
                    curve = getattr(fit, part)
                    cols = np.full(CURVE_PARAMS, -1, dtype=int)
                    for key, slot in _CURVE_SLOTS.items():
                        value = getattr(curve, key)
                        if isinstance(value, list):
                            cols[slot : slot + len(value)] = [
                                add(f"{p}fits[{i}].{part}.{key}[{u}]", x) for u, x in enumerate(value)
                            ]
                        elif value is not None:
                            cols[slot] = add(f"{p}fits[{i}].{part}.{key}", value)
                    layout.curves.append((len(mg["beta"]) - 1, axis, part, CURVE_FORMS.index(curve.form) + 1, cols))
        for key, rows in mg.items():
            g["mount_" + key] = np.array(rows, dtype=int)

        g["susp_pos"] = np.array(
            [vec(f"suspension.{c.name}.position", c.position) for c in spec.suspension], dtype=int
        ).reshape(-1, 3)
        g["susp_k"] = np.array([vec(f"suspension.{c.name}.k", c.k) for c in spec.suspension], dtype=int).reshape(-1, 3)
        g["susp_c"] = np.array([vec(f"suspension.{c.name}.c", c.c) for c in spec.suspension], dtype=int).reshape(-1, 3)

        for key in (
            "reciprocating_mass",
            "crank_radius",
            "rod_ratio",
            "gas_torque_order2",
            "gas_torque_phase_deg",
            "idle_rpm",
            "idle_mean_torque",
        ):
            g["engine_" + key] = np.array(add("engine." + key, getattr(en, key)))
        g["engine_centre"] = np.array(vec("engine.centre", en.centre))
        g["engine_cylinder_axis"] = np.array(vec("engine.cylinder_axis", en.cylinder_axis))

        g["point_pos"] = np.array(
            [vec(f"points.{p.name}.position", p.position) for p in spec.points], dtype=int
        ).reshape(-1, 3)
        g["lc_torque"] = np.array([add(f"load_cases.{c.name}.torque", c.torque) for c in spec.load_cases], dtype=int)
        g["lc_accel"] = np.array(
            [vec(f"load_cases.{c.name}.accel_g", c.accel_g) for c in spec.load_cases], dtype=int
        ).reshape(-1, 3)
        for i, effect in enumerate(spec.effects):
            for key, value in effect:
                path = f"effects[{i}].{key}"
                if isinstance(value, float):
                    g[f"effect{i}.{key}"] = np.array(add(path, value))
                elif isinstance(value, tuple):
                    g[f"effect{i}.{key}"] = np.array(vec(path, value))
                elif isinstance(value, dict):  # body-mode participation by name
                    for name, v in value.items():
                        g[f"effect{i}.{key}.{name}"] = np.array(vec(f"{path}.{name}", v))
        layout.nominal = np.array(values)
        return layout

    # -- lookup -----------------------------------------------------------------------
    def index(self, path: str) -> int:
        """Column of a scalar path; KeyError with nearby valid paths if unknown."""
        try:
            return self._index[path]
        except KeyError:
            raise KeyError(f"unknown path {path!r}; valid paths near it: {', '.join(self.near(path))}") from None

    def near(self, path: str, count: int = 6) -> list[str]:
        """Valid paths that share the longest prefix with ``path`` (for error messages)."""
        import difflib

        close = difflib.get_close_matches(path, self.paths, n=count, cutoff=0.0)
        return close

    def match(self, pattern: str) -> list[int]:
        """Columns whose path matches a glob (``*`` = one segment, a trailing index optional)."""
        return [i for i, p in enumerate(self.paths) if glob_match(pattern, p)]

    def matrix(self, n: int) -> np.ndarray:
        """``n`` copies of the nominal parameters: (n, P)."""
        return np.repeat(self.nominal[None, :], n, axis=0)

    # -- assembly ---------------------------------------------------------------------
    def assemble(self, values: np.ndarray) -> SystemBatch:
        """Build a batched system from a parameter matrix.

        values: (N, P) in the order of ``self.paths`` -> SystemBatch with leading axis N.
        """
        v = np.asarray(values, dtype=float)
        if v.ndim != 2 or v.shape[1] != len(self.paths):
            raise ValueError(f"parameter matrix must be (N, {len(self.paths)}), got {v.shape}")
        g = self._groups
        padded = np.concatenate([v, np.zeros((v.shape[0], 1))], axis=1)  # column -1 reads 0

        def take(key: str) -> np.ndarray:
            return padded[:, g[key]]

        is_rod = np.array([isinstance(m, RodMount) for m in self.spec.mounts])
        k0, lmax, fmax, n_exp = take("mount_k0"), take("mount_lmax"), take("mount_fmax"), take("mount_n")
        # Rods are stiff only along their axis: zero law on the two transverse local axes.
        lmax[:, is_rod, 1:] = 1.0
        n_exp[:, is_rod, 1:] = 1.0
        batch = SystemBatch.build(
            pt_mass=take("pt_mass"),
            pt_cg=take("pt_cg"),
            pt_inertia=take("pt_inertia"),
            crank_axis=take("crank_axis"),
            ch_mass=take("ch_mass"),
            ch_cg=take("ch_cg"),
            ch_inertia=take("ch_inertia"),
            mount_pos=take("mount_position"),
            mount_u=take("mount_axis_u"),
            mount_w=take("mount_axis_w"),
            is_rod=is_rod,
            k0=k0,
            lmax=lmax,
            fmax=fmax,
            n_exp=n_exp,
            beta=take("mount_beta"),
            loss_angle_deg=take("mount_loss"),
            susp_pos=take("susp_pos"),
            susp_k=take("susp_k"),
            susp_c=take("susp_c"),
            rec_mass=take("engine_reciprocating_mass"),
            crank_radius=take("engine_crank_radius"),
            rod_ratio=take("engine_rod_ratio"),
            engine_centre=take("engine_centre"),
            cylinder_axis=take("engine_cylinder_axis"),
            gas_torque=take("engine_gas_torque_order2"),
            gas_phase_deg=take("engine_gas_torque_phase_deg"),
            idle_rpm=take("engine_idle_rpm"),
            idle_torque=take("engine_idle_mean_torque"),
            point_pos=take("point_pos"),
            point_on_chassis=np.array([p.body == "chassis" for p in self.spec.points], dtype=bool),
            lc_torque=take("lc_torque"),
            lc_accel_g=take("lc_accel"),
            names=BatchNames.from_spec(self.spec),
        )
        if self.curves:
            batch = self._with_curves(batch, padded)
        if not self.spec.effects:
            return batch
        return apply_effects(batch, self.spec.effects, lambda key: take(key) if key in g else None)

    def _with_curves(self, batch: SystemBatch, padded: np.ndarray) -> SystemBatch:
        """Fitted-mount curves (kind 'fitted') into the per-axis curve arrays of the batch."""
        forms = {"stiffness": batch.curve_form_k.copy(), "damping": batch.curve_form_c.copy()}
        params = {"stiffness": batch.curve_k.copy(), "damping": batch.curve_c.copy()}
        freq_axes = batch.freq_axes.copy()
        for j, axis, part, form, cols in self.curves:
            forms[part][j, axis] = form
            params[part][:, j, axis] = padded[:, cols]
            freq_axes[j, axis] = True
        return replace(
            batch,
            curve_form_k=forms["stiffness"],
            curve_form_c=forms["damping"],
            curve_k=params["stiffness"],
            curve_c=params["damping"],
            freq_axes=freq_axes,
        )


def batch_from_spec(spec: SystemSpec) -> SystemBatch:
    """The nominal system as a batch of one."""
    layout = ParameterLayout.from_spec(spec)
    return layout.assemble(layout.matrix(1))
