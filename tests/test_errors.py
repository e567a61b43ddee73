"""Every bad input raises the documented exception — a subclass of SinsError (a ValueError)
naming the argument — and no input at all makes a Rust panic reach Python."""

import itertools

import numpy as np
import pytest

import sins_py as sp

EXC = [sp.ShapeError, sp.DTypeError, sp.NonFiniteError, sp.DegenerateGeometryError, sp.NotRotationError,
       sp.RankDeficientError, sp.ConfigError, sp.ConvergenceError, sp.LogError]


def test_hierarchy():
    assert issubclass(sp.SinsError, ValueError)
    for e in EXC:
        assert issubclass(e, sp.SinsError), e
        assert e.__module__ == "sins_py"
        assert e.__doc__
    assert all(name in sp.__all__ for name in ["SinsError"] + [e.__name__ for e in EXC])


@pytest.mark.parametrize("call,exc,msg", [
    (lambda: sp.two_vector([1, 2], [1, 2, 3]), sp.ShapeError, "f_s: expected shape"),
    (lambda: sp.two_vector([1, 2, 3], np.ones((2, 2, 3))), sp.ShapeError, r"w_s: expected shape \(3,\) or \(N, 3\)"),
    (lambda: sp.two_vector(np.ones((4, 3)), np.ones((5, 3))), sp.ShapeError, "different lengths"),
    (lambda: sp.two_vector(["a", "b", "c"], [1, 2, 3]), sp.DTypeError, "f_s"),
    (lambda: sp.two_vector([1, 2, 3], [1j, 2, 3]), sp.DTypeError, "w_s.*complex"),
    (lambda: sp.two_vector([1, 2, 3], [[1, 2], [3]]), sp.DTypeError, "w_s"),
    (lambda: sp.two_vector([np.nan, 0, 9.8], [1, 0, 0]), sp.NonFiniteError, "specific force"),
    (lambda: sp.two_vector(np.tile([0, 0, 9.8], (300, 1)), [np.inf, 0, 0]), sp.NonFiniteError, "angular rate"),
    (lambda: sp.two_vector([0, 0, 9.8], [0, 0, 1]), sp.DegenerateGeometryError, "nearly parallel"),
    (lambda: sp.two_vector([0, 0, 9.8], [1, 0, 0], frame="XYZ"), sp.ConfigError, "frame"),
    (lambda: sp.two_vector([0, 0, 9.8], [1, 0, 0], frame=3), sp.ConfigError, "frame"),
    (lambda: sp.two_vector([0, 0, 9.8], [1, 0, 0], min_angle_rad=-1.0), sp.ConfigError, "min_angle_rad"),
    (lambda: sp.Site(2.0), sp.ConfigError, "latitude_rad"),
    (lambda: sp.Site(0.5, np.nan), sp.ConfigError, "height_m"),
    (lambda: sp.Site(0.5, 0.0, -9.8), sp.ConfigError, "gravity_m_s2"),
    (lambda: sp.Attitude(np.eye(3) * 1.1), sp.NotRotationError, "not a rotation"),
    (lambda: sp.Attitude(np.diag([1.0, 1.0, -1.0])), sp.NotRotationError, "not a rotation"),
    (lambda: sp.Attitude(np.full((3, 3), np.nan)), sp.NonFiniteError, "DCM"),
    (lambda: sp.Attitude(np.eye(4)), sp.ShapeError, r"dcm: expected shape \(3, 3\)"),
    (lambda: sp.Attitude.from_euler(np.nan, 0, 0), sp.NonFiniteError, "euler"),
    (lambda: sp.Attitude.from_quaternion([0, 0, 0, 0]), sp.ShapeError, "zero quaternion"),
    (lambda: sp.euler_to_dcm(np.ones((2, 4))), sp.ShapeError, "euler_rad"),
    (lambda: sp.dcm_to_euler(np.ones((2, 3, 3, 1))), sp.ShapeError, "dcm"),
    (lambda: sp.quaternion_to_dcm([[1, 0, 0, 0], [0, 0, 0, 0]]), sp.ShapeError, r"q\[1\]"),
    (lambda: sp.log_so3(np.ones((3, 3))), sp.NotRotationError, "r: "),
    (lambda: sp.exp_so3([np.nan, 0, 0]), sp.NonFiniteError, "phi"),
    # Physical ranges where values enter (issue 29 item 9).
    (lambda: sp.AttitudeError([np.nan, 0, 0]), sp.NonFiniteError, "phi_onhe_rad"),
    (lambda: sp.Site(0.5, 0.0, 1e6), sp.ConfigError, "gravity_m_s2"),
    (lambda: sp.AlignConfig(zero_velocity_sigma_m_s=1e-320), sp.ConfigError, "zero_velocity_sigma_m_s"),
    (lambda: sp.AlignConfig(update_interval_s=1e308), sp.ConfigError, "update_interval_s"),
    (lambda: sp.Site(0.5).check_alignable(np.nan), sp.NonFiniteError, "max_latitude_rad"),
    (lambda: sp.cramer_rao_bound(dwell_s=1e12), sp.ConfigError, "dwell_s"),
    (lambda: sp.greville_pinv(np.full((2, 2), np.inf)), sp.NonFiniteError, "a contains"),
    (lambda: sp.greville_pinv(np.ones((0, 3))), sp.ShapeError, "empty"),
    (lambda: sp.lsq_solve(np.ones((3, 0)), np.ones(3)), sp.ShapeError, "no columns"),
    (lambda: sp.SqrtInfoAccumulator(0), sp.ConfigError, "unknowns"),
    (lambda: sp.LsqConfig(rank_rtol=np.nan), sp.ConfigError, "rank_rtol"),
    (lambda: sp.two_vector_error_model(sp.Attitude.from_euler(0, 0, 0), sp.Site(0.5), [np.nan, 0, 0], [0, 0, 0]),
     sp.NonFiniteError, "accelerometer bias"),
])
def test_bad_input_raises_documented_exception(call, exc, msg):
    with pytest.raises(exc, match=msg):
        call()


GARBAGE = [None, 0, -1.5, np.nan, "x", [], [[]], [1, 2], np.zeros(0), np.zeros((0, 3)), np.zeros((3, 0)),
           np.full(3, np.nan), np.full((2, 3), np.inf), np.ones((3, 3)), np.ones((40, 40)), np.eye(3),
           np.array([1e308, 1e308, 1e308]), np.array([5e-324, 0, 0]), np.array([1, 2, 3], dtype=object),
           np.ones((2, 3, 3)), np.ones(4), {"a": 1}, np.array([True, False, True])]


def _calls():
    yield lambda a, b: sp.two_vector(a, b)
    yield lambda a, b: sp.two_vector(a, b, "NED", 0.1)
    yield lambda a, b: sp.greville_pinv(a)
    yield lambda a, b: sp.greville(a, 1e-3)
    yield lambda a, b: sp.lsq_solve(a, b)
    yield lambda a, b: sp.lsq_solve(a, b, b)
    yield lambda a, b: sp.Attitude(a, "ENU")
    yield lambda a, b: sp.Attitude.from_quaternion(a)
    yield lambda a, b: sp.euler_to_dcm(a)
    yield lambda a, b: sp.dcm_to_euler(a)
    yield lambda a, b: sp.dcm_to_quaternion(a)
    yield lambda a, b: sp.quaternion_to_dcm(a)
    yield lambda a, b: sp.log_so3(a)
    yield lambda a, b: sp.exp_so3(a)
    yield lambda a, b: sp.skew(a)
    yield lambda a, b: sp.two_vector_error_model(sp.Attitude.from_euler(0, 0, 0), sp.Site(0.3), a, b)
    yield lambda a, b: sp.SqrtInfoAccumulator(3).add_rows(a, b)


def test_no_panic_for_any_input():
    """Every binding on every pair of odd inputs either returns or raises an ordinary exception
    (TypeError for a non-array Python object where a number is required is fine): never a
    pyo3 PanicException (a BaseException, so `except Exception` would not catch it)."""
    for call in _calls():
        for a, b in itertools.product(GARBAGE, repeat=2):
            try:
                call(a, b)
            except (ValueError, TypeError):
                pass


def test_the_bound_of_the_default_design_is_not_degenerate():
    """``cramer_rao_bound()`` starts from the paper's attitude (platform OZ up) unless told
    otherwise; from the identity (sensor y up, series 1 about a horizontal axis) the heading's σ
    is 1e9 rad (issue 29 item 9)."""
    cfg = sp.ProcedureConfig(model="joint")
    b = sp.cramer_rao_bound(cfg)
    assert all(np.isfinite(b["euler_std"])) and max(b["euler_std"]) < 0.1, b["euler_std"]
    degenerate = sp.cramer_rao_bound(cfg, initial_attitude=np.eye(3))
    assert degenerate["euler_std"][0] > 1e6  # the heading: undetermined
