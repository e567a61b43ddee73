"""The paper's procedure in plain numpy: what an analyst would write instead of sins.

Readings level (per-position mean readings in, calibration and attitude out), the paper's
equations as printed (method.md §4): the two-vector alignment (eq. 1), series 1 gyro calibration
with ``H_i = [E3 | -Ω cos φ Ĉ_i(:,3)]`` (eqs. 5, 7, 8), series 2 accelerometer calibration with
``H_i = [E3 | -g Ĉ_i(:,1) | g Ĉ_i(:,3) | diag(g Ĉ_i(:,2))]`` (eqs. 11, 13, 14), both solved with
``numpy.linalg.pinv`` (in units of the expected size of each unknown), and the final two-vector alignment on the corrected readings of the last
position. Parameters in the null space of H (the accelerometer on the turn axis of series 2)
are reported as ``None`` and not used for the correction, as the Rust ``Paper`` model does.

It is the baseline of ``benches/compare.py`` and is checked against the Rust ``Paper`` model on
the same readings by ``tests/test_numpy_baseline.py``.
"""

from __future__ import annotations

import numpy as np

EARTH_RATE_RAD_S = 7.292115e-5


def two_vector(f_s: np.ndarray, w_s: np.ndarray) -> np.ndarray:
    """Eq. (1): C (x_s = C x_n, ONHE -> sensor) from specific force and Earth rate."""
    h = f_s / np.linalg.norm(f_s)
    w = w_s / np.linalg.norm(w_s)
    e = np.cross(w, h)
    e /= np.linalg.norm(e)
    n = np.cross(h, e)
    return np.column_stack((n, h, e))


def turn_matrix(axis: int, delta: float) -> np.ndarray:
    """ΔC of eqs. (5) and (11): a passive turn by δ about platform axis 0 (OX) or 2 (OZ)."""
    c, s = np.cos(delta), np.sin(delta)
    if axis == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


#: The units the unknowns are solved in: the paper's error bounds (method.md §5) and 1 mrad of
#: initial attitude error. H has columns of very different sizes (1, g, Ω cos φ ≈ 4e-5); in
#: these units its singular values compare like with like.
GYRO_UNIT_RAD_S = 0.01 * np.pi / 180 / 3600
ACCEL_UNIT_M_S2 = 2e-4 * 9.80665
SCALE_UNIT = 1e-5
ATTITUDE_UNIT_RAD = 1e-3


def _pinv_solve(h: np.ndarray, y: np.ndarray, units: np.ndarray, null_tol: float = 0.1):
    """x = D (H D)⁺ y (eqs. 8, 14 in the units D) and which parameters H determines (the
    share of e_i in the null space of H D is at most ``null_tol``)."""
    hd = h * units
    # rcond well above rounding: the exact degeneracies of eq. (13) (Δa₁, Δϑ₀ and d₁₁ enter
    # only the constant X rows) sit at 1e-17 relative and must not be inverted.
    x = units * (np.linalg.pinv(hd, rcond=1e-8) @ y)
    _, s, vt = np.linalg.svd(hd)
    rank = int(np.sum(s > 1e-8 * s[0]))
    share = np.linalg.norm(vt[rank:], axis=0)
    return x, share <= null_tol


def calibrate(readings, latitude_rad: float, gravity_m_s2: float, delta_rad: float,
              n_turns: int, earth_rate_rad_s: float = EARTH_RATE_RAD_S) -> dict:
    """The paper's procedure on per-position readings.

    Args:
        readings: dict ``{(series, index): (rate_rad_s (3,), specific_force_m_s2 (3,))}``,
            series 1 and 2, index 0..n_turns.
    Returns:
        dict with ``gyro_bias_rad_s``, ``accel_bias_m_s2``, ``accel_scale`` (lists of 3, None
        where unobservable), ``psi0``, ``dcm_onhe`` (the final attitude, ONHE -> sensor).
    """
    g = gravity_m_s2
    w_n = earth_rate_rad_s * np.array([np.cos(latitude_rad), np.sin(latitude_rad), 0.0])
    g_n = np.array([0.0, g, 0.0])
    omega_cos = earth_rate_rad_s * np.cos(latitude_rad)
    m = 3 * (n_turns + 1)

    # Series 1: eqs. (5), (7), (8).
    w0, f0 = readings[(1, 0)]
    c = two_vector(f0, w0)
    dc = turn_matrix(2, delta_rad)
    h = np.zeros((m, 4))
    y = np.zeros(m)
    for i in range(n_turns + 1):
        w_i, _ = readings[(1, i)]
        h[3 * i:3 * i + 3, :3] = np.eye(3)
        h[3 * i:3 * i + 3, 3] = -omega_cos * c[:, 2]
        y[3 * i:3 * i + 3] = w_i - c @ w_n
        c = dc @ c
    x1, obs1 = _pinv_solve(h, y, np.array([GYRO_UNIT_RAD_S] * 3 + [ATTITUDE_UNIT_RAD]))

    # Series 2: eqs. (11), (13), (14).
    w0, f0 = readings[(2, 0)]
    c = two_vector(f0, w0)
    dc = turn_matrix(0, delta_rad)
    h = np.zeros((m, 8))
    y = np.zeros(m)
    for i in range(n_turns + 1):
        _, f_i = readings[(2, i)]
        r = slice(3 * i, 3 * i + 3)
        h[r, :3] = np.eye(3)
        h[r, 3] = -g * c[:, 0]
        h[r, 4] = g * c[:, 2]
        h[r, 5:] = np.diag(g * c[:, 1])
        y[r] = f_i - c @ g_n
        c = dc @ c
    x2, obs2 = _pinv_solve(
        h, y, np.array([ACCEL_UNIT_M_S2] * 3 + [ATTITUDE_UNIT_RAD] * 2 + [SCALE_UNIT] * 3)
    )

    def est(x, ok):
        return [float(v) if o else None for v, o in zip(x, ok)]

    gyro = est(x1[:3], obs1[:3])
    bias = est(x2[:3], obs2[:3])
    scale = est(x2[5:], obs2[5:])
    # Final alignment: the last position of series 2, corrected readings.
    w_l, f_l = readings[(2, n_turns)]
    corr = lambda v: 0.0 if v is None else v  # noqa: E731
    w_c = w_l - np.array([corr(v) for v in gyro])
    f_c = (f_l - np.array([corr(v) for v in bias])) / (1.0 + np.array([corr(v) for v in scale]))
    return {
        "gyro_bias_rad_s": gyro,
        "accel_bias_m_s2": bias,
        "accel_scale": scale,
        "psi0": float(x1[3]),
        "dcm_onhe": two_vector(f_c, w_c),
    }


# --- A Monte Carlo trial generator in numpy (the analyst's simulator at the readings level) ---

#: Sensor axes in ONHE at the start of series 1 (OX west, OZ up) and series 2 (OX north, OZ up).
C_START = {
    1: np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
    2: np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


def simulate_readings(rng: np.random.Generator, latitude_rad: float, gravity_m_s2: float,
                      delta_rad: float, n_turns: int, gyro_bias_rad_s: float,
                      accel_bias_m_s2: float, accel_scale: float, turn_error_rad: float):
    """Exact mean readings of one trial: sensor errors uniform within their bounds, every turn
    off by a uniform error within ``turn_error_rad``."""
    w_n = EARTH_RATE_RAD_S * np.array([np.cos(latitude_rad), np.sin(latitude_rad), 0.0])
    g_n = np.array([0.0, gravity_m_s2, 0.0])
    bg = rng.uniform(-gyro_bias_rad_s, gyro_bias_rad_s, 3)
    ba = rng.uniform(-accel_bias_m_s2, accel_bias_m_s2, 3)
    d = rng.uniform(-accel_scale, accel_scale, 3)
    out = {}
    for series, axis in ((1, 2), (2, 0)):
        c = C_START[series]
        for i in range(n_turns + 1):
            out[(series, i)] = (c @ w_n + bg, (1.0 + d) * (c @ g_n) + ba)
            c = turn_matrix(axis, delta_rad + rng.uniform(-turn_error_rad, turn_error_rad)) @ c
    return out


def monte_carlo(trials: int, seed: int = 2018, latitude_rad: float = np.radians(60.0),
                gravity_m_s2: float = 9.819176953070151, delta_rad: float = np.pi / 8,
                n_turns: int = 4) -> float:
    """Runs ``trials`` trials (generation + procedure); returns the RMS azimuth-row error proxy
    (so that the work is used)."""
    rng = np.random.default_rng(seed)
    acc = 0.0
    for _ in range(trials):
        r = simulate_readings(rng, latitude_rad, gravity_m_s2, delta_rad, n_turns,
                              0.01 * np.pi / 180 / 3600, 2e-4 * 9.80665, 1e-5, 1e-4)
        acc += calibrate(r, latitude_rad, gravity_m_s2, delta_rad, n_turns)["dcm_onhe"][0, 2]
    return acc
