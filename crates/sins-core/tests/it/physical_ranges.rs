//! Values far outside any physical range are refused where they enter, naming the field,
//! instead of giving a silently wrong number (issue 29 item 9): a 1e12 s dwell made the bound
//! 350× too small, a zero-velocity σ of 1e-320 overflowed the Kalman gain, a NaN latitude
//! limit let every site pass.

use nalgebra::Vector3;
use sins_core::align::{AlignConfig, AlignError, Aligner};
use sins_core::filters::PositionReading;
use sins_core::frame::Site;
use sins_core::procedure::{
    cramer_rao_bound, Design, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
};
use sins_core::Error;

#[test]
fn align_config_values_outside_physical_ranges_are_refused() {
    let site = Site::new(0.8, 0.0).unwrap();
    type Edit = fn(&mut AlignConfig);
    let cases: [(&str, Edit); 5] = [
        ("zero_velocity_sigma_m_s", |c| {
            c.zero_velocity_sigma_m_s = 1e-320
        }),
        ("zero_velocity_sigma_m_s", |c| {
            c.zero_velocity_sigma_m_s = 1e9
        }),
        ("update_interval_s", |c| c.update_interval_s = 1e308),
        ("initial_heading_sigma_rad", |c| {
            c.initial_heading_sigma_rad = 1e3
        }),
        ("gyro_arw_rad_sqrt_s", |c| c.gyro_arw_rad_sqrt_s = 1e200),
    ];
    for (field, edit) in cases {
        let mut cfg = AlignConfig::default();
        edit(&mut cfg);
        match cfg.validate() {
            Err(AlignError::InvalidConfig { what, .. }) => assert_eq!(what, field),
            other => panic!("{field}: {other:?}"),
        }
        assert!(Aligner::new(site, cfg).is_err(), "{field}");
    }
    AlignConfig::default().validate().unwrap();
}

#[test]
fn a_nan_or_out_of_range_latitude_limit_is_refused() {
    let site = Site::new(0.8, 0.0).unwrap();
    assert_eq!(
        site.check_alignable(f64::NAN),
        Err(Error::NonFinite {
            what: "max_latitude_rad"
        })
    );
    assert!(matches!(
        site.check_alignable(-0.1),
        Err(Error::InvalidSite { .. })
    ));
    assert!(matches!(
        site.check_alignable(0.5),
        Err(Error::PolarLatitude { .. })
    ));
    site.check_alignable(1.4).unwrap();
}

#[test]
fn gravity_outside_the_earths_range_is_refused() {
    for g in [1e6, 0.98, 32.17, f64::NAN, -9.8] {
        assert!(
            matches!(
                Site::with_gravity(0.8, 0.0, g),
                Err(Error::InvalidSite {
                    what: "gravity_m_s2",
                    ..
                })
            ),
            "{g}"
        );
    }
    Site::with_gravity(0.8, 0.0, 9.80665).unwrap();
}

#[test]
fn a_reading_of_a_1e12_s_dwell_is_refused() {
    let cfg = ProcedureConfig::default();
    let mut p = Procedure::new(cfg).unwrap();
    let r = PositionReading::from_means(
        Vector3::new(1e-5, 5e-5, 0.0),
        Vector3::new(0.0, 0.0, 9.81),
        1e12,
    );
    let tag = PositionTag::new(Series::One, 0);
    match p.feed(tag, &r) {
        Err(ProcedureError::ImplausibleReading { what, value, .. }) => {
            assert_eq!(what, "duration_s");
            assert_eq!(value, 1e12);
        }
        other => panic!("{other:?}"),
    }
    // The same reading over a minute goes in.
    let r = PositionReading::from_means(r.rate_rad_s, r.specific_force_m_s2, 60.0);
    p.feed(tag, &r).unwrap();
}

#[test]
fn a_bound_for_a_1e12_s_dwell_is_refused() {
    let cfg = ProcedureConfig::default();
    let c = nalgebra::Matrix3::identity();
    for (dwell, turn, field) in [
        (1e12, 3.25, "design.dwell_s"),
        (60.0, 1e12, "design.turn_s"),
    ] {
        match cramer_rao_bound(&cfg, &Design::new(c, dwell, turn)) {
            Err(ProcedureError::InvalidConfig { what, .. }) => assert_eq!(what, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}
