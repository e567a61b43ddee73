"""The procedure from Python: ProcedureConfig (keywords, attributes, repr, pickling), feeding
positions one by one against the batch call, the readings path against the sample path on the
same noise-free run, the Calibration's estimates with observability, and the documented
exception for every bad input."""

import pickle

import numpy as np
import pytest

import sins_py as sp


def _run(dwell_s=10.0):
    sc = sp.Scenario.paper(sp.ImuErrors.paper([1, -1, 1, -1, 1, 1, -1, 1, -1]), sp.PaperSchedule(dwell_s=dwell_s))
    return sc, sp.simulate(sc)


def _dwell_means(sc, d):
    """The mean readings of every dwell of series 1 and 2 (in the procedure's order), averaged
    here in numpy from the simulated samples."""
    out, dur = [], []
    for k, step in enumerate(sc.schedule.to_dict()["steps"]):
        if step["kind"] != "dwell" or step["series"] not in (1, 2):
            continue
        sel = (d["step_index"] == k) & ~d["moving"]
        t = d["dt_s"][sel].sum()
        out.append([d["dtheta_rad"][sel].sum(0) / t, d["dv_m_s"][sel].sum(0) / t])
        dur.append(t)
    return np.array(out), np.array(dur)


def test_config_keywords_attributes_repr_pickle():
    c = sp.ProcedureConfig()
    assert (c.model, c.turns, c.n_turns, c.series3, c.output_frame) == ("joint", "commanded", 4, False, sp.LocalFrame.ONHE)
    assert c.delta_rad == pytest.approx(np.pi / 8) and c.turn_check_rtol == 0.3 and c.positions == 10
    np.testing.assert_array_equal(c.q_sensor_from_platform, np.eye(3))
    assert c.site.latitude_rad == pytest.approx(np.radians(60))
    q = sp.euler_to_dcm([0.1, 0.2, 0.3])
    c2 = sp.ProcedureConfig(model="paper", series3=True, turns="measured", output_frame="NED", n_turns=5,
                            delta_rad=0.3, q_sensor_from_platform=q, site=sp.Site(0.5, 100.0),
                            scales={"gyro_bias_rad_s": 1e-7}, turn_check_rtol=None, gyro_quantization_rad=1e-8)
    assert (c2.model, c2.series3, c2.turns, c2.output_frame.name, c2.n_turns, c2.positions) == ("paper", True, "measured", "NED", 5, 18)
    assert c2.turn_check_rtol is None and c2.scales["gyro_bias_rad_s"] == 1e-7
    assert c2.scales["accel_scale"] == c.scales["accel_scale"]
    np.testing.assert_array_equal(c2.q_sensor_from_platform, q)
    for cfg in (c, c2):
        assert pickle.loads(pickle.dumps(cfg)) == cfg
        assert sp.ProcedureConfig.from_dict(cfg.to_dict()) == cfg
        assert eval(repr(cfg), {"ProcedureConfig": sp.ProcedureConfig, "Site": sp.Site}) == cfg
    assert c2.replace(model="consistent").model == "consistent" and c2.replace().to_dict() == c2.to_dict()
    assert c != c2


@pytest.mark.parametrize("kw, match", [
    ({"modle": "paper"}, "unknown field"),
    ({"model": "best"}, "model"),
    ({"turns": "guessed"}, "turns"),
    ({"n_turns": 0}, "n_turns"),
    ({"n_turns": 17}, "n_turns"),
    ({"delta_rad": float("nan")}, "delta_rad"),
    ({"q_sensor_from_platform": 2 * np.eye(3)}, "rotation"),
    ({"scales": {"gyro_bias": 1.0}}, "scales"),
    ({"scales": {"gyro_bias_rad_s": -1.0}}, "scales.gyro_bias_rad_s"),
    ({"site": {"latitude_rad": 1.5700}}, "latitude"),
    ({"iterations": 0}, "iterations"),
    ({"joint_max_passes": 0}, "joint_max_passes"),
    ({"joint_max_passes": 101}, "joint_max_passes"),
    ({"delta_rad": "big"}, "delta_rad"),
])
def test_bad_config_raises_config_error(kw, match):
    with pytest.raises(sp.ConfigError, match=match):
        sp.ProcedureConfig(**kw)


def test_feeding_one_by_one_equals_the_batch_call():
    sc, d = _run()
    readings, dur = _dwell_means(sc, d)
    assert readings.shape == (10, 2, 3)
    for model in ("paper", "consistent"):
        cfg = sp.ProcedureConfig(model=model)
        p = sp.Procedure(cfg)
        for k, r in enumerate(readings):
            assert p.expected == (1 + k // 5, k % 5)
            p.feed(1 + k // 5, k % 5, r[0], r[1], dur[k])
        assert p.expected is None
        one = p.finish().to_dict()
        batch = sp.calibrate_readings(readings, cfg, duration_s=dur).to_dict()
        assert one == batch
        p.reset()
        assert p.expected == (1, 0)


def test_readings_path_equals_sample_path():
    """The same noise-free run two ways: dwell means averaged in numpy → calibrate_readings, and
    the samples through the Rust filters → calibrate_samples (with table state, and by static
    detection). Only the rounding of the averaging differs."""
    sc, d = _run()
    readings, dur = _dwell_means(sc, d)
    for model in ("paper", "consistent"):
        cfg = sp.ProcedureConfig(model=model)
        a = sp.calibrate_readings(readings, cfg, duration_s=dur)
        b = sp.calibrate_samples(d["t_s"], d["dt_s"], d["dtheta_rad"], d["dv_m_s"], cfg,
                                 step_index=d["step_index"], moving=d["moving"], schedule=sc.schedule)
        c = sp.calibrate_samples(d["t_s"], d["dt_s"], d["dtheta_rad"], d["dv_m_s"], cfg)
        for other in (b, c):
            np.testing.assert_allclose(other.euler, a.euler, rtol=0, atol=1e-11)
            np.testing.assert_allclose(other.attitude.dcm, a.attitude.dcm, rtol=0, atol=1e-11)
            for name in a.values:
                np.testing.assert_array_equal(other.observable[name], a.observable[name])
                np.testing.assert_allclose(other.values[name], a.values[name], rtol=1e-6, atol=1e-12)
        # the truth: the true attitude at the last dwell, errors well below the two-vector one
        truth = sp.Attitude(d["dcm"][~d["moving"] & (d["series"] == 2)][-1])
        err = a.attitude.error_to(truth)
        assert err.angle_rad < 1.0 * sp.ARCMIN


def test_calibration_estimates_and_observability():
    sc, d = _run()
    readings, dur = _dwell_means(sc, d)
    cal = sp.calibrate_readings(readings, sp.ProcedureConfig(model="paper"), duration_s=dur)
    # Series 2 turns about OX: the x accelerometer's bias and scale are not observable.
    ax, sx = cal.accel_bias_m_s2[0], cal.accel_scale[0]
    assert not ax.observable and ax.value is None and ax.std_dev == np.inf and not sx.observable
    assert np.isnan(cal.values["accel_bias_m_s2"][0]) and np.isinf(cal.std_dev["accel_bias_m_s2"][0])
    assert cal.observable["accel_bias_m_s2"].tolist() == [False, True, True]
    assert cal.observable["gyro_bias_rad_s"].all()
    for k, e in enumerate(cal.gyro_bias_rad_s):
        assert e.value == cal.values["gyro_bias_rad_s"][k] and np.isfinite(e.std_dev)
    # the paper's gyro biases are ±0.01 deg/h, estimated well within that
    truth = np.array([1, -1, 1]) * 0.01 * sp.DEG_PER_HOUR
    assert np.abs(cal.values["gyro_bias_rad_s"] - truth).max() < 0.005 * sp.DEG_PER_HOUR
    assert isinstance(cal.attitude, sp.Attitude) and isinstance(cal.two_vector_attitude, sp.Attitude)
    np.testing.assert_array_equal(cal.euler, cal.attitude.euler)
    assert cal.predicted_error_std.shape == (3,) and (cal.predicted_error_std >= 0).all()
    assert [s.series for s in cal.series] == [1, 2] and cal.series[0].positions == 5
    assert isinstance(cal.series[0].initial_attitude_error, sp.AttitudeError)
    assert "paper" in repr(cal) and "unobservable" in repr(ax)


def test_bad_inputs_raise_the_documented_exceptions():
    sc, d = _run()
    readings, dur = _dwell_means(sc, d)
    cfg = sp.ProcedureConfig()
    p = sp.Procedure(cfg)
    with pytest.raises(sp.ProcedureError, match="series 1 position 1 out of order: expected series 1 position 0"):
        p.feed(1, 1, readings[1, 0], readings[1, 1], 10.0)
    with pytest.raises(sp.NonFiniteError, match="series 1 position 0"):
        p.feed(1, 0, [np.nan, 0, 0], readings[0, 1], 10.0)
    with pytest.raises(sp.ShapeError, match="rate_rad_s"):
        p.feed(1, 0, readings[0, 0][:2], readings[0, 1], 10.0)
    with pytest.raises(sp.ConfigError, match="series"):
        p.feed(4, 0, readings[0, 0], readings[0, 1], 10.0)
    p.feed(1, 0, readings[0, 0], readings[0, 1], 10.0)
    with pytest.raises(sp.ProcedureError, match="did not happen"):
        p.feed(1, 1, readings[0, 0], readings[0, 1], 10.0)  # no turn
    with pytest.raises(sp.ProcedureError, match="incomplete: no reading for series 1 position 1"):
        p.finish()
    pm = sp.Procedure(cfg.replace(turns="measured"))
    pm.feed(1, 0, readings[0, 0], readings[0, 1], 10.0)
    with pytest.raises(sp.ProcedureError, match="no measured turn"):
        pm.feed(1, 1, readings[1, 0], readings[1, 1], 10.0)
    # the batch call: NaN (naming the position), wrong shapes, wrong count
    bad = readings.copy()
    bad[6, 1, 2] = np.inf
    with pytest.raises(sp.NonFiniteError, match="series 2 position 1"):
        sp.calibrate_readings(bad, cfg)
    with pytest.raises(sp.ShapeError, match=r"expected shape \(N, 2, 3\)"):
        sp.calibrate_readings(readings[:, :, :2], cfg)
    with pytest.raises(sp.ShapeError, match="needs 10 positions, got 9"):
        sp.calibrate_readings(readings[:9], cfg)
    with pytest.raises(sp.ShapeError, match="duration_s"):
        sp.calibrate_readings(readings, cfg, duration_s=np.ones(3))
    with pytest.raises(sp.DTypeError):
        sp.calibrate_readings(readings.astype(complex), cfg)
    # the sample path
    t, dt, th, dv = d["t_s"], d["dt_s"], d["dtheta_rad"], d["dv_m_s"]
    with pytest.raises(sp.ShapeError, match="dtheta_rad"):
        sp.calibrate_samples(t, dt, th[:, :2], dv)
    with pytest.raises(sp.ShapeError, match="dt_s"):
        sp.calibrate_samples(t, dt[1:], th, dv)
    with pytest.raises(sp.ConfigError, match="go together"):
        sp.calibrate_samples(t, dt, th, dv, step_index=d["step_index"])
    th2 = th.copy()
    th2[123, 1] = np.nan
    with pytest.raises(sp.NonFiniteError, match="sample 123"):
        sp.calibrate_samples(t, dt, th2, dv, step_index=d["step_index"], moving=d["moving"], schedule=sc.schedule)
    with pytest.raises(sp.ProcedureError, match="static interval"):
        sp.calibrate_samples(t[:50], dt[:50], th[:50], dv[:50])
    with pytest.raises(sp.ConfigError, match="series 1 has"):
        sp.calibrate_samples(t, dt, th, dv, sp.ProcedureConfig(n_turns=3), step_index=d["step_index"],
                             moving=d["moving"], schedule=sc.schedule)
    # every one of them is a SinsError and a ValueError
    assert issubclass(sp.ProcedureError, sp.SinsError) and issubclass(sp.ProcedureError, ValueError)
