"""The default estimator (the ``joint`` model) vectorised over trials in numpy: the honest
baseline of ``sins_py.monte_carlo_scenario`` and ``calibrate_readings`` with the default model.

The model is the one of ``docs/method.md`` (the joint estimator) for a schedule of commanded
turns on an exact table, as ``sins_py.Scenario.paper`` runs it: one initial attitude carried
through every turn, the unknowns Φ₀ (3), b_g, b_a (3 + 3), k_a = K_a − I and k_g = K_g − I
(9 + 9) with the datasheet priors, each sensor axis's readings weighted by the exact covariance
of their interval means (white noise, floor, quantum, Gauss–Markov), Gauss–Newton from the
two-vector attitude with the same stopping rule. An analyst who knows numpy writes it this way:

* :func:`noise_covariance` — the (P, P) covariance of one axis's interval means, once per
  schedule (every trial shares it), and its Cholesky factor;
* :func:`calibrate_joint_batched` — K trials at once: the chain's attitudes (K, P, 3, 3), the
  whitened Jacobian (K, 6P, 27) and residuals, the normal matrices by stacked ``matmul``, a
  stacked ``np.linalg.solve`` for the first pass and ``np.linalg.inv`` from the second on (its
  diagonal decides the stop, as the Rust solve's does, and is the covariance at the stop);
* :func:`monte_carlo_joint_batched` — the readings-level trial: the IMU's constant errors drawn
  from the datasheet σ, the exact mean readings of the true attitudes, the noise drawn with the
  same covariance (``L z``), the estimator, the errors against the truth.

``tests/test_joint_baseline.py`` checks it against ``sins_py.calibrate_readings`` on the same
readings; ``benches/compare.py`` times it beside sins.
"""

from __future__ import annotations

import numpy as np
from numpy_baseline import EARTH_RATE_RAD_S
from numpy_batched import _turns, attitude_error, two_vector

#: Columns of the unknowns: Φ₀, b_g, b_a, k_a (row-major), k_g (row-major).
PHI, BG, BA, KA, KG, N_UNKNOWNS = 0, 3, 6, 9, 18, 27
#: A step below this share of every unknown's σ ends a trial's solve from the second pass on
#: (``STOP_STEP_SIGMA`` of ``crates/sins-core/src/procedure/joint/solve.rs``).
STOP_STEP_SIGMA = 0.25


def schedule_turns(n_turns: int, delta_rad: float, reposition_rad: float = np.pi):
    """The commanded links of the paper's two series: n turns by δ about platform axis 2, a
    reposition about axis 2, n turns by δ about axis 0. Returns (P, 3, 3) T_p with
    C_p = T_p C_0 (the passive turns multiplied up)."""
    links = [None] + [(2, delta_rad)] * n_turns + [(2, reposition_rad)] + [(0, delta_rad)] * n_turns
    out, t = [], np.eye(3)
    for link in links:
        if link is not None:
            t = _turns(link[0], np.array(link[1])) @ t
        out.append(t)
    return np.stack(out)


def _slow(tn: dict, a0, a1, b0, b1):
    """Covariance of the Gauss–Markov (and random-walk) means over [a0, a1] and [b0, b1]."""
    ta, tb = a1 - a0, b1 - b0
    c = np.zeros(np.broadcast(a0, b0).shape)
    s, tau = tn["gauss_markov_sigma"], tn["gauss_markov_tau_s"]
    if s > 0 and tau > 0:
        def k(u):
            x = np.abs(u) / tau
            return np.where(x < 1e-4, tau * tau * (x * x / 2 - x ** 3 / 6),
                            tau * tau * (x - 1 + np.exp(-x)))
        c = c + s * s * (k(a1 - b0) - k(a0 - b0) - k(a1 - b1) + k(a0 - b1))
    q = tn["random_walk"]
    if q > 0:
        def k3(u):
            return np.abs(u) ** 3 / 6
        lin = 0.5 * (tb * (a1 ** 2 - a0 ** 2) / 2 + ta * (b1 ** 2 - b0 ** 2) / 2)
        c = c + q * q * (lin - 0.5 * (k3(a1 - b0) - k3(a0 - b0) - k3(a1 - b1) + k3(a0 - b1)))
    return c / (ta * tb)


def noise_covariance(cfg: dict, t_start_s: np.ndarray, duration_s: np.ndarray) -> dict:
    """Per triad (``gyro``, ``accel``): the (P, P) covariance R of one axis's interval means
    (white density²/T, floor², LSB²/(6T²), the slow terms between all pairs; non-overlapping
    intervals) and its lower Cholesky factor ``L``."""
    t0 = t_start_s[0]
    a0 = t_start_s - t0
    a1 = a0 + duration_s
    out = {}
    for name, floor, lsb in (("gyro", cfg["gyro_floor_rad_s"], cfg["gyro_quantization_rad"]),
                             ("accel", cfg["accel_floor_m_s2"], cfg["accel_quantization_m_s"])):
        tn = cfg["noise"][name]
        r = _slow(tn, a0[:, None], a1[:, None], a0[None, :], a1[None, :])
        q = lsb / (duration_s * np.sqrt(6.0))
        r[np.diag_indices_from(r)] += tn["white_density"] ** 2 / duration_s + floor ** 2 + q * q
        out[name] = {"R": r, "L": np.linalg.cholesky(r)}
    return out


def _units_and_info(cfg: dict):
    """The unknowns' units (as the Rust solver scales them) and prior informations in those
    units (0 where the prior is flat)."""
    sc, pr = cfg["scales"], cfg["priors"]
    off = np.array([i != j for i in range(3) for j in range(3)])
    unit = np.concatenate([np.full(3, sc["attitude_rad"]), np.full(3, sc["gyro_bias_rad_s"]),
                           np.full(3, sc["accel_bias_m_s2"]),
                           np.where(off, 1e-5, sc["accel_scale"]), np.full(9, 1e-5)])
    sigma = np.concatenate([np.full(3, np.inf), np.full(3, pr["gyro_bias_rad_s"]),
                            np.full(3, pr["accel_bias_m_s2"]),
                            np.where(off, pr["accel_misalignment_rad"], pr["accel_scale"]),
                            np.where(off, pr["gyro_misalignment_rad"], pr["gyro_scale"])])
    return unit, (unit / sigma) ** 2


def _site_vectors(cfg: dict, earth_rate_rad_s: float):
    lat, g = cfg["site"]["latitude_rad"], cfg["site"]["gravity_m_s2"]
    return (earth_rate_rad_s * np.array([np.cos(lat), np.sin(lat), 0.0]),
            np.array([0.0, g, 0.0]))


def _skew(v: np.ndarray) -> np.ndarray:
    o = np.zeros(v.shape[:-1])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1),
                     np.stack([-y, x, o], -1)], -2)


def _exp_so3(phi: np.ndarray) -> np.ndarray:
    """(K, 3, 3) exp([φ×]) (Rodrigues, series for small angles)."""
    th2 = np.sum(phi * phi, axis=-1)[..., None, None]
    th = np.sqrt(th2)
    small = th2 < 1e-12
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1 - th2 / 6, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24, (1 - np.cos(safe)) / (safe * safe))
    k = _skew(phi)
    return np.eye(3) + a * k + b * (k @ k)


def calibrate_joint_batched(readings: np.ndarray, cfg: dict, t_start_s: np.ndarray,
                            duration_s: np.ndarray, turns: np.ndarray,
                            earth_rate_rad_s: float = EARTH_RATE_RAD_S, noise: dict | None = None):
    """The joint estimator on K trials: ``readings`` (K, P, 2, 3) (rate, specific force, sensor
    axes), ``cfg`` a ``ProcedureConfig.to_dict()``, the intervals' starts and durations (P,),
    ``turns`` (P, 3, 3) from :func:`schedule_turns`. Returns the estimates and σ of every
    unknown in SI (``value``, ``std``: (K, 27) in the column order of this module), the
    attitude at the last position ``dcm_last`` (K, 3, 3, ONHE → sensor) and its error
    covariance ``phi_cov`` (K, 3, 3)."""
    k, p = readings.shape[:2]
    w_n, g_n = _site_vectors(cfg, earth_rate_rad_s)
    noise = noise or noise_covariance(cfg, t_start_s, duration_s)
    # Whitening: L⁻¹ over the positions, one factor per triad (model white noise).
    linv = {t: np.linalg.inv(noise[t]["L"]) for t in ("gyro", "accel")}
    unit, info = _units_and_info(cfg)
    c0 = two_vector(readings[:, 0, 1], readings[:, 0, 0])
    bg = np.zeros((k, 3))
    ba = np.zeros((k, 3))
    ka = np.zeros((k, 3, 3))
    kg = np.zeros((k, 3, 3))
    total = np.zeros((k, N_UNKNOWNS))
    eye = np.eye(3)
    wx, gx = _skew(w_n), _skew(g_n)
    # The Rust solve's passes and stopping rules (`procedure/joint/solve.rs`): at most
    # `joint_max_passes`; from the second pass on a trial stops after a step below 10⁻⁵ of
    # every unit, or below a quarter of every unknown's σ at that pass (commanded turns, as
    # here), and keeps that pass's N⁻¹ as its covariance. The next pass runs on the trials
    # still going only (`a`), as the Rust lanes skip a stopped lane's walk. Not mirrored: the
    # Rust path's damped (Levenberg–Marquardt) re-solve of a trial whose passes run out with a
    # step of 3 σ or more (`procedure/joint/damped.rs`); the navigation grade never needs it.
    passes = max(int(cfg.get("joint_max_passes", cfg["iterations"])), 1)
    ninv = np.zeros((k, N_UNKNOWNS, N_UNKNOWNS))
    a = np.arange(k)
    factors = (linv["gyro"], linv["accel"])
    for it in range(passes):
        m = a.size
        c = turns[:, None] @ c0[a][None]                   # (P, m, 3, 3)
        cw, cg = c @ w_n, c @ g_n                          # (P, m, 3)
        kgi, kai = eye + kg[a], eye + ka[a]
        res = np.empty((2, p, m, 3))
        res[0] = readings[a, :, 0].transpose(1, 0, 2) - ((kgi @ cw[..., None])[..., 0] + bg[a])
        res[1] = readings[a, :, 1].transpose(1, 0, 2) - ((kai @ cg[..., None])[..., 0] + ba[a])
        # The Jacobian by (triad, position, trial, axis, unknown): each triad's block is one
        # contiguous (P, m·3·27) matrix, whitened by one matrix product for every trial at once.
        h = np.zeros((2, p, m, 3, N_UNKNOWNS))
        h[0, ..., BG:BG + 3] = eye * unit[BG:BG + 3]
        h[1, ..., BA:BA + 3] = eye * unit[BA:BA + 3]
        h[0, ..., PHI:PHI + 3] = -(kgi @ (c @ wx)) * unit[PHI]
        h[1, ..., PHI:PHI + 3] = -(kai @ (c @ gx)) * unit[PHI]
        for i in range(3):
            h[0, :, :, i, KG + 3 * i:KG + 3 * i + 3] = cw * unit[KG + 3 * i:KG + 3 * i + 3]
            h[1, :, :, i, KA + 3 * i:KA + 3 * i + 3] = cg * unit[KA + 3 * i:KA + 3 * i + 3]
        # Whitened over the positions (one factor for the three axes of a triad).
        hw = np.stack([f @ h[j].reshape(p, -1) for j, f in enumerate(factors)])
        yw = np.stack([f @ res[j].reshape(p, -1) for j, f in enumerate(factors)])
        # Per trial: (m, 6P, 27) rows and (m, 6P) residuals.
        hk = hw.reshape(2, p, m, 3, N_UNKNOWNS).transpose(2, 0, 1, 3, 4).reshape(m, -1, N_UNKNOWNS)
        yk = yw.reshape(2, p, m, 3).transpose(2, 0, 1, 3).reshape(m, -1)
        ht = hk.transpose(0, 2, 1)
        n = ht @ hk + np.diag(info)
        rhs = (ht @ yk[..., None])[..., 0] - info * total[a]
        last = it + 1 == passes
        if it == 0 and not last:
            dx = np.linalg.solve(n, rhs[..., None])[..., 0]
        else:
            # From the second pass on N⁻¹ decides the stop and is the covariance if it does.
            inv = np.linalg.inv(n)
            dx = (inv @ rhs[..., None])[..., 0]
        total[a] += dx
        step = dx * unit
        c0[a] = c0[a] @ _exp_so3(step[:, PHI:PHI + 3])
        bg[a] += step[:, BG:BG + 3]
        ba[a] += step[:, BA:BA + 3]
        ka[a] += step[:, KA:KA + 9].reshape(m, 3, 3)
        kg[a] += step[:, KG:KG + 9].reshape(m, 3, 3)
        if it >= 1 or last:
            sd = np.sqrt(np.maximum(np.diagonal(inv, axis1=1, axis2=2), 0.0))
            tiny = np.all(np.abs(dx) < 1e-5, axis=1)
            within = np.all(np.abs(dx) < STOP_STEP_SIGMA * sd, axis=1)
            stop = tiny | within | last
            ninv[a[stop]] = inv[stop]
            a = a[~stop]
            if a.size == 0:
                break
    value = np.concatenate([np.zeros((k, 3)), bg, ba, ka.reshape(k, 9), kg.reshape(k, 9)], axis=1)
    std = np.sqrt(np.maximum(np.diagonal(ninv, axis1=1, axis2=2), 0.0)) * unit
    phi_cov = ninv[:, PHI:PHI + 3, PHI:PHI + 3] * unit[PHI] ** 2
    return {"value": value, "std": std, "dcm_last": turns[-1] @ c0, "phi_cov": phi_cov}


def draw_imu(rng: np.random.Generator, trials: int, imu: dict) -> dict:
    """The constant errors of K IMUs from a ``sins_py.ImuErrors.to_dict()`` datasheet (turn-on
    σ): biases, scale factors (diagonal) and misalignments (off-diagonal) of both triads."""
    out = {}
    for name in ("gyro", "accel"):
        t = imu[name]
        z = rng.standard_normal((trials, 15))
        off = ~np.eye(3, dtype=bool)
        m = np.zeros((trials, 3, 3))
        m[:, off] = z[:, 6:12] * t["misalignment_sigma_rad"]
        m[:, np.arange(3), np.arange(3)] = z[:, 3:6] * t["scale_factor_sigma"]
        sigma = t["bias_sigma_rad_s" if name == "gyro" else "bias_sigma_m_s2"]
        out[name] = {"bias": z[:, 0:3] * sigma, "k": m}
    return out


def simulate_joint_readings(rng: np.random.Generator, trials: int, imu: dict, cfg: dict,
                            noise: dict, turns: np.ndarray, c_start: np.ndarray,
                            earth_rate_rad_s: float = EARTH_RATE_RAD_S):
    """K noisy readings-level trials: the drawn errors, the exact mean readings of the true
    attitudes ``turns @ c_start`` and noise with each triad's covariance (``L z``, independent
    between axes). Returns the readings (K, P, 2, 3), the draws and the last true attitude."""
    w_n, g_n = _site_vectors(cfg, earth_rate_rad_s)
    d = draw_imu(rng, trials, imu)
    c = turns @ c_start                                   # (P, 3, 3), the same for every trial
    p = c.shape[0]
    eye = np.eye(3)
    out = np.empty((trials, p, 2, 3))
    out[:, :, 0] = (c @ w_n) @ np.swapaxes(eye + d["gyro"]["k"], 1, 2) + d["gyro"]["bias"][:, None]
    out[:, :, 1] = ((c @ g_n) @ np.swapaxes(eye + d["accel"]["k"], 1, 2)
                    + d["accel"]["bias"][:, None])
    z = rng.standard_normal((trials, 2, p, 3))
    out[:, :, 0] += noise["gyro"]["L"] @ z[:, 0]
    out[:, :, 1] += noise["accel"]["L"] @ z[:, 1]
    return out, d, c[-1]


def monte_carlo_joint_batched(trials: int, imu: dict, cfg: dict, c_start: np.ndarray,
                              dwell_s: float = 60.0, gap_s: float = 0.0, seed: int = 7,
                              chunk: int = 2048) -> dict:
    """``trials`` readings-level trials of the joint estimator (draws + readings + estimator +
    errors) in chunks: returns the attitude errors (trials, 3) [rad] at the last position and
    the gyro-bias errors (trials, 3) [rad/s] with their σ."""
    p = 2 * (cfg["n_turns"] + 1)
    turns = schedule_turns(cfg["n_turns"], cfg["delta_rad"])
    dur = np.full(p, dwell_s)
    t_start = np.arange(p) * (dwell_s + gap_s)
    noise = noise_covariance(cfg, t_start, dur)
    rng = np.random.default_rng(seed)
    att, bias, sigma = [], [], []
    for start in range(0, trials, chunk):
        k = min(chunk, trials - start)
        r, d, c_last = simulate_joint_readings(rng, k, imu, cfg, noise, turns, c_start)
        sol = calibrate_joint_batched(r, cfg, t_start, dur, turns, noise=noise)
        att.append(attitude_error(sol["dcm_last"], np.broadcast_to(c_last, (k, 3, 3))))
        bias.append(sol["value"][:, BG:BG + 3] - d["gyro"]["bias"])
        sigma.append(sol["std"][:, BG:BG + 3])
    return {"attitude_error_rad": np.concatenate(att),
            "gyro_bias_error_rad_s": np.concatenate(bias),
            "gyro_bias_std_rad_s": np.concatenate(sigma)}
