"""Alignment from Python (``sp.align``): the real record against the ``sins align`` table of
docs/results.md, spans that agree within their σ, a synthetic fixed base against its truth, the Kalman
history, every error class, the configuration and the plot."""

import json
import pathlib
import pickle
import re

import numpy as np
import pytest

import sins_py as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def record(lasergyro_path):
    rec = sp.read_psins(lasergyro_path)
    h = rec["header"]
    return rec, sp.Site(h["latitude_rad"], h["height_m"])


def _align(rec, site, **kw):
    return sp.align(rec["t_s"], rec["dt_s"], rec["dtheta_rad"], rec["dv_m_s"], site, sensor_axes="rfu", **kw)


def _results_table():
    """docs/results.md's table of ``sins align`` on the record: span → {method: (heading°, σ′)}."""
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    # The table under its own header, up to the first line that is not a table row.
    header = "| span | two-vector | inertial | Kalman |"
    assert text.count(header) == 1, "the sins align table header of docs/results.md"
    table = text.split(header, 1)[1].split("\n\n", 1)[0]
    rows = {}
    for span, *cells in re.findall(r"^\| (0–300 s|0–600 s|whole record) \| ([^|]+?) \| ([^|]+?) \| ([^|]+?) \|$",
                                   table, flags=re.M):
        vals = []
        for c in cells:
            m = re.fullmatch(r"([\d.]+)°(?: ± ([\d.]+)′)?", c.strip())
            assert m, c
            vals.append((float(m.group(1)), None if m.group(2) is None else float(m.group(2))))
        rows[span] = dict(zip(("two-vector", "inertial", "kalman"), vals))
    assert set(rows) == {"0–300 s", "0–600 s", "whole record"}, rows
    return rows


SPANS = {"0–300 s": 300.0, "0–600 s": 600.0, "whole record": None}


def test_real_record_gives_the_figures_of_sins_align(record):
    rec, site = record
    for span, methods in _results_table().items():
        for method, (heading_deg, sigma_arcmin) in methods.items():
            a = _align(rec, site, method=method, end_s=SPANS[span])
            assert a.method == method
            # docs/results.md rounds to 0.001° and 0.1′.
            assert a.heading_pitch_roll_deg[0] == pytest.approx(heading_deg, abs=0.01), (span, method)
            if sigma_arcmin is not None:
                assert a.std_dev_rad[0] / sp.ARCMIN == pytest.approx(sigma_arcmin, abs=0.051), (span, method)
            assert a.sensor_axes == "rfu"
            assert a.span_s[0] == 0.0
            if SPANS[span] is not None:
                assert a.span_s[1] == pytest.approx(SPANS[span]) and a.samples == round(SPANS[span] / 0.01)


def test_spans_agree_within_their_sigma(record):
    rec, site = record
    runs = [_align(rec, site, end_s=e) for e in SPANS.values()]
    assert runs[-1].span_s[1] == pytest.approx(rec["t_s"][-1] - rec["t_s"][0] + rec["dt_s"][0])
    for i in range(len(runs)):
        for j in range(i + 1, len(runs)):
            d = abs(runs[i].euler_rad[0] - runs[j].euler_rad[0])
            assert d < max(runs[i].std_dev_rad[0], runs[j].std_dev_rad[0]), (i, j, d / sp.ARCMIN)
    # A later span of the record aligns the same standing vehicle.
    late = _align(rec, site, start_s=600.0, end_s=1200.0)
    assert late.span_s == pytest.approx((600.0, 1200.0))
    assert abs(late.euler_rad[0] - runs[1].euler_rad[0]) < max(late.std_dev_rad[0], runs[1].std_dev_rad[0])


def test_history_of_the_kalman_filter(record):
    rec, site = record
    a = _align(rec, site, start_s=100.0, end_s=400.0)
    h = a.history
    m = a.convergence["kalman"]["updates"]
    assert m == len(h["t_s"]) > 200
    assert h["euler_rad"].shape == h["std_dev_rad"].shape == h["innovation_m_s"].shape == (m, 3)
    t = h["t_s"]
    assert np.all(np.diff(t) > 0)
    # Record time: after the 30-s coarse phase from the start of the span, up to its end.
    assert 130.0 <= t[0] < 132.0 and 399.0 <= t[-1] <= 400.0
    np.testing.assert_allclose(np.diff(t), 1.0, atol=1e-6)
    # The heading σ starts at the configured 1° and shrinks to the final one.
    assert h["std_dev_rad"][0, 0] < sp.DEG and h["std_dev_rad"][-1, 0] < 0.2 * h["std_dev_rad"][0, 0]
    assert h["std_dev_rad"][-1, 0] == pytest.approx(a.std_dev_rad[0], rel=0.01)
    assert abs(h["euler_rad"][-1, 0] - a.euler_rad[0]) < 0.1 * a.std_dev_rad[0]
    assert np.max(np.abs(h["innovation_m_s"])) < 0.5
    # The other methods have no history.
    for method in ("two-vector", "inertial"):
        b = _align(rec, site, method=method, end_s=300.0)
        assert b.history["t_s"].shape == (0,) and b.history["euler_rad"].shape == (0, 3)
        assert b.convergence["kalman"] is None
    assert _align(rec, site, method="two-vector", end_s=300.0).convergence["inertial_residual_rms_m_s"] is None


def _fixed_base(truth_euler_deg=(123.4, 1.5, -2.0), seconds=150.0, dt=0.01, noise=True, seed=7, axes_m=None):
    """Increments of an IMU standing still at 45° N; with noise: white noise at the default
    configuration's densities and biases drawn from its priors (seeded)."""
    cfg = sp.AlignConfig()
    site = sp.Site(45.0 * sp.DEG, 100.0)
    truth = sp.Attitude.from_euler(*np.radians(truth_euler_deg), frame="NED")
    w = truth.dcm @ site.earth_rate("NED")
    f = truth.dcm @ site.specific_force("NED")
    n = int(round(seconds / dt))
    dtheta = np.tile(w * dt, (n, 1))
    dv = np.tile(f * dt, (n, 1))
    if noise:
        rng = np.random.default_rng(seed)
        dtheta += rng.normal(0.0, cfg.gyro_bias_sigma_rad_s, 3) * dt
        dv += rng.normal(0.0, cfg.accel_bias_sigma_m_s2, 3) * dt
        dtheta += rng.normal(0.0, cfg.gyro_arw_rad_sqrt_s * np.sqrt(dt), (n, 3))
        dv += rng.normal(0.0, cfg.accel_vrw_m_s_sqrt_s * np.sqrt(dt), (n, 3))
    if axes_m is not None:  # x_sensor = M^T x_flu
        dtheta, dv = dtheta @ axes_m, dv @ axes_m
    t = dt * np.arange(1, n + 1)
    return t, np.full(n, dt), dtheta, dv, site, truth


def _err(a, truth):
    d = a.euler_rad - truth.euler
    d[0] = sp.wrap_pi(d[0])
    return d


def test_synthetic_fixed_base_against_the_truth():
    t, dt, dth, dv, site, truth = _fixed_base(noise=False)
    for method in ("two-vector", "inertial", "kalman"):
        a = sp.align(t, dt, dth, dv, site, method=method)
        assert a.attitude.error_to(truth).angle_rad < 0.1 * sp.ARCSEC, method
        assert np.all(np.abs(_err(a, truth)) < 0.1 * sp.ARCSEC)
        assert a.heading_pitch_roll_deg[0] == pytest.approx(123.4, abs=1e-6)
        assert a.samples == len(t) and a.duration_s == pytest.approx(150.0)
    # With noise and biases of the configured grade: within 3σ on every angle.
    t, dt, dth, dv, site, truth = _fixed_base(noise=True, seconds=300.0)
    a = sp.align(t, dt, dth, dv, site)
    err = _err(a, truth)
    assert np.all(np.abs(err) < 3.0 * a.std_dev_rad), (err / sp.ARCMIN, a.std_dev_rad / sp.ARCMIN)
    # The east gyro bias is not observable apart from the heading: σ ≥ σ(ε)/(Ω cos φ).
    assert a.std_dev_rad[0] > sp.AlignConfig().gyro_bias_sigma_rad_s / site.horizontal_earth_rate
    # The same increments in another axes convention give the same result, bit for bit.
    frd = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # columns: sensor x, y, z in flu
    t, dt, dth2, dv2, site, truth = _fixed_base(noise=True, seconds=300.0, axes_m=frd)
    b = sp.align(t, dt, dth2, dv2, site, sensor_axes="frd")
    np.testing.assert_array_equal(b.euler_rad, a.euler_rad)
    assert b.sensor_axes == "frd"
    # Read in the wrong axes, the attitude is another one.
    assert sp.align(t, dt, dth2, dv2, site).attitude.error_to(truth).angle_rad > 1.0


def test_config_and_to_dict():
    t, dt, dth, dv, site, _ = _fixed_base(noise=False, seconds=120.0)
    c = sp.AlignConfig(frame="NED", update_interval_s=2.0, coarse_s=20.0)
    assert c.frame == sp.LocalFrame.NED and c.coarse_s == 20.0 and c.update_interval_s == 2.0
    assert sp.AlignConfig.from_dict(c.to_dict()) == c and pickle.loads(pickle.dumps(c)) == c
    assert c != sp.AlignConfig() and "coarse_s=20.0" in repr(c)
    a = sp.align(t, dt, dth, dv, site, config=c)
    assert a.attitude.frame == sp.LocalFrame.NED
    assert len(a.history["t_s"]) == 50  # (120 − 20) s at 2 s
    d = a.to_dict()
    json.dumps(d)
    # The keys of `sins align --json` (schema sins.alignment/1) but the file and the schema id.
    schema = json.loads((ROOT / "docs" / "schemas" / "sins.alignment-1.schema.json").read_text())
    assert set(schema["required"]) - {"schema", "file"} <= set(d)
    assert d["heading_pitch_roll_deg"] == list(a.heading_pitch_roll_deg)
    assert len(d["history"]["euler_rad"]) == 50 and d["convergence"]["kalman"]["updates"] == 50
    assert d["latitude_deg"] == pytest.approx(45.0)


def test_errors_are_typed():
    t, dt, dth, dv, site, _ = _fixed_base(noise=False, seconds=100.0)
    with pytest.raises(sp.ShapeError, match="dv"):
        sp.align(t, dt, dth, dv[:, :2], site)
    with pytest.raises(sp.ShapeError, match="dt_s"):
        sp.align(t, dt[:-1], dth, dv, site)
    with pytest.raises(sp.DTypeError):
        sp.align(t, dt, dth.astype(complex), dv, site)
    bad = dth.copy()
    bad[1234, 1] = np.nan
    with pytest.raises(sp.NonFiniteError, match="sample 1234"):
        sp.align(t, dt, bad, dv, site)
    tt = t.copy()
    tt[500] = tt[499]
    with pytest.raises(sp.AlignError, match="sample 500"):
        sp.align(tt, dt, dth, dv, site)
    tt[500] = np.inf
    with pytest.raises(sp.NonFiniteError, match="sample 500"):
        sp.align(tt, dt, dth, dv, site)
    for start, end in ((-1.0, None), (100.0, None), (0.0, 150.0), (50.0, 40.0)):
        with pytest.raises(sp.AlignError, match="outside the record"):
            sp.align(t, dt, dth, dv, site, start_s=start, end_s=end)
    with pytest.raises(sp.AlignError, match="no samples"):
        sp.align(t[:0], dt[:0], dth[:0], dv[:0], site)
    with pytest.raises(sp.AlignError, match="too short for the kalman method"):
        sp.align(t, dt, dth, dv, site, end_s=60.0)
    with pytest.raises(sp.AlignError, match="too short for the inertial method"):
        sp.align(t, dt, dth, dv, site, method="inertial", end_s=20.0)
    big = dth.copy()
    big[10] = 1.0
    with pytest.raises(sp.AlignError, match="sample 10: angular rate"):
        sp.align(t, dt, big, dv, site)
    # The vehicle drives off after 40 s: 1 m/s² for 3 s along x.
    moving = dv.copy()
    moving[4000:4300, 0] += 0.01
    with pytest.raises(sp.MovingBaseError, match="moving") as e:
        sp.align(t, dt, dth, moving, site)
    assert isinstance(e.value, sp.AlignError) and isinstance(e.value, ValueError)
    with pytest.raises(sp.MovingBaseError):
        sp.align(t, dt, dth, moving, site, method="inertial")
    for axes in ("fru", "ffu", "xyz", "fl"):
        with pytest.raises(sp.ConfigError, match="sensor_axes"):
            sp.align(t, dt, dth, dv, site, sensor_axes=axes)
    with pytest.raises(sp.ConfigError, match="method"):
        sp.align(t, dt, dth, dv, site, method="best")
    with pytest.raises(sp.DegenerateGeometryError):
        sp.align(t, dt, dth, dv, sp.Site(89.99 * sp.DEG))
    with pytest.raises(sp.ConfigError, match="coarse_s"):
        sp.AlignConfig(coarse_s=-1.0)
    with pytest.raises(sp.ConfigError, match="two_vector_min_angle_rad"):
        sp.AlignConfig(two_vector_min_angle_rad=2.0)
    with pytest.raises(sp.ConfigError, match="nope"):
        sp.AlignConfig.from_dict({"nope": 1.0})
    with pytest.raises(sp.ConfigError, match="frame"):
        sp.AlignConfig(frame="NWU")


def test_plot_renders(tmp_path, record):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    rec, site = record
    a = _align(rec, site, end_s=300.0)
    fig = sp.plots.alignment(a)
    assert len(fig.axes) == 3
    fig.savefig(tmp_path / "align.png")
    assert (tmp_path / "align.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    t, dt, dth, dv, site2, truth = _fixed_base(noise=True)
    _, ax = plt.subplots(1, 3)
    b = sp.align(t, dt, dth, dv, site2, method="two-vector")
    assert sp.plots.alignment(b, truth=truth, ax=ax) is ax[0].figure
    sp.plots.alignment(b, truth=truth.euler).savefig(tmp_path / "tv.png")
    with pytest.raises(ValueError, match="three Axes"):
        sp.plots.alignment(a, ax=ax[:2])
    plt.close("all")


def test_calibrate_samples_applies_the_sensor_axes():
    """The same simulated session written in a record's (right, forward, up) axes and read back
    with ``sensor_axes="rfu"`` calibrates to the same numbers as in (forward, left, up) axes."""
    sc = sp.Scenario.paper(sp.ImuErrors.navigation_grade(), sp.PaperSchedule(dwell_s=20.0))
    run = sp.simulate(sc)
    cfg = sc.procedure_config(sp.ProcedureConfig(turn_check_rtol=None))
    table = dict(step_index=run["step_index"], moving=run["moving"], schedule=sc.schedule)
    # x_rfu: right = −left, forward, up.
    to_rfu = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    flu = sp.calibrate_samples(run["t_s"], run["dt_s"], run["dtheta_rad"], run["dv_m_s"], config=cfg, **table)
    rfu = sp.calibrate_samples(run["t_s"], run["dt_s"], run["dtheta_rad"] @ to_rfu.T, run["dv_m_s"] @ to_rfu.T,
                               config=cfg, sensor_axes="rfu", **table)
    assert np.array_equal(flu.euler, rfu.euler)
    assert [e.value for e in flu.gyro_bias_rad_s] == [e.value for e in rfu.gyro_bias_rad_s]
    with pytest.raises(sp.ConfigError, match="right-handed"):
        sp.calibrate_samples(run["t_s"], run["dt_s"], run["dtheta_rad"], run["dv_m_s"], config=cfg,
                             sensor_axes="fru", **table)
