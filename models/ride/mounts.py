"""Vertical engine-mount elements for the 10-DOF ride model (seeds 001 and 002).

Each element joins an engine point (vertical displacement ``z_e``) and a body point
(``z_b``).  Forces are positive in compression-free tension sense used by the seeds:
``F = k (z_e - z_b) + c (dz_e - dz_b)`` acts downward on the engine and upward on the body.

* **Rubber** (seed 001 eq. 8, seed 002 eq. 4/5): ``k``, ``c`` (N/m, N s/m); seed 002's added
  hydraulic damping ``c_h`` is simply added to ``c``.
* **Hydraulic** (seed 001 eqs. 4-7, its Figure 3): rubber path ``k_r``, ``c_r`` in parallel
  with a fluid path: upper-chamber stiffness ``k_h1`` from the engine point to an effective
  fluid mass ``m`` (one extra DOF ``z_h``), and lower-chamber stiffness ``k_h2`` with
  damping ``c_h`` from the fluid mass to the body point::

      F_engine = k_r (z_e - z_b) + c_r (dz_e - dz_b) + k_h1 (z_e - z_h)
      F_body   = k_r (z_e - z_b) + c_r (dz_e - dz_b) + k_h2 (z_h - z_b) + c_h (dz_h - dz_b)
      m ddz_h  = k_h1 (z_e - z_h) - k_h2 (z_h - z_b) - c_h (dz_h - dz_b)

  **Low/high-frequency switch.** Seed 001 uses two linear models of the same structure: at
  low excitation frequencies the decoupler rests on its cage and the fluid flows through
  the inertia track (``m = m_i = A_p^2 I_i``, ``c_h = c_hi = A_p^2 R_i``); at high
  frequencies the decoupler is free and the fluid passes it (``m = m_d = A_p^2 I_d``,
  ``c_h = c_hd = A_p^2 R_d``).  A real decoupler switches with amplitude (it closes when
  its travel exceeds the gap); the seed switches with frequency.  Here the choice is made
  once per run (so the model stays linear): ``mode="inertia_track"``, ``"decoupler"``, or
  ``"auto"``, which picks the inertia track when the engine's order-2 frequency is below
  ``switch_hz`` (default 50 Hz: seed 001 credits the inertia track for 1-50 Hz,
  n_e < 1500 rpm) and the decoupler otherwise.
"""

from __future__ import annotations

import numpy as np


def hydraulic_dynamic_stiffness(f_hz, k_r, c_r, k_h1, k_h2, c_h, m) -> np.ndarray:
    """Complex dynamic stiffness F_body / (z_e - z_b) (N/m) of a hydraulic mount with the body
    point fixed, at frequencies ``f_hz`` (Hz, array).  Closed form of the element above:
    ``k_r + i w c_r + k_h1 (k_h2 + i w c_h) / (k_h1 + k_h2 + i w c_h - w^2 m)``.
    """
    w = 2 * np.pi * np.asarray(f_hz, float)
    z2 = k_h2 + 1j * w * c_h
    return k_r + 1j * w * c_r + k_h1 * z2 / (k_h1 + z2 - w * w * m)


def choose_hydraulic_mode(mode: str, engine_order2_hz: float, switch_hz: float) -> str:
    """Resolve ``"auto"`` to ``"inertia_track"`` or ``"decoupler"`` (see module docstring)."""
    if mode == "auto":
        return "inertia_track" if engine_order2_hz < switch_hz else "decoupler"
    if mode not in ("inertia_track", "decoupler"):
        raise ValueError(f"unknown hydraulic mode {mode!r}")
    return mode
