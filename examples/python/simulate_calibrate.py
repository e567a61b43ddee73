"""Simulate a rig session with a navigation-grade IMU, calibrate it with the table state and
print every estimate beside the simulator's truth, in units of its own σ.

    python3 examples/python/simulate_calibrate.py [SEED]
"""

import sys

import numpy as np

import sins_py as sp

DEG_PER_HOUR = np.pi / 180 / 3600
MICRO_G = 9.80665e-6


def main(seed: int = 0) -> dict:
    sc = sp.Scenario.paper(sp.ImuErrors.navigation_grade()).with_seed(seed)
    run = sp.simulate(sc)
    # What the datasheet and the rig tell the estimator (priors, noise, the table's accuracy).
    cfg = sc.procedure_config(sp.ProcedureConfig(turn_check_rtol=None))
    cal = sp.calibrate_samples(run["t_s"], run["dt_s"], run["dtheta_rad"], run["dv_m_s"], config=cfg,
                               step_index=run["step_index"], moving=run["moving"], schedule=sc.schedule)
    # The truth: the biases in force (their mean over the run) from the simulator's arrays.
    truth = {"gyro": run["gyro_bias_rad_s"].mean(axis=0), "accel": run["accel_bias_m_s2"].mean(axis=0)}
    z = {}
    for name, est, unit, label in (("gyro", cal.gyro_bias_rad_s, DEG_PER_HOUR, "deg/h"),
                                   ("accel", cal.accel_bias_m_s2, MICRO_G, "µg")):
        for k, e in enumerate(est):
            if e.value is None:
                continue
            t = truth[name][k]
            z[f"{name}_{'xyz'[k]}"] = (e.value - t) / e.std_dev
            print(f"{name} bias {'xyz'[k]}  {e.value / unit:+10.5f} ± {e.std_dev / unit:.5f} {label}"
                  f"   truth {t / unit:+10.5f}   {(e.value - t) / e.std_dev:+.2f}σ")
    heading, pitch, roll = np.degrees(cal.euler)
    print(f"heading {heading:.4f}°  pitch {pitch:.4f}°  roll {roll:.4f}°  "
          f"(1σ {np.degrees(cal.predicted_error_std[0]) * 60:.2f}′)")
    return z


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
