// The fingerprint of a simulated record (included by `base_motion.rs`).

/// FNV-1a over the bits of every sample and truth attitude of `sc`.
fn fingerprint(sc: &Scenario) -> (u64, u64) {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let mut n = 0u64;
    for (s, t) in Simulator::new(sc).unwrap() {
        for x in s.dtheta_rad.iter().chain(s.dv_m_s.iter()).chain(t.attitude.dcm().iter()) {
            eat(*x);
        }
        eat(s.t_s);
        n += 1;
    }
    (h, n)
}

/// The paper's schedule with every IMU and turntable error on, 200 Hz, seed 5, trial 2.
fn fixed_base_scenario() -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: 3.0,
            series3: true,
            ..Default::default()
        },
    );
    sc.turntable.errors = TurntableErrors {
        per_turn_sigma_rad: 1e-4,
        encoder_sigma_rad: 2e-5,
        scale_error: 1e-4,
        fixed_turn_errors_rad: vec![1e-4; 5],
        axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
        wobble_amplitude_rad: 1e-5,
    };
    sc.sample_rate_hz = 200.0;
    sc.seed = 5;
    sc.trial = 2;
    sc
}
