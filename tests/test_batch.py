"""``sins_py.calibrate_readings_batch`` — the Paper model on many trials in SIMD lanes — gives
``calibrate_readings``'s numbers on every trial, bit for bit, and fails as it does, naming the
trial."""

import pathlib
import sys

import numpy as np
import pytest

import sins_py as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benches"))

import numpy_batched as bb  # noqa: E402

P = bb.PAPER
SITE = sp.Site(P["latitude_rad"], 0.0, gravity_m_s2=P["gravity_m_s2"])
CFG = sp.ProcedureConfig(model="paper", site=SITE)


def _trials(k, seed=3):
    """K trials of the paper's experiment as (K, 10, 2, 3) readings with standard errors."""
    rng = np.random.default_rng(seed)
    r = bb.simulate_readings_batched(bb.draw_trials(rng, k), **P)[0].reshape(k, 10, 2, 3)
    se = np.empty_like(r)
    se[..., 0, :] = 1e-4 * np.pi / 180 / 3600 * rng.uniform(0.8, 1.2, (k, 10, 3))
    se[..., 1, :] = 1e-6 * 9.80665 * rng.uniform(0.8, 1.2, (k, 10, 3))
    return r, se


def test_batch_equals_calibrate_readings_on_every_trial():
    r, se = _trials(45)
    dur = np.full((45, 10), 60.0)
    out = sp.calibrate_readings_batch(r, CFG, duration_s=dur, std_err=se)
    assert out["scalar_trials"] == 0
    assert out["simd"] in ("scalar", "lanes2", "avx2", "avx512")
    for t in range(45):
        cal = sp.calibrate_readings(r[t], CFG, duration_s=60.0, std_err=se[t])
        for name, est in [("gyro_bias_rad_s", cal.gyro_bias_rad_s),
                          ("accel_bias_m_s2", cal.accel_bias_m_s2),
                          ("accel_scale", cal.accel_scale)]:
            for j in range(3):
                e = est[j]
                if e.observable:
                    assert out[name][t, j] == e.value
                    assert out[name + "_std"][t, j] == e.std_dev
                else:
                    assert np.isnan(out[name][t, j]) and np.isinf(out[name + "_std"][t, j])
        assert np.array_equal(out["attitude_dcm"][t], cal.attitude.dcm)
        assert np.array_equal(out["two_vector_dcm"][t], cal.two_vector_attitude.dcm)
        assert np.array_equal(out["euler_rad"][t], cal.euler)
    # The paper's degeneracy: Δa₁ is not determined, Δa₂ and Δa₃ are.
    assert np.isnan(out["accel_bias_m_s2"][:, 0]).all()
    assert np.isfinite(out["accel_bias_m_s2"][:, 1:]).all()


def test_errors_name_the_trial_and_keep_their_class():
    r, _ = _trials(12)
    bad = r.copy()
    bad[7, 3, 0, 1] = np.nan
    with pytest.raises(sp.NonFiniteError, match="trial 7"):
        sp.calibrate_readings_batch(bad, CFG)
    bad = r.copy()
    bad[5, 6] = bad[5, 5]  # a turn that did not happen
    with pytest.raises(sp.ProcedureError, match="trial 5"):
        sp.calibrate_readings_batch(bad, CFG)
    with pytest.raises(sp.ShapeError, match="10 positions per trial"):
        sp.calibrate_readings_batch(r[:, :9], CFG)
    with pytest.raises(sp.ShapeError):
        sp.calibrate_readings_batch(r, CFG, duration_s=np.ones((12, 9)))
    with pytest.raises(sp.ConfigError, match="Paper model"):
        sp.calibrate_readings_batch(r, sp.ProcedureConfig(model="joint", site=SITE))
    # Zero trials: empty arrays.
    out = sp.calibrate_readings_batch(np.zeros((0, 10, 2, 3)), CFG)
    assert out["gyro_bias_rad_s"].shape == (0, 3)
