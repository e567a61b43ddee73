"""Units, the site, frames and attitude conversions: values, round trips, repr and pickling."""

import math
import pickle

import numpy as np
import pytest

import sins_py as sp


def test_units_are_si_multipliers():
    assert sp.DEG == math.pi / 180
    assert sp.ARCMIN == sp.DEG / 60
    assert math.isclose(0.01 * sp.DEG_PER_HOUR, 0.01 * math.pi / 180 / 3600, rel_tol=1e-15)
    assert sp.MICRO_G == 1e-6 * sp.G0
    assert sp.EARTH_RATE_RAD_S == 7.292115e-5


def test_normal_gravity_somigliana():
    assert math.isclose(sp.normal_gravity(0.0), sp.WGS84_GAMMA_E_M_S2, rel_tol=1e-15)
    assert abs(sp.normal_gravity(45 * sp.DEG) - 9.80619777) < 1e-7
    assert sp.normal_gravity(45 * sp.DEG, 1000.0) < sp.normal_gravity(45 * sp.DEG)


def test_site_reference_vectors():
    site = sp.Site(60 * sp.DEG)
    assert site.gravity_m_s2 == sp.normal_gravity(60 * sp.DEG)
    np.testing.assert_allclose(site.specific_force(), [0, site.gravity_m_s2, 0])
    w = site.earth_rate("ONHE")
    np.testing.assert_allclose(w, [sp.EARTH_RATE_RAD_S * 0.5, sp.EARTH_RATE_RAD_S * math.sqrt(3) / 2, 0],
                               rtol=1e-15, atol=1e-25)
    w_ned = site.earth_rate(sp.LocalFrame.NED)
    assert w_ned[2] < 0  # up component is negative down
    np.testing.assert_allclose(sp.LocalFrame.NED.to("ENU") @ w_ned, site.earth_rate("enu"), atol=1e-20)
    assert math.isclose(site.horizontal_earth_rate, sp.EARTH_RATE_RAD_S * 0.5, rel_tol=1e-15)
    s2 = sp.Site(0.3, 100.0, 9.8)
    assert (s2.latitude_rad, s2.height_m, s2.gravity_m_s2) == (0.3, 100.0, 9.8)


def test_frames():
    for f in (sp.LocalFrame.ONHE, sp.LocalFrame.NED, sp.LocalFrame.ENU):
        t = f.from_onhe()
        np.testing.assert_allclose(t @ t.T, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(np.cross(f.north(), f.up()), f.east(), atol=1e-15)
        assert sp.LocalFrame.from_name(f.name.lower()) == f
        assert pickle.loads(pickle.dumps(f)) == f
        assert repr(f) == f"LocalFrame.{f.name}"


def test_attitude_round_trips_all_frames():
    rng = np.random.default_rng(1)
    for frame in ("ONHE", "NED", "ENU"):
        e = np.array([0.5, -0.2, 0.1])
        a = sp.Attitude.from_euler(*e, frame=frame)
        np.testing.assert_allclose(a.euler, e, atol=1e-14)
        b = sp.Attitude.from_quaternion(a.quaternion, frame)
        np.testing.assert_allclose(b.dcm, a.dcm, atol=1e-15)
        # batch conversions
        eul = np.column_stack([rng.uniform(-3, 3, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(-3, 3, 50)])
        c = sp.euler_to_dcm(eul, frame)
        assert c.shape == (50, 3, 3)
        np.testing.assert_allclose(sp.dcm_to_euler(c, frame), eul, atol=1e-12)
        np.testing.assert_allclose(sp.quaternion_to_dcm(sp.dcm_to_quaternion(c)), c, atol=1e-14)
        # the same physical attitude in another frame keeps its Euler angles
        np.testing.assert_allclose(a.in_frame("NED").euler, a.euler, atol=1e-14)


def test_quaternion_convention_scalar_first():
    a = sp.Attitude.from_quaternion([1, 0, 0, 0])
    np.testing.assert_array_equal(a.dcm, np.eye(3))
    half = math.sqrt(0.5)
    c = sp.quaternion_to_dcm([half, 0, 0, half])  # 90° about z
    np.testing.assert_allclose(c @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_attitude_error_and_correction():
    truth = sp.Attitude.from_euler(0.0, 0.0, 0.0)
    est = sp.Attitude.from_euler(1e-3, 0.0, 0.0)
    err = est.error_to(truth)
    assert abs(err.vertical_rad + 1e-3) < 1e-12
    assert abs(err.euler_error(est)[0] - 1e-3) < 1e-9
    back = est.corrected_by(err.phi_onhe_rad)
    np.testing.assert_allclose(back.dcm, truth.dcm, atol=1e-15)
    assert err.angle_rad == pytest.approx(1e-3)
    assert err.tilt_rad == pytest.approx(0.0, abs=1e-15)


def test_so3_helpers():
    phi = np.array([0.1, -0.2, 0.3])
    r = sp.exp_so3(phi)
    np.testing.assert_allclose(sp.log_so3(r), phi, atol=1e-15)
    np.testing.assert_allclose(sp.skew(phi) @ [1.0, 2.0, 3.0], np.cross(phi, [1.0, 2.0, 3.0]), atol=1e-15)
    assert sp.wrap_pi(3 * math.pi) == pytest.approx(math.pi)


def test_repr_and_pickle():
    site = sp.Site(0.9, 12.5)
    assert eval(repr(site), {"Site": sp.Site}) == site
    a = sp.Attitude.from_euler(0.1, 0.2, 0.3, frame="ENU")
    assert "heading_deg=5.729578" in repr(a)
    for obj in (site, a, sp.LsqConfig(rank_rtol=1e-10), sp.AttitudeError([1e-3, 2e-3, 0.0])):
        back = pickle.loads(pickle.dumps(obj))
        assert repr(back) == repr(obj)
    assert pickle.loads(pickle.dumps(a)) == a
    assert pickle.loads(pickle.dumps(a)).frame == sp.LocalFrame.ENU
