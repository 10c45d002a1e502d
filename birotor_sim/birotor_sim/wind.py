"""Wind gusts for the simulator: a seeded sum of sinusoids with a first-order spectrum.

Each odom axis gets N_COMPONENTS sinusoids a sin(omega t + phi). The angular frequencies are
drawn from the normalised one-sided spectrum of a first-order (Dryden-like, exponentially
correlated) gust of correlation time T, S(omega) ~ 1 / (1 + (omega T)^2), cut at
MAX_FREQUENCY_HZ: omega = tan(pi u / 2) / T with u uniform on (0, u_max). The phases are
uniform and every amplitude is std sqrt(2 / N_COMPONENTS), so each axis has the requested RMS
(the random-frequency spectral representation of a stationary Gaussian process). The table is
drawn from its own stream of the run's seed, so the gusts do not shift the sensor noise.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np

from birotor_sim.dynamics import N_GUST_COLUMNS

N_COMPONENTS = 16
MAX_FREQUENCY_HZ = 10.0
_STREAM = 0x57494E44  # 'WIND': the gusts' seed-sequence stream, apart from the sensor noise


def gust_table(std_mps: Sequence[float], time_constant_s: float, seed: int,
               n_components: int = N_COMPONENTS) -> np.ndarray:
    """
    Rows (axis, amplitude m/s, angular frequency rad/s, phase rad) of the gusts, shape
    (3 n, N_GUST_COLUMNS) (no rows for an axis with std 0).

    std_mps: RMS gust speed per odom axis; time_constant_s: correlation time T > 0.
    """
    if not time_constant_s > 0.0:
        raise ValueError(f'gust time constant must be > 0 s, got {time_constant_s!r}')
    rng = np.random.default_rng([int(seed), _STREAM])
    u_max = 2.0 / math.pi * math.atan(2.0 * math.pi * MAX_FREQUENCY_HZ * time_constant_s)
    rows = []
    for axis, std in enumerate(std_mps):
        u = rng.uniform(0.0, u_max, n_components)
        phase = rng.uniform(0.0, 2.0 * math.pi, n_components)
        if std <= 0.0:
            continue
        omega = np.tan(0.5 * math.pi * u) / time_constant_s
        amplitude = std * math.sqrt(2.0 / n_components)
        rows += [(axis, amplitude, w, p) for w, p in zip(omega, phase, strict=True)]
    return np.array(rows, dtype=float).reshape(-1, N_GUST_COLUMNS)
