//! The fixed-size least squares allocates nothing: Greville's pseudo-inverse, the accumulator's
//! `add_rows`/`add_row` and both solves run under a counting global allocator without changing
//! the count of the calling thread.

use nalgebra::{SMatrix, SVector};
use sins_core::lsq::{
    default_tolerance, greville, greville_pinv, solve_batch, svd, LsqConfig, SqrtInfoAccumulator,
};
use sins_testkit::alloc::allocations_of;

fn h15x8() -> SMatrix<f64, 15, 8> {
    SMatrix::from_fn(|i, j| ((i * 8 + j) as f64 * 0.731).sin() + if i == j { 2.0 } else { 0.0 })
}

#[test]
fn the_counter_counts() {
    assert!(allocations_of(|| vec![1u8; 16]) >= 1);
}

#[test]
fn greville_does_not_allocate() {
    let h = h15x8();
    let mut rank_deficient = h;
    let c = h.column(2).into_owned();
    rank_deficient.set_column(5, &c);
    assert_eq!(
        allocations_of(|| greville_pinv(&h, default_tolerance::<15, 8>()).unwrap()),
        0
    );
    assert_eq!(
        allocations_of(|| greville(&rank_deficient, 1e-10).unwrap()),
        0
    );
    let h4 = h.fixed_columns::<4>(0).into_owned();
    assert_eq!(
        allocations_of(|| greville_pinv(&h4, default_tolerance::<15, 4>()).unwrap()),
        0
    );
}

#[test]
fn accumulator_does_not_allocate() {
    let h = h15x8();
    let y = SVector::<f64, 15>::from_fn(|i, _| (i as f64).cos());
    let w = SVector::<f64, 15>::from_fn(|i, _| 1.0 + i as f64);
    let cfg = LsqConfig::default();
    let mut acc = SqrtInfoAccumulator::<8>::new();
    let n = allocations_of(|| {
        for b in 0..5 {
            let hb: SMatrix<f64, 3, 8> = h.fixed_rows::<3>(3 * b).into_owned();
            let yb: SVector<f64, 3> = y.fixed_rows::<3>(3 * b).into_owned();
            let wb: SVector<f64, 3> = w.fixed_rows::<3>(3 * b).into_owned();
            acc.add_rows(&hb, &yb, Some(&wb)).unwrap();
        }
        acc.add_row(&h.row(0).transpose(), y[0], 0.5).unwrap();
        acc.add_prior(&SVector::zeros(), &SVector::repeat(10.0))
            .unwrap();
    });
    assert_eq!(n, 0, "add_rows / add_row / add_prior");
    assert_eq!(
        allocations_of(|| acc.solve(&cfg).unwrap()),
        0,
        "accumulator solve"
    );
    // Errors do not allocate either.
    let mut bad = y;
    bad[3] = f64::NAN;
    assert_eq!(
        allocations_of(|| acc.add_rows(&h, &bad, None).unwrap_err()),
        0
    );
    assert_eq!(
        allocations_of(|| SqrtInfoAccumulator::<8>::new().solve(&cfg).unwrap_err()),
        0
    );
}

#[test]
fn batch_solve_and_svd_do_not_allocate() {
    let h = h15x8();
    let y = SVector::<f64, 15>::from_fn(|i, _| (i as f64).cos());
    let w = SVector::<f64, 15>::from_fn(|i, _| 1.0 + i as f64);
    let cfg = LsqConfig::default();
    assert_eq!(
        allocations_of(|| solve_batch(&h, &y, Some(&w), &cfg).unwrap()),
        0
    );
    let mut rank_deficient = h;
    rank_deficient.column_mut(7).fill(0.0);
    let n = allocations_of(|| {
        let s = solve_batch(&rank_deficient, &y, None, &cfg).unwrap();
        // The null-space iterator does not allocate either.
        s.null_space().fold(0.0, |acc, v| acc + v[7])
    });
    assert_eq!(n, 0);
    assert_eq!(allocations_of(|| svd(&h).unwrap()), 0);
}
