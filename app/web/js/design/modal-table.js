// The on-ground modal table: frequency, dominant DOF and the kinetic-energy distribution
// over the six powertrain coordinates as a heat-map (per cent). The bounce mode is in bold.
// Entries may be slightly negative (models/modal.py, docs/physics.md 4): a note under the
// table says why whenever one is.
import { el } from "../dom.js";

// Why a share can be negative. The share of coordinate k in mode r is φ_kr (M φ_r)_k / φ_rᵀ M φ_r
// of the real (undamped) mode shape φ_r: with a coupled M the off-diagonal terms add cross
// terms M_kl φ_kr φ_lr, split between the two coordinates, and where those two move against
// each other the cross term is negative and can outweigh the coordinate's own M_kk φ_kr².
export const NEGATIVE_SHARE_NOTE = "A negative share is no error: each share is the coordinate's displacement times its "
  + "inertia force in the mode, φ_k (Mφ)_k / φᵀMφ, and the powertrain's mass matrix couples the coordinates (the products "
  + "of inertia; with a CG offset also translation with rotation). Its cross terms are split between two coordinates and are "
  + "negative where they move against each other, which can outweigh a small own term. The shares of a mode still sum to "
  + "100 %; the modes are undamped (real), so no phase is involved.";

const DOF_TITLES = { x: "fore-aft", y: "lateral", z: "bounce", rx: "roll", ry: "pitch", rz: "yaw" };

function heat(fraction) {
  const a = Math.max(0, Math.min(1, fraction));
  return `rgba(192,57,43,${(0.85 * a).toFixed(3)})`;
}

export function modalTable(evaluation) {
  const m = evaluation.modes;
  const head = el("tr", {}, el("th", { scope: "col" }, "Mode"), el("th", { scope: "col" }, "Frequency", el("span", { class: "unit" }, "Hz")),
    el("th", { scope: "col", class: "text" }, "Dominant"),
    ...m.dofs.map((d) => el("th", { scope: "col", title: DOF_TITLES[d] || d }, d, el("span", { class: "unit" }, DOF_TITLES[d] || "KE %"))));
  const rows = m.frequencies_hz.map((f, r) => el("tr", { class: r === m.bounce_mode ? "bounce" : "", dataset: { mode: String(r) } },
    el("td", {}, String(r + 1)),
    el("td", { class: "freq", dataset: { value: String(f) } }, f.toFixed(2)),
    el("td", { class: "text" }, m.dominant_dof[r] + (r === m.bounce_mode ? " (bounce)" : "")),
    ...m.energy_fraction[r].map((e) => el("td", { class: e < 0 ? "heat negative" : "heat", style: `background:${heat(e)};color:${e > 0.6 ? "#fff" : "inherit"}`,
      title: `${(100 * e).toFixed(2)} % of the kinetic energy${e < 0 ? " (negative: see the note under the table)" : ""}` }, (100 * e).toFixed(1)))));
  const table = el("table", { class: "data modal-table", "aria-label": "modal table with kinetic-energy distribution" },
    el("thead", {}, head), el("tbody", {}, rows));
  const lowest = Math.min(...m.energy_fraction.flat());
  if (!(lowest < 0)) return table;
  const note = el("p", { class: "hint modal-negative" }, `Negative shares (down to ${(100 * lowest).toFixed(1)} %): ${NEGATIVE_SHARE_NOTE}`);
  const box = document.createDocumentFragment();
  box.append(table, note);
  return box;
}
