//! Float functions that work with and without std (through `libm`).
#![allow(dead_code)]

#[cfg(feature = "std")]
mod imp {
    #[inline]
    pub fn sqrt(x: f64) -> f64 {
        x.sqrt()
    }
    #[inline]
    pub fn sin(x: f64) -> f64 {
        x.sin()
    }
    #[inline]
    pub fn cos(x: f64) -> f64 {
        x.cos()
    }
    #[inline]
    pub fn atan2(y: f64, x: f64) -> f64 {
        y.atan2(x)
    }
    #[inline]
    pub fn asin(x: f64) -> f64 {
        x.asin()
    }
    #[inline]
    pub fn hypot(x: f64, y: f64) -> f64 {
        x.hypot(y)
    }
    #[inline]
    pub fn exp(x: f64) -> f64 {
        x.exp()
    }
}

#[cfg(not(feature = "std"))]
mod imp {
    #[inline]
    pub fn sqrt(x: f64) -> f64 {
        libm::sqrt(x)
    }
    #[inline]
    pub fn sin(x: f64) -> f64 {
        libm::sin(x)
    }
    #[inline]
    pub fn cos(x: f64) -> f64 {
        libm::cos(x)
    }
    #[inline]
    pub fn atan2(y: f64, x: f64) -> f64 {
        libm::atan2(y, x)
    }
    #[inline]
    pub fn asin(x: f64) -> f64 {
        libm::asin(x)
    }
    #[inline]
    pub fn hypot(x: f64, y: f64) -> f64 {
        libm::hypot(x, y)
    }
    #[inline]
    pub fn exp(x: f64) -> f64 {
        libm::exp(x)
    }
}

pub use imp::*;

/// `|x|`.
#[inline]
pub fn abs(x: f64) -> f64 {
    x.abs()
}

/// `√(x² + y²)` with one square root when the squares can neither overflow nor lose the
/// result to underflow (the larger magnitude within 10^±150), [`hypot`] otherwise: the libm
/// call is several times slower, and only its range safety is needed in the rotations.
#[inline]
pub fn hypot_fast(x: f64, y: f64) -> f64 {
    let m = x.abs().max(y.abs());
    if m < 1e150 && m > 1e-150 {
        sqrt(x * x + y * y)
    } else {
        hypot(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hypot_fast_over_the_whole_range() {
        for (x, y) in [
            (3.0, 4.0),
            (1e-200, 0.0),
            (3e200, 4e200),
            (3e-200, 4e-200),
            (1e140, 1e-140),
            (0.0, 0.0),
            (-5.0, 12.0),
        ] {
            let (f, h) = (hypot_fast(x, y), hypot(x, y));
            assert!(
                (f - h).abs() <= 2.0 * f64::EPSILON * h,
                "{x} {y}: {f} vs {h}"
            );
        }
        assert!(hypot_fast(f64::NAN, 1.0).is_nan());
        assert_eq!(hypot_fast(f64::INFINITY, 1.0), f64::INFINITY);
    }
}
