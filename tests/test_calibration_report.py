"""The ``sins.calibration/1`` report of ``sins calibrate --json`` on a simulated log.

* The document validates against ``docs/schemas/sins.calibration-1.schema.json``.
* Every parameter the ``Calibration`` holds is in it (biases, scale factors, misalignments,
  g-sensitivity), each with σ and, on a simulated log, the truth beside it.
* The estimates equal the ``Calibration`` that ``sins_py`` computes from the same samples
  with the same configuration, to the unit conversion's rounding.
* The text report prints every estimated group and marks an estimate the data do not
  determine as the prior.
"""

import json
import pathlib
import subprocess

import numpy as np
import pytest

import sins_py as sp

jsonschema = pytest.importorskip("jsonschema")

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "docs" / "schemas" / "sins.calibration-1.schema.json"

GROUPS = {
    # report key: (Calibration attribute, SI per report unit, count)
    "gyro_bias_deg_h": ("gyro_bias_rad_s", sp.DEG_PER_HOUR, 3),
    "accel_bias_ug": ("accel_bias_m_s2", sp.MICRO_G, 3),
    "accel_scale_ppm": ("accel_scale", 1e-6, 3),
    "gyro_scale_ppm": ("gyro_scale", 1e-6, 3),
    "gyro_misalignment_urad": ("gyro_misalignment_rad", 1e-6, 6),
    "accel_misalignment_urad": ("accel_misalignment_rad", 1e-6, 6),
    "gyro_g_sensitivity_deg_h_per_g": ("gyro_g_sensitivity", sp.DEG_PER_HOUR / sp.G0, 9),
}


@pytest.fixture(scope="module")
def session(sins_bin, tmp_path_factory):
    """A simulated navigation-grade session on the paper's schedule with 20-s dwells."""
    d = tmp_path_factory.mktemp("report")
    sc = sp.Scenario.paper(sp.ImuErrors.navigation_grade(), sp.PaperSchedule(dwell_s=20.0))
    scenario = d / "sc.toml"
    scenario.write_text(sc.to_toml())
    log = d / "run.mcap"
    subprocess.run(
        [sins_bin, "simulate", "--scenario", str(scenario), "-o", str(log), "-q"], check=True
    )
    return sc, log


def calibrate(sins_bin, log, *extra):
    out = subprocess.run(
        [sins_bin, "calibrate", str(log), *extra], check=True, capture_output=True, text=True
    )
    return out.stdout


def test_json_has_every_estimate_and_validates(sins_bin, session):
    sc, log = session
    doc = json.loads(calibrate(sins_bin, log, "--json"))
    jsonschema.Draft202012Validator(json.loads(SCHEMA.read_text())).validate(doc)
    assert doc["model"] == "joint"
    for key, (_, _, n) in GROUPS.items():
        assert len(doc[key]) == n, key
        for p in doc[key]:
            # A simulated log: the truth beside every parameter.
            assert "truth" in p, key
    # The joint model estimates the gyro scale factors and misalignments: values, finite σ.
    for key in ["gyro_scale_ppm", "gyro_misalignment_urad", "accel_misalignment_urad"]:
        assert all(p["value"] is not None and p["std_dev"] > 0 for p in doc[key]), key
    # Honest σ on the observable ones of a seeded run (at least the biases and the
    # accelerometer scale factors, which 20-s dwells determine).
    z = [p["error_sigmas"] for k in GROUPS for p in doc[k] if p["observable"] and "error_sigmas" in p]
    assert len(z) >= 9
    assert max(abs(v) for v in z) < 4.5, z


def test_json_equals_the_python_calibration(sins_bin, session):
    sc, log = session
    doc = json.loads(calibrate(sins_bin, log, "--json"))
    run = sp.simulate(sc)
    cfg = sc.procedure_config(sp.ProcedureConfig())
    cal = sp.calibrate_samples(
        run["t_s"], run["dt_s"], run["dtheta_rad"], run["dv_m_s"], config=cfg,
        step_index=run["step_index"], moving=run["moving"], schedule=sc.schedule,
    )
    for key, (attr, unit, _) in GROUPS.items():
        for p, e in zip(doc[key], getattr(cal, attr)):
            assert p["observable"] == e.observable, key
            if e.value is None:
                assert p["value"] is None, key
            else:
                assert p["value"] == pytest.approx(e.value / unit, rel=1e-9, abs=1e-12), key
                assert p["std_dev"] == pytest.approx(e.std_dev / unit, rel=1e-9), key
    h = np.degrees(cal.euler[0]) % 360.0
    assert doc["heading_pitch_roll_deg"][0] % 360.0 == pytest.approx(h, abs=1e-9)


def test_text_prints_every_group_and_marks_priors(sins_bin, session):
    _, log = session
    text = calibrate(sins_bin, log)
    for name in ["gyro bias", "accel bias", "accel scale", "gyro scale", "gyro misalign",
                 "accel misalign", "gyro g-sens"]:
        assert name in text, name
    doc = json.loads(calibrate(sins_bin, log, "--json"))
    priors = sum(
        1 for k in GROUPS for p in doc[k] if p["value"] is not None and not p["observable"]
    )
    assert text.count("not determined by the data") == priors
    # The paper's model estimates no misalignments: said once, not printed as numbers.
    paper = calibrate(sins_bin, log, "--model", "paper")
    assert "not estimated by the paper model" in paper
    assert "gyro misalign" not in paper.split("not estimated")[0]
