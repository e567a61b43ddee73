"""The two-vector method (eq. 1): batch against the loop of single calls, physics, the error
model of eq. (2) against a numerical perturbation of the algorithm."""

import numpy as np
import pytest

import sins_py as sp


def _readings(n, frame, rng, lat=60 * sp.DEG):
    site = sp.Site(lat)
    eul = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.4, 1.4, n),
                           rng.uniform(-np.pi, np.pi, n)])
    c = sp.euler_to_dcm(eul, frame)
    f = c @ site.specific_force(frame)
    w = c @ site.earth_rate(frame)
    return site, c, f, w


@pytest.mark.parametrize("frame", ["ONHE", "NED", "ENU"])
def test_batch_equals_loop_of_single_calls(frame):
    rng = np.random.default_rng(7)
    _, c, f, w = _readings(1000, frame, rng)  # above the GIL-release threshold
    batch = sp.two_vector(f, w, frame)
    assert batch.shape == (1000, 3, 3) and batch.dtype == np.float64
    loop = np.stack([sp.two_vector(f[i], w[i], frame) for i in range(len(f))])
    np.testing.assert_array_equal(batch, loop)
    # exact readings give the truth back
    np.testing.assert_allclose(batch, c, atol=1e-12)


def test_broadcast_one_vector_and_dtypes():
    rng = np.random.default_rng(3)
    _, _, f, w = _readings(5, "NED", rng)
    one = sp.two_vector(f, np.tile(w[0], (5, 1)), "NED")
    np.testing.assert_array_equal(sp.two_vector(f, w[0], "NED"), one)
    # lists, float32 and integer inputs are converted to float64
    np.testing.assert_array_equal(sp.two_vector(f[0].tolist(), w[0].tolist(), "NED"),
                                  sp.two_vector(f[0], w[0], "NED"))
    r = sp.two_vector(f.astype(np.float32), w.astype(np.float32), "NED")
    assert r.dtype == np.float64
    assert sp.two_vector([0, 0, 10], [1, 0, 1]).shape == (3, 3)
    # non-contiguous views
    big = np.zeros((5, 6))
    big[:, ::2] = f
    np.testing.assert_array_equal(sp.two_vector(big[:, ::2], w, "NED"), sp.two_vector(f, w, "NED"))


def test_result_is_a_rotation_even_for_noisy_input():
    rng = np.random.default_rng(11)
    f = rng.normal(size=(200, 3))
    w = rng.normal(size=(200, 3))
    c = sp.two_vector(f, w)
    np.testing.assert_allclose(c @ np.transpose(c, (0, 2, 1)), np.broadcast_to(np.eye(3), c.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(c), 1.0, atol=1e-14)


def test_error_model_matches_perturbed_algorithm():
    """Eq. (2) to first order: the model's Φ equals the error of two_vector on biased readings."""
    rng = np.random.default_rng(5)
    for lat in (10 * sp.DEG, 45 * sp.DEG, 60 * sp.DEG, -70 * sp.DEG):
        site = sp.Site(lat)
        truth = sp.Attitude.from_euler(rng.uniform(-3, 3), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        da = rng.uniform(-1, 1, 3) * 2e-4 * sp.G0
        dw = rng.uniform(-1, 1, 3) * 0.01 * sp.DEG_PER_HOUR
        f = truth.dcm @ site.specific_force() + da
        w = truth.dcm @ site.earth_rate() + dw
        est = sp.Attitude(sp.two_vector(f, w))
        phi = est.error_to(truth).phi_onhe_rad
        model = sp.two_vector_error_model(truth, site, da, dw)
        # first order only: the neglected terms are a fraction of a percent of Φ here
        np.testing.assert_allclose(model.phi.phi_onhe_rad, phi, rtol=0, atol=1e-2 * np.abs(phi).max())


def test_paper_two_vector_azimuth_magnitude():
    """60° N, gyro bias 0.01 deg/h east: azimuth error ≈ δω_E/(Ω cos φ) ≈ 4.7 arcmin (paper: ±5)."""
    site = sp.Site(60 * sp.DEG)
    truth = sp.Attitude.from_euler(0.0, 0.0, 0.0)
    e = sp.two_vector_error_model(truth, site, [0, 0, 0], [0, -0.01 * sp.DEG_PER_HOUR, 0])
    assert 4.0 < abs(e.euler_rad[0]) / sp.ARCMIN < 5.5
    assert "heading_arcmin" in repr(e)


def test_two_vector_degenerate_raises():
    with pytest.raises(sp.DegenerateGeometryError, match="nearly parallel"):
        sp.two_vector([0, 0, 9.8], [0, 0, 1e-4])
    f = np.tile([0.0, 0.0, 9.8], (400, 1))
    w = np.tile([1e-5, 0.0, 5e-5], (400, 1))
    w[321] = [0, 0, 1e-4]
    with pytest.raises(sp.DegenerateGeometryError, match="reading 321"):
        sp.two_vector(f, w)
    with pytest.raises(sp.DegenerateGeometryError, match="zero vector"):
        sp.two_vector([0, 0, 0], [1, 0, 0])
    with pytest.raises(sp.DegenerateGeometryError):
        sp.two_vector_error_model(sp.Attitude.from_euler(0, 0, 0), sp.Site(89.9 * sp.DEG), [0, 0, 0], [0, 0, 0])
    # the threshold is a parameter
    sp.two_vector([0, 0, 9.8], [1e-5, 0, 1e-4], min_angle_rad=1 * sp.DEG)
    with pytest.raises(sp.DegenerateGeometryError):
        sp.two_vector([0, 0, 9.8], [1e-5, 0, 1e-4], min_angle_rad=10 * sp.DEG)
