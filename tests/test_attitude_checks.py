"""DCM conversions refuse what is not a rotation, accept float32 rotations, and the rotation
logarithm is right at and near a half turn (issue 29 item 8 and "Smaller")."""

import math

import numpy as np
import pytest

import sins_py as sp

NON_ROTATIONS = {
    "reflection": np.diag([1.0, 1.0, -1.0]),
    "minus identity": -np.eye(3),
    "twice identity": 2.0 * np.eye(3),
    "zero": np.zeros((3, 3)),
}


def _rotation(seed):
    rng = np.random.default_rng(seed)
    return sp.exp_so3(rng.uniform(-2.0, 2.0, 3))


@pytest.mark.parametrize("name", sorted(NON_ROTATIONS))
@pytest.mark.parametrize("fn", [sp.dcm_to_euler, sp.dcm_to_quaternion], ids=lambda f: f.__name__)
def test_dcm_conversions_refuse_non_rotations(fn, name):
    m = NON_ROTATIONS[name]
    # the same class Attitude raises for the same matrix
    with pytest.raises(sp.NotRotationError):
        sp.Attitude(m)
    with pytest.raises(sp.NotRotationError, match="not a rotation"):
        fn(m)


@pytest.mark.parametrize("fn", [sp.dcm_to_euler, sp.dcm_to_quaternion], ids=lambda f: f.__name__)
def test_a_bad_matrix_in_a_batch_is_named_by_its_index(fn):
    batch = np.stack([_rotation(1), _rotation(2), np.diag([1.0, 1.0, -1.0]), _rotation(3)])
    with pytest.raises(sp.NotRotationError, match=r"dcm\[2\]"):
        fn(batch)
    # without the bad one the batch converts, row for row as the single calls
    good = batch[[0, 1, 3]]
    out = fn(good)
    for i in range(3):
        np.testing.assert_array_equal(out[i], fn(good[i]))


def test_float32_rotations_are_accepted_to_float32_precision():
    c = _rotation(7)
    c32 = c.astype(np.float32)
    dev = np.abs(c32.astype(np.float64).T @ c32.astype(np.float64) - np.eye(3)).max()
    assert dev > 1e-9, "the test needs a matrix that float64's 1e-9 check refuses"
    # the float64 copy of the rounded matrix is still refused at float64's tolerance ...
    with pytest.raises(sp.NotRotationError):
        sp.dcm_to_euler(c32.astype(np.float64))
    # ... but as float32 it is a rotation to float32 precision
    np.testing.assert_allclose(sp.dcm_to_euler(c32), sp.dcm_to_euler(c), atol=1e-6)
    q = sp.dcm_to_quaternion(c32)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15
    np.testing.assert_allclose(sp.quaternion_to_dcm(q), c, atol=1e-6)
    a = sp.Attitude(c32)
    np.testing.assert_allclose(a.dcm.T @ a.dcm, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(a.dcm, c, atol=1e-6)
    # a batch of float32 rotations
    batch = np.stack([_rotation(s) for s in range(5)]).astype(np.float32)
    assert sp.dcm_to_euler(batch).shape == (5, 3)
    # float32 precision is not a licence for non-rotations
    for m in NON_ROTATIONS.values():
        with pytest.raises(sp.NotRotationError):
            sp.dcm_to_quaternion(m.astype(np.float32))
    with pytest.raises(sp.NotRotationError):
        sp.dcm_to_euler((c * 1.001).astype(np.float32))


@pytest.mark.parametrize("k", [0, 1, 2])
def test_log_of_an_exact_half_turn_is_a_half_turn(k):
    d = -np.ones(3)
    d[k] = 1.0
    r = np.diag(d)  # diag(1, -1, -1) is the FLU <-> FRD flip
    phi = sp.log_so3(r)
    assert abs(np.linalg.norm(phi) - math.pi) < 1e-15
    assert abs(abs(phi[k]) - math.pi) < 1e-15
    np.testing.assert_allclose(sp.exp_so3(phi), r, atol=1e-15)


@pytest.mark.parametrize("delta", [1e-3, 1e-6, 1e-9, 1e-12])
def test_log_near_a_half_turn_has_the_right_axis(delta):
    u = np.array([0.3, -0.5, 0.81])
    u /= np.linalg.norm(u)
    v = (math.pi - delta) * u
    np.testing.assert_allclose(sp.log_so3(sp.exp_so3(v)), v, atol=1e-14)


def test_error_to_of_a_half_turn():
    a = sp.Attitude(np.eye(3))
    b = sp.Attitude(np.diag([1.0, -1.0, -1.0]))
    assert abs(a.error_to(b).angle_rad - math.pi) < 1e-15
