"""The numpy joint estimator (``benches/numpy_joint.py``), the baseline ``benches/compare.py``
times the default estimator against, does the Rust work:

* on the same readings it gives ``sins_py.calibrate_readings``'s estimates and σ with the
  default (joint) model of ``Scenario.paper`` with the navigation grade: the same MAP problem
  (unknowns, priors, the noise covariance with its Gauss–Markov terms), solved to convergence;
* its readings-level trial simulates the problem ``sins_py.monte_carlo_scenario`` runs: the
  heading RMS over its trials agrees with the Rust Monte Carlo's, and with its own σ.
"""

import pathlib
import sys

import numpy as np
import pytest

import sins_py as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benches"))

import numpy_joint as nj  # noqa: E402
from numpy_baseline import C_START  # noqa: E402

P = 10
DWELL = np.full(P, 60.0)
T_START = np.arange(P) * 60.0
NAMES = [("gyro_bias_rad_s", nj.BG, [0, 1, 2]), ("accel_bias_m_s2", nj.BA, [0, 1, 2]),
         ("accel_scale", nj.KA, [0, 4, 8]), ("gyro_scale", nj.KG, [0, 4, 8]),
         ("accel_misalignment_rad", nj.KA, [1, 2, 3, 5, 6, 7]),
         ("gyro_misalignment_rad", nj.KG, [1, 2, 3, 5, 6, 7])]


@pytest.fixture(scope="module")
def setup():
    sc = sp.Scenario.paper(sp.ImuErrors.navigation_grade())
    cfg = sc.procedure_config(sp.ProcedureConfig(turn_check_rtol=None))
    d = cfg.to_dict()
    turns = nj.schedule_turns(d["n_turns"], d["delta_rad"])
    noise = nj.noise_covariance(d, T_START, DWELL)
    return sc, cfg, d, turns, noise


def test_schedule_is_the_scenarios():
    # The chain of the paper's two series ends each series where the Rust schedule starts the
    # next: series 2 position 0 is C_START[2].
    t = nj.schedule_turns(4, np.pi / 8)
    np.testing.assert_allclose(t[5] @ C_START[1], C_START[2], atol=1e-15)


def test_joint_baseline_equals_rust_on_the_same_readings(setup):
    sc, cfg, d, turns, noise = setup
    imu = sp.ImuErrors.navigation_grade().to_dict()
    readings, _, _ = nj.simulate_joint_readings(np.random.default_rng(5), 12, imu, d, noise,
                                                turns, C_START[1])
    sol = nj.calibrate_joint_batched(readings, d, T_START, DWELL, turns, noise=noise)
    for k in range(readings.shape[0]):
        rust = sp.calibrate_readings(readings[k], cfg, duration_s=DWELL, t_start_s=T_START)
        for name, col, idx in NAMES:
            want = np.array([e.value for e in getattr(rust, name)])
            want_sd = np.array([e.std_dev for e in getattr(rust, name)])
            got = sol["value"][k, col + np.array(idx)]
            got_sd = sol["std"][k, col + np.array(idx)]
            # The same MAP estimate: far inside its σ (both stop Gauss–Newton by the same
            # rules; 40 trials of two seeds differ by ≤ 1.5e-6 σ), and the same σ.
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-4 * want_sd.min(),
                                       err_msg=name)
            np.testing.assert_allclose(got_sd, want_sd, rtol=1e-6, err_msg=name)
        # The attitude at the last position: the residual rotation far below its σ.
        e = rust.attitude.dcm.T @ sol["dcm_last"][k]
        phi = 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
        sd = np.sqrt(np.diag(sol["phi_cov"][k]))
        assert np.all(np.abs(phi) < 1e-4 * sd.max()), (phi, sd)


def test_joint_baseline_trial_is_the_rust_monte_carlo(setup):
    sc, cfg, d, turns, noise = setup
    imu = sp.ImuErrors.navigation_grade().to_dict()
    n = 1500
    out = nj.monte_carlo_joint_batched(n, imu, d, C_START[1], seed=11)
    rms = np.sqrt(np.mean(out["attitude_error_rad"] ** 2, axis=0))
    rust = sp.monte_carlo_scenario(sc, n, threads=1)
    heading = next(q for q in rust["attitude"] if q["name"] == "heading")
    # Independent draws of the same distributions: the RMS of 1500 trials scatters by ~2 %.
    assert rms[1] / sp.ARCMIN == pytest.approx(heading["rms"], rel=0.1)
    # And its σ is honest on its own data: gyro-bias RMS over the mean σ.
    ratio = (np.sqrt(np.mean(out["gyro_bias_error_rad_s"] ** 2, axis=0))
             / np.mean(out["gyro_bias_std_rad_s"], axis=0))
    np.testing.assert_allclose(ratio, 1.0, atol=0.1)
