"""Draws the Allan deviation of the real laser-gyro record with its fitted noise model to
docs/allan_lasergyro.png and prints the fitted terms in datasheet units.

    python scripts/allan_lasergyro.py [OUT.png]

The record is ``$SINS_DATA_DIR/psins-lasergyro/lasergyro.imu`` (default ``../shared/data``
next to the repository): 30 min of a ring-laser-gyro IMU standing on a vehicle.
"""

from __future__ import annotations

import os
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")

import sins_py as sp  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _fmt(term: dict, scale: float, unit: str) -> str:
    sigma = term["sigma"]
    s = "∞" if sigma is None else f"{sigma / scale:.3g}"
    return f"{term['value'] / scale:.4g} ± {s} {unit}"


def main() -> None:
    data = pathlib.Path(os.environ.get("SINS_DATA_DIR", ROOT.parent / "shared" / "data"))
    path = data / "psins-lasergyro" / "lasergyro.imu"
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "allan_lasergyro.png"
    rec = sp.read_psins(str(path))
    r = sp.allan(rec["t_s"], rec["dt_s"], rec["dtheta_rad"], rec["dv_m_s"])
    fig = sp.plots.allan(r)
    fig.suptitle("lasergyro.imu (PSINS, 30 min standing on a vehicle): overlapping Allan deviation, "
                 "68 % bands, fitted model of the three axes")
    fig.savefig(out, dpi=110)
    print(f"wrote {out} ({len(r['tau_s'])} cluster times, {r['samples']} samples at {1 / r['dt_s']:.0f} Hz)")
    units = {
        "gyro": {"noise_density": (sp.DEG_PER_SQRT_HOUR, "deg/√h"), "gauss_markov_sigma": (sp.DEG_PER_HOUR, "deg/h"),
                 "bias_instability": (sp.DEG_PER_HOUR, "deg/h"),
                 "random_walk": (sp.DEG_PER_HOUR_PER_SQRT_HOUR, "deg/h/√h"),
                 "quantization_lsb": (sp.ARCSEC, "arcsec"), "gauss_markov_tau_s": (1.0, "s")},
        "accel": {"noise_density": (sp.MICRO_G_PER_SQRT_HZ, "µg/√Hz"), "gauss_markov_sigma": (sp.MICRO_G, "µg"),
                  "bias_instability": (sp.MICRO_G, "µg"), "random_walk": (sp.MICRO_G / 60.0, "µg/√h"),
                  "quantization_lsb": (1e-3, "mm/s"), "gauss_markov_tau_s": (1.0, "s")},
    }
    for triad in ("gyro", "accel"):
        u = units[triad]
        fit = r[f"{triad}_fit"]
        tri = fit["triad"]
        print(f"\n{triad}: the simulator's model, three axes at once (χ² {tri['chi2']:.3g} on {tri['dof']} dof)")
        for key in ("noise_density", "gauss_markov_sigma", "gauss_markov_tau_s", "random_walk", "quantization_lsb"):
            print(f"  {key:20s} {_fmt(tri[key], *u[key])}")
        for k, ax in enumerate(fit["axes"]):
            s = ax["slopes"]
            terms = ", ".join(f"{key.split('_')[0]} {_fmt(s[key], *u[key])}" for key in
                              ("noise_density", "bias_instability", "random_walk", "quantization_lsb"))
            print(f"  axis {'xyz'[k]} slopes: {terms}")


if __name__ == "__main__":
    main()
