"""The Ferraris method and the calibration document in Python (sins_py.ferraris,
apply_calibration, to_imucal) on imucal's example session (shared data imucal-ferraris/):
imucal's calibrated rows to 1e-12, the document against its schema, round trips of applying a
calibration, imucal itself (when installed) loading our file, and the errors."""

import json
import os
import pathlib

import numpy as np
import pytest

import sins_py as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEG = np.pi / 180.0
RATE_HZ = 102.4


@pytest.fixture(scope="module")
def imucal_dir() -> pathlib.Path:
    """``$SINS_DATA_DIR/imucal-ferraris`` (default ``../shared/data``); under ``CI=true`` a
    missing folder is a failure, otherwise a skip."""
    data = pathlib.Path(os.environ.get("SINS_DATA_DIR", ROOT.parent / "shared" / "data"))
    path = data / "imucal-ferraris"
    if not (path / "example_ferraris_session.csv").exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{path} is missing (CI=true)")
        pytest.skip(f"{path} not found; set SINS_DATA_DIR")
    return path


def session(d: pathlib.Path):
    """The example session as increments (m/s², deg/s → SI) and its section list."""
    raw = np.genfromtxt(d / "example_ferraris_session.csv", delimiter=",", names=True)
    dt = 1.0 / RATE_HZ
    gyr = np.column_stack([raw["gyr_x"], raw["gyr_y"], raw["gyr_z"]])
    acc = np.column_stack([raw["acc_x"], raw["acc_y"], raw["acc_z"]])
    sections = json.loads((d / "example_ferraris_session_list.json").read_text())
    return gyr * DEG * dt, acc * dt, dt, sections


def test_ferraris_reproduces_imucals_calibrated_rows(imucal_dir):
    dth, dv, dt, sections = session(imucal_dir)
    doc = sp.ferraris(None, dt, dth, dv, sections)
    assert doc["schema"] == "sins.imu-calibration/1"
    assert doc["warnings"] == []
    angles = [r["integrated_angle_rad"] / DEG for r in doc["rotations"]]
    assert all(abs(a + 360.0) < 30.0 for a in angles), angles
    th, v = sp.apply_calibration(doc, dth[:50], dv[:50], dt)
    expected = np.genfromtxt(imucal_dir / "ferraris_example.csv", delimiter=",", names=True)
    exp_gyr = np.column_stack([expected["gyr_x"], expected["gyr_y"], expected["gyr_z"]])
    exp_acc = np.column_stack([expected["acc_x"], expected["acc_y"], expected["acc_z"]])
    rel = lambda a, b: np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))  # noqa: E731
    assert rel(th / dt / DEG, exp_gyr) < 1e-12
    assert rel(v / dt, exp_acc) < 1e-12
    # The same through imucal's form of it (raw data in m/s^2 and deg/s).
    i = sp.to_imucal(doc)
    assert i["cal_type"] == "Ferraris" and i["from_gyr_unit"] == "deg/s"
    th2, v2 = sp.apply_calibration(i, dth[:50], dv[:50], dt)
    assert rel(th2 / dt / DEG, exp_gyr) < 1e-12 and rel(v2 / dt, exp_acc) < 1e-12


def test_the_document_follows_its_schema(imucal_dir):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "docs" / "schemas" / "sins.imu-calibration-1.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    dth, dv, dt, sections = session(imucal_dir)
    doc = sp.ferraris(None, dt, dth, dv, sections, latitude_deg=49.6)
    jsonschema.Draft202012Validator(schema).validate(doc)
    assert abs(doc["site"]["latitude_rad"] - 49.6 * DEG) < 1e-15
    # With a latitude the gravity is the site's normal gravity, not imucal's 9.81.
    assert abs(doc["site"]["gravity_m_s2"] - sp.normal_gravity(49.6 * DEG, 0.0)) < 1e-12
    assert len(doc["covariance"]["parameters"]) == 33
    sig = np.array(doc["accel"]["bias_sigma_m_s2"])
    assert np.all(sig > 0) and np.all(sig < 0.01)
    doc["method"] = "table"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft202012Validator(schema).validate(doc)


def test_applying_a_calibration_round_trips():
    rng = np.random.default_rng(7)
    n, dt = 200, 0.01
    f = rng.normal(0.0, 3.0, (n, 3)) + [0.0, 0.0, 9.8]
    w = rng.normal(0.0, 0.5, (n, 3))
    m_a = np.eye(3) + rng.normal(0.0, 0.03, (3, 3))
    m_g = np.eye(3) + rng.normal(0.0, 0.03, (3, 3))
    b_a, b_g = rng.normal(0.0, 0.5, 3), rng.normal(0.0, 0.05, 3)
    g_s = rng.normal(0.0, 1e-4, (3, 3))
    # The raw data a sensor with this correction gives (the correction inverted, in numpy).
    f_raw = np.linalg.solve(m_a, f.T).T + b_a
    w_raw = np.linalg.solve(m_g, w.T).T + b_g + f @ g_s.T
    doc = {
        "schema": "sins.imu-calibration/1",
        "convention": "f = M_a (f_raw - b_a); w = M_g (w_raw - b_g - G f)",
        "method": "imucal",
        "source": None,
        "accel": {"bias_m_s2": b_a.tolist(), "matrix": m_a.tolist(), "bias_sigma_m_s2": None,
                  "matrix_sigma": None},
        "gyro": {"bias_rad_s": b_g.tolist(), "matrix": m_g.tolist(),
                 "g_sensitivity_rad_s_per_m_s2": g_s.tolist(), "bias_sigma_rad_s": None,
                 "matrix_sigma": None, "g_sensitivity_sigma_rad_s_per_m_s2": None},
        "covariance": None,
        "sigma_note": None,
        "site": {"latitude_rad": None, "height_m": 0.0, "gravity_m_s2": 9.81},
        "static_intervals": [],
        "rotations": [],
        "quality": {k: None for k in ["pose_norm_rms_m_s2", "pose_norm_max_m_s2",
                                      "gravity_transfer_rms_deg", "gravity_transfer_max_deg",
                                      "held_out_gravity_transfer_rms_deg",
                                      "accel_bias_spread_m_s2"]},
        "warnings": [],
    }
    th, v = sp.apply_calibration(doc, w_raw * dt, f_raw * dt, dt)
    np.testing.assert_allclose(v / dt, f, rtol=0, atol=1e-11)
    np.testing.assert_allclose(th / dt, w, rtol=0, atol=1e-11)
    # The identity leaves the samples as they are (JSON text accepted too).
    ident_doc = json.loads(json.dumps(doc))
    ident_doc["accel"].update(bias_m_s2=[0, 0, 0], matrix=np.eye(3).tolist())
    ident_doc["gyro"].update(bias_rad_s=[0, 0, 0], matrix=np.eye(3).tolist(),
                             g_sensitivity_rad_s_per_m_s2=np.zeros((3, 3)).tolist())
    th, v = sp.apply_calibration(json.dumps(ident_doc), w_raw * dt, f_raw * dt, np.full(n, dt))
    np.testing.assert_array_equal(th, w_raw * dt)
    np.testing.assert_array_equal(v, f_raw * dt)
    # imucal's form of it gives back the same correction.
    back = sp.to_imucal(doc, "m/s^2", "rad/s")
    th2, v2 = sp.apply_calibration(back, w_raw * dt, f_raw * dt, dt)
    np.testing.assert_allclose(v2 / dt, f, rtol=0, atol=1e-11)
    np.testing.assert_allclose(th2 / dt, w, rtol=0, atol=1e-11)


def test_imucal_itself_agrees(imucal_dir):
    """imucal (installed) computes the same calibration and applies our file as we do."""
    pytest.importorskip("imucal")
    pd = pytest.importorskip("pandas")
    from imucal import (
        CalibrationInfo,
        FerrarisCalibration,
        ferraris_regions_from_section_list,
    )

    data = pd.read_csv(imucal_dir / "example_ferraris_session.csv", header=0, index_col=0)
    section_list = pd.read_json(imucal_dir / "example_ferraris_session_list.json").T
    regions = ferraris_regions_from_section_list(data, section_list)
    theirs = FerrarisCalibration().compute(regions, RATE_HZ, from_acc_unit="m/s^2", from_gyr_unit="deg/s")
    dth, dv, dt, sections = session(imucal_dir)
    ours = sp.to_imucal(sp.ferraris(None, dt, dth, dv, sections))
    for k in ["K_a", "R_a", "b_a", "K_g", "R_g", "K_ga", "b_g"]:
        a, b = np.array(ours[k]), getattr(theirs, k)
        assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))) < 1e-12, k
    loaded = CalibrationInfo.from_json(json.dumps(ours))
    cal = loaded.calibrate_df(data.head(50), "m/s^2", "deg/s")
    th, v = sp.apply_calibration(ours, dth[:50], dv[:50], dt)
    np.testing.assert_allclose(cal[["gyr_x", "gyr_y", "gyr_z"]].to_numpy(), th / dt / DEG, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cal[["acc_x", "acc_y", "acc_z"]].to_numpy(), v / dt, rtol=1e-12, atol=1e-12)


def test_bad_input_is_named(imucal_dir):
    dth, dv, dt, sections = session(imucal_dir)
    short = {k: v for k, v in sections.items() if k != "y_rot"}
    with pytest.raises(sp.ImuCalibrationError, match='no "y_rot"'):
        sp.ferraris(None, dt, dth, dv, short)
    # Twice the rate: each turn integrates to half (imucal issue 25).
    with pytest.raises(sp.ImuCalibrationError, match="wrong sample rate"):
        sp.ferraris(None, dt / 2, dth / 2, dv / 2, sections)
    with pytest.raises(sp.ShapeError):
        sp.ferraris(None, dt, dth[:, :2], dv, sections)
    with pytest.raises(sp.NonFiniteError):
        bad = dth.copy()
        bad[3, 1] = np.nan
        sp.ferraris(None, dt, bad, dv, sections)
    doc = sp.ferraris(None, dt, dth, dv, sections)
    other = dict(doc, schema="sins.calibration/1")
    with pytest.raises(sp.ImuCalibrationError, match="sins.calibration/1"):
        sp.apply_calibration(other, dth[:5], dv[:5], dt)
    singular = json.loads(json.dumps(doc))
    singular["gyro"]["matrix"][0] = [0.0, 0.0, 0.0]
    with pytest.raises(sp.ImuCalibrationError, match="singular"):
        sp.apply_calibration(singular, dth[:5], dv[:5], dt)
    assert issubclass(sp.ImuCalibrationError, ValueError)
