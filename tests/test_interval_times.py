"""Readings given without samples: their averaging intervals are laid end to end when no times
are given (as documented), and bad times are refused, never replaced.

The joint model's correlated noise terms (Gauss–Markov and random-walk biases) use the
intervals' times: with every dwell put at [0, d] the σ of a noisy IMU's heading claimed 2.6 ×
too much over 60 seeded sessions (issue 29). Here the three entry points —
``calibrate_readings``, ``calibrate_readings_batch`` and ``Procedure.feed`` — agree with each
other and with explicit end-to-end times, and bad times raise ``ConfigError`` naming the index.
"""

import numpy as np
import pytest

import sins_py as sp


@pytest.fixture(scope="module")
def session():
    """Readings of a tactical-grade session with correlated bias noise on the paper's schedule."""
    sc = sp.Scenario.paper(sp.ImuErrors.tactical_grade())
    cfg = sc.procedure_config(sp.ProcedureConfig(turn_check_rtol=None))
    run = sp.simulate(sc)
    step, moving = run["step_index"], run["moving"]
    rows, dur = [], []
    for s in np.unique(step[~moving]):
        m = (step == s) & ~moving
        t = run["dt_s"][m].sum()
        rows.append([run["dtheta_rad"][m].sum(axis=0) / t, run["dv_m_s"][m].sum(axis=0) / t])
        dur.append(t)
    return cfg, np.array(rows), np.array(dur)


def euler(cal):
    return np.asarray(cal.euler)


def test_default_is_end_to_end(session):
    cfg, r, d = session
    starts = np.concatenate([[0.0], np.cumsum(d)[:-1]])
    default = sp.calibrate_readings(r, cfg, duration_s=d)
    explicit = sp.calibrate_readings(r, cfg, duration_s=d, t_start_s=starts)
    np.testing.assert_array_equal(euler(default), euler(explicit))
    np.testing.assert_array_equal(default.predicted_error_std, explicit.predicted_error_std)
    # The times matter for this IMU: dwells an hour apart decorrelate its bias noise.
    apart = sp.calibrate_readings(r, cfg, duration_s=d, t_start_s=starts + 3600.0 * np.arange(len(d)))
    assert not np.array_equal(apart.predicted_error_std, default.predicted_error_std)
    # The batch call and the procedure fed one reading at a time give the same.
    batch = sp.calibrate_readings_batch(r[None], cfg, duration_s=d[None])
    np.testing.assert_array_equal(batch["euler_rad"][0], euler(default))
    p = sp.Procedure(cfg)
    for k in range(len(d)):
        series, index = p.expected
        p.feed(series, index, r[k, 0], r[k, 1], float(d[k]))
    np.testing.assert_array_equal(euler(p.finish()), euler(default))


def test_overlapping_or_bad_times_are_refused(session):
    cfg, r, d = session
    starts = np.concatenate([[0.0], np.cumsum(d)[:-1]])
    for bad, what in [
        (np.where(np.arange(len(d)) == 3, np.nan, starts), "t_start_s[3]"),
        (starts[::-1].copy(), "t_start_s[1]"),
        (np.zeros(len(d)), "t_start_s[1]"),
    ]:
        with pytest.raises(sp.ConfigError, match=r"t_start_s\[\d+\]") as e:
            sp.calibrate_readings(r, cfg, duration_s=d, t_start_s=bad)
        assert what in str(e.value)
        with pytest.raises(sp.ConfigError, match="trial 0"):
            sp.calibrate_readings_batch(r[None], cfg, duration_s=d[None], t_start_s=bad)
    p = sp.Procedure(cfg)
    p.feed(1, 0, r[0, 0], r[0, 1], float(d[0]), t_start_s=100.0)
    with pytest.raises(sp.ConfigError, match="starts before the previous interval ends"):
        p.feed(1, 1, r[1, 0], r[1, 1], float(d[1]), t_start_s=50.0)
