"""10-DOF full-vehicle ride model with engine on rubber or hydraulic mounts (seeds 001, 002).

Degrees of freedom (order of ``q``), ISO 8855 axes (x forward, y left, z up), SI units::

    0 z_e     engine bounce (m)            3 z_b     body bounce (m)
    1 th_e    engine pitch (rad, about y)  4 th_b    body pitch (rad, about y)
    2 ph_e    engine roll (rad, about x)   5 ph_b    body roll (rad, about x)
    6..9      unsprung masses FL, FR, RL, RR (m)
    10..      one fluid mass per hydraulic mount (m), in mount order

A point at (x, y) from a body's CG moves vertically by ``z + y*roll - x*pitch`` (small
rotations, pitch positive nose-down).  The model is linear about static equilibrium:
``M q'' + C q' + K q = B_u u`` with inputs ``u = [q_road (4), dq_road (4), F_z, M_x, M_y]``
(road under each wheel in m and m/s; engine vertical force N, roll moment N m, pitch
moment N m, all acting on the engine).

It is integrated exactly for inputs linear between samples (first-order-hold
discretisation by the matrix exponential of the augmented system), so the result does not
depend on an ODE tolerance, and a 20 s run at 1 kHz takes a fraction of a second.

Engine excitation of an in-line four (seed 001 eqs. 14-16, seed 002 eqs. 7-9), crank speed
``w = 2 pi rpm/60``::

    F_z = 4 m_p r lam w^2 cos(2 w t),   M_y = F_z l_r,
    M_x = M_e(rpm) (1 + 1.3 sin(2 w t)),  M_e = c2 rpm^2 + c1 rpm + c0   (N m)

The harmonic order is ``engine_excitation.order`` (default 2, the secondary force of an
in-line four).  Seed 001 also writes the same terms as ``cos(2 pi f t)`` with
``f = n_e/60``, i.e. order 1; ``order: 1`` reproduces that reading.

Speed from engine speed and gear (seed 001 eq. 17): ``v = 0.377 r_w rpm / (i_0 i_g)`` km/h.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from . import iso2631, road
from .full_vehicle_scenario import expand_cases, speed_kmh
from .mounts import choose_hydraulic_mode

N_BASE = 10
DOF_NAMES = ["z_e", "pitch_e", "roll_e", "z_b", "pitch_b", "roll_b", "z_FL", "z_FR", "z_RL", "z_RR"]
INPUT_NAMES = ["q_FL", "q_FR", "q_RL", "q_RR", "dq_FL", "dq_FR", "dq_RL", "dq_RR", "F_z", "M_x", "M_y"]


@dataclass
class LinearModel:
    """Second-order model ``M q'' + C q' + K q = Bu u``; shapes (n, n) and (n, 11)."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Bu: np.ndarray
    dof_names: list

    def state_space(self):
        """``(A, B)`` of ``x = [q, q']``: shapes (2n, 2n), (2n, 11)."""
        n = self.M.shape[0]
        minv = np.linalg.inv(self.M)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -minv @ self.K
        a[n:, n:] = -minv @ self.C
        b = np.zeros((2 * n, self.Bu.shape[1]))
        b[n:] = minv @ self.Bu
        return a, b


def mean_torque(rpm: float, coeffs) -> float:
    """Mean engine torque M_e (N m) from the quadratic ``[c2, c1, c0]`` in rpm (seed 001:
    -6.8e-6 rpm^2 + 0.059 rpm + 112.5)."""
    c2, c1, c0 = coeffs
    return c2 * rpm * rpm + c1 * rpm + c0


def engine_loads(t: np.ndarray, rpm: float, exc: dict) -> np.ndarray:
    """Engine inputs ``[F_z, M_x, M_y]`` (N, N m, N m), shape (3, nt), at times ``t`` (s)."""
    w = 2 * math.pi * rpm / 60.0
    k = exc.get("order", 2)
    fz = 4 * exc["reciprocating_mass"] * exc["crank_radius"] * exc["rod_ratio"] * w * w * np.cos(k * w * t)
    me = mean_torque(rpm, exc["torque_coefficients"])
    mx = me * (1 + exc["roll_fluctuation"] * np.sin(k * w * t))
    my = fz * exc["pitch_arm"]
    return np.vstack([fz, mx, my])


def _row(n, dof_z, dof_pitch, dof_roll, x, y):
    r = np.zeros(n)
    r[dof_z] = 1.0
    r[dof_pitch] = -x
    r[dof_roll] = y
    return r


def build_model(sc: dict, hydraulic_mode: str) -> LinearModel:
    """Assemble M, C, K, Bu from a validated scenario (see :mod:`models.ride.full_vehicle_scenario`).

    ``hydraulic_mode`` is ``"inertia_track"`` or ``"decoupler"`` (resolved already).
    """
    veh, mounts = sc["vehicle"], sc["mounts"]
    n_h = sum(1 for m in mounts if m["kind"] == "hydraulic")
    n = N_BASE + n_h
    mass = np.zeros(n)
    body, eng, ax = veh["body"], veh["engine"], veh["axles"]
    mass[:6] = [
        eng["mass"],
        eng["pitch_inertia"],
        eng["roll_inertia"],
        body["mass"],
        body["pitch_inertia"],
        body["roll_inertia"],
    ]
    mass[6:10] = veh["unsprung_mass"]
    kmat = np.zeros((n, n))
    cmat = np.zeros((n, n))
    bu = np.zeros((n, len(INPUT_NAMES)))

    def spring(r, k, c):
        kmat[:] += k * np.outer(r, r)
        cmat[:] += c * np.outer(r, r)

    wheels = [
        (ax["a"], ax["front_half_track"]),
        (ax["a"], -ax["front_half_track"]),
        (-ax["b"], ax["rear_half_track"]),
        (-ax["b"], -ax["rear_half_track"]),
    ]
    for i, (xw, yw) in enumerate(wheels):
        r = _row(n, 3, 4, 5, xw, yw)
        r[6 + i] -= 1.0
        spring(r, veh["suspension"]["k"][i], veh["suspension"]["c"][i])
        ru = np.zeros(n)
        ru[6 + i] = 1.0
        kt, ct = veh["tyre"]["k"][i], veh["tyre"]["c"][i]
        spring(ru, kt, ct)
        bu[6 + i, i] = kt
        bu[6 + i, 4 + i] = ct
    xc, yc = eng["cg"]
    ih = N_BASE
    for m in mounts:
        xe, ye = m["position"]
        re = _row(n, 0, 1, 2, xe, ye)
        rb = _row(n, 3, 4, 5, xc + xe, yc + ye)
        if m["kind"] == "rubber":
            spring(re - rb, m["k"], m["c"] + m.get("c_added", 0.0))
            continue
        spring(re - rb, m["k_r"], m["c_r"])
        path = m["inertia_track"] if hydraulic_mode == "inertia_track" else m["decoupler"]
        rh = np.zeros(n)
        rh[ih] = 1.0
        spring(re - rh, m["k_h1"], 0.0)
        spring(rh - rb, m["k_h2"], path["c"])
        mass[ih] = path["m"]
        ih += 1
    bu[0, 8] = 1.0  # F_z on engine bounce
    bu[2, 9] = 1.0  # M_x on engine roll
    bu[1, 10] = 1.0  # M_y on engine pitch
    names = DOF_NAMES + [f"z_h_{m['name']}" for m in mounts if m["kind"] == "hydraulic"]
    return LinearModel(np.diag(mass), cmat, kmat, bu, names)


def discretise_foh(a: np.ndarray, b: np.ndarray, dt: float):
    """Exact discretisation for inputs linear between samples.

    Returns ``(Phi, G0, G1)`` with ``x[k+1] = Phi x[k] + G0 u[k] + G1 (u[k+1] - u[k])``.
    """
    ns, nu = b.shape
    big = np.zeros((ns + 2 * nu, ns + 2 * nu))
    big[:ns, :ns] = a * dt
    big[:ns, ns : ns + nu] = b * dt
    big[ns : ns + nu, ns + nu :] = np.eye(nu)
    e = expm(big)
    return e[:ns, :ns], e[:ns, ns : ns + nu], e[:ns, ns + nu :]


def engine_phasors(rpm: float, exc: dict) -> tuple[float, np.ndarray, np.ndarray]:
    """Split :func:`engine_loads` into its mean and its harmonic (order ``k``, default 2) part.

    Returns ``(omega_k, mean, phasor)``: ``omega_k = k w`` (rad/s), ``mean`` shape (3,) and
    complex ``phasor`` shape (3,) of ``[F_z, M_x, M_y]`` with load = mean + Re(phasor e^{i omega2 t}).
    """
    w = 2 * math.pi * rpm / 60.0
    amp = 4 * exc["reciprocating_mass"] * exc["crank_radius"] * exc["rod_ratio"] * w * w
    me = mean_torque(rpm, exc["torque_coefficients"])
    mean = np.array([0.0, me, 0.0])
    phasor = np.array([amp, -1j * exc["roll_fluctuation"] * me, amp * exc["pitch_arm"]])
    return exc.get("order", 2) * w, mean, phasor


def simulate(model: LinearModel, u: np.ndarray, dt: float, harmonic=None) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``M q'' + C q' + K q = Bu u`` sampled every ``dt`` s.

    ``u``: inputs, shape (11, nt).  The start is the static equilibrium of ``u[:, 0]`` minus
    the harmonic part, plus the periodic steady state of ``harmonic = (omega, phasor)``
    (``phasor``: complex input amplitudes at the first sample, shape (11,): the harmonic
    part of ``u`` is ``Re(phasor e^{i omega (t - t[0])})``), so that a periodic engine load
    starts without a free transient.  Returns ``(x, xdot)``, shape (2n, nt) each: states
    ``[q, q']`` and their derivatives (so accelerations are ``xdot[n:]``).
    """
    a, b = model.state_space()
    phi, g0, g1 = discretise_foh(a, b, dt)
    n = model.M.shape[0]
    ns, nt = a.shape[0], u.shape[1]
    x = np.empty((ns, nt))
    u0 = u[:, 0].copy()
    x[n:, 0] = 0.0
    if harmonic is not None:
        om, ph = harmonic
        u0 = u0 - ph.real
        qh = np.linalg.solve(model.K - om * om * model.M + 1j * om * model.C, model.Bu @ ph)
        x[n:, 0] = (1j * om * qh).real
    x[:n, 0] = np.linalg.solve(model.K, model.Bu @ u0)
    if harmonic is not None:
        x[:n, 0] += qh.real
    drive = g0 @ u[:, :-1] + g1 @ np.diff(u, axis=1)
    xk = x[:, 0].copy()
    for k in range(nt - 1):
        xk = phi @ xk + drive[:, k]
        x[:, k + 1] = xk
    return x, a @ x + b @ u


def modal_frequencies(model: LinearModel) -> np.ndarray:
    """Undamped natural frequencies (Hz), ascending, of ``eig(K, M)``."""
    from scipy.linalg import eigh

    w2 = eigh(model.K, model.M, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0, None)) / (2 * math.pi)


def run_case(sc: dict) -> dict:
    """Run one validated scenario case (no ``cases`` list); see :func:`run_scenario`."""
    t_start = time.perf_counter()
    sim, op, exc = sc["simulation"], sc["operating"], sc["engine_excitation"]
    fs, dur = float(sim["fs"]), float(sim["duration"])
    dt = 1.0 / fs
    warm = float(sim["warmup"])
    i_w = int(round(warm * fs))
    t = (np.arange(int(round(dur * fs)) + 1 + i_w) - i_w) * dt  # starts at -warmup
    rpm = float(op["rpm"])
    if op.get("speed_kmh") is not None:
        v_kmh = float(op["speed_kmh"])
    else:
        dtr = sc["drivetrain"]
        v_kmh = speed_kmh(rpm, dtr["wheel_radius"], dtr["final_drive"], dtr["gears"][op["gear"] - 1])
    v = v_kmh / 3.6
    f2 = exc.get("order", 2) * rpm / 60.0
    mode = choose_hydraulic_mode(sim["hydraulic_mode"], f2, sim["switch_hz"])
    model = build_model(sc, mode)
    u = np.zeros((len(INPUT_NAMES), t.size))
    ax = sc["vehicle"]["axles"]
    rd = sc.get("road")
    if rd is not None and v > 0:
        wheel_x = np.array([ax["a"], ax["a"], -ax["b"], -ax["b"]])
        rng = np.random.default_rng(rd["seed"])
        length = max(v * (dur + warm) + ax["a"] + ax["b"] + 20.0, 4.0 / road.ISO_BAND[0])
        kw = dict(n_tracks=2, coherence=rd["coherence"])
        if rd["method"] == "white_noise":
            kw["n_cut"] = rd["n_cut"]
        else:
            kw["band"] = tuple(rd["band"])
        gd0 = rd["gd0"] if rd.get("gd0") is not None else road.class_gd0(rd["class"])
        xg, zg = road.generate(rd["method"], length, rd["dx"], gd0, rng, **kw)
        q, qd = road.wheel_inputs(xg, zg, t, v, wheel_x, np.array([0, 1, 0, 1]), s0=ax["b"] + 10.0 + v * warm)
        u[0:4], u[4:8] = q, qd
    harmonic = None
    if exc.get("enabled", True):
        u[8:11] = engine_loads(t, rpm, exc)
        om, _, ph = engine_phasors(rpm, exc)
        # phasor referred to the first sample time t[0] = -warmup
        harmonic = (om, np.concatenate([np.zeros(8), ph * np.exp(1j * om * t[0])]))
    x, xdot = simulate(model, u, dt, harmonic)
    n = model.M.shape[0]
    acc = xdot[n:]
    # weight the whole record (warm-up included) so the filters have settled, then drop
    # the warm-up: weighted_rms discards warmup + discard seconds
    body = {"z": acc[3], "pitch": acc[4], "roll": acc[5]}
    disc = float(sim["discard"]) + warm
    out = {
        "name": sc.get("name", ""),
        "rpm": rpm,
        "speed_kmh": v_kmh,
        "engine_order2_hz": f2,
        "hydraulic_mode": mode if any(m["kind"] == "hydraulic" for m in sc["mounts"]) else None,
        "mean_torque_Nm": mean_torque(rpm, exc["torque_coefficients"]),
        "natural_frequencies_hz": modal_frequencies(model)[:12].round(3).tolist(),
        "rms": {
            "awb": float(iso2631.weighted_rms("Wk", body["z"], fs, disc)),
            "awphi": float(iso2631.weighted_rms("We", body["pitch"], fs, disc)),
            "awteta": float(iso2631.weighted_rms("We", body["roll"], fs, disc)),
            "ab": float(iso2631.rms(body["z"][int(disc * fs) :])),
            "aphi": float(iso2631.rms(body["pitch"][int(disc * fs) :])),
            "ateta": float(iso2631.rms(body["roll"][int(disc * fs) :])),
        },
        "units": {"awb": "m/s^2", "awphi": "rad/s^2", "awteta": "rad/s^2"},
        "weightings": {"awb": "Wk", "awphi": "We", "awteta": "We"},
    }
    outs = sc.get("outputs", {})
    i0 = int(round(disc * fs))
    if outs.get("psd", False):
        f, p = iso2631.psd_welch(
            np.vstack([body["z"], body["pitch"], body["roll"]])[:, i0:], fs, nperseg=min(t.size - i0, int(4 * fs))
        )
        m = f <= outs.get("psd_fmax_hz", 100.0)
        out["psd"] = {"f_hz": f[m].tolist(), "z": p[0, m].tolist(), "pitch": p[1, m].tolist(), "roll": p[2, m].tolist()}
    if outs.get("time_histories", False):
        step = max(1, int(outs.get("decimate", 1)))
        sl = slice(None, None, step)
        sl = slice(i_w, None, step)
        out["time"] = {
            "t": t[sl].tolist(),
            "body_z_acc": body["z"][sl].tolist(),
            "body_pitch_acc": body["pitch"][sl].tolist(),
            "body_roll_acc": body["roll"][sl].tolist(),
            "engine_z": x[0, sl].tolist(),
            "road_FL": u[0, sl].tolist(),
        }
    out["elapsed_s"] = time.perf_counter() - t_start
    return out


def run_scenario(scenario: dict, progress=None) -> dict:  # noqa: ANN001 - progress: (str) -> None
    """Validate and run a ``"mountopt.ride/1"`` scenario (see :mod:`models.ride.full_vehicle_scenario`);
    ``progress(message)``, if given, hears of each case before it runs.

    Returns ``{"format": "mountopt.ride-result/1", "name", "cases": [case result, ...]}``;
    a scenario without ``cases`` gives one case.  Each case result has ``rms`` (``awb``
    Wk-weighted body vertical acceleration, m/s^2; ``awphi`` and ``awteta`` We-weighted
    body pitch and roll accelerations, rad/s^2; and unweighted ``ab``, ``aphi``, ``ateta``),
    the speed, the resolved hydraulic mode, natural frequencies, and optionally ``psd`` and
    ``time`` histories.  Raises :class:`models.ride.fields.ScenarioError` (a ValueError)
    listing every ``"path: reason"``.
    """
    return run_cases(expand_cases(scenario), scenario.get("name", ""), progress)


def run_cases(cases: list[dict], name: str, progress=None) -> dict:  # noqa: ANN001
    """:func:`run_scenario` of the cases :func:`models.ride.full_vehicle_scenario.expand_cases` has
    returned; ``name`` is the scenario's."""
    results = []
    for i, case in enumerate(cases):
        if progress is not None:
            progress(f"case {i + 1}/{len(cases)}: {case.get('name', '')}")
        results.append(run_case(case))
    return {"format": "mountopt.ride-result/1", "name": name, "cases": results}


def frequency_response(model: LinearModel, f_hz) -> np.ndarray:
    """Complex receptance ``Q/U = (K - w^2 M + i w C)^-1 Bu`` at ``f_hz`` (Hz, shape (nf,)).

    Returns shape (nf, n_dof, 11): DOF displacement per unit input (m or rad per m, m/s, N,
    N m); multiply by ``-w^2`` for accelerations.
    """
    f = np.atleast_1d(np.asarray(f_hz, float))
    out = np.empty((f.size, model.M.shape[0], model.Bu.shape[1]), complex)
    for i, fi in enumerate(f):
        w = 2 * math.pi * fi
        out[i] = np.linalg.solve(model.K - w * w * model.M + 1j * w * model.C, model.Bu)
    return out
