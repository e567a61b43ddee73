"""The paper's experiment from Python: the Monte Carlo arrays against the report of
``paper_experiment`` (same conditions, trials and seed), determinism across thread counts, bad
conditions, and the GIL released while the trials run."""

import math
import threading
import time

import numpy as np
import pytest

import sins_py as sp

METHODS = ("two_vector", "paper", "consistent", "consistent_gyro_turns")
KEYS = ("azimuth_arcmin", "vertical_arcmin", "gyro_bias_deg_h", "accel_bias_g")
TRIALS, SEED = 6, 11


def _rms(xs):
    # Left to right, as the Rust report sums: the same float64 operations in the same order.
    s = 0.0
    for x in xs:
        s += float(x) * float(x)
    return math.sqrt(s / max(len(xs), 1))


@pytest.fixture(scope="module")
def report():
    return sp.paper_experiment(trials=TRIALS, seed=SEED, fast=True)


def test_report_is_the_cli_json(report):
    assert report["schema"] == "sins.paper/1"
    assert report["conditions"]["monte_carlo_trials"] == TRIALS and report["conditions"]["seed"] == SEED
    assert report["conditions"]["mode"] == "readings" and report["samples_simulated"] == 0
    assert [r["table_errors"] for r in report["results"]] == ["none", "per_turn", "encoder", "systematic"]
    assert [m["method"] for m in report["results"][0]["methods"]] == list(METHODS)
    assert report["paper_two_vector"]["azimuth_arcmin"] == 5.0


def test_monte_carlo_rms_equals_the_report(report):
    for res in report["results"]:
        mc = sp.monte_carlo(trials=TRIALS, seed=SEED, table_errors=res["table_errors"], mode="readings")
        assert mc["samples_simulated"] == 0
        for m in res["methods"]:
            arrays = mc[m["method"]]
            for key in KEYS:
                a = arrays[key]
                assert a.shape == (TRIALS,)
                want = m["rms"][key]
                if want is None:  # not applicable (two-vector) or unobservable (inf in Rust)
                    assert np.isnan(a).all() or np.isinf(a).any(), (m["method"], key)
                    continue
                # bit for bit: the same trials, the same sum
                assert _rms(a) == want, (res["table_errors"], m["method"], key)
    # and the proposed method beats the two-vector one in azimuth, as in the paper
    mc = sp.monte_carlo(trials=TRIALS, seed=SEED, table_errors="per_turn")
    assert _rms(mc["consistent"]["azimuth_arcmin"]) < _rms(mc["two_vector"]["azimuth_arcmin"])
    assert np.isnan(mc["two_vector"]["gyro_bias_deg_h"]).all()


def test_monte_carlo_is_deterministic_across_threads():
    a = sp.monte_carlo(trials=5, seed=3, table_errors="encoder", threads=1)
    b = sp.monte_carlo(trials=5, seed=3, table_errors="encoder", threads=2)
    c = sp.monte_carlo(trials=5, seed=4, table_errors="encoder")
    for m in METHODS:
        for k in KEYS:
            np.testing.assert_array_equal(a[m][k], b[m][k])
    assert not np.array_equal(a["paper"]["azimuth_arcmin"], c["paper"]["azimuth_arcmin"])
    assert sp.monte_carlo(trials=0)["paper"]["azimuth_arcmin"].shape == (0,)


def test_samples_mode_equals_readings_mode():
    kw = dict(trials=2, seed=5, table_errors="systematic", dwell_s=2.0, sample_rate_hz=50.0)
    r = sp.monte_carlo(mode="readings", **kw)
    s = sp.monte_carlo(mode="samples", **kw)
    assert s["samples_simulated"] > 0
    for m in METHODS:
        np.testing.assert_allclose(s[m]["azimuth_arcmin"], r[m]["azimuth_arcmin"], rtol=1e-3, atol=1e-3)


@pytest.mark.parametrize("kw, match", [
    ({"table_errors": "wobbly"}, "table_errors"),
    ({"mode": "fast"}, "mode"),
    ({"latitude_deg": 89.5}, "latitude_deg"),
    ({"gyro_bias_deg_h": -0.01}, "gyro_bias_deg_h"),
    ({"turn_error_mrad": float("nan")}, "turn_error_mrad"),
    ({"dwell_s": 0.0}, "dwell_s"),
    ({"threads": 0}, "threads"),
])
def test_bad_conditions_raise_config_error(kw, match):
    with pytest.raises(sp.ConfigError, match=match):
        sp.monte_carlo(trials=1, **kw)


def test_python_runs_while_monte_carlo_runs():
    """While one thread is inside monte_carlo, the main thread keeps executing Python bytecode
    (with the GIL held it would be frozen until the call returned)."""
    started = threading.Event()

    def work():
        started.set()
        # Sized to last far longer than the 10 ms below on any machine (~0.1 ms a trial).
        sp.monte_carlo(trials=3000, table_errors="per_turn", threads=1)

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    time.sleep(0.01)
    ticks = 0
    while t.is_alive():
        ticks += 1
    t.join()
    assert ticks > 1000, ticks


def test_monte_carlo_methods_subset():
    """A method run alone gives the numbers it gives among all four; the others are absent."""
    full = sp.monte_carlo(trials=6, table_errors="per_turn", threads=2)
    one = sp.monte_carlo(trials=6, table_errors="per_turn", threads=1, methods=["paper"])
    assert set(one) == {"paper", "samples_simulated"}
    for key, col in full["paper"].items():
        np.testing.assert_array_equal(one["paper"][key], col, err_msg=key)
    two = sp.monte_carlo(trials=6, table_errors="per_turn", methods=["consistent", "two_vector"])
    assert set(two) == {"consistent", "two_vector", "samples_simulated"}
    np.testing.assert_array_equal(two["two_vector"]["azimuth_arcmin"],
                                  full["two_vector"]["azimuth_arcmin"])
    with pytest.raises(sp.ConfigError, match="methods"):
        sp.monte_carlo(trials=2, methods=["papper"])
    with pytest.raises(sp.ConfigError, match="empty"):
        sp.monte_carlo(trials=2, methods=[])
