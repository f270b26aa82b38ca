//! MODEL.md section 7: metrics with known answers, lag recovery, and paper C's arithmetic.

use omnisim::analysis::csvlog::{LogOptions, parse_log};
use omnisim::analysis::metrics::{agreement, architecture_table, balance, find_lag, pearson};
use omnisim::analysis::validation::{Simulated, ValidationOptions, validate};
use serde_json::Value;

fn figures() -> Value {
    serde_json::from_str(include_str!("../data/seed-figures.json")).unwrap()
}

fn wave(n: usize, dt: f64) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let y = t
        .iter()
        .map(|t| (1.3 * t).sin() + 0.4 * (3.7 * t).cos() + 0.2 * (0.5 * t).sin())
        .collect();
    (t, y)
}

#[test]
fn rmse_mae_and_pearson_have_their_known_answers() {
    let (_, y) = wave(2000, 0.01);
    let same = agreement(&y, &y);
    assert_eq!((same.rmse_a, same.mae_a, same.bias_a), (0.0, 0.0, 0.0));
    assert!((same.pearson.unwrap() - 1.0).abs() < 1e-12);
    // Shifted by a constant c: RMSE = MAE = |c|, bias = c, r = 1.
    let shifted: Vec<f64> = y.iter().map(|v| v + 0.3).collect();
    let a = agreement(&shifted, &y);
    assert!(
        (a.rmse_a - 0.3).abs() < 1e-12
            && (a.mae_a - 0.3).abs() < 1e-12
            && (a.bias_a - 0.3).abs() < 1e-12
    );
    assert!((a.pearson.unwrap() - 1.0).abs() < 1e-12);
    // Scaled by 2: the error is y itself; r = 1.
    let scaled: Vec<f64> = y.iter().map(|v| 2.0 * v).collect();
    let a = agreement(&scaled, &y);
    let rms = (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt();
    assert!((a.rmse_a - rms).abs() < 1e-12);
    assert!((a.pearson.unwrap() - 1.0).abs() < 1e-12);
    // Anti-correlated: r = −1.
    let neg: Vec<f64> = y.iter().map(|v| 0.5 - v).collect();
    assert!((pearson(&neg, &y).unwrap() + 1.0).abs() < 1e-12);
    // Constant: r undefined.
    let flat = vec![0.42; y.len()];
    assert_eq!(agreement(&flat, &y).pearson, None);
    assert_eq!(pearson(&y, &flat), None);
}

#[test]
fn a_log_delayed_by_a_quarter_second_is_found_within_one_sample() {
    let dt = 0.001;
    let (t, y) = wave(20_000, dt);
    let delay = 0.25;
    // meas(t) = sim(t − delay).
    let meas: Vec<f64> = t
        .iter()
        .map(|t| {
            let s = t - delay;
            (1.3 * s).sin() + 0.4 * (3.7 * s).cos() + 0.2 * (0.5 * s).sin()
        })
        .collect();
    let (lag, r) = find_lag(&y, &meas, dt, 0.5);
    assert!((lag - delay).abs() <= dt + 1e-12, "lag {lag}");
    assert!(r.unwrap() > 0.999);
    let (lag, _) = find_lag(&meas, &y, dt, 0.5);
    assert!((lag + delay).abs() <= dt + 1e-12, "negative lag {lag}");
}

#[test]
fn validation_recovers_the_lag_and_the_balance_of_a_synthetic_log() {
    // A simulated run and a "measurement" 10 % higher, 0.2 s late, with a 0.05 A offset.
    let dt = 0.001;
    let t: Vec<f64> = (0..10_001).map(|k| k as f64 * dt).collect();
    let current = |t: f64, k: f64| 0.3 + 0.2 * (2.0 * t + k).sin() + 0.1 * (7.0 * t).cos();
    let sim: Vec<Vec<f64>> = (0..4)
        .map(|m| t.iter().map(|&t| current(t, m as f64)).collect())
        .collect();
    let mut csv = String::from("time_s;M1 [A];M2 [A];M3 [A];M4 [A]\n");
    for &tm in &t {
        let row: Vec<String> = (0..4)
            .map(|m| format!("{:.6}", 1.1 * current(tm - 0.2, m as f64) + 0.05).replace('.', ","))
            .collect();
        csv.push_str(&format!(
            "{};{}\n",
            format!("{tm:.3}").replace('.', ","),
            row.join(";")
        ));
    }
    let log = parse_log(csv.as_bytes(), &LogOptions::default()).unwrap();
    assert!(log.decimal_comma);
    let v = validate(
        &Simulated {
            t_s: &t,
            current_a: &sim,
            duty: None,
        },
        &log,
        &ValidationOptions::default(),
    )
    .unwrap();
    assert!((v.lag_s - 0.2).abs() <= dt + 1e-9, "lag {}", v.lag_s);
    for m in &v.motors {
        assert!(m.pearson.unwrap() > 0.999, "{m:?}");
        // meas = 1.1 sim + 0.05 and every current is positive: mean|meas| = 1.1 mean|sim| + 0.05.
        assert!(
            (m.balance.measured_mean_abs_a - (1.1 * m.balance.simulated_mean_abs_a + 0.05)).abs()
                < 2e-3,
            "{m:?}"
        );
        assert!((m.balance.measured_power_w - 12.0 * m.balance.measured_mean_abs_a).abs() < 1e-12);
    }
    let total_meas: f64 = v.motors.iter().map(|m| m.balance.measured_mean_abs_a).sum();
    assert!((v.total.balance.measured_mean_abs_a - total_meas).abs() < 1e-12);
    assert!((v.overlap_s - (10.0 - 0.2)).abs() < 2e-3);
}

#[test]
fn paper_c_tables_five_to_seven_follow_from_their_own_columns() {
    let f = figures();
    for table in [
        "paperC_table5_omni_balance",
        "paperC_table6_mecanum_balance",
    ] {
        let t = &f[table];
        let u = t["supply_V"].as_f64().unwrap();
        for m in ["M1", "M2", "M3", "M4"] {
            let pm = t["measured_power_W"][m].as_f64().unwrap();
            let ps = t["simulated_power_W"][m].as_f64().unwrap();
            // The printed powers are 12 V × the (unrounded) currents.
            let im = t["measured_current_A"][m].as_f64().unwrap();
            let is = t["simulated_current_A"][m].as_f64().unwrap();
            assert!(
                (pm - u * im).abs() <= u * 0.005 + 1e-9,
                "{table} {m} measured"
            );
            assert!(
                (ps - u * is).abs() <= u * 0.005 + 1e-9,
                "{table} {m} simulated"
            );
            // The error % is (meas − sim)/meas of the unrounded currents = of the powers.
            let b = balance(pm / u, ps / u, u);
            let printed = t["current_error_pct"][m].as_f64().unwrap();
            assert!(
                (b.current_error_pct.unwrap() - printed).abs() < 0.01,
                "{table} {m}: {:?} vs {printed}",
                b.current_error_pct
            );
            assert!((b.measured_power_w - pm).abs() < 1e-9);
        }
        // The total's error is the current error of the printed totals.
        let b = balance(
            t["measured_current_A"]["total"].as_f64().unwrap(),
            t["simulated_current_A"]["total"].as_f64().unwrap(),
            u,
        );
        assert!(
            (b.current_error_pct.unwrap() - t["current_error_pct"]["total"].as_f64().unwrap())
                .abs()
                < 0.05
        );
    }
    let t7 = &f["paperC_table7_architectures"];
    let rows = vec![
        (
            "a".to_string(),
            "omni".to_string(),
            t7["omni"]["measured_W"].as_f64().unwrap(),
            t7["omni"]["simulated_W"].as_f64().unwrap(),
        ),
        (
            "b".to_string(),
            "mecanum".to_string(),
            t7["mecanum"]["measured_W"].as_f64().unwrap(),
            t7["mecanum"]["simulated_W"].as_f64().unwrap(),
        ),
    ];
    let (table, reduction) = architecture_table(&rows);
    assert!(
        (reduction.measured.unwrap()
            - t7["measured_reduction_mecanum_vs_omni_pct"]
                .as_f64()
                .unwrap())
        .abs()
            < 0.05
    );
    // Recomputed deviations: omni 3.22 %, Mecanum 21.48 % (the paper prints 3.7 and 21.42).
    assert!((table[0].deviation_pct.unwrap() - 3.22).abs() < 0.01);
    assert!((table[1].deviation_pct.unwrap() - 21.48).abs() < 0.01);
    assert_eq!(table[0].reduction_measured_pct, Some(0.0));
}

#[test]
fn an_interpolation_plan_gives_what_interpolate_gives() {
    use omnisim::analysis::metrics::{InterpolationPlan, interpolate};
    let t: Vec<f64> = (0..500).map(|k| (k as f64 * 0.013).powf(1.1)).collect();
    let y: Vec<f64> = t.iter().map(|t| (3.0 * t).sin()).collect();
    let last = t[t.len() - 1];
    let at: Vec<f64> = (0..=997).map(|k| last * k as f64 / 997.0).collect();
    let planned = InterpolationPlan::new(&t, &at).apply(&y);
    for (p, d) in planned.iter().zip(interpolate(&t, &y, &at)) {
        assert!((p - d.unwrap()).abs() < 1e-12, "{p} vs {d:?}");
    }
}

/// A deterministic stream of uniform numbers in [−0.5, 0.5).
fn noise(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

#[test]
fn the_fused_statistics_equal_the_separate_formulas_on_random_data() {
    use omnisim::analysis::metrics::{compare, mean_abs};
    let mut r = noise(42);
    for n in [1, 2, 3, 17, 1000, 4099] {
        // A large mean and a small spread on one side, as a current with an offset.
        let sim: Vec<f64> = (0..n).map(|_| 2.0 + 0.3 * r()).collect();
        let meas: Vec<f64> = sim.iter().map(|s| 1.1 * s - 0.4 + 0.05 * r()).collect();
        let c = compare(&sim, &meas);
        let nf = n as f64;
        let d: Vec<f64> = sim.iter().zip(&meas).map(|(s, m)| s - m).collect();
        let mut se = 0.0;
        let mut ae = 0.0;
        let mut bias = 0.0;
        for d in &d {
            se += d * d;
            ae += d.abs();
            bias += d;
        }
        let a = c.agreement;
        assert_eq!(a.rmse_a, (se / nf).sqrt(), "n {n}");
        assert_eq!(a.mae_a, ae / nf, "n {n}");
        assert_eq!(a.bias_a, bias / nf, "n {n}");
        assert_eq!(a.pearson, pearson(&sim, &meas), "n {n}");
        assert_eq!(c.simulated_mean_abs_a, mean_abs(&sim), "n {n}");
        assert_eq!(c.measured_mean_abs_a, mean_abs(&meas), "n {n}");
        // Pearson against the textbook two-pass formula.
        if n >= 3 {
            let (ms, mm) = (sim.iter().sum::<f64>() / nf, meas.iter().sum::<f64>() / nf);
            let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
            for (s, m) in sim.iter().zip(&meas) {
                sxy += (s - ms) * (m - mm);
                sxx += (s - ms) * (s - ms);
                syy += (m - mm) * (m - mm);
            }
            let want = sxy / (sxx.sqrt() * syy.sqrt());
            assert!((a.pearson.unwrap() - want).abs() < 1e-12, "n {n}");
        }
    }
}

#[test]
fn comparing_through_a_plan_equals_comparing_the_interpolated_channels() {
    use omnisim::analysis::metrics::{InterpolationPlan, compare};
    let mut r = noise(7);
    // A non-uniform simulated clock, points inside and beyond both ends.
    let mut t = vec![0.0];
    for _ in 1..3000 {
        let last = t[t.len() - 1];
        t.push(last + 0.001 * (1.0 + r()));
    }
    let end = t[t.len() - 1];
    let at: Vec<f64> = (0..2500)
        .map(|k| -0.01 + (end + 0.02) * k as f64 / 2499.0)
        .collect();
    let plan = InterpolationPlan::new(&t, &at);
    for channels in 1..=6 {
        let sims: Vec<Vec<f64>> = (0..channels)
            .map(|c| {
                t.iter()
                    .map(|t| (t * (3.0 + c as f64)).sin() + 0.1 * r())
                    .collect()
            })
            .collect();
        let meas: Vec<Vec<f64>> = (0..channels)
            .map(|_| at.iter().map(|t| t.cos() + 0.2 * r()).collect())
            .collect();
        let sim_refs: Vec<&[f64]> = sims.iter().map(Vec::as_slice).collect();
        let meas_refs: Vec<&[f64]> = meas.iter().map(Vec::as_slice).collect();
        let fused = plan.compare(&sim_refs, &meas_refs);
        assert_eq!(fused.len(), channels);
        for c in 0..channels {
            let separate = compare(&plan.apply(&sims[c]), &meas[c]);
            assert_eq!(
                format!("{:?}", fused[c]),
                format!("{separate:?}"),
                "channel {c} of {channels}"
            );
        }
    }
}

#[test]
fn the_aligned_series_are_what_the_validation_compared() {
    use omnisim::analysis::csvlog::ParsedLog;
    use omnisim::analysis::metrics::compare;
    use omnisim::analysis::validation::aligned_series;
    let dt = 0.001;
    let t: Vec<f64> = (0..6000).map(|k| k as f64 * dt).collect();
    let current = |t: f64, m: usize| 0.4 + 0.3 * (1.7 * t + m as f64).sin();
    let sim: Vec<Vec<f64>> = (0..4)
        .map(|m| t.iter().map(|&t| current(t, m)).collect())
        .collect();
    let time_s: Vec<f64> = (0..5000).map(|k| 0.5 + k as f64 * 0.002).collect();
    let measured = |m: usize| -> Vec<f64> {
        time_s
            .iter()
            .map(|&t| 1.1 * current(t - 0.12, m) + 0.03)
            .collect()
    };
    let per_motor = ParsedLog {
        time_s: time_s.clone(),
        motors: (0..4).map(|m| (m + 1, measured(m))).collect(),
        ..ParsedLog::default()
    };
    let total_only = ParsedLog {
        time_s: time_s.clone(),
        total_a: Some(
            (0..time_s.len())
                .map(|k| (0..4).map(|m| measured(m)[k].abs()).sum())
                .collect(),
        ),
        ..ParsedLog::default()
    };
    let simulated = Simulated {
        t_s: &t,
        current_a: &sim,
        duty: None,
    };
    let options = ValidationOptions {
        remove_offset: true,
        filter_window_s: 0.01,
        ..ValidationOptions::default()
    };
    let v = validate(&simulated, &per_motor, &options).unwrap();
    let a = aligned_series(&simulated, &per_motor, &options).unwrap();
    assert_eq!(a.lag_s, v.lag_s);
    assert_eq!(a.t_s.len(), v.samples);
    assert_eq!(a.motors.len(), 4);
    for (m, row) in a.motors.iter().zip(&v.motors) {
        assert_eq!(m.motor, row.motor);
        let c = compare(&m.simulated_a, &m.measured_a);
        assert_eq!(c.agreement.rmse_a, row.rmse_a);
        assert_eq!(c.agreement.pearson, row.pearson);
        assert_eq!(c.measured_mean_abs_a, row.balance.measured_mean_abs_a);
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    assert!((mean(&a.total_measured_a) - v.total.balance.measured_mean_abs_a).abs() < 1e-12);
    assert!((mean(&a.total_simulated_a) - v.total.balance.simulated_mean_abs_a).abs() < 1e-12);

    let v = validate(&simulated, &total_only, &options).unwrap();
    let a = aligned_series(&simulated, &total_only, &options).unwrap();
    assert!(a.motors.is_empty());
    let c = compare(&a.total_simulated_a, &a.total_measured_a);
    assert_eq!(Some(c.agreement), v.total.agreement);
    assert_eq!(c.measured_mean_abs_a, v.total.balance.measured_mean_abs_a);
}

/// MODEL.md 5: a log's one total current comes from a sensor in the supply line, a bus
/// current. A dynamic run (it has duties) is compared on Σ d_i·I_i: a log of exactly that
/// agrees perfectly, signed, regeneration included, and an unsigned sensor (|Σ d_i·I_i|)
/// is recognised and compared on magnitudes. A quasi-static run (no duty) is compared on
/// Σ|I_i|, its upper bound, and says so.
#[test]
fn a_total_only_log_is_compared_with_the_bus_current_of_a_dynamic_run() {
    use omnisim::analysis::csvlog::ParsedLog;
    let dt = 0.002;
    let t: Vec<f64> = (0..4000).map(|k| k as f64 * dt).collect();
    // Four motors whose currents reverse, and duties that reverse with them at times.
    let current: Vec<Vec<f64>> = (0..4)
        .map(|m| {
            t.iter()
                .map(|&t| 0.8 * (1.1 * t + m as f64).sin() + 0.1)
                .collect()
        })
        .collect();
    let duty: Vec<Vec<f64>> = (0..4)
        .map(|m| {
            t.iter()
                .map(|&t| 0.6 * (0.7 * t + 0.5 * m as f64).cos())
                .collect()
        })
        .collect();
    let bus: Vec<f64> = (0..t.len())
        .map(|k| (0..4).map(|m| duty[m][k] * current[m][k]).sum())
        .collect();
    assert!(
        bus.iter().any(|&b| b < -0.05),
        "the bus current reverses somewhere"
    );
    let abs_sum: Vec<f64> = (0..t.len())
        .map(|k| (0..4).map(|m| current[m][k].abs()).sum())
        .collect();
    let options = ValidationOptions {
        max_lag_s: 0.0,
        ..ValidationOptions::default()
    };
    let log_of = |total: &[f64]| ParsedLog {
        time_s: t.clone(),
        total_a: Some(total.to_vec()),
        ..ParsedLog::default()
    };
    let dynamic = Simulated {
        t_s: &t,
        current_a: &current,
        duty: Some(&duty),
    };
    let v = validate(&dynamic, &log_of(&bus), &options).unwrap();
    let total = v.total.agreement.unwrap();
    assert!(total.rmse_a < 1e-12, "{total:?}");
    assert!((total.pearson.unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(v.current_sign, "signed");
    assert!(
        v.warnings.iter().any(|w| w.contains("bus current")),
        "{:?}",
        v.warnings
    );

    // An unsigned supply sensor reads |Σ d_i·I_i|: compared on magnitudes, and said so.
    let unsigned: Vec<f64> = bus.iter().map(|b| b.abs()).collect();
    let v = validate(&dynamic, &log_of(&unsigned), &options).unwrap();
    assert!(v.total.agreement.unwrap().rmse_a < 1e-12);
    assert_eq!(v.current_sign, "magnitude");

    // The same log against a quasi-static run (no duty): Σ|I_i| stands in, which is not
    // the bus current: the difference shows, and the warning names the upper bound.
    let quasi_static = Simulated {
        t_s: &t,
        current_a: &current,
        duty: None,
    };
    let v = validate(&quasi_static, &log_of(&bus), &options).unwrap();
    assert!(v.total.agreement.unwrap().rmse_a > 0.1);
    assert!(
        v.warnings.iter().any(|w| w.contains("upper bound")),
        "{:?}",
        v.warnings
    );
    let v = validate(&quasi_static, &log_of(&abs_sum), &options).unwrap();
    assert!(v.total.agreement.unwrap().rmse_a < 1e-12);
}

/// Issue 24: `auto` decides the sign once per log. Three motors reverse in the model and
/// a fourth (like the Robotino's M3) only turns backwards; every logged channel is ≥ 0
/// (a sensor board that reports |I|). Every channel is then compared on magnitudes, the
/// one-way motor too (deciding per channel made it `signed`, the log `mixed`), and one
/// warning says so. A log with one clearly negative channel is signed throughout.
#[test]
fn the_current_sign_is_decided_once_per_log() {
    use omnisim::analysis::csvlog::ParsedLog;
    let t: Vec<f64> = (0..2000).map(|k| k as f64 * 0.005).collect();
    let sim: Vec<Vec<f64>> = (0..4)
        .map(|m| {
            t.iter()
                .map(|&t| {
                    if m == 2 {
                        -0.5 - 0.2 * (0.9 * t).sin().abs()
                    } else {
                        0.7 * (0.8 * t + m as f64).sin()
                    }
                })
                .collect()
        })
        .collect();
    let log_of = |values: &dyn Fn(usize, usize) -> f64| ParsedLog {
        time_s: t.clone(),
        motors: (0..4)
            .map(|m| (m + 1, (0..t.len()).map(|k| values(m, k)).collect()))
            .collect(),
        ..ParsedLog::default()
    };
    let options = ValidationOptions {
        max_lag_s: 0.0,
        ..ValidationOptions::default()
    };
    let run = Simulated {
        t_s: &t,
        current_a: &sim,
        duty: None,
    };
    let unsigned = log_of(&|m, k| sim[m][k].abs());
    let v = validate(&run, &unsigned, &options).unwrap();
    assert_eq!(v.current_sign, "magnitude", "{:?}", v.warnings);
    for m in &v.motors {
        assert_eq!(m.current_sign, "magnitude", "{}", m.motor);
        assert!(m.rmse_a < 1e-12, "{}: {}", m.motor, m.rmse_a);
    }
    assert_eq!(
        v.warnings
            .iter()
            .filter(|w| w.contains("currents look unsigned"))
            .count(),
        1,
        "{:?}",
        v.warnings
    );
    // The same log with the one-way motor's sign kept: signed sensors, compared as is.
    let signed = log_of(&|m, k| if m == 2 { sim[m][k] } else { sim[m][k].abs() });
    let v = validate(&run, &signed, &options).unwrap();
    assert_eq!(v.current_sign, "signed", "{:?}", v.warnings);
    assert!(omnisim::analysis::validation::log_is_unsigned(
        unsigned.motors.iter().map(|(_, v)| v.as_slice()),
        sim.iter().map(Vec::as_slice),
    ));
}

/// A lag found at the edge of the search is said: the best alignment may lie beyond it
/// (the Robotino log against a dynamic run gave −0.500 s at a ±0.5 s search, silently).
#[test]
fn a_lag_at_the_edge_of_the_search_gets_a_warning_and_one_inside_does_not() {
    use omnisim::analysis::csvlog::ParsedLog;
    let t: Vec<f64> = (0..3000).map(|k| k as f64 * 0.005).collect();
    let wave = |t: f64| (0.9 * t).sin() + 0.4 * (2.3 * t).sin();
    let sim: Vec<Vec<f64>> = vec![t.iter().map(|&t| wave(t)).collect()];
    let run = Simulated {
        t_s: &t,
        current_a: &sim,
        duty: None,
    };
    let log_late_by = |lag: f64| ParsedLog {
        time_s: t.clone(),
        motors: vec![(1, t.iter().map(|&t| wave(t - lag)).collect())],
        ..ParsedLog::default()
    };
    let options = ValidationOptions {
        max_lag_s: 0.2,
        ..ValidationOptions::default()
    };
    let inside = validate(&run, &log_late_by(0.1), &options).unwrap();
    assert!((inside.lag_s - 0.1).abs() < 0.01, "{}", inside.lag_s);
    assert!(
        !inside
            .warnings
            .iter()
            .any(|w| w.contains("edge of the search"))
    );
    let beyond = validate(&run, &log_late_by(0.6), &options).unwrap();
    assert!(
        beyond
            .warnings
            .iter()
            .any(|w| w.contains("edge of the search")),
        "lag {} s: {:?}",
        beyond.lag_s,
        beyond.warnings
    );
}

/// Issue 29: a log much longer than the run is compared on the overlap only, and says so
/// ("covers 18.0 s: the log spans 256.0 s"); a log the run covers does not.
#[test]
fn a_short_overlap_with_a_long_log_is_said() {
    use omnisim::analysis::csvlog::ParsedLog;
    let run_t: Vec<f64> = (0..=1800).map(|k| k as f64 * 0.01).collect();
    let sim = vec![
        run_t
            .iter()
            .map(|t| 1.0 + 0.3 * (t * 0.7).sin())
            .collect::<Vec<f64>>(),
    ];
    let run = Simulated {
        t_s: &run_t,
        current_a: &sim,
        duty: None,
    };
    let log = |seconds: f64| {
        let t: Vec<f64> = (0..=(seconds * 10.0) as usize)
            .map(|k| k as f64 * 0.1)
            .collect();
        ParsedLog {
            motors: vec![(1, t.iter().map(|t| 1.0 + 0.3 * (t * 0.7).sin()).collect())],
            time_s: t,
            ..ParsedLog::default()
        }
    };
    let options = ValidationOptions {
        max_lag_s: 0.0,
        ..ValidationOptions::default()
    };
    let long = validate(&run, &log(256.0), &options).unwrap();
    assert!(
        long.warnings
            .iter()
            .any(|w| w.contains("covers 18.0 s") && w.contains("256.0 s")),
        "{:?}",
        long.warnings
    );
    let same = validate(&run, &log(18.0), &options).unwrap();
    assert!(
        !same
            .warnings
            .iter()
            .any(|w| w.contains("the comparison covers")),
        "{:?}",
        same.warnings
    );
}
