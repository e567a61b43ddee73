//! The pose solve allocates nothing once its scratch is sized: a binary of its own whose
//! global allocator counts the allocations of each thread (`sins_testkit::alloc`).

use nalgebra::Vector3;
use sins_core::poses::{
    calibrate_in, scratch_len, solve, PoseConfig, StaticIntervals, TransitionUse, MAX_POSES,
};
use sins_core::sample::ImuSample;
use sins_core::units::{DEG, G0};
use sins_testkit::alloc::allocations_of;

#[global_allocator]
static GLOBAL: sins_testkit::alloc::Counting = sins_testkit::alloc::Counting;

/// Six faces of a cube, each held 3 s at 100 Hz, quarter and half turns about sensor axes
/// between them (constant axis, so the increments are exact), with a gyro bias.
fn session() -> (Vec<ImuSample>, Vec<(usize, usize)>) {
    // Gravity in sensor axes per pose and the turn (axis, angle) to the next pose.
    let ups = [
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, -1.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
    ];
    let bias = Vector3::new(1.0, -2.0, 0.5) * DEG;
    let (dt, n_s, n_m) = (0.01, 300, 200);
    let mut out = Vec::new();
    let mut ranges = Vec::new();
    let mut t = 0.0;
    let mut push = |out: &mut Vec<ImuSample>, dth: Vector3<f64>, f: Vector3<f64>| {
        t += dt;
        out.push(ImuSample {
            t_s: t,
            dt_s: dt,
            dtheta_rad: dth + bias * dt,
            dv_m_s: f * dt,
        });
    };
    for k in 0..ups.len() {
        let f = ups[k] * G0;
        let first = out.len();
        for _ in 0..n_s {
            push(&mut out, Vector3::zeros(), f);
        }
        ranges.push((first, out.len()));
        if k + 1 == ups.len() {
            break;
        }
        // The turn taking ups[k] to ups[k+1] in sensor axes: x_{k+1} = Aᵀ x_k, A = exp(φ).
        let (a, b) = (ups[k], ups[k + 1]);
        let c = a.cross(&b);
        let phi = if c.norm() > 1e-9 {
            c.normalize() * c.norm().atan2(a.dot(&b))
        } else {
            let p = if a.x.abs() < 0.5 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            p * std::f64::consts::PI
        };
        // f rotates from a to b: body vectors see the negative turn.
        let phi = -phi;
        for _ in 0..n_m {
            push(&mut out, phi / n_m as f64, f);
        }
    }
    (out, ranges)
}

#[test]
fn the_pose_solve_does_not_allocate() {
    let (samples, ranges) = session();
    let iv = StaticIntervals::from_ranges(&samples, &ranges).unwrap();
    let cfg = PoseConfig::default();
    let mut scratch = vec![0.0; scratch_len(iv.len())];
    let mut iterations = 0;
    let n = allocations_of(|| {
        let c = solve(&samples, &iv, None, &cfg, TransitionUse::All, &mut scratch).unwrap();
        iterations = c.iterations;
    });
    assert_eq!(n, 0, "{n} allocations");
    assert!(iterations >= 2);
    // The whole calibration (detection, checks, three solves, quality) neither.
    let mut scratch = vec![0.0; scratch_len(MAX_POSES)];
    let n = allocations_of(|| {
        let r = calibrate_in(&samples, None, &cfg, &mut scratch).unwrap();
        assert_eq!(r.intervals.len(), 7);
    });
    assert_eq!(n, 0, "{n} allocations");
}
