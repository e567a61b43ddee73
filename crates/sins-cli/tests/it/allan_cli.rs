//! `sins allan` on a simulated standing record: the document validates its own claims (the
//! fitted white noise within its σ of the simulator's), and the IMU file it writes is one that
//! `sins plan --imu` reads, as TOML and as Kalibr's `imu.yaml`.

use sins_rig::prelude::*;

#[test]
fn allan_fits_the_simulated_noise_and_writes_an_imu_file() {
    let dir = std::env::temp_dir().join(format!("sins-allan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // 600 s standing (one long first dwell) of a tactical-grade IMU at 100 Hz.
    let imu = ImuErrors::tactical_grade();
    let sc = Scenario::paper(
        imu.clone(),
        PaperSchedule {
            dwell_s: 700.0,
            ..Default::default()
        },
    );
    let path = dir.join("still.mcap");
    let mut w = sins_log::SessionWriter::create(&path).unwrap();
    for (s, _) in Simulator::new(&sc).unwrap().take(60_000) {
        w.write_sample(&s).unwrap();
    }
    w.finish().unwrap();
    let p = path.to_str().unwrap();
    let doc = crate::sins_json(&["allan", p, "--json"]);
    assert_eq!(doc["schema"], "sins.allan/1", "{doc}");
    let out = dir.join("imu.toml");
    let o = out.to_str().unwrap();
    let r = crate::sins_output(&["allan", p, "-o", o]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(
        text.contains("gyros: white") && text.contains("accelerometers: white"),
        "{text}"
    );
    // The file is an IMU model: its white noise is the simulator's, within 30 %.
    let fitted = ImuErrors::from_path(&out).unwrap();
    for (f, t) in [
        (
            fitted.gyro.noise_density_rad_sqrt_s,
            imu.gyro.noise_density_rad_sqrt_s,
        ),
        (
            fitted.accel.noise_density_m_s_sqrt_s,
            imu.accel.noise_density_m_s_sqrt_s,
        ),
    ] {
        assert!((f / t - 1.0).abs() < 0.3, "fitted {f}, simulated {t}");
    }
    // `sins plan --imu` reads it.
    let plan = crate::sins_json(&["plan", "--imu", o, "--budget-s", "1200", "--json"]);
    assert!(plan["design"].is_object(), "{plan}");
    // The record itself is refused as the output.
    let r = crate::sins_output(&["allan", p, "-o", p]);
    assert_eq!(r.status.code(), Some(1));
    let r = crate::sins_output(&["allan", p, "--kalibr", p]);
    assert_eq!(r.status.code(), Some(1));

    // Kalibr's imu.yaml: the same white noise as the TOML, the record's rate, a random walk
    // that includes the fitted Gauss–Markov term; read back by `--imu`.
    let yaml = dir.join("imu.yaml");
    let y = yaml.to_str().unwrap();
    let r = crate::sins_output(&["allan", p, "--kalibr", y, "--rostopic", "/vn100/imu"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let k = sins_rig::allan::KalibrImu::parse(&std::fs::read_to_string(&yaml).unwrap()).unwrap();
    assert_eq!(k.update_rate_hz, 100.0);
    assert_eq!(k.rostopic, "/vn100/imu");
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(
        rel(
            k.gyroscope_noise_density,
            fitted.gyro.noise_density_rad_sqrt_s
        ) < 1e-6
    );
    assert!(
        rel(
            k.accelerometer_noise_density,
            fitted.accel.noise_density_m_s_sqrt_s
        ) < 1e-6
    );
    let gm = fitted.gyro.gauss_markov;
    assert!(k.gyroscope_random_walk >= fitted.gyro.random_walk_rad_s_sqrt_s);
    if gm.is_on() {
        assert!(k.gyroscope_random_walk >= (2.0 * gm.sigma * gm.sigma / gm.tau_s).sqrt() * 0.999);
    }
    let plan = crate::sins_json(&["plan", "--imu", y, "--budget-s", "1200", "--json"]);
    assert!(plan["design"].is_object(), "{plan}");

    // --plot: an SVG with both panels (three curves and three bands each, the fitted model),
    // every point inside its panel; another extension is refused before the analysis runs.
    let fig = dir.join("adev.svg");
    let r = crate::sins_output(&["allan", p, "--plot", fig.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let svg = std::fs::read_to_string(&fig).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches(r#"class="band""#).count(), 6);
    assert!(svg.matches("<polyline").count() >= 8, "{svg}");
    assert!(svg.contains("Allan deviation [deg/h]") && svg.contains("Allan deviation [µg]"));
    assert!(svg.contains("white noise") && svg.contains("fitted model"));
    for pts in svg.split(r#"points=""#).skip(1) {
        for xy in pts.split('"').next().unwrap().split(' ') {
            let (x, y) = xy.split_once(',').unwrap();
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            // The panels span x 70…920 and y 40…340 (crates/sins-cli/src/cli/allan/plot.rs).
            assert!(
                (69.0..=921.0).contains(&x) && (39.0..=341.0).contains(&y),
                "{xy}"
            );
        }
    }
    let r = crate::sins_output(&["allan", p, "--plot", "adev.png"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains(".svg"));
    std::fs::remove_dir_all(&dir).ok();
}

/// A record with a rig turn in it is refused with the span and the angle named; `--start/--end`
/// on its still part, or `--allow-motion` (then with the turn as a warning in the document),
/// analyse it; a span outside the record is an error; a clipped channel is a warning.
#[test]
fn allan_refuses_a_turn_and_analyses_a_still_span() {
    let dir = std::env::temp_dir().join(format!("sins-allan-turn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = Scenario::paper(
        ImuErrors::tactical_grade(),
        PaperSchedule {
            dwell_s: 40.0,
            ..Default::default()
        },
    );
    let path = dir.join("turn.mcap");
    let mut w = sins_log::SessionWriter::create(&path).unwrap();
    // 100 s at 100 Hz: the first 40 s dwell, the first turn, the next dwell.
    for (s, _) in Simulator::new(&sc).unwrap().take(10_000) {
        w.write_sample(&s).unwrap();
    }
    w.finish().unwrap();
    let p = path.to_str().unwrap();
    let r = crate::sins_output(&["allan", p]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("not a standing record") && err.contains("turned") && err.contains("--start"),
        "{err}"
    );
    let still = crate::sins_json(&["allan", p, "--json", "--start", "0", "--end", "38"]);
    assert_eq!(still["warnings"].as_array().unwrap().len(), 0, "{still}");
    assert!(
        still["duration_s"].as_f64().unwrap() <= 38.0 + 1e-9,
        "{still}"
    );
    let moving = crate::sins_json(&["allan", p, "--json", "--allow-motion"]);
    let w = moving["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| w.as_str().unwrap().contains("turns at")),
        "{w:?}"
    );
    let r = crate::sins_output(&["allan", p, "--start", "50", "--end", "20"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("start < end"));

    // An accelerometer clipped at its range for five samples of the still part: a warning
    // naming the channel and the time; the clean still part has none.
    let mut samples: Vec<_> = Simulator::new(&sc)
        .unwrap()
        .take(3800)
        .map(|(s, _)| s)
        .collect();
    for s in &mut samples[2000..2005] {
        s.dv_m_s.y = 0.16; // 16 g over 10 ms
    }
    let clipped = dir.join("clipped.mcap");
    let mut w = sins_log::SessionWriter::create(&clipped).unwrap();
    for s in &samples {
        w.write_sample(s).unwrap();
    }
    w.finish().unwrap();
    let doc = crate::sins_json(&["allan", clipped.to_str().unwrap(), "--json"]);
    let w = doc["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| {
            let w = w.as_str().unwrap();
            w.starts_with("accel y holds") && w.contains("clipped") && w.contains("t = 20.01 s")
        }),
        "{w:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A driver's dropped messages in a standing record: a few are filled in (rates interpolated
/// across each gap, reported) and the deviation is the gap-free record's; a gap longer than
/// `--max-gap-s` is refused naming the longest span without one, and a span that leaves it
/// out is analysed — the record is read only up to the end of the span.
#[test]
fn allan_fills_a_few_dropped_samples_and_refuses_a_long_gap() {
    let dir = std::env::temp_dir().join(format!("sins-allan-gaps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = Scenario::paper(
        ImuErrors::tactical_grade(),
        PaperSchedule {
            dwell_s: 700.0,
            ..Default::default()
        },
    );
    let samples: Vec<_> = Simulator::new(&sc)
        .unwrap()
        .take(60_000)
        .map(|(s, _)| s)
        .collect();
    let write = |name: &str, keep: &dyn Fn(usize) -> bool| {
        let path = dir.join(name);
        let mut w = sins_log::SessionWriter::create(&path).unwrap();
        for (k, s) in samples.iter().enumerate() {
            if keep(k) {
                w.write_sample(s).unwrap();
            }
        }
        w.finish().unwrap();
        path
    };
    let full = write("full.mcap", &|_| true);
    // Three samples dropped at 200 s, one at 400 s.
    let dropped = write("dropped.mcap", &|k| {
        !(20_000..20_003).contains(&k) && k != 40_000
    });
    let a = crate::sins_json(&["allan", full.to_str().unwrap(), "--json"]);
    let b = crate::sins_json(&["allan", dropped.to_str().unwrap(), "--json"]);
    let w = b["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| {
            let w = w.as_str().unwrap();
            w.contains("2 time gaps") && w.contains("4 samples") && w.contains("t = 200.000 s")
        }),
        "{w:?}"
    );
    assert_eq!(a["samples"], b["samples"]);
    // Every point of every channel's deviation moved by far less than its own confidence
    // interval: at most 15 % of the gap-free record's half-width (measured: 7.4 %; the
    // relative change grows with τ, to 0.5 % at the longest, where the four samples' lost
    // noise weighs most among few clusters).
    fn flat(v: &serde_json::Value, out: &mut Vec<f64>) {
        match v {
            serde_json::Value::Array(a) => a.iter().for_each(|x| flat(x, out)),
            x => out.push(x.as_f64().unwrap()),
        }
    }
    let f = |doc: &serde_json::Value, key: &str| {
        let mut out = Vec::new();
        flat(&doc[key], &mut out);
        out
    };
    let mut points = 0;
    for triad in ["gyro_adev_rad_s", "accel_adev_m_s2"] {
        let (lo, hi) = (
            triad.replacen("_adev_", "_adev_lo_", 1),
            triad.replacen("_adev_", "_adev_hi_", 1),
        );
        let (p, q, lo, hi) = (f(&a, triad), f(&b, triad), f(&a, &lo), f(&a, &hi));
        assert_eq!(p.len(), q.len(), "{triad}");
        for k in 0..p.len() {
            let half_width = (hi[k] - lo[k]) / 2.0;
            assert!(
                (q[k] - p[k]).abs() < 0.15 * half_width,
                "{triad}[{k}]: {} vs {}",
                p[k],
                q[k]
            );
            points += 1;
        }
    }
    assert!(points > 60, "{points}");

    // A 2-s gap at 300 s: refused, naming the span to analyse; that span is analysed.
    let long = write("long.mcap", &|k| !(30_000..30_200).contains(&k));
    let l = long.to_str().unwrap();
    let r = crate::sins_output(&["allan", l]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("time gap of 2 s after t = 300.000 s")
            && err.contains("(--max-gap-s)")
            && err.contains("the longest is 0.000 … 300.000 s"),
        "{err}"
    );
    let s = crate::sins_json(&["allan", l, "--json", "--start", "0", "--end", "290"]);
    assert!(s["warnings"].as_array().unwrap().is_empty(), "{s}");
    assert!(
        (s["duration_s"].as_f64().unwrap() - 290.0).abs() < 0.02,
        "{s}"
    );
    // Raised, the limit fills the gap (200 of 60 000 samples, within 1 %).
    let raised = crate::sins_json(&["allan", l, "--json", "--max-gap-s", "3"]);
    assert_eq!(raised["samples"], a["samples"]);
    let r = crate::sins_output(&["allan", l, "--max-gap-s", "-1"]);
    assert!(String::from_utf8_lossy(&r.stderr).contains("--max-gap-s"));
    std::fs::remove_dir_all(&dir).ok();
}
