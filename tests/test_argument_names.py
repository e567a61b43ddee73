"""The sample arrays are named with their units (issue 24): ``dtheta_rad`` and ``dv_m_s``, as
the dict keys of ``read_mcap`` / ``read_psins`` are. The old names are refused with a message
that gives the new one, not silently ignored."""

import inspect

import numpy as np
import pytest

import sins_py as sp

N = 2000
DT = 0.01


def _record():
    t = np.arange(1, N + 1) * DT
    dt = np.full(N, DT)
    site = sp.Site(latitude_rad=np.radians(50.0), height_m=0.0)
    dtheta = np.tile([7.3e-5 * DT * 0.6, 0.0, 7.3e-5 * DT * 0.8], (N, 1))
    dv = np.tile([0.0, 0.0, 9.81 * DT], (N, 1))
    return t, dt, dtheta, dv, site


@pytest.mark.parametrize("func", [sp.align, sp.calibrate_samples, sp.write_mcap])
def test_signatures_carry_the_units(func):
    names = list(inspect.signature(func).parameters)
    assert "dtheta_rad" in names and "dv_m_s" in names
    assert "dtheta" not in names and "dv" not in names


def test_old_names_are_refused_with_the_new_one(tmp_path):
    t, dt, dtheta, dv, site = _record()
    # Old code, all by the old names: the new name is what is missing.
    with pytest.raises(TypeError, match="dtheta_rad"):
        sp.align(t, dt, dtheta=dtheta, dv=dv, site=site, method="two-vector")
    # An old name beside the new ones: said to be renamed.
    with pytest.raises(TypeError, match="'dtheta' is now called 'dtheta_rad'"):
        sp.align(t, dt, dtheta, dv, site, method="two-vector", dtheta=dtheta)
    with pytest.raises(TypeError, match="'dv' is now called 'dv_m_s'"):
        sp.calibrate_samples(t, dt, dtheta_rad=dtheta, dv_m_s=dv, dv=dv)
    with pytest.raises(TypeError, match="'dtheta' is now called 'dtheta_rad'"):
        sp.write_mcap(tmp_path / "x.mcap", t, dt, dtheta, dv, dtheta=dtheta)
    assert not (tmp_path / "x.mcap").exists()
    with pytest.raises(TypeError, match="unexpected keyword argument 'dtheta_deg'"):
        sp.align(t, dt, dtheta, dv, site, dtheta_deg=1.0)


def test_new_names_work_by_keyword():
    t, dt, dtheta, dv, site = _record()
    by_position = sp.align(t, dt, dtheta, dv, site, method="two-vector")
    by_name = sp.align(t_s=t, dt_s=dt, dtheta_rad=dtheta, dv_m_s=dv, site=site, method="two-vector")
    assert np.array_equal(by_name.euler_rad, by_position.euler_rad)
