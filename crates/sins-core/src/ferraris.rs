//! The Ferraris calibration (Ferraris et al. 1995): six static faces and three rotations of a
//! known angle, solved in closed form.
//!
//! A hand session without a turntable: the unit rests on each of its six faces (`x_p` = +x
//! up, `x_a` = −x up, … `z_a`), then is turned by hand about each of its axes by a known angle
//! (`x_rot`, `y_rot`, `z_rot`, typically −360°: clockwise, imucal's convention). Every section
//! is reduced to a [`SectionStats`] (sample count, mean rates, scatter, integrated increments)
//! while the samples stream past; [`ferraris`] turns the nine into an
//! [`ImuCorrection`] — `f = M_a (f_raw − b_a)`,
//! `ω = M_g (ω_raw − b_g − G f)`:
//!
//! | step | formula (Ferraris' equation numbers as imucal cites them) |
//! |---|---|
//! | face means | `U_p = [f̄(x_p) f̄(y_p) f̄(z_p)]`, `U_n = [f̄(x_a) f̄(y_a) f̄(z_a)]` (columns) |
//! | accelerometer bias | `b_a = diag(U_p + U_n) / 2` (eqs. 19–20) |
//! | accelerometer matrix | `K_a R_a = (U_p − U_n) / (2g)` (eqs. 21–23), so `M_a = 2g (U_p − U_n)⁻¹` |
//! | gyro bias | the mean rate over all six faces, each sample weighted alike |
//! | g-sensitivity | `G = (W_p − W_n) / (2g)` with `W` the faces' mean rates (eq. 9) |
//! | gyro matrix | `Θ = [∫(ω_raw − b_g − G f) dt]` over the three rotations (eqs. 13–14), `K_g R_g = Θ / α` (eqs. 12, 15), so `M_g = α Θ⁻¹` |
//!
//! This is what imucal computes (`imucal/ferraris_calibration.py`); the sections' sums make
//! it exact for uneven sample intervals too (the integrals are sums of increments, the
//! accelerometer correction inside the rotation integral is applied to the summed Δv, which
//! is linear). The units are the raw data's: with SI samples (m/s², rad/s, the angle in rad)
//! the correction is SI; with raw counts, `b` is in counts and `M` maps counts to the units
//! of `g` and of the angle per second.
//!
//! What the method does not model: the Earth's rotation (the static gyro means contain its
//! projection, ≈ 7.3e-5 rad/s; the gyro bias absorbs it — negligible for a MEMS gyro, not for
//! a navigation-grade one), and any error of the hand placement: a face that is not level, a
//! rotation not about the stated axis or not by the stated angle go straight into `M_a` and
//! `M_g`. It has no redundancy to detect them, except the accelerometer bias, which the four
//! faces where an axis is horizontal also give (see [`FerrarisResult::bias_spread_raw`]).
//!
//! # Uncertainty
//!
//! [`FerrarisResult::covariance`] is the spread the *sensor noise* of the sections gives the
//! closed form: each face mean's covariance is its samples' scatter divided by their count,
//! each rotation integral's is the faces' pooled per-sample scatter times `Σ dt²` (the rotation
//! samples' own scatter is the motion, not noise), propagated through the closed form with a
//! central-difference Jacobian. It assumes white noise (a correlated drift makes it
//! optimistic) and contains none of the placement errors above: a lower bound, not a total.
//!
//! # Examples
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::ferraris::{ferraris, FerrarisConfig, FerrarisSections, Section};
//!
//! let g = 9.81;
//! let dt = 0.01;
//! let mut sections = FerrarisSections::default();
//! // An ideal sensor with an accelerometer bias of 0.1 m/s² on x.
//! let bias = Vector3::new(0.1, 0.0, 0.0);
//! for (k, face) in Section::FACES.iter().enumerate() {
//!     let up = Vector3::ith(k / 2, if k % 2 == 0 { g } else { -g });
//!     for i in 0..100 {
//!         let wiggle = if i % 2 == 0 { 1e-3 } else { -1e-3 };
//!         let f = up + bias + Vector3::repeat(wiggle);
//!         sections[*face].push(&(Vector3::repeat(1e-5 * wiggle) * dt), &(f * dt), dt);
//!     }
//! }
//! for (k, rot) in Section::ROTATIONS.iter().enumerate() {
//!     // −360° about axis k in 2 s.
//!     let w = Vector3::ith(k, -std::f64::consts::PI);
//!     let f = Vector3::ith(k, g) + bias;
//!     for _ in 0..200 {
//!         sections[*rot].push(&(w * dt), &(f * dt), dt);
//!     }
//! }
//! let r = ferraris(&sections, &FerrarisConfig::default())?;
//! assert!((r.correction.accel.bias_m_s2 - bias).norm() < 1e-12);
//! assert!((r.correction.gyro.matrix - nalgebra::Matrix3::identity()).norm() < 1e-12);
//! assert!(r.sigma()[0] > 0.0); // the wiggle is the noise
//! # Ok::<(), sins_core::ferraris::FerrarisError>(())
//! ```

use core::fmt;
use core::ops::{Index, IndexMut};

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

use crate::correction::{AccelCorrection, GyroCorrection, ImuCorrection};
use crate::error::Num;
use crate::math::sqrt;

/// Number of estimated parameters: `b_a` (3), `M_a` (9, row-major), `b_g` (3), `M_g` (9),
/// `G` (9) — the order of [`FerrarisResult::covariance`] and [`param_vector`].
pub const N_PARAMS: usize = 33;
/// Number of closed-form inputs: six faces' mean specific force and rate (36), three
/// rotations' integrated Δθ and Δv (18).
const N_INPUTS: usize = 54;

/// imucal's gravity constant \[m/s²\] (`FerrarisCalibration.grav`).
pub const IMUCAL_GRAVITY_M_S2: f64 = 9.81;

/// The nine sections of a Ferraris session, in imucal's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Section {
    /// +x up (the x accelerometer reads +g).
    XP,
    /// −x up.
    XA,
    /// +y up.
    YP,
    /// −y up.
    YA,
    /// +z up.
    ZP,
    /// −z up.
    ZA,
    /// The rotation about x (from the `x_p` face).
    XRot,
    /// The rotation about y.
    YRot,
    /// The rotation about z.
    ZRot,
}

impl Section {
    /// All nine, in imucal's order (`FERRARIS_SECTIONS`).
    pub const ALL: [Section; 9] = [
        Section::XP,
        Section::XA,
        Section::YP,
        Section::YA,
        Section::ZP,
        Section::ZA,
        Section::XRot,
        Section::YRot,
        Section::ZRot,
    ];
    /// The six static faces: `x_p, x_a, y_p, y_a, z_p, z_a`.
    pub const FACES: [Section; 6] = [
        Section::XP,
        Section::XA,
        Section::YP,
        Section::YA,
        Section::ZP,
        Section::ZA,
    ];
    /// The three rotations: `x_rot, y_rot, z_rot`.
    pub const ROTATIONS: [Section; 3] = [Section::XRot, Section::YRot, Section::ZRot];

    /// imucal's label (`x_p`, …, `z_rot`).
    pub fn label(self) -> &'static str {
        match self {
            Section::XP => "x_p",
            Section::XA => "x_a",
            Section::YP => "y_p",
            Section::YA => "y_a",
            Section::ZP => "z_p",
            Section::ZA => "z_a",
            Section::XRot => "x_rot",
            Section::YRot => "y_rot",
            Section::ZRot => "z_rot",
        }
    }

    /// The section with imucal's label, if it is one.
    pub fn from_label(label: &str) -> Option<Section> {
        Section::ALL.into_iter().find(|s| s.label() == label)
    }

    /// Whether it is a static face.
    pub fn is_face(self) -> bool {
        (self as usize) < 6
    }

    /// The sensor axis (0 = x, 1 = y, 2 = z) the section is about.
    pub fn axis(self) -> usize {
        match self {
            Section::XP | Section::XA | Section::XRot => 0,
            Section::YP | Section::YA | Section::YRot => 1,
            Section::ZP | Section::ZA | Section::ZRot => 2,
        }
    }
}

impl fmt::Display for Section {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// One section's samples, reduced as they stream past: count, the mean and scatter of the
/// per-sample specific force and rate (Welford's update), and the summed increments.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionStats {
    samples: u64,
    /// Mean of `[Δv/dt; Δθ/dt]` (raw units).
    mean: Vector6<f64>,
    /// Sum of the outer products of the deviations from the mean (Welford's M2).
    m2: Matrix6<f64>,
    sum_dtheta: Vector3<f64>,
    sum_dv: Vector3<f64>,
    sum_dt_s: f64,
    sum_dt2_s2: f64,
    non_finite: bool,
}

impl SectionStats {
    /// An empty section.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one sample: raw increments `Δθ`, `Δv` over `dt_s` (raw units × s). A sample with a
    /// non-finite value or `dt_s ≤ 0` marks the section bad ([`FerrarisError::BadSample`]).
    pub fn push(&mut self, dtheta_raw: &Vector3<f64>, dv_raw: &Vector3<f64>, dt_s: f64) {
        let ok = dt_s.is_finite()
            && dt_s > 0.0
            && dtheta_raw
                .iter()
                .chain(dv_raw.iter())
                .all(|x| x.is_finite());
        if !ok {
            self.non_finite = true;
            return;
        }
        let x = Vector6::new(
            dv_raw.x / dt_s,
            dv_raw.y / dt_s,
            dv_raw.z / dt_s,
            dtheta_raw.x / dt_s,
            dtheta_raw.y / dt_s,
            dtheta_raw.z / dt_s,
        );
        self.samples += 1;
        let d = x - self.mean;
        self.mean += d / self.samples as f64;
        self.m2 += d * (x - self.mean).transpose();
        self.sum_dtheta += dtheta_raw;
        self.sum_dv += dv_raw;
        self.sum_dt_s += dt_s;
        self.sum_dt2_s2 += dt_s * dt_s;
    }

    /// Samples pushed.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Mean specific force (raw units).
    pub fn mean_accel(&self) -> Vector3<f64> {
        self.mean.fixed_rows::<3>(0).into_owned()
    }

    /// Mean rate (raw units).
    pub fn mean_gyro(&self) -> Vector3<f64> {
        self.mean.fixed_rows::<3>(3).into_owned()
    }

    /// The summed Δθ (raw units × s).
    pub fn sum_dtheta(&self) -> Vector3<f64> {
        self.sum_dtheta
    }

    /// The summed Δv (raw units × s).
    pub fn sum_dv(&self) -> Vector3<f64> {
        self.sum_dv
    }

    /// The section's duration, Σ dt \[s\].
    pub fn duration_s(&self) -> f64 {
        self.sum_dt_s
    }

    /// The per-sample covariance of `[f; ω]` (raw units², sample covariance, n − 1).
    pub fn sample_covariance(&self) -> Matrix6<f64> {
        if self.samples < 2 {
            return Matrix6::zeros();
        }
        self.m2 / (self.samples - 1) as f64
    }
}

/// The nine sections of a session, indexable by [`Section`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FerrarisSections {
    /// In the order of [`Section::ALL`].
    pub sections: [SectionStats; 9],
}

impl Index<Section> for FerrarisSections {
    type Output = SectionStats;
    fn index(&self, s: Section) -> &SectionStats {
        &self.sections[s as usize]
    }
}

impl IndexMut<Section> for FerrarisSections {
    fn index_mut(&mut self, s: Section) -> &mut SectionStats {
        &mut self.sections[s as usize]
    }
}

/// Settings of [`ferraris`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct FerrarisConfig {
    /// The gravity the faces see \[m/s² or the accelerometer's output unit\] (imucal: 9.81;
    /// negative if the sensor's +axis reads −g when it points up).
    pub gravity_m_s2: f64,
    /// The stated angle of each rotation \[rad, or the gyro's output unit × s\] (imucal:
    /// −360°, clockwise seen from the +axis).
    pub rotation_angle_rad: f64,
    /// The largest relative difference accepted between each rotation's integrated angle (its
    /// raw integral's norm) and |`rotation_angle_rad`|: a wrong sample rate (half the rate
    /// gives half the angle) or a section cut in the middle of the turn. `None`: no check
    /// (raw counts, whose integral is in counts × s).
    pub max_angle_error: Option<f64>,
}

impl Default for FerrarisConfig {
    fn default() -> Self {
        FerrarisConfig {
            gravity_m_s2: IMUCAL_GRAVITY_M_S2,
            rotation_angle_rad: -2.0 * core::f64::consts::PI,
            max_angle_error: Some(0.25),
        }
    }
}

/// What makes a Ferraris session unusable.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FerrarisError {
    /// A setting that cannot be used.
    BadConfig {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A section has fewer samples than the method needs (two: a mean and a scatter).
    TooFewSamples {
        /// Which section.
        section: Section,
        /// Samples it has.
        samples: u64,
    },
    /// A sample of the section was NaN, infinite or had `dt ≤ 0`.
    BadSample {
        /// Which section.
        section: Section,
    },
    /// The difference of a face pair (`+axis up` minus `−axis up`) does not point mostly along
    /// that axis with the sign of gravity: the faces are mislabelled, swapped or not faces.
    FaceAxis {
        /// The `_p` face of the pair.
        section: Section,
        /// The component along the axis over the difference's norm (1 for a perfect pair;
        /// accepted above 0.5).
        alignment: f64,
    },
    /// The six faces do not span three directions: the accelerometer matrix is singular.
    SingularFaces {
        /// `|det(U_p − U_n)|` over the product of its columns' norms (1 for orthogonal
        /// faces).
        conditioning: f64,
    },
    /// A rotation's integral does not point mostly along its axis: the turn was about another
    /// axis, or the section does not hold it.
    RotationAxis {
        /// Which rotation.
        section: Section,
        /// The component along the axis over the integral's norm (accepted above 0.5).
        alignment: f64,
    },
    /// A rotation's integrated angle is far from the stated one: a wrong sample rate, the
    /// wrong angle stated, or a section that cuts the turn.
    RotationAngle {
        /// Which rotation.
        section: Section,
        /// Its integral's norm (bias and g-sensitivity removed) \[rad\].
        integrated_rad: f64,
        /// The stated angle \[rad\].
        expected_rad: f64,
    },
    /// The three rotations do not span three directions: the gyro matrix is singular.
    SingularRotations {
        /// `|det Θ|` over the product of its columns' norms.
        conditioning: f64,
    },
}

impl fmt::Display for FerrarisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FerrarisError::BadConfig { what, value } => {
                write!(f, "Ferraris: invalid {what} = {}", Num(value))
            }
            FerrarisError::TooFewSamples { section, samples } => write!(
                f,
                "Ferraris: section {section} has {samples} samples, needs at least 2"
            ),
            FerrarisError::BadSample { section } => write!(
                f,
                "Ferraris: section {section} holds a sample with NaN, infinity or dt <= 0"
            ),
            FerrarisError::FaceAxis { section, alignment } => write!(
                f,
                "Ferraris: faces {section} and its opposite differ mostly off axis {} \
                 (alignment {:.3}, need > 0.5, sign of gravity): mislabelled or swapped faces",
                ["x", "y", "z"][section.axis()],
                Num(alignment)
            ),
            FerrarisError::SingularFaces { conditioning } => write!(
                f,
                "Ferraris: the six faces do not span three directions (conditioning {:.3e}): \
                 the accelerometer matrix is singular",
                conditioning
            ),
            FerrarisError::RotationAxis { section, alignment } => write!(
                f,
                "Ferraris: rotation {section} turned mostly about another axis than {} \
                 (alignment {:.3}, need > 0.5)",
                ["x", "y", "z"][section.axis()],
                Num(alignment)
            ),
            FerrarisError::RotationAngle {
                section,
                integrated_rad,
                expected_rad,
            } => write!(
                f,
                "Ferraris: rotation {section} integrates to {:.1} deg, stated {:.1} deg: a wrong \
                 sample rate, a wrong stated angle, or a section that cuts the turn",
                Num(integrated_rad.to_degrees()),
                Num(expected_rad.to_degrees())
            ),
            FerrarisError::SingularRotations { conditioning } => write!(
                f,
                "Ferraris: the three rotations do not span three directions (conditioning \
                 {:.3e}): the gyro matrix is singular",
                conditioning
            ),
        }
    }
}

impl core::error::Error for FerrarisError {}

/// The result of [`ferraris`].
#[derive(Debug, Clone, PartialEq)]
pub struct FerrarisResult {
    /// The correction (units: see the [module](self)).
    pub correction: ImuCorrection,
    /// Covariance of [`param_vector`]`(&correction)` from the sections' sensor noise alone
    /// (see the [module](self)).
    pub covariance: SMatrix<f64, N_PARAMS, N_PARAMS>,
    /// Each rotation's integral (bias and g-sensitivity removed, before `M_g`), its norm
    /// signed by its component along the axis \[rad\] — the angle the raw gyros saw.
    pub integrated_angles_rad: [f64; 3],
    /// A rotation measured the other way than stated (the sign of its integral along its
    /// axis differs from the stated angle's): imucal accepts it and returns a gyro matrix
    /// with a negative diagonal entry.
    pub reversed_rotations: [bool; 3],
    /// `det M_g < 0`: the corrected gyro frame is a mirror image of the raw one (an odd number
    /// of reversed rotations, or a left-handed gyro triad) — accepted, but worth a warning.
    pub gyro_mirrored: bool,
    /// The spread of the accelerometer bias the faces give: for each axis i, the largest
    /// difference between `b_a[i]` (from the two faces where i is vertical) and the value
    /// the other two face pairs give (`(U_p + U_n)[i, j] / 2`, j ≠ i, axis i horizontal).
    /// Zero for a linear sensor placed exactly; the method uses only the first.
    pub bias_spread_raw: Vector3<f64>,
}

impl FerrarisResult {
    /// The σ of every parameter (the square root of the covariance's diagonal), in the order
    /// of [`param_vector`].
    pub fn sigma(&self) -> SVector<f64, N_PARAMS> {
        self.covariance.diagonal().map(|v| sqrt(v.max(0.0)))
    }
}

/// The parameters of a correction as one vector: `b_a`, `M_a` row-major, `b_g`, `M_g`
/// row-major, `G` row-major (the order of [`FerrarisResult::covariance`]).
pub fn param_vector(c: &ImuCorrection) -> SVector<f64, N_PARAMS> {
    let mut p = SVector::<f64, N_PARAMS>::zeros();
    let mut k = 0;
    let mut put = |x: f64| {
        p[k] = x;
        k += 1;
    };
    c.accel.bias_m_s2.iter().for_each(|&x| put(x));
    row_major(&c.accel.matrix).for_each(&mut put);
    c.gyro.bias_rad_s.iter().for_each(|&x| put(x));
    row_major(&c.gyro.matrix).for_each(&mut put);
    row_major(&c.gyro.g_sensitivity_rad_s_per_m_s2).for_each(&mut put);
    p
}

fn row_major(m: &Matrix3<f64>) -> impl Iterator<Item = f64> + '_ {
    (0..3).flat_map(move |i| (0..3).map(move |j| m[(i, j)]))
}

/// The closed form's inputs: the faces' mean specific force and rate, the rotations' summed
/// increments and durations, the faces' sample counts (the gyro bias weights samples alike).
#[derive(Debug, Clone, Copy)]
struct Inputs {
    /// `[f̄(face 0); ω̄(face 0); …; ∫Δθ(rot 0); ∫Δv(rot 0); …]`.
    x: SVector<f64, N_INPUTS>,
    face_samples: [f64; 6],
    rot_duration_s: [f64; 3],
}

impl Inputs {
    fn of(s: &FerrarisSections) -> Self {
        let mut x = SVector::<f64, N_INPUTS>::zeros();
        let mut face_samples = [0.0; 6];
        for (k, face) in Section::FACES.iter().enumerate() {
            let st = &s[*face];
            x.fixed_rows_mut::<3>(6 * k).copy_from(&st.mean_accel());
            x.fixed_rows_mut::<3>(6 * k + 3).copy_from(&st.mean_gyro());
            face_samples[k] = st.samples as f64;
        }
        let mut rot_duration_s = [0.0; 3];
        for (k, rot) in Section::ROTATIONS.iter().enumerate() {
            let st = &s[*rot];
            x.fixed_rows_mut::<3>(36 + 6 * k).copy_from(&st.sum_dtheta);
            x.fixed_rows_mut::<3>(36 + 6 * k + 3).copy_from(&st.sum_dv);
            rot_duration_s[k] = st.sum_dt_s;
        }
        Inputs {
            x,
            face_samples,
            rot_duration_s,
        }
    }

    fn face_accel(&self, k: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(6 * k).into_owned()
    }
    fn face_gyro(&self, k: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(6 * k + 3).into_owned()
    }
    fn rot_dtheta(&self, k: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(36 + 6 * k).into_owned()
    }
    fn rot_dv(&self, k: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(36 + 6 * k + 3).into_owned()
    }
}

/// The closed form and its by-products.
struct Solved {
    correction: ImuCorrection,
    theta: Matrix3<f64>,
    u_s: Matrix3<f64>,
}

/// `|det m|` over the product of its columns' norms: 1 for orthogonal columns, 0 singular.
fn conditioning(m: &Matrix3<f64>) -> f64 {
    let norms: f64 = m.column_iter().map(|c| c.norm()).product();
    if norms > 0.0 {
        m.determinant().abs() / norms
    } else {
        0.0
    }
}

/// Below it a 3×3 matrix of face differences or rotation integrals counts as singular.
const MIN_CONDITIONING: f64 = 1e-6;

fn solve(inp: &Inputs, cfg: &FerrarisConfig) -> Result<Solved, FerrarisError> {
    let g = cfg.gravity_m_s2;
    // Columns: the faces x, y, z up (U_p) and down (U_n).
    let u_p = Matrix3::from_columns(&[inp.face_accel(0), inp.face_accel(2), inp.face_accel(4)]);
    let u_n = Matrix3::from_columns(&[inp.face_accel(1), inp.face_accel(3), inp.face_accel(5)]);
    // Eqs. 19–20: the bias of axis i from the two faces where i is vertical.
    let u_s = u_p + u_n;
    let b_a = u_s.diagonal() / 2.0;
    // Eqs. 21–23: K_a R_a = U_d / 2g (the bias cancels in the difference).
    let u_d = u_p - u_n;
    for i in 0..3 {
        let col = u_d.column(i);
        let alignment = col[i] * g.signum() / col.norm();
        if !(alignment > 0.5) {
            return Err(FerrarisError::FaceAxis {
                section: Section::FACES[2 * i],
                alignment,
            });
        }
    }
    let c = conditioning(&u_d);
    let inv_ud = match u_d.try_inverse() {
        Some(m) if c >= MIN_CONDITIONING => m,
        _ => return Err(FerrarisError::SingularFaces { conditioning: c }),
    };
    let m_a = inv_ud * (2.0 * g);
    // The gyro bias: every face sample weighted alike (imucal stacks the six faces).
    let n_faces: f64 = inp.face_samples.iter().sum();
    let b_g = (0..6).fold(Vector3::zeros(), |acc, k| {
        acc + inp.face_gyro(k) * inp.face_samples[k]
    }) / n_faces;
    // Eq. 9: the rate change between opposite faces over the change of the corrected force.
    let w_p = Matrix3::from_columns(&[inp.face_gyro(0), inp.face_gyro(2), inp.face_gyro(4)]);
    let w_n = Matrix3::from_columns(&[inp.face_gyro(1), inp.face_gyro(3), inp.face_gyro(5)]);
    let gs = (w_p - w_n) / (2.0 * g);
    // Eqs. 13–14: ∫(ω_raw − b_g − G f) dt with f = M_a (f_raw − b_a); linear, so on the sums.
    let mut theta = Matrix3::zeros();
    for k in 0..3 {
        let t = inp.rot_duration_s[k];
        let f_int = m_a * (inp.rot_dv(k) - b_a * t);
        theta.set_column(k, &(inp.rot_dtheta(k) - b_g * t - gs * f_int));
    }
    let c = conditioning(&theta);
    let inv_theta = match theta.try_inverse() {
        Some(m) if c >= MIN_CONDITIONING => m,
        _ => return Err(FerrarisError::SingularRotations { conditioning: c }),
    };
    // Eqs. 12, 15: K_g R_g = Θ / α.
    let m_g = inv_theta * cfg.rotation_angle_rad;
    Ok(Solved {
        correction: ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: b_a,
                matrix: m_a,
            },
            gyro: GyroCorrection {
                bias_rad_s: b_g,
                matrix: m_g,
                g_sensitivity_rad_s_per_m_s2: gs,
            },
        },
        theta,
        u_s,
    })
}

/// The covariance of the closed form's inputs from the sections' scatter (see the
/// [module](self)).
fn input_covariance(s: &FerrarisSections) -> SMatrix<f64, N_INPUTS, N_INPUTS> {
    let mut c = SMatrix::<f64, N_INPUTS, N_INPUTS>::zeros();
    let mut pooled = Matrix6::zeros();
    let mut dof = 0.0;
    for (k, face) in Section::FACES.iter().enumerate() {
        let st = &s[*face];
        let n = st.samples as f64;
        // The mean's covariance: the samples' over their count.
        c.fixed_view_mut::<6, 6>(6 * k, 6 * k)
            .copy_from(&(st.sample_covariance() / n));
        pooled += st.m2;
        dof += n - 1.0;
    }
    let pooled = pooled / dof;
    for (k, rot) in Section::ROTATIONS.iter().enumerate() {
        // Σ x_i dt_i of white samples of covariance C: C Σ dt_i².
        let st = &s[*rot];
        let b = 36 + 6 * k;
        let mut blk = Matrix6::zeros();
        // Order in the inputs: Δθ first, Δv second; in `pooled`: f first, ω second.
        blk.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&pooled.fixed_view::<3, 3>(3, 3));
        blk.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&pooled.fixed_view::<3, 3>(0, 0));
        blk.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&pooled.fixed_view::<3, 3>(3, 0));
        blk.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&pooled.fixed_view::<3, 3>(0, 3));
        c.fixed_view_mut::<6, 6>(b, b)
            .copy_from(&(blk * st.sum_dt2_s2));
    }
    c
}

/// The Ferraris calibration of a session's nine sections (see the [module](self)).
///
/// # Errors
///
/// A bad setting, a section with fewer than two samples or a bad sample, faces that are
/// mislabelled or do not span three directions, a rotation about the wrong axis, by an angle
/// far from the stated one, or rotations that do not span three directions
/// ([`FerrarisError`]).
pub fn ferraris(
    sections: &FerrarisSections,
    cfg: &FerrarisConfig,
) -> Result<FerrarisResult, FerrarisError> {
    let bad = |what, value: f64| Err(FerrarisError::BadConfig { what, value });
    if !(cfg.gravity_m_s2.is_finite() && cfg.gravity_m_s2 != 0.0) {
        return bad("gravity_m_s2", cfg.gravity_m_s2);
    }
    if !(cfg.rotation_angle_rad.is_finite() && cfg.rotation_angle_rad != 0.0) {
        return bad("rotation_angle_rad", cfg.rotation_angle_rad);
    }
    if let Some(tol) = cfg.max_angle_error {
        if !(tol.is_finite() && tol > 0.0) {
            return bad("max_angle_error", tol);
        }
    }
    for s in Section::ALL {
        let st = &sections[s];
        if st.non_finite {
            return Err(FerrarisError::BadSample { section: s });
        }
        if st.samples < 2 {
            return Err(FerrarisError::TooFewSamples {
                section: s,
                samples: st.samples,
            });
        }
    }
    let inp = Inputs::of(sections);
    let sol = solve(&inp, cfg)?;
    let alpha = cfg.rotation_angle_rad;
    let mut integrated_angles_rad = [0.0; 3];
    let mut reversed_rotations = [false; 3];
    for (k, rot) in Section::ROTATIONS.iter().enumerate() {
        let col = sol.theta.column(k);
        let norm = col.norm();
        let alignment = col[k].abs() / norm;
        if !(alignment > 0.5) {
            return Err(FerrarisError::RotationAxis {
                section: *rot,
                alignment,
            });
        }
        integrated_angles_rad[k] = norm * col[k].signum();
        reversed_rotations[k] = col[k].signum() != alpha.signum();
        if let Some(tol) = cfg.max_angle_error {
            if ((norm - alpha.abs()) / alpha.abs()).abs() > tol {
                return Err(FerrarisError::RotationAngle {
                    section: *rot,
                    integrated_rad: integrated_angles_rad[k],
                    expected_rad: alpha,
                });
            }
        }
    }
    let mut bias_spread_raw = Vector3::zeros();
    for i in 0..3 {
        for j in (0..3).filter(|&j| j != i) {
            let d = (sol.u_s[(i, j)] / 2.0 - sol.correction.accel.bias_m_s2[i]).abs();
            bias_spread_raw[i] = f64::max(bias_spread_raw[i], d);
        }
    }
    let covariance = propagate(&inp, cfg, &input_covariance(sections))?;
    Ok(FerrarisResult {
        gyro_mirrored: sol.correction.gyro.matrix.determinant() < 0.0,
        correction: sol.correction,
        covariance,
        integrated_angles_rad,
        reversed_rotations,
        bias_spread_raw,
    })
}

/// `J C Jᵀ` with `J` the closed form's Jacobian by central differences (the closed form is
/// smooth away from the singular cases refused before).
fn propagate(
    inp: &Inputs,
    cfg: &FerrarisConfig,
    c_in: &SMatrix<f64, N_INPUTS, N_INPUTS>,
) -> Result<SMatrix<f64, N_PARAMS, N_PARAMS>, FerrarisError> {
    let mut jac = SMatrix::<f64, N_PARAMS, N_INPUTS>::zeros();
    // Steps relative to each input group's size: a face mean's scale is its norm, a
    // rotation integral's too.
    for j in 0..N_INPUTS {
        let group = j / 3;
        let scale = inp.x.fixed_rows::<3>(3 * group).norm().max(1e-300);
        let h = 1e-6 * scale;
        let mut plus = *inp;
        plus.x[j] += h;
        let mut minus = *inp;
        minus.x[j] -= h;
        let p = param_vector(&solve(&plus, cfg)?.correction);
        let m = param_vector(&solve(&minus, cfg)?.correction);
        jac.set_column(j, &((p - m) / (2.0 * h)));
    }
    Ok(jac * c_in * jac.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    /// A session of a sensor whose raw outputs are `raw = T(truth)`, with `T` the inverse of
    /// `truth_cal`, alternating noise of amplitude `noise` on every face sample.
    fn session(truth: &ImuCorrection, noise: f64, angle_rad: f64) -> FerrarisSections {
        let g = IMUCAL_GRAVITY_M_S2;
        let dt = 0.01;
        let a_inv = truth.accel.matrix.try_inverse().unwrap();
        let g_inv = truth.gyro.matrix.try_inverse().unwrap();
        // raw from true: f_raw = M_a⁻¹ f + b_a, ω_raw = M_g⁻¹ ω + b_g + G f.
        let raw = |f: Vector3<f64>, w: Vector3<f64>| {
            (
                a_inv * f + truth.accel.bias_m_s2,
                g_inv * w + truth.gyro.bias_rad_s + truth.gyro.g_sensitivity_rad_s_per_m_s2 * f,
            )
        };
        let mut s = FerrarisSections::default();
        for (k, face) in Section::FACES.iter().enumerate() {
            let up = Vector3::ith(k / 2, if k % 2 == 0 { g } else { -g });
            for i in 0..400 {
                let e = if i % 2 == 0 { noise } else { -noise };
                let (f, w) = raw(up, Vector3::zeros());
                let f = f + Vector3::new(e, -e, e);
                let w = w + Vector3::new(-e, e, e) * 1e-3;
                s[*face].push(&(w * dt), &(f * dt), dt);
            }
        }
        for (k, rot) in Section::ROTATIONS.iter().enumerate() {
            // An uneven turn: the rate rises and falls, the samples' intervals vary.
            let n = 300;
            let weights: f64 = (0..n)
                .map(|i| (PI * (i as f64 + 0.5) / n as f64).sin())
                .sum();
            for i in 0..n {
                let dt_i = dt * (1.0 + 0.3 * ((i % 3) as f64 - 1.0));
                let share = (PI * (i as f64 + 0.5) / n as f64).sin() / weights;
                // Rate such that ω·dt_i is this sample's share of the angle.
                let w = Vector3::ith(k, angle_rad * share / dt_i);
                let (f, w) = raw(Vector3::ith(k, g), w);
                s[*rot].push(&(w * dt_i), &(f * dt_i), dt_i);
            }
        }
        s
    }

    fn truth() -> ImuCorrection {
        ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: Vector3::new(0.3, -1.2, 0.8),
                // Upper-triangular: a Ferraris-type truth (R_a with rows of unit norm is
                // not assumed — the closed form returns the full matrix).
                matrix: Matrix3::new(1.05, 0.02, -0.01, 0.0, 0.93, 0.03, 0.0, 0.0, 1.08),
            },
            gyro: GyroCorrection {
                bias_rad_s: Vector3::new(0.02, -0.05, 0.08),
                matrix: Matrix3::new(0.95, 0.01, 0.04, -0.02, 1.1, 0.0, 0.03, -0.01, 0.97),
                g_sensitivity_rad_s_per_m_s2: Matrix3::new(
                    1e-4, -2e-4, 0.0, 3e-4, 0.0, 1e-4, 0.0, -1e-4, 2e-4,
                ),
            },
        }
    }

    #[test]
    fn recovers_a_known_correction_without_noise() {
        let t = truth();
        let r = ferraris(&session(&t, 0.0, -2.0 * PI), &FerrarisConfig::default()).unwrap();
        let c = r.correction;
        assert!((c.accel.bias_m_s2 - t.accel.bias_m_s2).norm() < 1e-12);
        assert!((c.accel.matrix - t.accel.matrix).norm() < 1e-12);
        assert!((c.gyro.bias_rad_s - t.gyro.bias_rad_s).norm() < 1e-12);
        assert!(
            (c.gyro.g_sensitivity_rad_s_per_m_s2 - t.gyro.g_sensitivity_rad_s_per_m_s2).norm()
                < 1e-12
        );
        assert!((c.gyro.matrix - t.gyro.matrix).norm() < 1e-10);
        assert!(!r.gyro_mirrored && r.reversed_rotations == [false; 3]);
        assert!(r.bias_spread_raw.norm() < 1e-12);
        assert!(r.sigma().norm() < 1e-12, "no noise, no σ");
    }

    #[test]
    fn sigma_follows_the_noise() {
        let t = truth();
        let cfg = FerrarisConfig::default();
        let s1 = ferraris(&session(&t, 0.01, -2.0 * PI), &cfg)
            .unwrap()
            .sigma();
        let s2 = ferraris(&session(&t, 0.02, -2.0 * PI), &cfg)
            .unwrap()
            .sigma();
        // σ of the accelerometer bias: the noise over √(2·400) (two faces, the mean of two).
        let expected = 0.01 / (2.0f64 * 400.0).sqrt();
        assert!(
            (s1[0] - expected).abs() < 0.01 * expected,
            "{} vs {expected}",
            s1[0]
        );
        for k in 0..N_PARAMS {
            if s1[k] > 1e-14 {
                assert!(
                    (s2[k] / s1[k] - 2.0).abs() < 1e-4,
                    "param {k}: {} {}",
                    s1[k],
                    s2[k]
                );
            }
        }
    }

    #[test]
    fn reversed_rotations_mirror_the_gyro_frame() {
        let t = truth();
        // Turned +360° while −360° is stated: the gyro matrix comes out negated (imucal's
        // snapshot has such a session).
        let r = ferraris(&session(&t, 0.0, 2.0 * PI), &FerrarisConfig::default()).unwrap();
        assert_eq!(r.reversed_rotations, [true; 3]);
        assert!(r.gyro_mirrored);
        assert!((r.correction.gyro.matrix + t.gyro.matrix).norm() < 1e-10);
        assert!((r.integrated_angles_rad[0] - 2.0 * PI / 0.95).abs() < 0.2);
    }

    #[test]
    fn bad_sessions_are_typed_errors() {
        let t = truth();
        let cfg = FerrarisConfig::default();
        // Half the angle (imucal issue 25: the wrong sample rate).
        let e = ferraris(&session(&t, 0.0, -PI), &cfg).unwrap_err();
        assert!(
            matches!(
                e,
                FerrarisError::RotationAngle {
                    section: Section::XRot,
                    ..
                }
            ),
            "{e}"
        );
        // Swapped faces.
        let mut s = session(&t, 0.0, -2.0 * PI);
        s.sections.swap(Section::XP as usize, Section::XA as usize);
        let e = ferraris(&s, &cfg).unwrap_err();
        assert!(
            matches!(
                e,
                FerrarisError::FaceAxis {
                    section: Section::XP,
                    ..
                }
            ),
            "{e}"
        );
        // A rotation about the wrong axis.
        let mut s = session(&t, 0.0, -2.0 * PI);
        s.sections
            .swap(Section::XRot as usize, Section::YRot as usize);
        let e = ferraris(&s, &cfg).unwrap_err();
        assert!(matches!(e, FerrarisError::RotationAxis { .. }), "{e}");
        // Faces x and y differing along the same diagonal: each looks like its axis (0.71),
        // together they span two directions.
        let mut s = session(&t, 0.0, -2.0 * PI);
        let d = Vector3::new(7.0, 7.0, 0.0);
        for (face, f) in [
            (Section::XP, d),
            (Section::XA, -d),
            (Section::YP, d),
            (Section::YA, -d),
        ] {
            let mut st = SectionStats::new();
            for _ in 0..10 {
                st.push(&Vector3::zeros(), &(f * 0.01), 0.01);
            }
            s[face] = st;
        }
        let e = ferraris(&s, &cfg).unwrap_err();
        assert!(matches!(e, FerrarisError::SingularFaces { .. }), "{e}");
        // An empty section, a NaN sample.
        let mut s = session(&t, 0.0, -2.0 * PI);
        s[Section::ZRot] = SectionStats::new();
        let e = ferraris(&s, &cfg).unwrap_err();
        assert_eq!(
            e,
            FerrarisError::TooFewSamples {
                section: Section::ZRot,
                samples: 0
            }
        );
        let mut s = session(&t, 0.0, -2.0 * PI);
        s[Section::YA].push(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros(), 0.01);
        assert_eq!(
            ferraris(&s, &cfg).unwrap_err(),
            FerrarisError::BadSample {
                section: Section::YA
            }
        );
        let mut bad = cfg;
        bad.gravity_m_s2 = 0.0;
        assert!(matches!(
            ferraris(&session(&t, 0.0, -2.0 * PI), &bad).unwrap_err(),
            FerrarisError::BadConfig {
                what: "gravity_m_s2",
                ..
            }
        ));
    }

    proptest::proptest! {
        /// Any correction of a consumer unit (scale errors to 10 %, misalignments to 5°,
        /// biases to 1.5 m/s² and 5 deg/s) is recovered from a noise-free session.
        #[test]
        fn recovers_any_correction(
            a in proptest::array::uniform9(-0.1f64..0.1),
            g in proptest::array::uniform9(-0.1f64..0.1),
            gs in proptest::array::uniform9(-1e-3f64..1e-3),
            ba in proptest::array::uniform3(-1.5f64..1.5),
            bg in proptest::array::uniform3(-0.09f64..0.09),
        ) {
            let t = ImuCorrection {
                accel: AccelCorrection {
                    bias_m_s2: Vector3::from(ba),
                    matrix: Matrix3::identity() + Matrix3::from_row_slice(&a),
                },
                gyro: GyroCorrection {
                    bias_rad_s: Vector3::from(bg),
                    matrix: Matrix3::identity() + Matrix3::from_row_slice(&g),
                    g_sensitivity_rad_s_per_m_s2: Matrix3::from_row_slice(&gs),
                },
            };
            let r = ferraris(&session(&t, 0.0, -2.0 * PI), &FerrarisConfig::default()).unwrap();
            let c = r.correction;
            proptest::prop_assert!((c.accel.bias_m_s2 - t.accel.bias_m_s2).norm() < 1e-10);
            proptest::prop_assert!((c.accel.matrix - t.accel.matrix).norm() < 1e-10);
            proptest::prop_assert!((c.gyro.bias_rad_s - t.gyro.bias_rad_s).norm() < 1e-10);
            proptest::prop_assert!((c.gyro.matrix - t.gyro.matrix).norm() < 1e-9);
            proptest::prop_assert!(
                (c.gyro.g_sensitivity_rad_s_per_m_s2 - t.gyro.g_sensitivity_rad_s_per_m_s2)
                    .norm()
                    < 1e-10
            );
        }
    }

    #[test]
    fn labels_round_trip() {
        for s in Section::ALL {
            assert_eq!(Section::from_label(s.label()), Some(s));
        }
        assert_eq!(Section::from_label("x_plus"), None);
    }
}
