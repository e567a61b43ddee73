"""Every public function and constructor of sins_py against a table of bad inputs (issue 15).

The public callables are enumerated from the native module with ``inspect``, so a new function,
class or classmethod without an entry in ``ENTRIES`` fails ``test_every_public_callable_has_an_entry``.
Each entry is a call with good arguments; the walk substitutes every argument in turn by each
value of ``BAD`` (NaN, infinities, huge floats and ints, negatives, wrong types, wrong shapes and
dtypes, non-contiguous and huge broadcast arrays) and requires either a result without a silent
NaN or a documented exception: a subclass of ``SinsError``, or ``TypeError`` for a wrong Python
type — never ``PanicException``, ``OverflowError``, ``MemoryError``, another exception, a hang
or a dead process.

The walk runs in a child process (this file with ``--child``) under an address-space limit; the
parent reads one line per case, so a crash or a hang is a test failure naming the case, and the
walk resumes after it.
"""

from __future__ import annotations

import atexit
import inspect
import json
import math
import os
import pathlib
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time
import traceback

import numpy as np
import pytest
from test_ferraris import session as _ferraris_session  # imucal's example session
from test_poses import CUBE, FLAT
from test_poses import _session as _pose_session  # a noise-free hand session
from test_procedure import _dwell_means  # the dwell means of a simulated run, as there

import sins_py as sp
from sins_py import _sins_py

HERE = pathlib.Path(__file__).resolve()
# The child's address-space limit: large enough for numpy and the thread pool, small enough
# that an allocation of tens of GB fails at once instead of swapping the machine to death.
MEMORY_LIMIT_BYTES = 6 << 30
# The longest a single case may run before it counts as a hang.
CASE_TIMEOUT_S = 20.0

NAN, INF = float("nan"), float("inf")


def _bad_values():
    """(label, value) of every bad input; built in the child (the huge broadcast costs no memory)."""
    return [
        ("nan", NAN),
        ("inf", INF),
        ("-inf", -INF),
        ("1e300", 1e300),
        ("-1e300", -1e300),
        ("-1.0", -1.0),
        ("0.0", 0.0),
        ("10**30", 10**30),
        ("-10**30", -(10**30)),
        ("-1", -1),
        ("2**64", 2**64),
        ("10**300", 10**300),
        ("True", True),
        ("'x'", "x"),
        ("b'x'", b"x"),
        ("None", None),
        ("[]", []),
        ("[1, 2]", [1, 2]),
        ("object()", object()),
        ("{}", {}),
        ("array(nan)", np.array(NAN)),
        ("full(3, nan)", np.full(3, NAN)),
        ("full(3, 1e300)", np.full(3, 1e300)),
        ("zeros((2, 2, 2))", np.zeros((2, 2, 2))),
        ("zeros((0, 3))", np.zeros((0, 3))),
        ("complex(3)", np.array([1j, 0, 0])),
        ("str(3)", np.array(["a", "b", "c"])),
        ("object(3)", np.array([None, 1, 2], dtype=object)),
        ("non-contiguous(3)", np.arange(9.0)[::3]),
        ("non-contiguous(3, 3)", np.eye(6)[::2, ::2]),
        ("int32(3)", np.array([0, 0, 1], dtype=np.int32)),
        ("broadcast(10**8, 3)", np.broadcast_to(np.array([0.0, 0.0, 9.8]), (10**8, 3))),
    ]


#: Bad paths for the file readers: an endless device, a directory, nothing, a missing file.
PATHS = [("'/dev/zero'", "/dev/zero"), ("'/'", "/"), ("''", ""), ("'/nonexistent'", "/nonexistent/x.toml")]


class Entry:
    """One callable: how to get it (``target`` returns the callable, built in the child) and
    its good arguments. ``nonfinite_ok``: results may hold NaN/inf by design (documented)."""

    def __init__(self, target, args=(), kwargs=None, nonfinite_ok=False, skip=(), extra=()):
        self.target = target
        # (label, value) of bad values for this entry only (paths, for the file readers).
        self.extra = list(extra)
        self.args = list(args)
        self.kwargs = dict(kwargs or {})
        self.nonfinite_ok = nonfinite_ok
        self.skip = set(skip)


def _fixtures():
    """Good objects shared by the entries (small: the walk makes thousands of calls)."""
    fx = {}
    fx["site"] = sp.Site(1.0)
    fx["att"] = sp.Attitude.from_euler(0.3, 0.1, -0.2)
    sc = sp.Scenario.paper(sp.ImuErrors.paper([1, -1, 1, -1, 1, 1, -1, 1, -1]), sp.PaperSchedule(dwell_s=2.0))
    fx["sc"] = sc
    fx["cfg"] = sp.ProcedureConfig(model="paper")
    d = sp.simulate(sc)
    fx["run"] = d
    fx["readings"], fx["durations"] = _dwell_means(sc, d)
    fx["poses"] = _pose_session(CUBE)
    data = pathlib.Path(os.environ.get("SINS_DATA_DIR", pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"))
    fx["ferraris"] = _ferraris_session(data / "imucal-ferraris")
    dth, dv, dt, sections = fx["ferraris"]
    fx["cal"] = sp.ferraris(None, dt, dth, dv, sections)
    fx["tmp"] = tempfile.mkdtemp(prefix="sins-bad-input-")
    atexit.register(shutil.rmtree, fx["tmp"], True)
    fx["mcap"] = os.path.join(fx["tmp"], "run.mcap")
    n = 300
    sp.write_mcap(fx["mcap"], d["t_s"][:n], d["dt_s"][:n], d["dtheta_rad"][:n], d["dv_m_s"][:n])
    fx["psins"] = os.path.join(fx["tmp"], "run.imu")
    # A PSINS .imu text: three header rows (attitude and velocity; site, t0, ts [ms], g; the
    # gyro [arcsec] and accelerometer [ug] LSBs), then one row of six counts per sample.
    counts = np.round(np.column_stack([d["dtheta_rad"][:n] / 1e-7, d["dv_m_s"][:n] / 1e-5]))
    np.savetxt(fx["psins"], counts, fmt="%d", comments="",
               header="0 0 -90 0 0 0\n60 30 0 0 10 9.8\n0.0206 0.0206 0.0206 1.02 1.02 1.02")
    fx["sched_toml"] = sc.schedule.to_toml()
    fx["sc_toml"] = sc.to_toml()
    fx["sched_path"] = os.path.join(fx["tmp"], "s.toml")
    pathlib.Path(fx["sched_path"]).write_text(fx["sched_toml"])
    fx["sc_path"] = os.path.join(fx["tmp"], "sc.toml")
    pathlib.Path(fx["sc_path"]).write_text(fx["sc_toml"])
    # 60 s at rest at 100 Hz for the alignment
    m = 6000
    t = (np.arange(m) + 1) * 0.01
    c = fx["att"].dcm
    w = c @ fx["site"].earth_rate()
    f = c @ fx["site"].specific_force()
    fx["rest"] = (t, np.full(m, 0.01), np.tile(w * 0.01, (m, 1)), np.tile(f * 0.01, (m, 1)))
    acc = sp.SqrtInfoAccumulator(2)
    acc.add_rows(np.eye(2), np.ones(2))
    fx["acc"] = acc
    fx["sol"] = sp.lsq_solve(np.eye(3), np.ones(3))
    return fx


def _entries(fx):
    """The table: qualified name → Entry. Keys are the public functions, the constructors
    (``Cls``) and the classmethods (``Cls.name``) of the module, plus methods worth a walk."""
    d, (t, dt, dth, dv) = fx["run"], fx["rest"]
    v3 = [0.0, 0.0, 9.8]
    eye = np.eye(3)
    e = {
        "normal_gravity": Entry(lambda: sp.normal_gravity, [0.5, 0.0]),
        "euler_to_dcm": Entry(lambda: sp.euler_to_dcm, [[0.1, 0.2, 0.3]]),
        "dcm_to_euler": Entry(lambda: sp.dcm_to_euler, [eye]),
        "dcm_to_quaternion": Entry(lambda: sp.dcm_to_quaternion, [eye]),
        "quaternion_to_dcm": Entry(lambda: sp.quaternion_to_dcm, [[1.0, 0.0, 0.0, 0.0]]),
        "skew": Entry(lambda: sp.skew, [[1.0, 2.0, 3.0]]),
        "exp_so3": Entry(lambda: sp.exp_so3, [[0.1, 0.2, 0.3]]),
        "log_so3": Entry(lambda: sp.log_so3, [eye]),
        "wrap_pi": Entry(lambda: sp.wrap_pi, [4.0]),
        "two_vector": Entry(lambda: sp.two_vector, [v3, [1e-5, 0.0, 3e-5]], {"frame": "NED", "min_angle_rad": 0.01}),
        "two_vector_error_model": Entry(lambda: sp.two_vector_error_model,
                                        [fx["att"], fx["site"], [1e-3, 0, 0], [1e-8, 0, 0]], {"min_angle_rad": 0.01}),
        "greville_pinv": Entry(lambda: sp.greville_pinv, [np.ones((3, 2))], {"tol": 1e-9}),
        "greville": Entry(lambda: sp.greville, [np.ones((3, 2))], {"tol": 1e-9}),
        "greville_default_tolerance": Entry(lambda: sp.greville_default_tolerance, [3, 2]),
        "lsq_solve": Entry(lambda: sp.lsq_solve, [np.eye(3), np.ones(3)],
                           {"weights": np.ones(3), "config": sp.LsqConfig(), "require_full_rank": False}),
        "simulate": Entry(lambda: sp.simulate, [fx["sc"], 50], {"sample_budget": 10**6}),
        "calibrate_readings": Entry(lambda: sp.calibrate_readings, [fx["readings"], fx["cfg"]],
                                    {"duration_s": fx["durations"]}),
        "calibrate_readings_batch": Entry(lambda: sp.calibrate_readings_batch,
                                          [np.stack([fx["readings"]] * 3), fx["cfg"]],
                                          {"duration_s": np.stack([fx["durations"]] * 3),
                                           "std_err": np.zeros((3, *np.shape(fx["readings"]))),
                                           "t_start_s": np.cumsum(fx["durations"]) - fx["durations"]}),
        "calibrate_samples": Entry(lambda: sp.calibrate_samples,
                                   [d["t_s"], d["dt_s"], d["dtheta_rad"], d["dv_m_s"], fx["cfg"]],
                                   {"step_index": d["step_index"], "moving": d["moving"],
                                    "schedule": fx["sc"].schedule, "settle_s": 0.0, "sensor_axes": "flu"}),
        "cramer_rao_bound": Entry(lambda: sp.cramer_rao_bound, [fx["cfg"], fx["att"]],
                                  {"dwell_s": 10.0, "turn_s": 3.25}),
        "monte_carlo_scenario": Entry(lambda: sp.monte_carlo_scenario, [fx["sc"], 2],
                                      {"config": None, "threads": 1, "mode": "readings"}),
        "monte_carlo": Entry(lambda: sp.monte_carlo,
                             kwargs={"trials": 2, "seed": 1, "table_errors": "per_turn", "mode": "readings",
                                     "threads": 1, "latitude_deg": 50.0, "gyro_bias_deg_h": 0.01,
                                     "accel_bias_g": 1e-4, "accel_scale": 1e-5, "turn_error_mrad": 0.1,
                                     "dwell_s": 2.0, "sample_rate_hz": 50.0, "methods": ["paper"]},
                             nonfinite_ok=True),
        "paper_experiment": Entry(lambda: sp.paper_experiment,
                                  kwargs={"trials": 1, "seed": 1, "fast": True, "latitude_deg": 50.0,
                                          "turn_error_mrad": 0.1, "threads": 1},
                                  skip={("trials", "None")}),
        "read_mcap": Entry(lambda: sp.read_mcap, [fx["mcap"]], {"topic": None}, extra=PATHS),
        "write_mcap": Entry(lambda: sp.write_mcap,
                            [os.path.join(fx["tmp"], "w.mcap"), d["t_s"][:10], d["dt_s"][:10],
                             d["dtheta_rad"][:10], d["dv_m_s"][:10]], {"scenario": None}),
        # '/dev/zero' included: the reader streams lines of at most 64 KiB (LineTooLong).
        "read_psins": Entry(lambda: sp.read_psins, [fx["psins"]], extra=PATHS),
        "allan": Entry(lambda: sp.allan, [d["t_s"][:3000], d["dt_s"][:3000], d["dtheta_rad"][:3000],
                                          d["dv_m_s"][:3000]], {"taus": "octave", "allow_motion": True}),
        "align": Entry(lambda: sp.align, [t, dt, dth, dv, fx["site"]],
                       {"method": "two-vector", "start_s": 0.0, "end_s": 50.0, "sensor_axes": "flu",
                        "config": None}),
        "calibrate_poses": Entry(lambda: sp.calibrate_poses, list(fx["poses"]), {"site": None, "config": FLAT}),
        "ferraris": Entry(lambda: sp.ferraris, [None, fx["ferraris"][2], fx["ferraris"][0], fx["ferraris"][1],
                                                 fx["ferraris"][3]]),
        "apply_calibration": Entry(lambda: sp.apply_calibration,
                                   [fx["cal"], fx["ferraris"][0][:20], fx["ferraris"][1][:20], fx["ferraris"][2]]),
        "to_imucal": Entry(lambda: sp.to_imucal, [fx["cal"]]),
        "plan": Entry(lambda: sp.plan, ["navigation", 900.0],
                      {"table_accuracy_mrad": 0.0, "latitude_deg": 60.0, "minimise": "heading", "settle_s": 0.0},
                      nonfinite_ok=True),
        # constructors and classmethods
        "LocalFrame.from_name": Entry(lambda: sp.LocalFrame.from_name, ["NED"]),
        "Site": Entry(lambda: sp.Site, [0.5, 10.0, 9.81]),
        "Attitude": Entry(lambda: sp.Attitude, [eye, "ONHE"]),
        "Attitude.from_euler": Entry(lambda: sp.Attitude.from_euler, [0.1, 0.2, 0.3, "NED"]),
        "Attitude.from_quaternion": Entry(lambda: sp.Attitude.from_quaternion, [[1.0, 0.0, 0.0, 0.0]]),
        "AttitudeError": Entry(lambda: sp.AttitudeError, [[1e-3, 0.0, 0.0]]),
        "LsqConfig": Entry(lambda: sp.LsqConfig, [1e-8, 0.1, 1.0]),
        "SqrtInfoAccumulator": Entry(lambda: sp.SqrtInfoAccumulator, [3]),
        "ImuErrors": Entry(lambda: sp.ImuErrors),
        "ImuErrors.paper": Entry(lambda: sp.ImuErrors.paper, [[1, -1, 1, 1, 1, 1, 1, 1, 1]]),
        "ImuErrors.navigation_grade": Entry(lambda: sp.ImuErrors.navigation_grade),
        "ImuErrors.tactical_grade": Entry(lambda: sp.ImuErrors.tactical_grade),
        "ImuErrors.industrial_mems": Entry(lambda: sp.ImuErrors.industrial_mems),
        "ImuErrors.consumer_mems": Entry(lambda: sp.ImuErrors.consumer_mems),
        "Turntable": Entry(lambda: sp.Turntable),
        "PaperSchedule": Entry(lambda: sp.PaperSchedule,
                               kwargs={"delta_rad": 0.4, "n": 4, "dwell_s": 5.0, "series3": False,
                                       "heading_offset_rad": 0.0, "pitch_offset_rad": 0.0,
                                       "roll_offset_rad": 0.0}),
        "Schedule.paper": Entry(lambda: sp.Schedule.paper, [sp.PaperSchedule()]),
        "Schedule.two_position": Entry(lambda: sp.Schedule.two_position, [10.0]),
        "Schedule.from_path": Entry(lambda: sp.Schedule.from_path, [fx["sched_path"]], extra=PATHS),
        "Schedule.from_toml": Entry(lambda: sp.Schedule.from_toml, [fx["sched_toml"]]),
        "Scenario.paper": Entry(lambda: sp.Scenario.paper, [sp.ImuErrors(), sp.PaperSchedule()]),
        "Scenario.from_path": Entry(lambda: sp.Scenario.from_path, [fx["sc_path"]], extra=PATHS),
        "Scenario.from_toml": Entry(lambda: sp.Scenario.from_toml, [fx["sc_toml"]]),
        "ProcedureConfig": Entry(lambda: sp.ProcedureConfig,
                                 kwargs={"model": "paper", "delta_rad": 0.4, "n_turns": 4, "series3": False,
                                         "turns": "commanded", "output_frame": "ONHE",
                                         "two_vector_min_angle_rad": 0.01, "gyro_floor_rad_s": 1e-9,
                                         "accel_floor_m_s2": 1e-6, "gyro_quantization_rad": 0.0,
                                         "accel_quantization_m_s": 0.0, "paper_rank_rtol": 1e-8,
                                         "observability_tol": 0.1, "iterations": 3, "joint_max_passes": 20,
                                         "turn_check_rtol": 0.3,
                                         "report_crlb": False, "q_sensor_from_platform": eye,
                                         "site": fx["site"]}),
        "ProcedureConfig.from_dict": Entry(lambda: sp.ProcedureConfig.from_dict, [fx["cfg"].to_dict()]),
        "Procedure": Entry(lambda: sp.Procedure, [fx["cfg"]]),
        "AlignConfig": Entry(lambda: sp.AlignConfig,
                             kwargs={"frame": "NED", "coarse_s": 10.0, "min_fine_s": 10.0, "update_interval_s": 0.1,
                                     "gyro_arw_rad_sqrt_s": 1e-6, "max_dt_s": 1.0, "max_rate_rad_s": 1.0,
                                     "two_vector_min_angle_rad": 0.01}),
        "AlignConfig.from_dict": Entry(lambda: sp.AlignConfig.from_dict, [sp.AlignConfig().to_dict()]),
        # methods
        "Attitude.corrected_by": Entry(lambda: fx["att"].corrected_by, [[1e-3, 0.0, 0.0]]),
        "Attitude.in_frame": Entry(lambda: fx["att"].in_frame, ["NED"]),
        "Attitude.error_to": Entry(lambda: fx["att"].error_to, [fx["att"]]),
        "AttitudeError.euler_error": Entry(lambda: sp.AttitudeError([1e-3, 0, 0]).euler_error, [fx["att"]]),
        "Site.check_alignable": Entry(lambda: fx["site"].check_alignable, [1.5]),
        "Site.specific_force": Entry(lambda: fx["site"].specific_force, ["NED"]),
        "LocalFrame.to": Entry(lambda: sp.LocalFrame.NED.to, ["ENU"]),
        "SqrtInfoAccumulator.add_row": Entry(lambda: sp.SqrtInfoAccumulator(2).add_row, [[1.0, 0.0], 1.0, 1.0]),
        "SqrtInfoAccumulator.add_rows": Entry(lambda: sp.SqrtInfoAccumulator(2).add_rows,
                                              [np.eye(2), np.ones(2), np.ones(2)]),
        "SqrtInfoAccumulator.add_prior": Entry(lambda: sp.SqrtInfoAccumulator(2).add_prior, [[0.0, 0.0], [1.0, 1.0]]),
        "SqrtInfoAccumulator.solve": Entry(lambda: fx["acc"].solve, [sp.LsqConfig(), False]),
        "LsqSolution.covariance_with_sigma": Entry(lambda: fx["sol"].covariance_with_sigma, [2.0]),
        "Scenario.with_seed": Entry(lambda: fx["sc"].with_seed, [3]),
        "Scenario.with_trial": Entry(lambda: fx["sc"].with_trial, [3]),
        "Scenario.with_sample_rate": Entry(lambda: fx["sc"].with_sample_rate, [50.0]),
        "Scenario.procedure_config": Entry(lambda: fx["sc"].procedure_config, [fx["cfg"]]),
        "ProcedureConfig.replace": Entry(lambda: fx["cfg"].replace, kwargs={"n_turns": 4, "delta_rad": 0.4}),
        "Procedure.feed": Entry(lambda: sp.Procedure(fx["cfg"]).feed,
                                [1, 0, fx["readings"][0, 0], fx["readings"][0, 1], 2.0],
                                {"rate_std_err": None, "force_std_err": None, "turn": None}),
    }
    for cls in ("ImuErrors", "Turntable", "PaperSchedule", "Schedule", "Scenario"):
        c = getattr(sp, cls)
        good = {"ImuErrors": sp.ImuErrors.navigation_grade(), "Turntable": sp.Turntable(),
                "PaperSchedule": sp.PaperSchedule(), "Schedule": fx["sc"].schedule, "Scenario": fx["sc"]}[cls]
        e[f"{cls}.from_json"] = Entry(lambda c=c: c.from_json, [good.to_json()])
        e[f"{cls}.from_dict"] = Entry(lambda c=c: c.from_dict, [good.to_dict()])
    return e


#: Classes the module returns but does not let Python construct (no ``__new__``).
NO_CONSTRUCTOR = {"TwoVectorErrors", "LsqSolution", "Estimate", "SeriesDiagnostics", "Calibration", "Alignment",
                  "LocalFrame", "Schedule", "Scenario"}


def public_callables():
    """Qualified names of the module's public functions, constructors and classmethods."""
    names = []
    for name, obj in inspect.getmembers(_sins_py):
        if name.startswith("_"):
            continue
        if inspect.isclass(obj):
            if issubclass(obj, BaseException):
                continue
            if name not in NO_CONSTRUCTOR:
                names.append(name)
            for attr, raw in obj.__dict__.items():
                if attr.startswith("_"):
                    continue
                if isinstance(raw, classmethod) or type(raw).__name__ == "classmethod_descriptor":
                    names.append(f"{name}.{attr}")
        elif callable(obj):
            names.append(name)
    return sorted(names)


def _cases(entries):
    """Every (name, slot, label): the good call, then each argument replaced by each bad value."""
    labels = [lab for lab, _ in _bad_values()]
    out = []
    for name in sorted(entries):
        en = entries[name]
        out.append((name, None, None))
        slots = [i for i in range(len(en.args))] + sorted(en.kwargs)
        for s in slots:
            for lab in labels + [lab for lab, _ in en.extra]:
                if (s, lab) not in en.skip:
                    out.append((name, s, lab))
    return out


def _nonfinite(x) -> bool:
    if isinstance(x, float):
        return not math.isfinite(x)
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        return not np.isfinite(x).all()
    if isinstance(x, (tuple, list)):
        return any(_nonfinite(y) for y in x)
    return False


def _child(start: int) -> None:
    """Runs the cases from ``start`` on; one JSON line per case."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    fx = _fixtures()
    entries = _entries(fx)
    bad_all = dict(_bad_values())
    cases = _cases(entries)
    print(json.dumps({"total": len(cases)}), flush=True)
    for i in range(start, len(cases)):
        name, slot, label = cases[i]
        print(json.dumps({"start": i}), flush=True)
        en = entries[name]
        args, kwargs = list(en.args), dict(en.kwargs)
        bad = {**dict(_bad_values()), **dict(en.extra)} if en.extra else bad_all
        if isinstance(slot, int):
            args[slot] = bad[label]
        elif slot is not None:
            kwargs[slot] = bad[label]
        t0 = time.monotonic()
        verdict = "ok"
        try:
            r = en.target()(*args, **kwargs)
            if not en.nonfinite_ok and _nonfinite(r):
                verdict = f"silent non-finite result {r!r:.120}"
        except BaseException as e:  # noqa: B036 - PanicException is a BaseException
            ok = isinstance(e, (sp.SinsError, TypeError))
            if slot is None:
                verdict = f"the good call raised {type(e).__name__}: {str(e)[:200]}"
            elif not ok:
                verdict = f"{type(e).__module__}.{type(e).__name__}: {str(e)[:200]}"
            elif len(str(e)) > 600:
                verdict = f"message of {len(str(e))} characters: {str(e)[:100]}..."
            elif re.search(r"\d{40}", str(e)):
                # A huge f64 printed with `{}` (300 digits); messages use exponent form.
                verdict = f"a number of 40+ digits in the message: {str(e)[:200]}"
        dt_s = time.monotonic() - t0
        print(json.dumps({"done": i, "verdict": verdict, "s": round(dt_s, 3)}), flush=True)


def _walk():
    """Runs the walk in children; returns (failures, slowest) with the cases named."""
    failures, times = [], []
    start, total = 0, None
    # In a scratch directory: a bad path such as 'x' given to write_mcap is a valid file name.
    scratch = tempfile.mkdtemp(prefix="sins-bad-input-cwd-")
    while total is None or start < total:
        p = subprocess.Popen([sys.executable, str(HERE), "--child", str(start)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=scratch)
        current = None
        try:
            while True:
                ready, _, _ = select.select([p.stdout], [], [], CASE_TIMEOUT_S)
                if not ready:
                    failures.append((current, f"no answer within {CASE_TIMEOUT_S} s (a hang)"))
                    p.kill()
                    break
                line = p.stdout.readline()
                if not line:
                    p.wait()
                    if current is not None:
                        err = p.stderr.read().strip().splitlines()
                        failures.append((current, f"the process died (status {p.returncode}): "
                                                  f"{err[-1] if err else ''}"))
                    break
                msg = json.loads(line)
                if "total" in msg:
                    total = msg["total"]
                elif "start" in msg:
                    current = msg["start"]
                else:
                    current = None
                    times.append((msg["s"], msg["done"]))
                    if msg["verdict"] != "ok":
                        failures.append((msg["done"], msg["verdict"]))
        finally:
            if p.poll() is None:
                p.kill()
            p.wait()
        if total is None:
            raise RuntimeError(f"the child did not start: {p.stderr.read()}")
        last = max([i for i, _ in failures if i is not None] + [i for _, i in times] + [start - 1])
        start = last + 1
    shutil.rmtree(scratch, ignore_errors=True)
    return failures, sorted(times, reverse=True)[:5]


def test_every_public_callable_has_an_entry():
    """A new public function, class or classmethod must get an entry in the table."""
    fx = _fixtures()
    entries = _entries(fx)
    missing = [n for n in public_callables() if n not in entries]
    assert not missing, f"no bad-input entry for {missing}: add one to ENTRIES in {HERE.name}"


def test_every_callable_survives_every_bad_input():
    """The walk: thousands of calls, each a result or a documented exception."""
    t0 = time.monotonic()
    failures, slowest = _walk()
    fx = _fixtures()
    cases = _cases(_entries(fx))

    def name(i):
        if i is None:
            return "(start-up)"
        n, slot, label = cases[i]
        return n if slot is None else f"{n}: argument {slot!r} = {label}"

    report = "\n".join(f"{name(i)}: {v}" for i, v in failures)
    print(f"{len(cases)} cases in {time.monotonic() - t0:.1f} s; slowest: "
          + ", ".join(f"{name(i)} {s:.2f} s" for s, i in slowest))
    assert not failures, f"{len(failures)} bad outcomes:\n{report}"


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--child":
        try:
            _child(int(sys.argv[2]))
        except Exception:
            traceback.print_exc()
            raise
    else:
        sys.exit(pytest.main([str(HERE), "-q"]))


# ---- regression tests, one per item of issue 15 ----

def _isolated(code: str, timeout_s: float = 60.0) -> str:
    """Runs ``code`` (with ``sp`` and ``np`` imported) in a child under the memory limit; its
    stdout. A crash or a hang fails the test instead of killing pytest."""
    pre = ("import resource, numpy as np, sins_py as sp\n"
           f"resource.setrlimit(resource.RLIMIT_AS, ({MEMORY_LIMIT_BYTES}, {MEMORY_LIMIT_BYTES}))\n")
    r = subprocess.run([sys.executable, "-c", pre + code], capture_output=True, text=True, timeout=timeout_s)
    assert r.returncode == 0, f"status {r.returncode}: {r.stderr[-2000:]}"
    return r.stdout


def _raises_line(expr: str) -> str:
    """Code printing the class name of what ``expr`` raises (or 'no error')."""
    return (f"try:\n    {expr}\n    print('no error')\n"
            f"except BaseException as e:\n    print(type(e).__name__, '|', str(e)[:300])\n")


def _classes(out: str) -> list[str]:
    return [line.split(" | ")[0] for line in out.strip().splitlines()]


def test_item1_huge_increment_is_an_error_not_a_hang():
    code = """
sc = sp.Scenario.paper(schedule=sp.PaperSchedule(dwell_s=2.0))
d = sp.simulate(sc)
th = d["dtheta_rad"].copy()
k = int(np.nonzero(d["moving"])[0][3])
for row in (k, 5):
    th2 = th.copy()
    th2[row] = 1e308
""" + "\n".join("    " + line for line in _raises_line(
        "sp.calibrate_samples(d['t_s'], d['dt_s'], th2, d['dv_m_s'], sc.procedure_config(), "
        "step_index=d['step_index'], moving=d['moving'], schedule=sc.schedule)").splitlines()) + "\n" + \
        "\n".join("    " + line for line in _raises_line(
            "sp.calibrate_samples(d['t_s'], d['dt_s'], th2, d['dv_m_s'], sc.procedure_config())").splitlines())
    out = _isolated(code, timeout_s=60)
    lines = out.strip().splitlines()
    assert len(lines) == 4, out
    for line in lines:
        assert line.startswith("ProcedureError") and "implausible" in line, out
        assert len(line) < 400, line


def test_item2_sizes_are_bounded_where_they_enter():
    exprs = [
        "sp.SqrtInfoAccumulator(10**5)",
        "sp.simulate(sp.Scenario.paper(schedule=sp.PaperSchedule(dwell_s=1e12)))",
        "sp.monte_carlo(trials=1, mode='samples', dwell_s=1e12)",
        "sp.two_vector(np.broadcast_to(np.array([0, 0, 9.8]), (10**8, 3)), [1e-5, 0, 3e-5])",
        "sp.two_vector(np.broadcast_to(np.array([0, 0, 9.8]), (10**7 + 1, 3)), [1e-5, 0, 3e-5])",
        "sp.Schedule.paper(sp.PaperSchedule(n=10**9))",
        "sp.monte_carlo(trials=2, threads=10**6)",
        "sp.monte_carlo_scenario(sp.Scenario.paper(), 2, threads=10**6)",
    ]
    t0 = time.monotonic()
    out = _isolated("".join(_raises_line(e) for e in exprs), timeout_s=60)
    got = _classes(out)
    assert got == ["ConfigError", "ConfigError", "ConfigError", "LimitError", "LimitError", "ConfigError",
                   "ConfigError", "ConfigError"], out
    assert time.monotonic() - t0 < 30
    assert issubclass(sp.LimitError, sp.ConfigError)
    # The limits are documented maxima the user can see in the message.
    assert "1..=2000" in out.splitlines()[0]


def test_item5_simulate_has_bounds():
    fields = {
        "schedule.steps[0].duration_s": ("schedule", "steps", 0, "duration_s", 1e12),
        "schedule.steps[1].angle_rad": ("schedule", "steps", 1, "angle_rad", 1e12),
        "turntable.max_rate_rad_s": ("turntable", "max_rate_rad_s", 1e-300),
        "turntable.errors.per_turn_sigma_rad": ("turntable", "errors", "per_turn_sigma_rad", 1e300),
        "turntable.errors.encoder_sigma_rad": ("turntable", "errors", "encoder_sigma_rad", 1e300),
        "turntable.errors.scale_error": ("turntable", "errors", "scale_error", 1e300),
        "turntable.errors.wobble_amplitude_rad": ("turntable", "errors", "wobble_amplitude_rad", 1e300),
    }
    base = sp.Scenario.paper(schedule=sp.PaperSchedule(dwell_s=1.0)).to_dict()
    for what, path in fields.items():
        d = json.loads(json.dumps(base))
        node = d
        for key in path[:-2]:
            node = node[key]
        node[path[-2]] = path[-1]
        t0 = time.monotonic()
        with pytest.raises(sp.ConfigError) as e:
            sp.simulate(sp.Scenario.from_dict(d))
        assert time.monotonic() - t0 < 1.0, what
        assert len(str(e.value)) < 200, str(e.value)
        assert "e300" in str(e.value) or "e12" in str(e.value) or "e-300" in str(e.value), str(e.value)
    sc = sp.Scenario.paper(schedule=sp.PaperSchedule(dwell_s=1.0))
    n = len(sp.simulate(sc)["t_s"])
    with pytest.raises(sp.LimitError, match="budget of 100"):
        sp.simulate(sc, sample_budget=100)
    assert len(sp.simulate(sc, max_samples=100, sample_budget=100)["t_s"]) == 100
    assert len(sp.simulate(sc, sample_budget=n)["t_s"]) == n
    long = sp.Scenario.paper(schedule=sp.PaperSchedule(dwell_s=1e6))
    with pytest.raises(sp.LimitError, match="sample_budget|budget"):
        sp.simulate(long)


@pytest.mark.parametrize("call", [
    lambda: sp.Scenario.paper().with_seed(-1),
    lambda: sp.Scenario.paper().with_seed(2**64),
    lambda: sp.Scenario.paper().with_trial(-1),
    lambda: sp.simulate(sp.Scenario.paper(), max_samples=-1),
    lambda: sp.simulate(sp.Scenario.paper(), sample_budget=10**30),
    lambda: sp.monte_carlo(trials=-1),
    lambda: sp.monte_carlo(trials=10**30),
    lambda: sp.monte_carlo(seed=-1),
    lambda: sp.monte_carlo(threads=-1),
    lambda: sp.paper_experiment(trials=-1),
    lambda: sp.paper_experiment(seed=2**64),
    lambda: sp.paper_experiment(threads=0),
    lambda: sp.monte_carlo_scenario(sp.Scenario.paper(), -1),
    lambda: sp.monte_carlo_scenario(sp.Scenario.paper(), 2, threads=-5),
    lambda: sp.Procedure().feed(300, 0, [0, 0, 0], [0, 0, 9.8], 1.0),
    lambda: sp.Procedure().feed(1, -1, [0, 0, 0], [0, 0, 9.8], 1.0),
    lambda: sp.Procedure().feed(1, 10**30, [0, 0, 0], [0, 0, 9.8], 1.0),
    lambda: sp.PaperSchedule(n=-1),
    lambda: sp.PaperSchedule(n=10**30),
    lambda: sp.SqrtInfoAccumulator(-1),
    lambda: sp.SqrtInfoAccumulator(10**30),
    lambda: sp.greville_default_tolerance(-1, 3),
    lambda: sp.ImuErrors.paper([300] * 9),
    lambda: sp.ImuErrors.paper([1] * 8),
])
def test_item10_integers_out_of_range_are_config_errors(call):
    with pytest.raises(sp.ConfigError) as e:
        call()
    assert not isinstance(e.value, OverflowError)
    assert len(str(e.value)) < 200, str(e.value)


def test_item10_stub_attributes_are_read_only_properties():
    """The stub declares no plain attribute on a native class: every one is a read-only
    property, and setting one raises AttributeError as the stub says."""
    import ast

    stub = ast.parse((pathlib.Path(sp.__file__).parent / "_sins_py.pyi").read_text())
    plain = []
    for cls in (n for n in stub.body if isinstance(n, ast.ClassDef)):
        for item in cls.body:
            if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                if item.target.id.islower():
                    plain.append(f"{cls.name}.{item.target.id}")
    assert not plain, f"plain attributes in the stub (no setter exists): {plain}"
    sc = sp.Scenario.paper()
    with pytest.raises(AttributeError):
        sc.sample_rate_hz = 5.0


def test_item11_smaller_cases():
    with pytest.raises(sp.ConfigError, match="two_vector_min_angle_rad"):
        sp.ProcedureConfig(two_vector_min_angle_rad=float("nan"))
    c = sp.Attitude(np.eye(3)).corrected_by([1e160, 0, 0]).dcm
    assert np.isfinite(c).all() and np.allclose(c.T @ c, np.eye(3), atol=1e-12)
    a = sp.two_vector([0, 1e200, 0], [1e200, 1e200, 0])
    b = sp.two_vector([0, 1, 0], [1, 1, 0])
    np.testing.assert_allclose(a, b, atol=1e-12)
    for call in (lambda: sp.Site(1e300), lambda: sp.LsqConfig(rank_rtol=-1e300),
                 lambda: sp.simulate(sp.Scenario.paper().with_sample_rate(1e300))):
        with pytest.raises(sp.SinsError) as e:
            call()
        assert len(str(e.value)) < 200 and "0000000000" not in str(e.value), str(e.value)
