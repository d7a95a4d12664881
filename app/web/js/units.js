// Units as NVH engineers read them. Inside the API everything is SI (m, N/m, J, Hz);
// the viewer shows mm, N/mm, mJ, Hz and dB re 1 m/s². This file is the viewer's one
// vocabulary: every table header, tooltip, axis title, chart label and export header takes
// its display name (`label`; `title` with the unit; `short` where room is tight), its unit
// and its factor from SI (`scale`) from here, and the SI export its stored unit (`siUnit`).

// label: the display name; short and shortUnit: the short display name and unit where a
// label has little room (parallel coordinates, the scatter matrix, a phone's panels);
// si: the stored unit where the display unit is scaled from it. The code names
// ("tra_index", "point_accel_db[LHSF.z]") are the API's and the stored CSV's, never a label.
const METRICS = {
  tra_index: { label: "TRA decoupling index", short: "TRA index", unit: "–", scale: 1 },
  chassis_ke_rms: { label: "Chassis kinetic energy (RMS over sweep)", short: "chassis KE", unit: "mJ", si: "J", scale: 1e3 },
  point_accel_db: { label: "Acceleration", short: "accel", unit: "dB re 1 m/s²", shortUnit: "dB", scale: 1 },
  bounce_hz: { label: "Bounce frequency", short: "bounce", unit: "Hz", scale: 1 },
  max_mount_deflection: { label: "Max mount deflection", short: "max deflection", unit: "mm", si: "m", scale: 1e3 },
  max_rotation_deg: { label: "Max powertrain rotation", short: "max rotation", unit: "°", scale: 1 },
};

const STATS = { mean: "MEAN", std: "STDV" };

// "point_accel_db[LHSF.z].mean" -> {metric, arg, stat}
export function parseObjective(name) {
  const m = /^([a-z_0-9]+)(?:\[([^\]]*)\])?(?:\.([a-z]+))?(.*)$/i.exec(name) || [];
  return { metric: m[1] || name, arg: m[2] || "", stat: m[3] || "", rest: m[4] || "" };
}

// An objective's names: label ("Acceleration LHSF_Z MEAN"), title (the label with its unit,
// "TRA decoupling index MEAN [–]") and short ("LHSF_Z accel MEAN [dB]", "TRA index MEAN").
// A metric units.js does not know keeps its code name: add it to METRICS.
export function objectiveInfo(name) {
  const { metric, arg, stat, rest } = parseObjective(name);
  const base = METRICS[metric] || { label: metric, unit: "", scale: 1 };
  const where = arg ? ` ${arg.replace(".", " ").toUpperCase().replace(/ ([XYZ])$/, "_$1")}` : "";
  const statLabel = STATS[stat] || stat;
  const unit = base.shortUnit || base.unit;
  const label = `${base.label}${where}${statLabel ? " " + statLabel : ""}${rest}`;
  return {
    name,
    metric,
    stat,
    scale: base.scale,
    unit: base.unit,
    siUnit: base.si ?? base.unit,
    label,
    title: base.unit ? `${label} [${base.unit}]` : label,
    short: `${where.trim()}${where ? " " : ""}${base.short || base.label}${statLabel ? " " + statLabel : ""}${rest}`
      + (unit && unit !== "–" ? ` [${unit}]` : ""),
  };
}

export function withUnit(info) {
  return info.unit && info.unit !== "–" ? `${info.label} [${info.unit}]` : info.label;
}

// Design variables: "mounts.LHM.k0[2]" -> k0 in N/mm along w, etc.
const VARS = {
  position: { unit: "mm", si: "m", scale: 1e3, axes: ["x", "y", "z"] },
  k0: { unit: "N/mm", si: "N/m", scale: 1e-3, axes: ["u", "v", "w"] },
  lmax: { unit: "mm", si: "m", scale: 1e3, axes: ["u", "v", "w"] },
  fmax: { unit: "N", scale: 1, axes: ["u", "v", "w"] },
  beta: { unit: "–", scale: 1, axes: ["u", "v", "w"] },
  loss_angle_deg: { unit: "°", scale: 1, axes: ["u", "v", "w"] },
  mass: { unit: "kg", scale: 1, axes: [] },
};

export function variableInfo(path) {
  const m = /^mounts\.([^.]+)\.([a-z_0-9]+)(?:\[(\d+)\])?$/i.exec(path);
  if (!m) return { name: path, label: path, title: path, short: path, unit: "", siUnit: "", scale: 1 };
  const [, mount, field, index] = m;
  const v = VARS[field] || { unit: "", scale: 1, axes: [] };
  const axis = index !== undefined ? v.axes[Number(index)] ?? index : "";
  const label = `${mount} ${field}${axis ? " " + axis : ""}`;
  const title = v.unit ? `${label} [${v.unit}]` : label;  // "LHM k0 u [N/mm]": short already
  return { name: path, label, title, short: title, unit: v.unit, siUnit: v.si ?? v.unit, scale: v.scale };
}

export function fmt(value, digits = 3) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  if (!Number.isFinite(value)) return String(value);
  const a = Math.abs(value);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return value.toExponential(digits - 1);
  return significant(Math.max(digits, Math.ceil(Math.log10(a + 1e-300)) + 1)).format(value);
}

// One Intl.NumberFormat per precision: building one per call (as toLocaleString does) cost
// about 50 µs, most of the time of a Pareto table of a few hundred designs.
const formats = new Map();
function significant(digits) {
  if (!formats.has(digits)) formats.set(digits, new Intl.NumberFormat("en-GB", { maximumSignificantDigits: digits, useGrouping: false }));
  return formats.get(digits);
}

export function fixed(value, decimals = 2) {
  if (value === null || value === undefined || !Number.isFinite(value)) return "–";
  return value.toFixed(decimals);
}

export const mm = (m) => m * 1e3;
export const db = (amplitude) => 20 * Math.log10(Math.max(Math.abs(amplitude), 1e-30));

// Model-gap parameters (report.json, SI: solver/gap/candidates.py PARAMETER_UNITS) as the
// viewer shows them: a name in words, a display unit and the factor from SI to it. A vector
// component "cg_offset[2]" is the entry's label with its axis ("CG offset z"); a body mode's
// "participation.LHM[2]" names its place ("mode shape at LHM z"). The derived main
// quantities (resonance_hz, stiffening_ratio, min_stiffness, inertia_ratio) are here too.
export const GAP_PARAMETERS = {
  exponent: { label: "stiffening exponent", unit: "–", scale: 1 },
  strength: { label: "high- to low-frequency stiffness ratio", unit: "×", scale: 1 },
  order: { label: "fractional order", unit: "–", scale: 1 },
  scale: { label: "stiffness factor", unit: "×", scale: 1 },
  damping_ratio: { label: "damping ratio", unit: "%", scale: 100 },
  mass_scale: { label: "mass factor", unit: "×", scale: 1 },
  inertia_scale: { label: "inertia factor", unit: "×", scale: 1 },
  second_moment_scales: { label: "principal moment factor", unit: "×", scale: 1, axes: ["1", "2", "3"] },
  gas_torque_scale: { label: "gas torque factor", unit: "×", scale: 1 },
  extra_force_ratio: { label: "extra force, share of the modelled one", unit: "%", scale: 100 },
  reference_hz: { label: "reference frequency", unit: "Hz", scale: 1 },
  relaxation_hz: { label: "relaxation frequency", unit: "Hz", scale: 1 },
  frequency_hz: { label: "frequency", unit: "Hz", scale: 1 },
  loss_angle_delta_deg: { label: "loss angle change", unit: "°", scale: 1 },
  loss_angle_deg: { label: "loss angle", unit: "°", scale: 1 },
  chamber_loss_angle_deg: { label: "chamber loss angle", unit: "°", scale: 1 },
  gas_phase_delta_deg: { label: "gas torque phase change", unit: "°", scale: 1 },
  stiffness: { label: "bracket stiffness", unit: "N/mm", scale: 1e-3, axes: ["u", "v", "w"] },
  chamber_stiffness: { label: "chamber stiffness", unit: "N/mm", scale: 1e-3 },
  lower_chamber_stiffness: { label: "lower chamber stiffness", unit: "N/mm", scale: 1e-3 },
  k: { label: "stiffness", unit: "N/mm", scale: 1e-3 },
  fluid_mass: { label: "fluid mass (effective)", unit: "kg", scale: 1 },
  mass: { label: "mass", unit: "kg", scale: 1 },
  track_damping: { label: "inertia track damping", unit: "N·s/m", scale: 1 },
  participation: { label: "mode shape", unit: "mm", scale: 1e3 },
  cg_offset: { label: "CG offset", unit: "mm", scale: 1e3 },
  position: { label: "position", unit: "mm", scale: 1e3 },
  principal_axes_rotation_deg: { label: "principal axes rotation", unit: "°", scale: 1, axes: ["1", "2", "3"] },
  resonance_hz: { label: "fluid resonance", unit: "Hz", scale: 1 },
  stiffening_ratio: { label: "stiffness rise over the band", unit: "×", scale: 1 },
  min_stiffness: { label: "smallest bracket stiffness", unit: "N/mm", scale: 1e-3 },
  inertia_ratio: { label: "moment of inertia factor", unit: "×", scale: 1 },
};

// The model-gap overlays' quantities (GET /api/gap/{id}/overlays, SI) as the charts name them.
export const GAP_OVERLAY = {
  acceleration: { label: "acceleration", unit: "m/s²", scale: 1 },
  mount_force: { label: "mount force", unit: "N", scale: 1 },
  phase_deg: { label: "phase", unit: "°", scale: 1 },
  rpm: { label: "engine speed", unit: "rpm", scale: 1 },
  frequency_hz: { label: "frequency", unit: "Hz", scale: 1 },
};

// "cg_offset[2]" -> {label: "CG offset z", unit: "mm", scale: 1e3}; an unknown name keeps
// its own name and SI unit (scale 1).
export function gapParameterInfo(name, siUnit = "") {
  const m = /^([a-z_]+)(?:\.([^[\]]+))?(?:\[(\d+)\])?$/i.exec(name) || [];
  const base = GAP_PARAMETERS[m[1]];
  if (!base) return { label: name, unit: siUnit, scale: 1 };
  const axis = m[3] !== undefined ? (base.axes || ["x", "y", "z"])[Number(m[3])] ?? m[3] : "";
  const label = base.label + (m[2] ? ` at ${m[2]}` : "") + (axis ? ` ${axis}` : "");
  return { label, unit: base.unit, scale: base.scale };
}

// A fitted value in display units: 0 where it is zero to the precision its 1σ allows (below a
// thousandth of it) or below 1e-12 of the unit; never "7.2e-19 °".
export function gapValue(value, std, scale = 1, digits = 4) {
  if (value === null || value === undefined || !Number.isFinite(value)) return fmt(value, digits);
  const v = value * scale;
  if (Math.abs(v) < 1e-12 || (Number.isFinite(std) && Math.abs(value) < 1e-3 * Math.abs(std))) return "0";
  return fmt(v, digits);
}
