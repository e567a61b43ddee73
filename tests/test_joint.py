"""The joint estimator and its Cramér–Rao bound from Python (issue 12, items 3–4): the Monte
Carlo of the navigation-grade paper scenario reaches the bound with honest σ, for commanded
and gyro-measured turns; the bound without data equals the one a calibration reports; bad
inputs raise the documented classes."""

import math

import numpy as np
import pytest

import sins_py as sp

TRIALS = 200
SEED = 0  # the scenario default; see the note in test_monte_carlo_at_the_bound_with_honest_sigma


def _scenario(imu=None):
    return sp.Scenario.paper(imu or sp.ImuErrors.navigation_grade()).with_seed(SEED)


def _config(sc, turns="commanded"):
    return sc.procedure_config(sp.ProcedureConfig(turns=turns, turn_check_rtol=None))


@pytest.fixture(scope="module")
def reports():
    sc = _scenario()
    return {t: sp.monte_carlo_scenario(sc, TRIALS, _config(sc, t), threads=2) for t in ("commanded", "measured")}


def _checked(report):
    out = [q for q in report["attitude"] if q["name"] == "heading"]
    out += [q for q in report["parameters"] if q["name"].startswith(("gyro_bias", "accel_bias"))]
    assert len(out) == 7
    return out


def test_config_defaults_and_new_fields():
    c = sp.ProcedureConfig()
    assert c.model == "joint" and c.report_crlb is False
    assert c.priors["gyro_bias_rad_s"] is None and c.priors["gyro_scale"] == 0.0 and c.priors["table"] is None
    assert set(c.noise) == {"gyro", "accel"}
    assert len(c.reposition) == 2
    for name in ("joint", "paper", "consistent"):
        assert sp.ProcedureConfig(model=name).model == name
    pri = sp.ImuErrors.navigation_grade().priors()
    noise = sp.ImuErrors.navigation_grade().sensor_noise()
    c2 = sp.ProcedureConfig(priors=pri, noise=noise, report_crlb=True,
                            reposition=[{"axis": 2, "angle_rad": math.pi}, None])
    assert c2.priors == pri and c2.noise == noise and c2.report_crlb and c2.reposition[1] is None
    assert sp.ProcedureConfig(priors={"gyro_bias_rad_s": 0.01 * sp.DEG_PER_HOUR}).priors["gyro_bias_rad_s"] == \
        pytest.approx(0.01 * sp.DEG_PER_HOUR)
    assert sp.ProcedureConfig.from_dict(c2.to_dict()) == c2
    assert c2.replace(priors=None).priors == c.priors
    sc = _scenario()
    cfg = _config(sc)
    assert cfg.priors["gyro_bias_rad_s"] > 0 and cfg.noise["gyro"]["white_density"] > 0
    assert cfg.turn_check_rtol is None and cfg.model == "joint"


@pytest.mark.parametrize("kw, match", [
    ({"priors": {"gyro_bias": 1.0}}, "priors"),
    ({"priors": {"gyro_bias_rad_s": -1.0}}, "gyro_bias"),
    ({"priors": 3}, "priors"),
    ({"noise": {"gyro": {"white_density": "x"}}}, "noise"),
    ({"reposition": [{"axis": 7, "angle_rad": 0.0}, None]}, "reposition"),
    ({"model": "best"}, "model"),
])
def test_bad_new_fields_raise_config_error(kw, match):
    with pytest.raises(sp.ConfigError, match=match):
        sp.ProcedureConfig(**kw)


def test_calibration_exposes_new_estimates_and_crlb():
    sc = _scenario()
    d = sp.simulate(sc)
    readings, dur, t0 = _dwell_means(d)
    cal = sp.calibrate_readings(readings, _config(sc), duration_s=dur, t_start_s=t0)
    assert cal.model == "joint"
    assert (len(cal.gyro_scale), len(cal.gyro_misalignment_rad), len(cal.accel_misalignment_rad),
            len(cal.gyro_g_sensitivity)) == (3, 6, 6, 9)
    assert set(cal.values) >= {"gyro_scale", "gyro_misalignment_rad", "accel_misalignment_rad", "gyro_g_sensitivity"}
    b = cal.crlb
    assert set(b) == {"gyro_bias_rad_s", "accel_bias_m_s2", "accel_scale", "gyro_scale", "gyro_misalignment_rad",
                      "accel_misalignment_rad", "gyro_g_sensitivity", "attitude_error_std_rad", "euler_std"}
    assert cal.to_dict()["crlb"] == b
    # The Consistent model estimates none of the new terms, and reports the bound on request.
    c = sp.calibrate_readings(readings, _config(sc).replace(model="consistent"), duration_s=dur)
    assert c.crlb is None
    assert all(e.value is None and e.std_dev == 0.0 for e in c.gyro_g_sensitivity)
    c = sp.calibrate_readings(readings, _config(sc).replace(model="consistent", report_crlb=True), duration_s=dur)
    assert c.crlb is not None and c.crlb["euler_std"][0] > 0


def _dwell_means(d):
    """Per dwell: mean rate and specific force, the averaged time and the interval's start."""
    out, dur, t0 = [], [], []
    for k in np.unique(d["step_index"]):
        sel = (d["step_index"] == k) & ~d["moving"]
        if not sel.any() or d["moving"][d["step_index"] == k].any():
            continue
        t = d["dt_s"][sel].sum()
        out.append([d["dtheta_rad"][sel].sum(0) / t, d["dv_m_s"][sel].sum(0) / t])
        dur.append(t)
        t0.append(d["t_s"][sel][0] - d["dt_s"][sel][0])
    return np.array(out), np.array(dur), np.array(t0)


def test_bound_without_data_equals_the_reported_one():
    nav = _scenario()
    cfg = _config(nav)
    # Noise-free readings of the same design: a perfect IMU on the same schedule (the true
    # attitudes), timed as the design times them: 60 s dwells, 3.25 s turns, the
    # repositioning turn scaled by its angle.
    d = sp.simulate(_scenario(sp.ImuErrors()))
    readings, dur, _ = _dwell_means(d)
    assert readings.shape == (10, 2, 3)
    np.testing.assert_allclose(dur, 60.0, rtol=0, atol=1e-9)
    turn_s = 3.25
    turns = [0.0] + [turn_s] * 4 + [turn_s * abs(cfg.reposition[0]["angle_rad"] / cfg.delta_rad)] + [turn_s] * 4
    t_start = np.cumsum(turns) + 60.0 * np.arange(10)
    c0 = d["dcm"][np.flatnonzero(~d["moving"])[0]]
    bound = sp.cramer_rao_bound(cfg, initial_attitude=c0, dwell_s=60.0, turn_s=turn_s)
    heading_arcmin = bound["euler_std"][0] / sp.ARCMIN
    assert 2.0 <= heading_arcmin <= 3.5
    cal = sp.calibrate_readings(readings, cfg, duration_s=np.full(10, 60.0), t_start_s=t_start)
    for key, ref in bound.items():
        np.testing.assert_allclose(cal.crlb[key], ref, rtol=1e-6, atol=0, err_msg=key)
    # The same from an Attitude.
    att = sp.cramer_rao_bound(cfg, sp.Attitude(c0), 60.0, turn_s)
    np.testing.assert_allclose(att["euler_std"], bound["euler_std"], rtol=1e-12)


@pytest.mark.parametrize("turns", ["commanded", "measured"])
def test_monte_carlo_at_the_bound_with_honest_sigma(reports, turns):
    r = reports[turns]
    assert r["schema"] == "sins.mc/1" and r["trials"] == TRIALS and r["seed"] == SEED
    assert (r["mode"], r["model"], r["turns"]) == ("readings", "joint", turns)
    # 200 trials estimate an RMS to about ±5 % (1σ): the ±12 % band is about 2.4σ per
    # quantity (with seed 2018, accel_bias_x comes out at 1.13).
    heading = next(q for q in r["attitude"] if q["name"] == "heading")
    assert heading["unit"] == "arcmin"
    assert heading["rms"] <= 1.1 * heading["mean_crlb"], heading
    for q in _checked(r):
        assert abs(q["rms"] / q["mean_sigma"] - 1) <= 0.12, q
    # and the estimator beats the two-vector method on the last position
    assert heading["rms"] < r["two_vector_rms_arcmin"][0]


def _same(a, b):
    """Two reports of the same trials: equal bit for bit (sins_cli sums fixed chunks of trials
    in trial order, whatever the threads)."""
    fa, fb = _flat(a), _flat(b)
    assert fa.keys() == fb.keys()
    for k, v in fa.items():
        assert v == fb[k], k


def test_monte_carlo_is_deterministic(reports):
    sc = _scenario()
    cfg = _config(sc)
    _same(sp.monte_carlo_scenario(sc, TRIALS, cfg, threads=2), reports["commanded"])
    _same(sp.monte_carlo_scenario(sc, TRIALS, cfg, threads=1), reports["commanded"])
    # config=None is the scenario's configuration with the turn check off
    _same(sp.monte_carlo_scenario(sc, 20, threads=2), sp.monte_carlo_scenario(sc, 20, cfg, threads=2))
    other = sp.monte_carlo_scenario(sc.with_seed(SEED + 1), 20, cfg, threads=2)
    assert other["attitude"][0]["rms"] != sp.monte_carlo_scenario(sc, 20, cfg, threads=2)["attitude"][0]["rms"]


def _flat(report):
    out = {k: v for k, v in report.items() if k not in ("attitude", "parameters", "two_vector_rms_arcmin")}
    for group in ("attitude", "parameters"):
        for q in report[group]:
            out.update({(q["name"], k): v for k, v in q.items()})
    out.update({("two_vector", i): v for i, v in enumerate(report["two_vector_rms_arcmin"])})
    return out


def test_monte_carlo_counts_refused_trials_and_leaves_them_out():
    # Two Gauss–Newton passes, and the eight damped (Levenberg–Marquardt) steps that then
    # follow, are too few for some of the consumer MEMS grade's trials (6 of these 40, the
    # first trial 3): those are refused, counted and named, the figures are over the others.
    # (The industrial grade's trials, which four passes once left, the damped solve settles.)
    sc = sp.Scenario.paper(sp.ImuErrors.consumer_mems())
    cfg = sc.procedure_config(sp.ProcedureConfig(turn_check_rtol=None, joint_max_passes=2))
    r = sp.monte_carlo_scenario(sc, 40, cfg, threads=2)
    assert 0 < r["refused"] < 40
    assert "did not converge" in r["first_refused_error"]
    assert "Levenberg–Marquardt" in r["first_refused_error"]
    k = r["first_refused_trial"]
    # The trials before it are kept; it is refused among the first k + 1 as among the 40 (alone,
    # trial 0 is the run's error).
    if k == 0:
        with pytest.raises(sp.ConvergenceError):
            sp.monte_carlo_scenario(sc, 1, cfg, threads=1)
    else:
        assert "refused" not in sp.monte_carlo_scenario(sc, k, cfg, threads=2)
        first = sp.monte_carlo_scenario(sc, k + 1, cfg, threads=2)
        assert (first["refused"], first["first_refused_trial"]) == (1, k)
    assert all(math.isfinite(q["rms"]) for q in r["attitude"])
    ok = sp.monte_carlo_scenario(_scenario(), 4, threads=1)
    assert "refused" not in ok and "first_refused_trial" not in ok
    # A run of nothing but refused trials raises the first one's error: seed 1's trial 0 is
    # refused with two passes.
    with pytest.raises(sp.ConvergenceError, match="2 Gauss–Newton passes"):
        sp.monte_carlo_scenario(sc.with_seed(1), 1, cfg, threads=1)


def test_monte_carlo_samples_mode_runs():
    sc = _scenario()
    r = sp.monte_carlo_scenario(sc, 2, mode="samples", threads=2)
    assert r["mode"] == "samples" and r["trials"] == 2


@pytest.mark.parametrize("kw, match", [
    ({"trials": 0}, "trials"),
    ({"trials": -5}, "trials"),
    ({"trials": 10**30}, "trials"),
    ({"trials": 2.5}, "trials"),
    ({"trials": True}, "trials"),
    ({"trials": 2, "threads": 5000}, "threads"),
    ({"trials": 2, "threads": 0}, "threads"),
    ({"trials": 2, "threads": -1}, "threads"),
    ({"trials": 2, "threads": 2**80}, "threads"),
    ({"trials": 2, "mode": "bogus"}, "mode"),
])
def test_monte_carlo_bad_inputs(kw, match):
    with pytest.raises(sp.ConfigError, match=match):
        sp.monte_carlo_scenario(_scenario(), **kw)


@pytest.mark.parametrize("kw, exc", [
    ({"dwell_s": 0.0}, sp.ConfigError),
    ({"dwell_s": float("nan")}, sp.ConfigError),
    ({"turn_s": -1.0}, sp.ConfigError),
    ({"initial_attitude": 2 * np.eye(3)}, sp.NotRotationError),
    ({"initial_attitude": np.eye(2)}, sp.ShapeError),
])
def test_bound_bad_inputs(kw, exc):
    with pytest.raises(exc):
        sp.cramer_rao_bound(_config(_scenario()), **kw)


@pytest.mark.parametrize("edit, what", [
    (lambda dur, err: (dur * 0.0, err), "duration_s"),
    (lambda dur, err: (-dur, err), "duration_s"),
    (lambda dur, err: (dur, err - 1e-9), "std_err"),
    (lambda dur, err: (dur, err + 1e300), "std_err"),
])
def test_readings_no_static_position_gives_are_refused(edit, what):
    """A zero or negative duration and negative or absurd standard errors are a
    ProcedureError naming the field, not a calibration of nonsense (reliability issue)."""
    sc = _scenario()
    readings, dur, _ = _dwell_means(sp.simulate(sc))
    dur, err = edit(np.asarray(dur, dtype=float), np.zeros_like(readings))
    with pytest.raises(sp.ProcedureError, match=what):
        sp.calibrate_readings(readings, _config(sc), duration_s=dur, std_err=err)
