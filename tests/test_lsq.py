"""Least squares: Greville's pseudo-inverse against numpy.linalg.pinv, the rank-revealing solve
against numpy.linalg.lstsq, the accumulator against the batch solve."""

import pickle

import numpy as np
import pytest

import sins_py as sp


def _rank_deficient(rng, m, n, r):
    return rng.normal(size=(m, r)) @ rng.normal(size=(r, n))


@pytest.mark.parametrize("shape", [(1, 1), (3, 3), (6, 3), (15, 4), (15, 8), (20, 12), (32, 16), (3, 7), (5, 16),
                                   (33, 2), (60, 24), (4, 40)])
def test_greville_equals_numpy_pinv_full_rank(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(5):
        a = rng.normal(size=shape)
        p = sp.greville_pinv(a)
        assert p.shape == shape[::-1]
        np.testing.assert_allclose(p, np.linalg.pinv(a), rtol=0, atol=1e-10 * np.abs(p).max())
        _, rank, dep = sp.greville(a)
        assert rank == min(shape) and dep.sum() == shape[1] - rank


@pytest.mark.parametrize("m,n,r", [(15, 8, 6), (15, 8, 1), (10, 4, 2), (32, 16, 9), (4, 6, 2)])
def test_greville_equals_numpy_pinv_rank_deficient(m, n, r):
    rng = np.random.default_rng(m * n + r)
    for _ in range(5):
        a = _rank_deficient(rng, m, n, r)
        p, rank, _ = sp.greville(a)
        assert rank == r
        np.testing.assert_allclose(p, np.linalg.pinv(a), rtol=0, atol=1e-9 * np.abs(p).max())
        # the four Penrose identities
        np.testing.assert_allclose(a @ p @ a, a, atol=1e-12 * np.abs(a).max())
        np.testing.assert_allclose(p @ a @ p, p, atol=1e-12 * np.abs(p).max())


def test_greville_zero_and_duplicated_columns():
    a = np.zeros((5, 3))
    np.testing.assert_array_equal(sp.greville_pinv(a), np.zeros((3, 5)))
    rng = np.random.default_rng(0)
    b = rng.normal(size=(15, 4))
    b[:, 3] = b[:, 1]
    _, rank, dep = sp.greville(b)
    assert rank == 3 and dep.tolist() == [False, False, False, True]


def test_greville_shape_and_tolerance():
    with pytest.raises(sp.ShapeError, match="a: expected shape"):
        sp.greville_pinv(np.ones(3))
    with pytest.raises(sp.ConfigError, match="tol"):
        sp.greville_pinv(np.eye(3), tol=-1.0)
    assert sp.greville_default_tolerance(15, 8) == 1e4 * 15 * np.finfo(float).eps
    assert sp.greville_default_tolerance(3, 70) == 1e4 * 70 * np.finfo(float).eps
    with pytest.raises(sp.ShapeError, match="non-empty"):
        sp.greville_default_tolerance(0, 3)


def test_lsq_solve_equals_numpy_lstsq_and_reports_rank():
    rng = np.random.default_rng(42)
    h = rng.normal(size=(15, 8))
    h[:, 7] = 0.5 * h[:, 2]  # one combination the data cannot see
    y = rng.normal(size=15)
    w = rng.uniform(0.5, 2.0, 15)
    sol = sp.lsq_solve(h, y, w, sp.LsqConfig(noise_sigma=0.1))
    sw = np.sqrt(w)
    x_np, *_ = np.linalg.lstsq(h * sw[:, None], y * sw, rcond=None)
    np.testing.assert_allclose(sol.x, x_np, atol=1e-12)
    assert sol.rank == 7 and sol.nullity == 1 and not sol.is_full_rank
    assert sol.observable.tolist() == [True, True, False, True, True, True, True, False]
    assert np.isinf(sol.std_dev[2]) and np.isinf(sol.std_dev[7]) and np.isfinite(sol.std_dev[0])
    ns = sol.null_space
    assert ns.shape == (8, 1)
    np.testing.assert_allclose(h @ ns[:, 0], 0, atol=1e-12)
    np.testing.assert_allclose(sol.singular_values, np.linalg.svd(h * sw[:, None], compute_uv=False), atol=1e-12)
    r = y - h @ sol.x
    assert sol.rss == pytest.approx(np.sum(w * r * r), rel=1e-12)
    assert sol.residual_rms == pytest.approx(np.sqrt(sol.rss / 15), rel=1e-12)
    np.testing.assert_allclose(sol.covariance_with_sigma(0.2), 4 * sol.covariance, rtol=1e-14)
    assert sol.a_posteriori_sigma == pytest.approx(np.sqrt(sol.rss / 8))
    assert "rank=7" in repr(sol) and "False" in repr(sol)
    with pytest.raises(sp.RankDeficientError, match=r"rank 7 of 8.*\[2, 7\]"):
        sp.lsq_solve(h, y, w, require_full_rank=True)


def test_accumulator_equals_batch():
    rng = np.random.default_rng(9)
    h = rng.normal(size=(40, 5))
    y = h @ [1.0, -2.0, 0.5, 0.0, 3.0] + 1e-3 * rng.normal(size=40)
    acc = sp.SqrtInfoAccumulator(5)
    for i in range(20):
        acc.add_row(h[i], y[i])
    acc.add_rows(h[20:], y[20:])
    assert acc.rows == 40
    a, b = acc.solve(), sp.lsq_solve(h, y)
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)
    np.testing.assert_allclose(a.covariance, b.covariance, rtol=1e-9)
    r = acc.r
    np.testing.assert_allclose(r.T @ r, h.T @ h, rtol=1e-12, atol=1e-12)
    acc.reset()
    with pytest.raises(sp.RankDeficientError):
        acc.solve()
    acc.add_prior(np.zeros(5), np.full(5, 1.0))
    assert acc.solve().is_full_rank
    with pytest.raises(sp.ShapeError, match="h: expected shape"):
        acc.add_row(np.ones(4), 1.0)
    with pytest.raises(sp.ConfigError):
        acc.add_prior(np.zeros(5), np.zeros(5))


def test_lsq_bad_inputs():
    h = np.eye(3)
    with pytest.raises(sp.ShapeError, match="y: expected shape"):
        sp.lsq_solve(h, np.ones(4))
    with pytest.raises(sp.ShapeError, match="weights"):
        sp.lsq_solve(h, np.ones(3), np.ones(2))
    with pytest.raises(sp.NonFiniteError, match="h contains NaN"):
        sp.lsq_solve(np.array([[1.0, np.nan]]), [1.0])
    with pytest.raises(sp.ConfigError, match="negative weight"):
        sp.lsq_solve(h, np.ones(3), [1.0, -1.0, 1.0])
    with pytest.raises(sp.RankDeficientError, match="no observation"):
        sp.lsq_solve(h, np.ones(3), np.zeros(3))
    with pytest.raises(sp.ConfigError, match="noise_sigma"):
        sp.LsqConfig(noise_sigma=0.0)


def test_config_pickles_and_reprs():
    c = sp.LsqConfig(rank_rtol=1e-9, observability_tol=1e-5, noise_sigma=0.3)
    assert pickle.loads(pickle.dumps(c)) == c
    assert eval(repr(c), {"LsqConfig": sp.LsqConfig}) == c
