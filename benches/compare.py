"""Side by side, in one run: the numpy baseline of the paper's procedure against the Rust
Monte Carlo at the readings level, and the Python call overhead of sins_py.

    python benches/compare.py [--trials N] [--numpy-trials N] [--batch N]

The Rust figures come from ``cargo run --release -p sins-benches --example mc_rate`` (the Paper
model alone, like the baseline); ``sins_py.monte_carlo`` is timed with ``methods=["paper"]`` (the
baseline's work) and with all four methods of the paper experiment per trial (two-vector, Paper,
Consistent, Consistent with gyro turns). A numpy
trial, like a Rust one, is the draw of the sensor and turn errors, the exact mean readings of
the ten positions and the procedure; the procedure alone is timed too.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benches"))
import numpy_baseline as nb  # noqa: E402


def _best(fn, repeat=5):
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def numpy_rates(trials: int) -> tuple[float, float]:
    lat, g, delta, n = np.radians(60.0), 9.819176953070151, np.pi / 8, 4
    nb.monte_carlo(5)
    full = _best(lambda: nb.monte_carlo(trials), repeat=3)
    rng = np.random.default_rng(1)
    rs = [nb.simulate_readings(rng, lat, g, delta, n, 0.01 * np.pi / 180 / 3600,
                               2e-4 * 9.80665, 1e-5, 1e-4) for _ in range(trials)]
    proc = _best(lambda: [nb.calibrate(r, lat, g, delta, n) for r in rs], repeat=3)
    return trials / full, trials / proc


def rust_rates(trials: int, batch: int) -> dict:
    out = subprocess.run(
        ["cargo", "run", "--quiet", "--release", "-p", "sins-benches", "--example", "mc_rate",
         "--", str(trials), str(batch)],
        cwd=ROOT, check=True, capture_output=True, text=True, env=os.environ,
    ).stdout
    return json.loads(out)


def _sins_py():
    try:
        import sins_py as sp
    except ImportError:
        sys.path.insert(0, str(ROOT / "python"))
        try:
            import sins_py as sp
        except ImportError:
            return None
    return sp


def sins_py_rates(trials: int) -> dict | None:
    """Trials/s of ``sins_py.monte_carlo`` at the readings level: the Paper model alone (the
    baseline's work) and all four methods per trial, one thread and all cores."""
    sp = _sins_py()
    if sp is None:
        return None
    sp.monte_carlo(trials=4, threads=1)
    out = {}
    for key, methods, n in [("paper", ["paper"], 20 * trials), ("all4", None, trials)]:
        # The loop variables bound as defaults: each lambda is timed within its own iteration.
        one = _best(lambda n=n, m=methods: sp.monte_carlo(trials=n, threads=1, methods=m), repeat=3)
        allc = _best(lambda n=n, m=methods: sp.monte_carlo(trials=n, methods=m), repeat=3)
        out[key] = (n / one, n / allc)
    return out


def python_overhead(batch: int) -> dict | None:
    try:
        import sins_py as sp
    except ImportError:
        sys.path.insert(0, str(ROOT / "python"))
        try:
            import sins_py as sp
        except ImportError:
            return None
    k = np.arange(batch) % 100
    f = np.column_stack((1e-3 * k, np.full(batch, 9.8), np.zeros(batch)))
    w = np.column_stack((np.full(batch, 3.6e-5), np.full(batch, 6.3e-5), 1e-6 * k))
    sp.two_vector(f[:10], w[:10])
    t_batch = _best(lambda: sp.two_vector(f, w))
    n_single = min(batch, 20_000)
    t_single = _best(lambda: [sp.two_vector(f[i], w[i]) for i in range(n_single)], repeat=3)
    return {"batch_s": t_batch, "single_call_s": t_single / n_single}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4000, help="Rust Monte Carlo trials")
    ap.add_argument("--numpy-trials", type=int, default=300, help="numpy Monte Carlo trials")
    ap.add_argument("--batch", type=int, default=100_000, help="two-vector batch size")
    a = ap.parse_args()

    np_full, np_proc = numpy_rates(a.numpy_trials)
    r = rust_rates(a.trials, a.batch)
    print(f"Monte Carlo of the paper's procedure, readings level ({r['cores']} cores)")
    print(f"{'':46s}{'trials/s':>12s}{'× numpy':>10s}")
    print(f"{'numpy baseline (draw + readings + proc)':46s}{np_full:12.0f}{1.0:10.1f}")
    print(f"{'numpy baseline (procedure only)':46s}{np_proc:12.0f}{np_proc / np_full:10.1f}")
    for key, label in [("paper_trials_per_s_1", "sins Paper model, 1 thread"),
                       ("paper_trials_per_s_all", "sins Paper model, all cores"),
                       ("consistent_trials_per_s_1", "sins Consistent model, 1 thread"),
                       ("consistent_trials_per_s_all", "sins Consistent model, all cores")]:
        print(f"{label:46s}{r[key]:12.0f}{r[key] / np_full:10.1f}")
    spr = sins_py_rates(max(a.numpy_trials, 50))
    if spr is None:
        print("sins_py not importable: build it with `maturin develop --release`")
    else:
        for key, what in [("paper", "Paper model"), ("all4", "4 methods")]:
            for i, threads in enumerate(["1 thread", "all cores"]):
                rate = spr[key][i]
                label = f"sins_py.monte_carlo ({what}), {threads}"
                print(f"{label:46s}{rate:12.0f}{rate / np_full:10.1f}")
    ov = python_overhead(a.batch)
    n = r["two_vector_batch"]
    rust_s = r["two_vector_batch_rust_s"]
    print(f"\nPython call overhead: two-vector alignment of {n} readings")
    print(f"  Rust loop                        {rust_s * 1e3:9.3f} ms  ({rust_s / n * 1e9:6.1f} ns/reading)")
    if ov is None:
        print("  sins_py not importable: build it with `maturin develop --release`")
    else:
        b = ov["batch_s"]
        print(f"  sins_py.two_vector, one batch    {b * 1e3:9.3f} ms  ({b / n * 1e9:6.1f} ns/reading,"
              f" ×{b / rust_s:.2f} of Rust)")
        s = ov["single_call_s"]
        print(f"  sins_py.two_vector, one call     {s * 1e9:9.0f} ns per call (×{s / (rust_s / n):.0f}"
              " of Rust's per-reading time)")


if __name__ == "__main__":
    main()
