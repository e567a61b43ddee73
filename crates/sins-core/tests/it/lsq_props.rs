//! Properties of the least-squares module: Greville's pseudo-inverse against the Moore–Penrose
//! conditions and an SVD pseudo-inverse, the square-root accumulator against the batch solve,
//! rank-deficient cases (observability flags, null space), the faer path against the fixed-size
//! one, and errors on bad input.

use nalgebra::{DMatrix, SMatrix, SVector};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use sins_core::lsq::{
    default_tolerance, greville, solve_batch, svd, LsqConfig, LsqError, LsqSolution,
    SqrtInfoAccumulator,
};

// ---------------------------------------------------------------------------------------------
// helpers

/// max |a − b| ≤ tol·max(1, max |b|).
fn close<'a>(
    a: impl IntoIterator<Item = &'a f64>,
    b: impl IntoIterator<Item = &'a f64>,
    tol: f64,
) -> bool {
    let (a, b): (Vec<f64>, Vec<f64>) = (
        a.into_iter().copied().collect(),
        b.into_iter().copied().collect(),
    );
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol * scale)
}

fn mat<const M: usize, const N: usize>(v: &[f64]) -> SMatrix<f64, M, N> {
    SMatrix::from_column_slice(&v[..M * N])
}

/// An M×N matrix of rank `r` (almost surely) as a product of random M×r and r×N factors.
fn low_rank<const M: usize, const N: usize>(f: &[f64], r: usize) -> SMatrix<f64, M, N> {
    let left = DMatrix::from_column_slice(M, r, &f[..M * r]);
    let right = DMatrix::from_column_slice(r, N, &f[M * r..M * r + r * N]);
    let p = left * right;
    SMatrix::from_fn(|i, j| p[(i, j)])
}

fn to_dyn<const M: usize, const N: usize>(a: &SMatrix<f64, M, N>) -> DMatrix<f64> {
    DMatrix::from_fn(M, N, |i, j| a[(i, j)])
}

/// Singular values of `a` from nalgebra's (independent) SVD, descending.
fn reference_singular_values<const M: usize, const N: usize>(a: &SMatrix<f64, M, N>) -> Vec<f64> {
    let mut s: Vec<f64> = to_dyn(a).singular_values().iter().copied().collect();
    s.sort_by(|x, y| y.total_cmp(x));
    s
}

fn null_projector<const K: usize>(s: &LsqSolution<K>) -> SMatrix<f64, K, K> {
    let mut p = SMatrix::<f64, K, K>::zeros();
    for v in s.null_space() {
        p += v * v.transpose();
    }
    p
}

/// The four Moore–Penrose conditions and agreement with nalgebra's SVD pseudo-inverse and with
/// this crate's Jacobi SVD pseudo-inverse; `rank` is the rank `a` was built with.
fn check_greville<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    rank: usize,
) -> Result<(), TestCaseError> {
    let s = reference_singular_values(a);
    // Keep away from matrices whose numerical rank is itself ambiguous.
    prop_assume!(s[rank - 1] > 1e-5 * s[0]);
    let g = greville(a, default_tolerance::<M, N>()).unwrap();
    prop_assert_eq!(g.rank, rank);
    let p = g.pinv;
    let tol = 1e-9;
    let scale_p = p.amax();
    prop_assert!(close(&(a * p * a), a, tol), "A A⁺ A = A");
    prop_assert!(
        (p * a * p - p).amax() <= tol * scale_p.max(1.0),
        "A⁺ A A⁺ = A⁺"
    );
    let ap = a * p;
    let pa = p * a;
    prop_assert!((ap - ap.transpose()).amax() <= tol, "(A A⁺)ᵀ = A A⁺");
    prop_assert!((pa - pa.transpose()).amax() <= tol, "(A⁺ A)ᵀ = A⁺ A");

    // nalgebra's `pseudo_inverse` is not used as the reference: on these rank-deficient
    // products its SVD with vectors returns results that break A A⁺ A = A by up to 0.16
    // (dimforge/nalgebra#1172, #1313). faer's SVD is the independent reference.
    #[cfg(feature = "faer")]
    {
        let reference = faer_pinv(a, 1e-8);
        prop_assert!(
            close(p.iter(), reference.iter(), tol),
            "Greville = faer SVD pinv: diff {:e}",
            (p - reference).amax()
        );
    }
    let own_svd = svd(a).unwrap();
    let own = own_svd.pseudo_inverse(1e-8);
    prop_assert!(
        close(p.iter(), own.iter(), tol),
        "Greville = Jacobi SVD pinv"
    );
    // The null-space share from A⁺A against the one from the SVD's null-space basis.
    for j in 0..N {
        let share2: f64 = (rank..N).map(|c| own_svd.v[(j, c)].powi(2)).sum();
        // Compared squared: 1 − (A⁺A)_jj is what carries the rounding error (~ε·κ²).
        prop_assert!(
            (g.null_space_share[j].powi(2) - share2).abs() <= 1e-9,
            "null-space share of unknown {}: Greville {} vs SVD {}",
            j,
            g.null_space_share[j],
            share2.sqrt()
        );
    }
    Ok(())
}

/// The pseudo-inverse from faer's thin SVD, singular values ≤ rtol·σ₁ dropped.
#[cfg(feature = "faer")]
fn faer_pinv<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    rtol: f64,
) -> SMatrix<f64, N, M> {
    let af = faer::Mat::from_fn(M, N, |i, j| a[(i, j)]);
    let d = af.thin_svd().unwrap();
    let (u, s, v) = (d.U(), d.S().column_vector(), d.V());
    let mut p = SMatrix::<f64, N, M>::zeros();
    for k in 0..s.nrows() {
        if s[k] > rtol * s[0] {
            for i in 0..N {
                for j in 0..M {
                    p[(i, j)] += v[(i, k)] * u[(j, k)] / s[k];
                }
            }
        }
    }
    p
}

fn weights_vec<const M: usize>(w: &[f64]) -> SVector<f64, M> {
    SVector::from_column_slice(&w[..M])
}

/// Feeds `h`, `y` into an accumulator in blocks of 3 rows (M must be a multiple of 3).
fn accumulate<const M: usize, const K: usize>(
    h: &SMatrix<f64, M, K>,
    y: &SVector<f64, M>,
    w: Option<&SVector<f64, M>>,
) -> SqrtInfoAccumulator<K> {
    assert_eq!(M % 3, 0);
    let mut acc = SqrtInfoAccumulator::<K>::new();
    for b in 0..M / 3 {
        let hb: SMatrix<f64, 3, K> = h.fixed_rows::<3>(3 * b).into_owned();
        let yb: SVector<f64, 3> = y.fixed_rows::<3>(3 * b).into_owned();
        let wb: Option<SVector<f64, 3>> = w.map(|w| w.fixed_rows::<3>(3 * b).into_owned());
        acc.add_rows(&hb, &yb, wb.as_ref()).unwrap();
    }
    acc
}

/// The accumulator, the batch SVD solve and Greville give the same minimum-norm solution, rank,
/// singular values, covariance, flags and residual.
fn check_three_paths<const M: usize, const K: usize>(
    h: &SMatrix<f64, M, K>,
    y: &SVector<f64, M>,
    w: Option<&SVector<f64, M>>,
) -> Result<(LsqSolution<K>, LsqSolution<K>), TestCaseError> {
    let cfg = LsqConfig::default();
    let batch = solve_batch(h, y, w, &cfg).unwrap();
    let acc = accumulate(h, y, w).solve(&cfg).unwrap();
    let tol = 1e-9;
    prop_assert_eq!(acc.rank, batch.rank);
    prop_assert_eq!(acc.rows, M);
    prop_assert_eq!(acc.observable, batch.observable);
    prop_assert!(
        close(acc.x.iter(), batch.x.iter(), tol),
        "x: {} vs {}",
        acc.x,
        batch.x
    );
    prop_assert!(close(
        acc.singular_values.iter(),
        batch.singular_values.iter(),
        tol
    ));
    prop_assert!(close(acc.covariance.iter(), batch.covariance.iter(), tol));
    prop_assert!((acc.rss - batch.rss).abs() <= tol * batch.rss.max(1.0));
    prop_assert!(close(
        null_projector(&acc).iter(),
        null_projector(&batch).iter(),
        1e-8
    ));
    for i in 0..K {
        prop_assert_eq!(acc.std_dev[i].is_finite(), batch.observable[i]);
        prop_assert!(!acc.std_dev[i].is_nan() && !batch.std_dev[i].is_nan());
    }

    // Greville on the weighted system: x = (W^½H)⁺ W^½y.
    let sw = w.map_or(SVector::<f64, M>::repeat(1.0), |w| w.map(f64::sqrt));
    let hw = SMatrix::<f64, M, K>::from_fn(|i, j| sw[i] * h[(i, j)]);
    let yw = y.component_mul(&sw);
    let g = greville(&hw, default_tolerance::<M, K>()).unwrap();
    prop_assert_eq!(g.rank, batch.rank);
    let xg = g.pinv * yw;
    prop_assert!(
        close(xg.iter(), batch.x.iter(), 1e-8),
        "Greville x {} vs {}",
        xg,
        batch.x
    );
    Ok((batch, acc))
}

use sins_testkit::strategies::{entries, weights};

// ---------------------------------------------------------------------------------------------
// Greville

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn greville_full_rank_15x4(v in entries(60)) {
        check_greville(&mat::<15, 4>(&v), 4)?;
    }

    #[test]
    fn greville_full_rank_15x8(v in entries(120)) {
        check_greville(&mat::<15, 8>(&v), 8)?;
    }

    #[test]
    fn greville_full_rank_wide_5x7(v in entries(35)) {
        check_greville(&mat::<5, 7>(&v), 5)?;
    }

    #[test]
    fn greville_low_rank_15x8(r in 1usize..8, f in entries(15 * 8 + 8 * 8)) {
        check_greville(&low_rank::<15, 8>(&f, r), r)?;
    }

    #[test]
    fn greville_low_rank_15x4(r in 1usize..4, f in entries(15 * 4 + 4 * 4)) {
        check_greville(&low_rank::<15, 4>(&f, r), r)?;
    }

    #[test]
    fn greville_low_rank_wide_6x9(r in 1usize..6, f in entries(6 * 6 + 6 * 9)) {
        check_greville(&low_rank::<6, 9>(&f, r), r)?;
    }

    #[test]
    fn greville_duplicated_and_zero_columns(
        v in entries(120),
        dup in (0usize..8, 0usize..8),
        zero in 0usize..8,
    ) {
        let mut a = mat::<15, 8>(&v);
        let (from, to) = dup;
        let mut rank = 7;
        if from != to {
            let c = a.column(from).into_owned();
            a.set_column(to, &c);
            if zero != from && zero != to {
                rank = 6;
            }
        }
        a.column_mut(zero).fill(0.0);
        check_greville(&a, rank)?;
    }
}

#[test]
fn greville_zero_matrix() {
    let g = greville(
        &SMatrix::<f64, 15, 4>::zeros(),
        default_tolerance::<15, 4>(),
    )
    .unwrap();
    assert_eq!(g.rank, 0);
    assert_eq!(g.pinv, SMatrix::<f64, 4, 15>::zeros());
}

#[test]
fn greville_extreme_scales() {
    // Scaling by 1e±150 must not overflow or underflow the recursion.
    let a = SMatrix::<f64, 3, 2>::new(1.0, 2.0, 3.0, 4.0, 5.0, 7.0);
    let p = greville(&a, 1e-12).unwrap().pinv;
    for s in [1e150, 1e-150] {
        let ps = greville(&(a * s), 1e-12).unwrap().pinv * s;
        assert!((ps - p).amax() < 1e-13 * p.amax(), "scale {s}");
    }
}

// ---------------------------------------------------------------------------------------------
// accumulator = batch = Greville

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn accumulator_equals_batch_15x8(v in entries(120), y in entries(15)) {
        let h = mat::<15, 8>(&v);
        prop_assume!(reference_singular_values(&h)[7] > 1e-5);
        let (b, _) = check_three_paths(&h, &SVector::from_column_slice(&y), None)?;
        prop_assert_eq!(b.rank, 8);
        prop_assert!(b.observable.iter().all(|&o| o));
    }

    #[test]
    fn accumulator_equals_batch_weighted_15x8(v in entries(120), y in entries(15), w in weights(15)) {
        let h = mat::<15, 8>(&v);
        prop_assume!(reference_singular_values(&h)[7] > 1e-5);
        let w = weights_vec::<15>(&w);
        check_three_paths(&h, &SVector::from_column_slice(&y), Some(&w))?;
    }

    #[test]
    fn accumulator_equals_batch_weighted_15x4(v in entries(60), y in entries(15), w in weights(15)) {
        let h = mat::<15, 4>(&v);
        prop_assume!(reference_singular_values(&h)[3] > 1e-5);
        let w = weights_vec::<15>(&w);
        check_three_paths(&h, &SVector::from_column_slice(&y), Some(&w))?;
    }

    #[test]
    fn accumulator_equals_batch_low_rank(
        r in 1usize..8, f in entries(15 * 8 + 8 * 8), y in entries(15), w in weights(15),
    ) {
        let h = low_rank::<15, 8>(&f, r);
        let s = reference_singular_values(&h);
        prop_assume!(s[r - 1] > 1e-5 * s[0]);
        let w = weights_vec::<15>(&w);
        let (b, _) = check_three_paths(&h, &SVector::from_column_slice(&y), Some(&w))?;
        prop_assert_eq!(b.rank, r);
        prop_assert_eq!(b.nullity(), 8 - r);
        prop_assert!(b.condition_number.is_infinite() || b.condition_number > 1e12);
        // The null space is the null space of H.
        for n in b.null_space() {
            prop_assert!((h * n).amax() < 1e-9 * s[0]);
        }
        // The minimum-norm solution has no null-space component.
        for n in b.null_space() {
            prop_assert!(n.dot(&b.x).abs() < 1e-9 * b.x.norm().max(1.0));
        }
    }

    #[test]
    fn zero_column_is_unobservable(
        v in entries(120), y in entries(15), w in weights(15), zero in 0usize..8, weighted: bool,
    ) {
        let mut h = mat::<15, 8>(&v);
        h.column_mut(zero).fill(0.0);
        let s = reference_singular_values(&h);
        prop_assume!(s[6] > 1e-5 * s[0]);
        let w = weights_vec::<15>(&w);
        let (b, _) = check_three_paths(&h, &SVector::from_column_slice(&y), weighted.then_some(&w))?;
        prop_assert_eq!(b.rank, 7);
        for i in 0..8 {
            prop_assert_eq!(b.observable[i], i != zero);
            prop_assert_eq!(b.std_dev[i].is_infinite(), i == zero);
        }
        prop_assert_eq!(b.x[zero], 0.0);
        let n = b.null_space().next().unwrap();
        prop_assert!((n[zero] - 1.0).abs() < 1e-12, "null vector {}", n);
    }

    #[test]
    fn identical_columns_are_unobservable(
        v in entries(120), y in entries(15), w in weights(15), p in 0usize..8, q in 0usize..8,
        weighted: bool,
    ) {
        prop_assume!(p != q);
        let mut h = mat::<15, 8>(&v);
        let c = h.column(p).into_owned();
        h.set_column(q, &c);
        let s = reference_singular_values(&h);
        prop_assume!(s[6] > 1e-5 * s[0]);
        let w = weights_vec::<15>(&w);
        let (b, a) = check_three_paths(&h, &SVector::from_column_slice(&y), weighted.then_some(&w))?;
        prop_assert_eq!(b.rank, 7);
        for i in 0..8 {
            prop_assert_eq!(b.observable[i], i != p && i != q);
        }
        // The null vector is ±(e_p − e_q)/√2.
        for sol in [&b, &a] {
            let n = sol.null_space().next().unwrap();
            let r = std::f64::consts::FRAC_1_SQRT_2;
            prop_assert!((n[p].abs() - r).abs() < 1e-9 && (n[p] + n[q]).abs() < 1e-9, "{}", n);
            prop_assert!((sol.null_space_share[p] - r).abs() < 1e-9);
        }
        // Minimum norm splits the common coefficient equally.
        prop_assert!((b.x[p] - b.x[q]).abs() < 1e-9 * b.x.amax().max(1.0));
    }
}

#[test]
fn accumulator_single_rows_and_prior() {
    // Rows one at a time equal a block; a prior equals pseudo-observations in the batch.
    let h = SMatrix::<f64, 6, 3>::from_fn(|i, j| ((i * 3 + j) as f64 * 0.7).sin());
    let y = SVector::<f64, 6>::from_fn(|i, _| (i as f64).cos());
    let cfg = LsqConfig::default();
    let mut acc = SqrtInfoAccumulator::<3>::new();
    for i in 0..6 {
        acc.add_row(&h.row(i).transpose(), y[i], 2.0).unwrap();
    }
    let mean = SVector::<f64, 3>::new(0.1, -0.2, 0.3);
    let sd = SVector::<f64, 3>::new(0.5, 2.0, f64::INFINITY);
    acc.add_prior(&mean, &sd).unwrap();
    let sol = acc.solve(&cfg).unwrap();

    let mut hb = SMatrix::<f64, 8, 3>::zeros();
    let mut yb = SVector::<f64, 8>::zeros();
    let mut wb = SVector::<f64, 8>::repeat(2.0);
    hb.fixed_rows_mut::<6>(0).copy_from(&h);
    yb.fixed_rows_mut::<6>(0).copy_from(&y);
    for i in 0..2 {
        hb[(6 + i, i)] = 1.0;
        yb[6 + i] = mean[i];
        wb[6 + i] = 1.0 / (sd[i] * sd[i]);
    }
    let batch = solve_batch(&hb, &yb, Some(&wb), &cfg).unwrap();
    assert_eq!(sol.rows, 8);
    assert_eq!(batch.rows, 8);
    assert!(close(sol.x.iter(), batch.x.iter(), 1e-12));
    assert!(close(sol.covariance.iter(), batch.covariance.iter(), 1e-12));
    assert!((sol.rss - batch.rss).abs() < 1e-12);
    assert!((sol.residual_rms - (batch.rss / 8.0).sqrt()).abs() < 1e-12);
}

#[test]
fn covariance_matches_normal_equations() {
    let h = SMatrix::<f64, 9, 3>::from_fn(|i, j| ((i + 2 * j) as f64 * 0.37).cos() + j as f64);
    let w = SVector::<f64, 9>::from_fn(|i, _| 1.0 + i as f64);
    let y = SVector::<f64, 9>::from_fn(|i, _| (i as f64 * 0.3).sin());
    let cfg = LsqConfig::default().with_noise_sigma(0.01);
    let sol = solve_batch(&h, &y, Some(&w), &cfg).unwrap();
    let info = h.transpose() * SMatrix::<f64, 9, 9>::from_diagonal(&w) * h;
    let cov = info.try_inverse().unwrap() * 1e-4;
    assert!(close(sol.covariance.iter(), cov.iter(), 1e-10));
    for i in 0..3 {
        assert!((sol.std_dev[i] - cov[(i, i)].sqrt()).abs() < 1e-10 * cov[(i, i)].sqrt());
    }
    let c2 = sol.covariance_with_sigma(0.02);
    assert!(close(c2.iter(), (cov * 4.0).iter(), 1e-10));
    let xn = info.try_inverse().unwrap() * h.transpose() * w.component_mul(&y);
    assert!(close(sol.x.iter(), xn.iter(), 1e-10));
    assert!(sol.a_posteriori_sigma().unwrap() > 0.0);
    assert!(sol.is_full_rank());
    assert_eq!(sol.singular_values.len(), 3);
}

// ---------------------------------------------------------------------------------------------
// the paper's design matrices

const G: f64 = 9.81;
const OMEGA: f64 = 7.292115e-5;

fn rot_x(a: f64) -> SMatrix<f64, 3, 3> {
    let (s, c) = a.sin_cos();
    SMatrix::<f64, 3, 3>::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

fn rot_z(a: f64) -> SMatrix<f64, 3, 3> {
    let (s, c) = a.sin_cos();
    SMatrix::<f64, 3, 3>::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Series 1 (eq. 7): H_ωi = [E3 | −Ω cos φ Ĉ_i(:,3)], Ĉ_i = ΔC^i Ĉ, OX = west, OZ = up.
fn series1_h() -> SMatrix<f64, 15, 4> {
    // Rows of Ĉ: sensor axes in ONHE (north, up, east).
    let c0 = SMatrix::<f64, 3, 3>::new(0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut h = SMatrix::<f64, 15, 4>::zeros();
    for i in 0..5 {
        let ci = rot_z(i as f64 * std::f64::consts::PI / 8.0) * c0;
        for r in 0..3 {
            h[(3 * i + r, r)] = 1.0;
            h[(3 * i + r, 3)] = -OMEGA * 60f64.to_radians().cos() * ci[(r, 2)];
        }
    }
    h
}

/// Series 2 (eq. 13): H_ai = [E3 | −g Ĉ_i(:,1) | g Ĉ_i(:,3) | diag(g Ĉ_i(·,2))], OX = north.
fn series2_h() -> SMatrix<f64, 15, 8> {
    let c0 = SMatrix::<f64, 3, 3>::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let mut h = SMatrix::<f64, 15, 8>::zeros();
    for i in 0..5 {
        let ci = rot_x(i as f64 * std::f64::consts::PI / 8.0) * c0;
        for r in 0..3 {
            h[(3 * i + r, r)] = 1.0;
            h[(3 * i + r, 3)] = -G * ci[(r, 0)];
            h[(3 * i + r, 4)] = G * ci[(r, 2)];
            h[(3 * i + r, 5 + r)] = G * ci[(r, 1)];
        }
    }
    h
}

#[test]
fn paper_series1_is_full_rank() {
    let h = series1_h();
    let x_true = SVector::<f64, 4>::new(1e-7, -2e-7, 5e-8, 3e-3);
    let y = h * x_true;
    let cfg = LsqConfig::default();
    let sol = solve_batch(&h, &y, None, &cfg).unwrap();
    assert_eq!(sol.rank, 4);
    assert!(sol.observable.iter().all(|&o| o));
    assert!(close(sol.x.iter(), x_true.iter(), 1e-9));
    let g = greville(&h, default_tolerance::<15, 4>()).unwrap();
    assert_eq!(g.rank, 4);
    assert!(((g.pinv * y) - x_true).amax() < 1e-12);
}

#[test]
fn paper_series2_flags_the_turn_axis() {
    // The accelerometer on the turn axis OX stays horizontal: d11 has a zero column and Δa1 is
    // collinear with Δϑ0(2) (method §6). Rank 6; Δa1, Δϑ0, d11 unobservable.
    let h = series2_h();
    let x_true = SVector::<f64, 8>::from_column_slice(&[
        2e-4 * G,
        -1e-4 * G,
        1.5e-4 * G,
        1e-4,
        -2e-4,
        1e-5,
        -1e-5,
        5e-6,
    ]);
    let y = h * x_true;
    let cfg = LsqConfig::default();
    let batch = solve_batch(&h, &y, None, &cfg).unwrap();
    assert_eq!(batch.rank, 6);
    assert_eq!(
        batch.observable,
        [false, true, true, false, true, false, true, true]
    );
    for i in [1, 2, 4, 6, 7] {
        assert!(
            (batch.x[i] - x_true[i]).abs() < 1e-9 * x_true.amax(),
            "param {i}"
        );
        assert!(batch.std_dev[i].is_finite());
    }
    for i in [0, 3, 5] {
        assert_eq!(batch.std_dev[i], f64::INFINITY);
    }
    // Only the combination Δa1 − g Δϑ0 is seen.
    let seen = batch.x[0] - G * batch.x[3];
    assert!((seen - (x_true[0] - G * x_true[3])).abs() < 1e-12);

    let mut acc = SqrtInfoAccumulator::<8>::new();
    for b in 0..5 {
        let hb: SMatrix<f64, 3, 8> = h.fixed_rows::<3>(3 * b).into_owned();
        let yb: SVector<f64, 3> = y.fixed_rows::<3>(3 * b).into_owned();
        acc.add_rows(&hb, &yb, None).unwrap();
    }
    let acc = acc.solve(&cfg).unwrap();
    assert_eq!(acc.rank, 6);
    assert_eq!(acc.observable, batch.observable);
    assert!(close(acc.x.iter(), batch.x.iter(), 1e-10));

    let g = greville(&h, default_tolerance::<15, 8>()).unwrap();
    assert_eq!(g.rank, 6);
    assert!(close((g.pinv * y).iter(), batch.x.iter(), 1e-10));
}

// ---------------------------------------------------------------------------------------------
// faer path = fixed-size path

#[cfg(feature = "faer")]
mod faer_path {
    use super::*;
    use faer::Mat;
    use sins_core::lsq::dynamic::{self, DynLsqSolution, DynSqrtInfoAccumulator};

    fn to_faer<const M: usize, const N: usize>(a: &SMatrix<f64, M, N>) -> Mat<f64> {
        Mat::from_fn(M, N, |i, j| a[(i, j)])
    }

    fn projector(s: &DynLsqSolution) -> Vec<f64> {
        let k = s.unknowns();
        let mut p = vec![0.0; k * k];
        for n in s.null_space() {
            for i in 0..k {
                for j in 0..k {
                    p[i * k + j] += n[i] * n[j];
                }
            }
        }
        p
    }

    fn mat_vec(m: &Mat<f64>) -> Vec<f64> {
        let mut v = Vec::new();
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                v.push(m[(i, j)]);
            }
        }
        v
    }

    fn agree(d: &DynLsqSolution, f: &DynLsqSolution, tol: f64) -> Result<(), TestCaseError> {
        prop_assert_eq!(d.rank, f.rank);
        prop_assert_eq!(d.rows, f.rows);
        prop_assert_eq!(&d.observable, &f.observable);
        prop_assert!(close(&d.x, &f.x, tol), "x {:?} vs {:?}", d.x, f.x);
        prop_assert!(close(&d.singular_values, &f.singular_values, tol));
        prop_assert!(close(&mat_vec(&d.covariance), &mat_vec(&f.covariance), tol));
        prop_assert!((d.rss - f.rss).abs() <= tol * f.rss.max(1.0));
        prop_assert!((d.residual_rms - f.residual_rms).abs() <= tol * f.residual_rms.max(1.0));
        prop_assert!(close(&projector(d), &projector(f), 1e-8));
        for i in 0..d.unknowns() {
            prop_assert_eq!(d.std_dev[i].is_finite(), f.std_dev[i].is_finite());
            if f.std_dev[i].is_finite() {
                prop_assert!((d.std_dev[i] - f.std_dev[i]).abs() <= tol * f.std_dev[i].max(1.0));
            }
        }
        Ok(())
    }

    fn check<const M: usize, const K: usize>(
        h: &SMatrix<f64, M, K>,
        y: &SVector<f64, M>,
        w: &SVector<f64, M>,
    ) -> Result<(), TestCaseError> {
        let cfg = LsqConfig::default();
        let fixed = DynLsqSolution::from(&solve_batch(h, y, Some(w), &cfg).unwrap());
        let hf = to_faer(h);
        let dyn_batch =
            dynamic::solve_batch(hf.as_ref(), y.as_slice(), Some(w.as_slice()), &cfg).unwrap();
        agree(&dyn_batch, &fixed, 1e-10)?;
        let mut acc = DynSqrtInfoAccumulator::new(K);
        let mut start = 0;
        while start < M {
            let n = (M - start).min(3);
            acc.add_rows(
                hf.as_ref().subrows(start, n),
                &y.as_slice()[start..start + n],
                Some(&w.as_slice()[start..start + n]),
            )
            .unwrap();
            start += n;
        }
        agree(&acc.solve(&cfg).unwrap(), &fixed, 1e-10)?;
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn faer_equals_fixed_full_rank(v in entries(120), y in entries(15), w in weights(15)) {
            let h = mat::<15, 8>(&v);
            prop_assume!(reference_singular_values(&h)[7] > 1e-4);
            check(&h, &SVector::from_column_slice(&y), &weights_vec(&w))?;
        }

        #[test]
        fn faer_equals_fixed_low_rank(
            r in 1usize..8, f in entries(15 * 8 + 8 * 8), y in entries(15), w in weights(15),
        ) {
            let h = low_rank::<15, 8>(&f, r);
            let s = reference_singular_values(&h);
            prop_assume!(s[r - 1] > 1e-4 * s[0]);
            check(&h, &SVector::from_column_slice(&y), &weights_vec(&w))?;
        }

        #[test]
        fn faer_equals_fixed_fewer_rows_than_unknowns(v in entries(40), y in entries(5), w in weights(5)) {
            let h = mat::<5, 8>(&v);
            let s = reference_singular_values(&h);
            prop_assume!(s[4] > 1e-4 * s[0]);
            let cfg = LsqConfig::default();
            let w = weights_vec::<5>(&w);
            let y = SVector::<f64, 5>::from_column_slice(&y);
            let fixed = DynLsqSolution::from(&solve_batch(&h, &y, Some(&w), &cfg).unwrap());
            prop_assert_eq!(fixed.rank, 5);
            let d = dynamic::solve_batch(to_faer(&h).as_ref(), y.as_slice(), Some(w.as_slice()), &cfg)
                .unwrap();
            agree(&d, &fixed, 1e-10)?;
        }
    }

    #[test]
    fn faer_paper_series2() {
        let h = series2_h();
        let y = h * SVector::<f64, 8>::from_fn(|i, _| (i as f64 + 1.0) * 1e-4);
        let cfg = LsqConfig::default();
        let fixed = DynLsqSolution::from(&solve_batch(&h, &y, None, &cfg).unwrap());
        let d = dynamic::solve_batch(to_faer(&h).as_ref(), y.as_slice(), None, &cfg).unwrap();
        assert_eq!(d.rank, 6);
        assert_eq!(d.observable, fixed.observable);
        assert!(close(&d.x, &fixed.x, 1e-10));
        assert_eq!(d.nullity(), 2);
        assert!(!d.is_full_rank());
    }

    #[test]
    fn faer_bad_input() {
        let cfg = LsqConfig::default();
        let h = Mat::<f64>::zeros(4, 2);
        assert_eq!(
            dynamic::solve_batch(h.as_ref(), &[0.0; 3], None, &cfg),
            Err(LsqError::DimensionMismatch {
                what: "y",
                expected: 4,
                found: 3
            })
        );
        assert_eq!(
            dynamic::solve_batch(h.as_ref(), &[0.0; 4], Some(&[1.0; 5]), &cfg),
            Err(LsqError::DimensionMismatch {
                what: "weights",
                expected: 4,
                found: 5
            })
        );
        let mut hn = Mat::<f64>::zeros(4, 2);
        hn[(2, 1)] = f64::NAN;
        assert_eq!(
            dynamic::solve_batch(hn.as_ref(), &[0.0; 4], None, &cfg),
            Err(LsqError::NonFinite { what: "h", row: 2 })
        );
        assert_eq!(
            dynamic::solve_batch(h.as_ref(), &[0.0; 4], Some(&[1.0, 1.0, -1.0, 1.0]), &cfg),
            Err(LsqError::NegativeWeight {
                row: 2,
                weight: -1.0
            })
        );
        assert_eq!(
            dynamic::solve_batch(h.as_ref(), &[0.0; 4], Some(&[0.0; 4]), &cfg),
            Err(LsqError::NoObservations)
        );
        let mut acc = DynSqrtInfoAccumulator::new(2);
        assert_eq!(acc.solve(&cfg).unwrap_err(), LsqError::NoObservations);
        assert_eq!(
            acc.add_row(&[1.0, 2.0, 3.0], 0.0, 1.0),
            Err(LsqError::DimensionMismatch {
                what: "h",
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            acc.add_rows(hn.as_ref(), &[0.0; 4], None),
            Err(LsqError::NonFinite { what: "h", row: 2 })
        );
        assert_eq!(acc.rows(), 0);
        // A zero H is rank 0: x = 0, nothing observable, no NaN.
        let sol = dynamic::solve_batch(h.as_ref(), &[1.0; 4], None, &cfg).unwrap();
        assert_eq!(sol.rank, 0);
        assert!(sol.observable.iter().all(|&o| !o));
        assert!(sol.x.iter().all(|&x| x == 0.0));
        assert!((sol.residual_rms - 1.0).abs() < 1e-15);
    }
}

// ---------------------------------------------------------------------------------------------
// bad input

#[test]
fn bad_input_is_an_error() {
    let cfg = LsqConfig::default();
    let h = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 0.0, 1.0, 1.0, 1.0);
    let y = SVector::<f64, 3>::new(1.0, 2.0, 3.0);

    let mut hn = h;
    hn[(1, 0)] = f64::NAN;
    assert_eq!(
        solve_batch(&hn, &y, None, &cfg),
        Err(LsqError::NonFinite { what: "h", row: 1 })
    );
    let mut yn = y;
    yn[2] = f64::INFINITY;
    assert_eq!(
        solve_batch(&h, &yn, None, &cfg),
        Err(LsqError::NonFinite { what: "y", row: 2 })
    );
    let wneg = SVector::<f64, 3>::new(1.0, -0.5, 1.0);
    assert_eq!(
        solve_batch(&h, &y, Some(&wneg), &cfg),
        Err(LsqError::NegativeWeight {
            row: 1,
            weight: -0.5
        })
    );
    let wnan = SVector::<f64, 3>::new(1.0, 1.0, f64::NAN);
    assert_eq!(
        solve_batch(&h, &y, Some(&wnan), &cfg),
        Err(LsqError::NonFinite {
            what: "weight",
            row: 2
        })
    );
    assert_eq!(
        solve_batch(&h, &y, Some(&SVector::zeros()), &cfg),
        Err(LsqError::NoObservations)
    );
    let bad_cfg = LsqConfig::default().with_rank_rtol(f64::NAN);
    assert!(matches!(
        solve_batch(&h, &y, None, &bad_cfg),
        Err(LsqError::InvalidConfig {
            what: "rank_rtol",
            ..
        })
    ));
    assert!(matches!(
        solve_batch(&h, &y, None, &LsqConfig::default().with_noise_sigma(0.0)),
        Err(LsqError::InvalidConfig {
            what: "noise_sigma",
            ..
        })
    ));

    let mut acc = SqrtInfoAccumulator::<2>::new();
    assert_eq!(acc.solve(&cfg), Err(LsqError::NoObservations));
    assert_eq!(
        acc.add_rows(&hn, &y, None),
        Err(LsqError::NonFinite { what: "h", row: 1 })
    );
    assert_eq!(
        acc.add_rows(&h, &y, Some(&wneg)),
        Err(LsqError::NegativeWeight {
            row: 1,
            weight: -0.5
        })
    );
    assert_eq!(
        acc.add_row(&SVector::<f64, 2>::new(1.0, f64::NAN), 1.0, 1.0),
        Err(LsqError::NonFinite { what: "h", row: 0 })
    );
    assert_eq!(
        acc.add_row(&SVector::<f64, 2>::new(1.0, 1.0), 1.0, -1.0),
        Err(LsqError::NegativeWeight {
            row: 0,
            weight: -1.0
        })
    );
    // A failed block leaves the accumulator as it was.
    assert_eq!(acc, SqrtInfoAccumulator::new());
    acc.add_row(&SVector::<f64, 2>::new(1.0, 1.0), 1.0, 0.0)
        .unwrap();
    assert_eq!(
        acc.solve(&cfg),
        Err(LsqError::NoObservations),
        "zero weight adds nothing"
    );
    assert!(matches!(
        acc.add_prior(&SVector::zeros(), &SVector::<f64, 2>::new(-1.0, 1.0)),
        Err(LsqError::InvalidStdDev { row: 0, .. })
    ));

    assert!(matches!(
        greville(&hn, 1e-10),
        Err(LsqError::NonFinite {
            what: "matrix",
            row: 1
        })
    ));
    assert!(matches!(
        greville(&h, f64::NAN),
        Err(LsqError::InvalidConfig { .. })
    ));

    // Every error prints something useful and is a std error.
    let errors: [LsqError; 4] = [
        LsqError::NonFinite { what: "h", row: 1 },
        LsqError::NegativeWeight {
            row: 1,
            weight: -0.5,
        },
        LsqError::NoObservations,
        LsqError::DimensionMismatch {
            what: "y",
            expected: 4,
            found: 3,
        },
    ];
    for e in errors {
        let boxed: Box<dyn std::error::Error> = Box::new(e);
        assert!(!boxed.to_string().is_empty());
    }
    assert_eq!(
        LsqError::NonFinite { what: "h", row: 1 }.to_string(),
        "h contains NaN or infinity in row 1"
    );
}

#[test]
fn zero_matrix_solution_has_no_nan() {
    let sol = solve_batch(
        &SMatrix::<f64, 4, 3>::zeros(),
        &SVector::<f64, 4>::repeat(2.0),
        None,
        &LsqConfig::default(),
    )
    .unwrap();
    assert_eq!(sol.rank, 0);
    assert_eq!(sol.x, SVector::<f64, 3>::zeros());
    assert!(sol.condition_number.is_infinite());
    assert!(sol.std_dev.iter().all(|s| s.is_infinite()));
    assert!((sol.residual_rms - 2.0).abs() < 1e-15);
    assert_eq!(sol.nullity(), 3);
}

/// Issue 15 (left after its Python bound): a size from outside gets a typed error before any
/// allocation, not an abort on 10⁵ × 10⁵ floats.
#[cfg(feature = "faer")]
#[test]
fn dyn_accumulator_size_is_bounded() {
    use sins_core::lsq::dynamic::{DynSqrtInfoAccumulator, MAX_DYN_UNKNOWNS};
    use sins_core::lsq::LsqError;
    for k in [0, MAX_DYN_UNKNOWNS + 1, 100_000, usize::MAX] {
        assert!(matches!(
            DynSqrtInfoAccumulator::try_new(k),
            Err(LsqError::InvalidConfig { what, .. }) if what.starts_with("unknowns")
        ));
    }
    assert_eq!(DynSqrtInfoAccumulator::try_new(3).unwrap().unknowns(), 3);
}
