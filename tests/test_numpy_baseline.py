"""The numpy baseline of the paper's procedure (``benches/numpy_baseline.py``, the reference of
``benches/compare.py``) gives the numbers of the Rust ``Paper`` model on the same readings.

The readings and the Rust results come from the example program
``benches/examples/paper_readings_json.rs`` (run with ``cargo run --release``; the readings
are those of the first Monte Carlo trials of the paper's experiment). Without cargo the test is
skipped (a failure under ``CI=true``).
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benches"))

import numpy_baseline as nb  # noqa: E402

TRIALS = 8


@pytest.fixture(scope="module")
def rust():
    if shutil.which("cargo") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("cargo is needed for the Rust side of the comparison")
        pytest.skip("cargo not available")
    out = subprocess.run(
        ["cargo", "run", "--quiet", "--release", "-p", "sins-benches",
         "--example", "paper_readings_json", "--", str(TRIALS)],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)


def _numpy(cfg, trial):
    readings = {
        (r["series"], r["index"]): (np.array(r["rate_rad_s"]), np.array(r["specific_force_m_s2"]))
        for r in trial["readings"]
    }
    return nb.calibrate(
        readings, cfg["latitude_rad"], cfg["gravity_m_s2"], cfg["delta_rad"], cfg["n_turns"],
        earth_rate_rad_s=float(np.linalg.norm(cfg["earth_rate_onhe_rad_s"])),
    )


@pytest.mark.parametrize(
    "key, unit",
    [("gyro_bias_rad_s", nb.GYRO_UNIT_RAD_S), ("accel_bias_m_s2", nb.ACCEL_UNIT_M_S2),
     ("accel_scale", nb.SCALE_UNIT)],
)
def test_calibration_equals_rust(rust, key, unit):
    assert len(rust["trials"]) == TRIALS
    for trial in rust["trials"]:
        got = _numpy(rust["config"], trial)[key]
        want = trial["rust"][key]
        # Same parameters unobservable (None) on both sides ...
        assert [g is None for g in got] == [w is None for w in want], (trial["trial"], key)
        # ... and the observable ones equal to far below their size: Greville (Rust) and the SVD
        # pseudo-inverse (numpy) differ by rounding amplified by the conditioning of H.
        for g, w in zip(got, want):
            if w is not None:
                assert abs(g - w) <= 1e-6 * unit, (trial["trial"], key, g, w)


def test_final_attitude_equals_rust(rust):
    for trial in rust["trials"]:
        got = _numpy(rust["config"], trial)["dcm_onhe"]
        np.testing.assert_allclose(got, np.array(trial["rust"]["dcm_onhe"]), rtol=0, atol=1e-12)


def test_numpy_monte_carlo_runs():
    # The generator and the procedure together, as compare.py times them.
    assert np.isfinite(nb.monte_carlo(3))
