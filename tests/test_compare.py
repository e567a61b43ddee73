"""``benches/compare.py`` — the side-by-side timing the README's performance table quotes —
runs to the end and prints every group with its ratios (no cargo: the Python rows only). It
asserts no timing: only that the script a user runs works and says what it measures."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_compare_runs_and_prints_every_group():
    out = subprocess.run([sys.executable, str(ROOT / "benches" / "compare.py"), "--no-cargo",
                          "--rounds", "1", "--batch", "1000", "--allan-seconds", "60"],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    for title in ["Paper procedure alone", "Readings-level Monte Carlo trial, Paper model",
                  "the default estimator (joint), navigation grade",
                  "The default estimator (joint) alone", "Sample-level IMU error simulator",
                  "Allan deviation, six channels"]:
        assert title in text, title
    # Every group compares sins with the best baseline and with vectorised numpy.
    assert text.count("× best baseline") == 6
    assert text.count("× numpy batched") == 6
    for row in ["sins_py.monte_carlo_scenario, 1 thread", "numpy batched",
                "sins_py.calibrate_readings_batch (one call)"]:
        assert row in text, row
