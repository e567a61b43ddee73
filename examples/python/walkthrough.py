"""A walk-through of sins from Python, with plots: the paper's experiment, a simulated
session calibrated and compared with its truth, the accuracy the Cramér–Rao bound promises and
a Monte Carlo run that checks it, and alignment on the real record.

    python3 examples/python/walkthrough.py [OUTDIR]

Every figure is written to OUTDIR (default: ./walkthrough) as PNG; what each shows is printed.
"""

import os
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import sins_py as sp  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main(outdir: pathlib.Path) -> list:
    outdir.mkdir(parents=True, exist_ok=True)
    written = []

    # 1. The paper's experiment (noise-free, its §5): two-vector against the proposed method.
    mc = sp.monte_carlo(trials=200, seed=2018)
    fig = sp.plots.error_histograms(mc)
    written.append(outdir / "1_paper_errors.png")
    fig.savefig(written[-1], dpi=90)
    print("1. the paper's experiment: azimuth and vertical errors of the two-vector method and"
          " the proposed one over 200 trials →", written[-1].name)

    # 2. A simulated session with a navigation-grade IMU, calibrated with the table state.
    sc = sp.Scenario.paper(sp.ImuErrors.navigation_grade())
    run = sp.simulate(sc)
    cfg = sc.procedure_config(sp.ProcedureConfig(turn_check_rtol=None))
    cal = sp.calibrate_samples(run["t_s"], run["dt_s"], run["dtheta_rad"], run["dv_m_s"], config=cfg,
                               step_index=run["step_index"], moving=run["moving"], schedule=sc.schedule)
    truth_gyro = run["gyro_bias_rad_s"].mean(axis=0)
    z = [(e.value - t) / e.std_dev for e, t in zip(cal.gyro_bias_rad_s, truth_gyro) if e.value is not None]
    print(f"2. a simulated session: gyro-bias errors {np.round(z, 2)} σ; heading σ "
          f"{np.degrees(cal.predicted_error_std[0]) * 60:.2f}′")
    fig = sp.plots.calibration_residuals(cal)
    written.append(outdir / "2_residuals.png")
    fig.savefig(written[-1], dpi=90)

    # 3. What the data can give (the Cramér–Rao bound) and a Monte Carlo run against it.
    report = sp.monte_carlo_scenario(sc, 200)
    head = report["attitude"][0]
    print(f"3. 200 noisy trials: heading RMS {head['rms']:.3g}′, mean σ {head['mean_sigma']:.3g}′,"
          f" Cramér–Rao bound {head['mean_crlb']:.3g}′; two-vector {report['two_vector_rms_arcmin'][0]:.3g}′")

    # 4. Alignment on the real record, if the shared data is here.
    data = pathlib.Path(os.environ.get("SINS_DATA_DIR", ROOT.parent / "shared" / "data"))
    path = data / "psins-lasergyro" / "lasergyro.imu"
    if path.exists():
        rec = sp.read_psins(path)
        h = rec["header"]
        a = sp.align(rec["t_s"], rec["dt_s"], rec["dtheta_rad"], rec["dv_m_s"],
                     sp.Site(h["latitude_rad"], h["height_m"]), end_s=600.0, sensor_axes="rfu")
        fig = sp.plots.alignment(a)
        written.append(outdir / "4_alignment.png")
        fig.savefig(written[-1], dpi=90)
        print(f"4. the real record, 0–600 s: heading {a.heading_pitch_roll_deg[0]:.4f}° ± "
              f"{np.degrees(a.std_dev_rad[0]) * 60:.2f}′ →", written[-1].name)
    return written


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("walkthrough"))
