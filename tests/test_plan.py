"""sins_py.plan: schedule design from the Cramér–Rao bound."""

import math

import pytest

import sins_py


def _row(r, name):
    return next(x for x in r["quantities"] if x["name"] == name)


def test_plan_is_never_worse_than_the_paper():
    for grade in ["navigation", "tactical", "industrial", "consumer"]:
        r = sins_py.plan(grade, 900.0)
        h = _row(r, "heading")
        assert h["unit"] == "arcmin"
        assert h["plan"] <= h["paper"]
        assert abs(r["design"]["duration_s"] - 900.0) < 1e-6
        assert "[[steps]]" in r["schedule_toml"]


def test_target_budget_is_the_shortest():
    r = sins_py.plan("navigation", target="accel_bias_x=5ug")
    b = r["budget_s"]
    assert _row(r, "accel_bias_x")["plan"] <= 5.0
    below = sins_py.plan("navigation", b - 1.0, minimise="accel_bias_x")
    assert _row(below, "accel_bias_x")["plan"] > 5.0


def test_bad_input_raises_config_error():
    with pytest.raises(sins_py.ConfigError):
        sins_py.plan("navigation", -1.0)
    with pytest.raises(sins_py.ConfigError):
        sins_py.plan("navigation", 600.0, minimise="headding")
    with pytest.raises(sins_py.ConfigError):
        sins_py.plan("navigation", target="heading=1parsec")
    with pytest.raises(sins_py.ConfigError):
        sins_py.plan("navigation", 600.0, table_accuracy_mrad=math.nan)
    with pytest.raises(sins_py.SinsError):
        sins_py.plan("no-such-grade-or-file.toml", 600.0)


def test_accuracy_vs_time_plot():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    fig, data = sins_py.plots.accuracy_vs_time(budgets_s=[300.0, 1200.0], grades=("navigation",))
    b, best, paper = data["navigation"]["heading"]
    assert (best <= paper).all()
    assert best[1] < best[0]
    assert len(fig.axes) == 2


def test_per_series_turns_and_per_position_dwells():
    r = sins_py.plan("tactical", 900.0)
    d = r["design"]
    assert len(d["n_turns"]) == d["series"] == len(d["delta_deg"]) == len(d["dwell_s"])
    assert all(len(row) == n + 1 for row, n in zip(d["dwell_s"], d["n_turns"]))
    assert 0.5 * 900.0 < sum(map(sum, d["dwell_s"])) < 900.0  # the turns take the rest
    u = sins_py.plan("tactical", 900.0, uniform=True)
    du = u["design"]
    assert len(set(du["n_turns"])) == 1 and len(set(du["delta_deg"])) == 1
    assert all(len(set(row)) == 1 for row in du["dwell_s"])
    assert _row(r, "heading")["plan"] <= _row(u, "heading")["plan"]
