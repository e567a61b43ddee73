"""The Python bindings give the numbers the Rust crates give, for the same inputs.

The reference file is written by the Rust test ``crates/sins-py/tests/reference.rs`` (run by
``cargo test --workspace``, the first step of ``scripts/test.sh``) under the cargo target
directory. When it is missing this test runs that one Rust test itself; without cargo it is
skipped (a failure under ``CI=true``).
"""

import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import sins_py as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _target_dir():
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    return pathlib.Path(json.loads(out)["target_directory"])


@pytest.fixture(scope="module")
def ref():
    if shutil.which("cargo") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("cargo is needed for the Rust reference outputs")
        pytest.skip("cargo not available: no Rust reference outputs")
    path = _target_dir() / "tmp" / "sins-py-reference" / "core.json"
    # Rewrite a file written by an older version of the Rust test (it lacks the newer cases) or
    # before the extension under test was built (it may hold an older code's numbers).
    extension = pathlib.Path(sp._sins_py.__file__)
    if (not path.exists()
            or path.stat().st_mtime < extension.stat().st_mtime
            or not {"procedure", "pipeline"} <= json.loads(path.read_text()).keys()):
        subprocess.run(
            ["cargo", "test", "-p", "sins-py", "--test", "reference"],
            cwd=ROOT, check=True, capture_output=True,
        )
    return json.loads(path.read_text())


def _num(x):
    return np.inf if x == "inf" else (-np.inf if x == "-inf" else x)


def test_two_vector_batch_and_single_equal_rust(ref):
    for case in ref["two_vector"]:
        f = np.array(case["f_s"])
        w = np.array(case["w_s"])
        want = np.array(case["dcm"])
        # Bit for bit: the same Rust function on the same float64 inputs.
        np.testing.assert_array_equal(sp.two_vector(f, w, case["frame"]), want)
        for i in range(len(f)):
            np.testing.assert_array_equal(sp.two_vector(f[i], w[i], frame=case["frame"]), want[i])


def test_error_model_and_attitude_conversions_equal_rust(ref):
    for case in ref["two_vector"]:
        lat, h, g = case["site"]
        site = sp.Site(lat, h, g)
        frame = case["frame"]
        dcm = np.array(case["dcm"])
        for i, m in enumerate(case["model"]):
            truth = sp.Attitude.from_euler(*m["euler_true"], frame=frame)
            np.testing.assert_array_equal(truth.dcm, np.array(m["truth_dcm"]))
            np.testing.assert_array_equal(sp.euler_to_dcm(m["euler_true"], frame), truth.dcm)
            e = sp.two_vector_error_model(truth, site, m["accel_bias_s"], m["gyro_bias_s"])
            np.testing.assert_array_equal(e.phi.phi_onhe_rad, m["phi_onhe_rad"])
            np.testing.assert_array_equal(e.euler_rad, m["euler_error_rad"])
            est = sp.Attitude(dcm[i], frame)
            np.testing.assert_array_equal(est.euler, m["estimate_euler"])
            np.testing.assert_array_equal(est.quaternion, m["estimate_quaternion_wxyz"])
            np.testing.assert_array_equal(est.error_to(truth).phi_onhe_rad, m["error_to_truth"])
        # the batch conversions agree with the per-attitude ones
        eul = sp.dcm_to_euler(dcm, frame)
        np.testing.assert_array_equal(eul, [m["estimate_euler"] for m in case["model"]])
        q = sp.dcm_to_quaternion(dcm)
        np.testing.assert_array_equal(q, [m["estimate_quaternion_wxyz"] for m in case["model"]])


def test_greville_equals_rust(ref):
    for case in ref["greville"]:
        a = np.array(case["a"])
        pinv, rank, dependent = sp.greville(a)
        assert rank == case["rank"]
        assert dependent.tolist() == case["dependent"]
        assert sp.greville_default_tolerance(*a.shape) == case["tol"]
        want = np.array(case["pinv"])
        # The binding runs the core's dynamic-size recursion, the fixed-size one's operations in
        # the same order: the same numbers to the last bit.
        np.testing.assert_array_equal(pinv, want)
        np.testing.assert_array_equal(sp.greville_pinv(a), pinv)


def test_lsq_solve_equals_rust(ref):
    c = ref["lsq"]
    sol = sp.lsq_solve(c["h"], c["y"], c["weights"], sp.LsqConfig(noise_sigma=c["noise_sigma"]))
    assert sol.rank == c["rank"] and sol.rows == c["rows"]
    assert sol.observable.tolist() == c["observable"]
    np.testing.assert_array_equal(sol.x, c["x"])
    np.testing.assert_array_equal(sol.singular_values, c["singular_values"])
    np.testing.assert_array_equal(sol.std_dev, [_num(x) for x in c["std_dev"]])
    np.testing.assert_array_equal(sol.null_space_share, c["null_space_share"])
    np.testing.assert_array_equal(sol.covariance, c["covariance"])
    assert sol.rss == c["rss"] and sol.residual_rms == c["residual_rms"]
    assert sol.condition_number == _num(c["condition_number"])


def test_simulator_equals_rust_same_seed(ref):
    c = ref["simulator"]
    sc = sp.Scenario.from_json(c["scenario_json"])
    assert (sc.seed, sc.trial) == (7, 3)
    d = sp.simulate(sc, max_samples=len(c["t_s"]))
    for key in ("t_s", "dtheta_rad", "dv_m_s", "dcm", "gyro_bias_rad_s"):
        np.testing.assert_array_equal(d[key], np.array(c[key]), err_msg=key)
    # and the stream is deterministic across calls and pickling
    again = sp.simulate(__import__("pickle").loads(__import__("pickle").dumps(sc)), max_samples=len(c["t_s"]))
    np.testing.assert_array_equal(again["dtheta_rad"], d["dtheta_rad"])


def _cal_equal(got, want):
    """A Calibration.to_dict() against the Rust reference layout, bit for bit."""
    for name in ("gyro_bias_rad_s", "accel_bias_m_s2", "accel_scale"):
        for g, w in zip(got[name], want[name]):
            assert g["value"] == w["value"] and g["observable"] == w["observable"], name
            assert g["std_dev"] == _num(w["std_dev"]), name
    assert got["frame"] == want["frame"]
    for key in ("dcm", "euler_rad", "predicted_error_std_rad", "two_vector_dcm"):
        np.testing.assert_array_equal(np.array(got[key]), np.array(want[key]), err_msg=key)
    assert len(got["series"]) == len(want["series"])
    for g, w in zip(got["series"], want["series"]):
        w = dict(w, condition_number=_num(w["condition_number"]))
        assert g == w


def test_procedure_equals_rust(ref):
    for case in ref["procedure"]:
        cfg = sp.ProcedureConfig(model=case["model"], series3=case["series3"])
        readings = np.array(case["readings"])
        cal = sp.calibrate_readings(readings, cfg, duration_s=case["duration_s"])
        _cal_equal(cal.to_dict(), case["calibration"])
        # and fed one position at a time
        p = sp.Procedure(cfg)
        for r in readings:
            s, i = p.expected
            p.feed(s, i, r[0], r[1], case["duration_s"])
        _cal_equal(p.finish().to_dict(), case["calibration"])


def test_sample_path_equals_rust(ref):
    c = ref["pipeline"]
    sc = sp.Scenario.from_json(c["scenario_json"])
    d = sp.simulate(sc)
    for case in c["cases"]:
        cal = sp.calibrate_samples(d["t_s"], d["dt_s"], d["dtheta_rad"], d["dv_m_s"],
                                   sp.ProcedureConfig(model=case["model"]), step_index=d["step_index"],
                                   moving=d["moving"], schedule=sc.schedule)
        _cal_equal(cal.to_dict(), case["calibration"])
