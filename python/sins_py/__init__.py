"""sins_py: autonomous SINS alignment and rotary-rig autocalibration from Python.

The Rust crates ``sins-core`` (mathematics), ``sins-rig`` (the rig around the IMU) and
``sins-log`` (session logs) with numpy arrays in and out. SI units everywhere (rad, s, m/s²,
rad/s); multiply by the unit constants (``DEG``, ``DEG_PER_HOUR``, ``MICRO_G``, …) to convert
from datasheet units, divide to convert back.

Conventions (see the project README):

- ``C`` is the DCM from the local-level frame to the sensor frame, ``x_s = C x_n``.
- Local-level frames: ``"ONHE"`` (north, up, east: the paper's), ``"NED"``, ``"ENU"``.
- Heading/pitch/roll describe the sensor axes read as (forward, left, up): heading clockwise
  from north, pitch nose-up, roll right-side-down; the same physical angles in every frame.
- Attitude error Φ (eq. 6): ``C_true = C_est (I + [Φ×])``, components about north, up, east.
- Quaternions are scalar first, (w, x, y, z).

Errors are subclasses of :class:`SinsError`, itself a :class:`ValueError`; an input beyond a
documented maximum (a sample budget, a batch size, a number of threads) is a
:class:`LimitError`, a :class:`ConfigError`.

The native module ``sins_py._sins_py`` is private; everything public is re-exported here.
``sins_py.plots`` (matplotlib, the ``plots`` extra) is imported on demand.
"""

from ._sins_py import (
    __version__,
    # exceptions
    SinsError,
    ShapeError,
    DTypeError,
    NonFiniteError,
    DegenerateGeometryError,
    NotRotationError,
    RankDeficientError,
    ConfigError,
    LimitError,
    ConvergenceError,
    LogError,
    ProcedureError,
    AlignError,
    MovingBaseError,
    AllanError,
    ImuCalibrationError,
    # units
    DEG,
    ARCMIN,
    ARCSEC,
    MRAD,
    URAD,
    HOUR,
    DEG_PER_HOUR,
    DEG_PER_S,
    DEG_PER_SQRT_HOUR,
    DEG_PER_HOUR_PER_SQRT_HOUR,
    G0,
    MILLI_G,
    MICRO_G,
    MICRO_G_PER_SQRT_HZ,
    M_S_PER_SQRT_HOUR,
    PPM,
    # the Earth
    WGS84_A_M,
    WGS84_F,
    WGS84_B_M,
    WGS84_E2,
    WGS84_GM_M3_S2,
    EARTH_RATE_RAD_S,
    WGS84_GAMMA_E_M_S2,
    WGS84_GAMMA_P_M_S2,
    normal_gravity,
    # frames and the site
    LocalFrame,
    Site,
    # attitude
    Attitude,
    AttitudeError,
    euler_to_dcm,
    dcm_to_euler,
    dcm_to_quaternion,
    quaternion_to_dcm,
    skew,
    exp_so3,
    log_so3,
    wrap_pi,
    # the two-vector method
    two_vector,
    two_vector_error_model,
    TwoVectorErrors,
    # least squares
    greville_pinv,
    greville,
    greville_default_tolerance,
    lsq_solve,
    LsqConfig,
    LsqSolution,
    SqrtInfoAccumulator,
    # the rig
    ImuErrors,
    Turntable,
    PaperSchedule,
    Schedule,
    Scenario,
    simulate,
    # the procedure
    ProcedureConfig,
    Procedure,
    Estimate,
    SeriesDiagnostics,
    Calibration,
    calibrate_readings,
    calibrate_readings_batch,
    calibrate_samples,
    calibrate_poses,
    cramer_rao_bound,
    monte_carlo_scenario,
    # schedule design
    plan,
    # the paper's experiment
    monte_carlo,
    paper_experiment,
    # session logs
    read_mcap,
    write_mcap,
    read_psins,
    # alignment on a standing base
    AlignConfig,
    Alignment,
    align,
    # the noise of a standing IMU
    allan,
    # calibration without a turntable
    ferraris,
    apply_calibration,
    to_imucal,
)

__all__ = [
    "__version__",
    "SinsError",
    "ShapeError",
    "DTypeError",
    "NonFiniteError",
    "DegenerateGeometryError",
    "NotRotationError",
    "RankDeficientError",
    "ConfigError",
    "LimitError",
    "ConvergenceError",
    "LogError",
    "ProcedureError",
    "AlignError",
    "MovingBaseError",
    "AllanError",
    "ImuCalibrationError",
    "DEG",
    "ARCMIN",
    "ARCSEC",
    "MRAD",
    "URAD",
    "HOUR",
    "DEG_PER_HOUR",
    "DEG_PER_S",
    "DEG_PER_SQRT_HOUR",
    "DEG_PER_HOUR_PER_SQRT_HOUR",
    "G0",
    "MILLI_G",
    "MICRO_G",
    "MICRO_G_PER_SQRT_HZ",
    "M_S_PER_SQRT_HOUR",
    "PPM",
    "WGS84_A_M",
    "WGS84_F",
    "WGS84_B_M",
    "WGS84_E2",
    "WGS84_GM_M3_S2",
    "EARTH_RATE_RAD_S",
    "WGS84_GAMMA_E_M_S2",
    "WGS84_GAMMA_P_M_S2",
    "normal_gravity",
    "LocalFrame",
    "Site",
    "Attitude",
    "AttitudeError",
    "euler_to_dcm",
    "dcm_to_euler",
    "dcm_to_quaternion",
    "quaternion_to_dcm",
    "skew",
    "exp_so3",
    "log_so3",
    "wrap_pi",
    "two_vector",
    "two_vector_error_model",
    "TwoVectorErrors",
    "greville_pinv",
    "greville",
    "greville_default_tolerance",
    "lsq_solve",
    "LsqConfig",
    "LsqSolution",
    "SqrtInfoAccumulator",
    "ImuErrors",
    "Turntable",
    "PaperSchedule",
    "Schedule",
    "Scenario",
    "simulate",
    "ProcedureConfig",
    "Procedure",
    "Estimate",
    "SeriesDiagnostics",
    "Calibration",
    "calibrate_readings",
    "calibrate_readings_batch",
    "calibrate_samples",
    "calibrate_poses",
    "cramer_rao_bound",
    "monte_carlo_scenario",
    "monte_carlo",
    "paper_experiment",
    "read_mcap",
    "write_mcap",
    "read_psins",
    "AlignConfig",
    "Alignment",
    "align",
    "allan",
    "ferraris",
    "apply_calibration",
    "to_imucal",
    "plan",
    "plots",
]


def __getattr__(name):
    # ``sins_py.plots`` needs matplotlib only when one of its functions is called; importing
    # it on attribute access keeps ``import sins_py`` free of it.
    if name == "plots":
        import importlib

        return importlib.import_module(".plots", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
