"""Write the example elastomer-mount table ``ride-seed000-mount-elastomer.csv``.

``python -m models.ride.make_example_mount_csv OUT.csv`` regenerates it (deterministic).

The values are synthetic but plausible for a passenger-car rubber engine mount, in the
seed 000 test plan (MTS 831.50 elastomer tester, harmonic excitation y = A sin(w t),
1-40 Hz at +-0.01, +-0.2 and +-2.0 mm).  They follow the seed's elastomer forms
(eq. 2 power law for K, eq. 3 logarithm for C) with:

* K(w) = 120 kN/m * w^0.05 at 0.01 mm (131 kN/m at 1 Hz, 159 kN/m at 40 Hz: a dynamic
  hardening of 21 %, typical of filled natural rubber);
* amplitude softening (Payne effect) of 5 % at 0.2 mm and 15 % at 2 mm;
* C(w) = -203 ln(w) + 1274 N s/m (900 N s/m at 1 Hz falling to 150 N s/m at 40 Hz; loss
  factor w C / K from 0.04 to 0.24), the same at all amplitudes;
* 1 % multiplicative Gaussian measurement scatter, numpy seed 2631.

The seed's own eq. 3 (C about 1.1e5 N s/m) is not used: with K about 1e5 N/m it would mean
a loss factor of 5-100, not a rubber mount (see docs/seeds.md).
"""

from __future__ import annotations

import sys

import numpy as np

FREQS_HZ = [1, 2, 3, 4, 5, 6, 8, 10, 12.5, 15, 20, 25, 30, 35, 40]
AMPLITUDES_M = [1e-5, 2e-4, 2e-3]
SOFTENING = {1e-5: 1.0, 2e-4: 0.95, 2e-3: 0.85}
B1, B2 = 120e3, 0.05
S1, S2 = -203.0, 1274.0
SEED = 2631


def rows():
    rng = np.random.default_rng(SEED)
    out = []
    for a in AMPLITUDES_M:
        for f in FREQS_HZ:
            w = 2 * np.pi * f
            k = SOFTENING[a] * B1 * w**B2 * (1 + 0.01 * rng.standard_normal())
            c = (S1 * np.log(w) + S2) * (1 + 0.01 * rng.standard_normal())
            out.append((f, a, k, c))
    return out


def text() -> str:
    doc = [line.strip() for line in (__doc__ or "").strip().splitlines()]
    lines = ["# " + line if line else "#" for line in doc]
    lines.append("frequency_hz,amplitude_m,K_n_per_m,C_ns_per_m")
    lines += [f"{f:g},{a:g},{k:.1f},{c:.2f}" for f, a, k, c in rows()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "/dev/stdout"
    with open(out, "w", encoding="utf-8") as fh:
        fh.write(text())
