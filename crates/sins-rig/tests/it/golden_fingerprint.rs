//! The fingerprint of a simulated record, and the scenario it is taken of (`base_motion.rs`).

use sins_rig::prelude::*;

/// FNV-1a over the bits of every sample and truth attitude of `sc`.
pub fn fingerprint(sc: &Scenario) -> (u64, u64) {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let mut n = 0u64;
    for (s, t) in Simulator::new(sc).unwrap() {
        for x in s
            .dtheta_rad
            .iter()
            .chain(s.dv_m_s.iter())
            .chain(t.attitude.dcm().iter())
        {
            eat(*x);
        }
        eat(s.t_s);
        n += 1;
    }
    (h, n)
}

/// The paper's schedule with every IMU and turntable error on, 200 Hz, seed 5, trial 2.
pub fn fixed_base_scenario() -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: 3.0,
            series3: true,
            ..Default::default()
        },
    );
    sc.turntable.errors = sins_testkit::fixtures::all_turntable_errors(5);
    sc.sample_rate_hz = 200.0;
    sc.seed = 5;
    sc.trial = 2;
    sc
}
