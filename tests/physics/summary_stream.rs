//! Issue 31 items 1-2: a summary-only run computes the quasi-static model in chunks and
//! accumulates its summary as they come. What must hold: the chunked series is the
//! one-pass series sample for sample, and the streamed summary is `summarize` of the
//! whole series to the last bit (its JSON byte for byte), whatever the chunk length,
//! for every bundled scenario, both friction models, motor groups, a gearbox, passive
//! wheels and a commanded trajectory.

use omnisim::analysis::cost::CostWeights;
use omnisim::analysis::summary::{SummaryAccumulator, summarize};
use omnisim::model::friction::FrictionModel;
use omnisim::model::quasistatic::{self, QuasiStaticOptions, Scratch};
use omnisim::model::robot::Robot;
use omnisim::model::series::Series;
use omnisim::model::trajectory::{DrivingMode, Trajectory};
use omnisim::scenarios;
use omnisim::simulation::{ModelKind, SimRequest, simulate, simulate_summary};
use serde_json::{Value, json};

fn json_of<T: serde::Serialize>(x: &T) -> String {
    serde_json::to_string(x).unwrap()
}

/// Every quasi-static request to check: the bundled scenarios under both friction
/// models, at their rate and at an odd one (chunks that do not divide the count).
fn requests() -> Vec<(String, SimRequest)> {
    let mut out = Vec::new();
    for sc in scenarios::all() {
        for friction in [FrictionModel::Seed, FrictionModel::Contact] {
            for hz in [None, Some(777.0)] {
                let mut r = sc.request();
                r.model = Some(ModelKind::QuasiStatic);
                r.friction = Some(friction);
                r.sample_hz = hz.or(r.sample_hz);
                out.push((format!("{} {friction:?} {hz:?}", sc.name), r));
            }
        }
    }
    out
}

#[test]
fn a_summary_only_run_gives_the_full_run_s_summary_byte_for_byte() {
    let requests = requests();
    assert!(requests.len() >= 16, "{}", requests.len());
    for (name, request) in &requests {
        let full = simulate(request).unwrap();
        let streamed = simulate_summary(request).unwrap();
        assert_eq!(json_of(&streamed.summary), json_of(&full.summary), "{name}");
        assert_eq!(streamed.samples, full.series.len(), "{name}");
        assert_eq!(streamed.warnings, full.warnings, "{name}");
        assert_eq!(streamed.friction, full.friction, "{name}");
    }
}

/// The chunked run of `robot` on `trajectory`: the chunks appended, and the summary
/// accumulated from them.
fn chunked(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &QuasiStaticOptions,
    chunk: usize,
) -> (Series, String) {
    let mut scratch = Scratch::default();
    let mut acc = SummaryAccumulator::new(&robot.motors);
    let mut joined: Option<Series> = None;
    let mut chunks = 0;
    quasistatic::run_chunked(robot, trajectory, options, chunk, &mut scratch, |c| {
        assert!(c.len() <= chunk);
        chunks += 1;
        acc.push(c);
        match &mut joined {
            None => joined = Some(c.clone()),
            Some(s) => append(s, c),
        }
    })
    .unwrap();
    let samples = trajectory.sample_count(options.sample_hz);
    assert_eq!(chunks, samples.div_ceil(chunk));
    let mut series = joined.unwrap();
    series.motors = robot.motors.clone();
    (
        series,
        json_of(&acc.finish(options.supply_v, CostWeights::default())),
    )
}

/// `chunk`'s columns after `series`' (the same layout).
fn append(series: &mut Series, chunk: &Series) {
    let mut to: Vec<&mut Vec<f64>> = vec![
        &mut series.t_s,
        &mut series.x_m,
        &mut series.y_m,
        &mut series.theta_rad,
    ];
    to.extend(series.wheel_rad_s.iter_mut());
    to.extend(series.torque_nm.iter_mut());
    to.extend(series.current_a.iter_mut());
    to.push(&mut series.power_w);
    to.extend(series.motor_speed_rad_s.iter_mut());
    let from = chunk.columns();
    assert_eq!(to.len(), from.len());
    for (a, b) in to.into_iter().zip(from) {
        a.extend_from_slice(b);
    }
}

fn check(name: &str, robot: &Robot, trajectory: &Trajectory, friction: FrictionModel) {
    let options = QuasiStaticOptions {
        friction,
        sample_hz: 1000.0,
        supply_v: 12.0,
    };
    // The reference: the whole motion sampled first, the model in one pass.
    let whole = quasistatic::run_on(
        robot,
        trajectory,
        trajectory.sample_columns(options.sample_hz),
        &options,
    )
    .unwrap();
    let reference = json_of(&summarize(&whole.series, 12.0, CostWeights::default()));
    assert_eq!(
        quasistatic::run(robot, trajectory, &options)
            .unwrap()
            .series,
        whole.series
    );
    for chunk in [1, 2, 7, 1000, 4096, 1 << 20] {
        let (series, summary) = chunked(robot, trajectory, &options, chunk);
        assert_eq!(
            series, whole.series,
            "{name} {friction:?}, chunks of {chunk}"
        );
        assert_eq!(summary, reference, "{name} {friction:?}, chunks of {chunk}");
    }
}

fn square(mode: &str) -> Value {
    json!({"mode": mode, "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0,
        "omega_max_rad_s": 1.0, "alpha_max_rad_s2": 2.0},
        "segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
            {"type": "line", "dx_m": -1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": -1.0}]})
}

#[test]
fn chunks_of_any_length_give_the_one_pass_series_and_summary() {
    let paper_c = scenarios::find("paperC-mecanum-square").unwrap().request();
    let robot = Robot::from_json(&paper_c.robot).unwrap();
    let trajectory = Trajectory::from_json(&paper_c.trajectory).unwrap();
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        check("paper C mecanum", &robot, &trajectory, friction);
    }

    // Motor groups and a gearbox (motor-side speed columns, MODEL.md 1).
    let skid = Robot::from_json(&json!({"name": "field skid", "mass_kg": 50.0,
        "layout": {"type": "skid_rect", "lx_m": 0.255, "ly_m": 0.275,
            "wheel_radius_m": 0.165, "wheel_mass_kg": 1.5, "motors": "per_side"},
        "motor": {"kt_nm_per_a": 0.05, "resistance_ohm": 0.5, "inductance_h": 0.001,
            "gear_ratio": 24.0, "gear_efficiency": 0.8, "current_limit_a": 1.0}}))
    .unwrap();
    assert_eq!(skid.motor_count(), 2);
    let diff = Trajectory::from_json(&square("differential")).unwrap();
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        check("grouped, geared skid", &skid, &diff, friction);
    }

    // Passive wheels (MODEL.md 3): casters' resistance at their shares of the load.
    let casters = Robot::from_json(&json!({
        "name": "diff-on-casters", "mass_kg": 4.0, "com_offset_x_m": 0.02,
        "wheels": [
            {"x_m": 0.0, "y_m": 0.115, "radius_m": 0.035, "mass_kg": 0.1},
            {"x_m": 0.0, "y_m": -0.115, "radius_m": 0.035, "mass_kg": 0.1},
            {"x_m": -0.12, "y_m": 0.0, "radius_m": 0.01, "passive": "ball_caster"},
            {"x_m": 0.12, "y_m": 0.0, "radius_m": 0.02, "passive": "caster"}
        ],
        "motors": [{"name": "left", "wheels": [0]}, {"name": "right", "wheels": [1]}],
        "friction": {"mu_rolling": 0.015, "mu_caster": 0.02},
        "motor": {"kt_nm_per_a": 0.9, "resistance_ohm": 8.0, "no_load_current_a": 0.1},
        "supply_v": 12.0
    }))
    .unwrap();
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        check("casters", &casters, &diff, friction);
    }

    // A commanded trajectory (its pose integrated sample by sample).
    let commanded = Trajectory::from_json(&json!({"mode": "omni", "commanded": [
        {"t_s": 0.0, "vx_m_s": 0.0, "vy_m_s": 0.0, "omega_rad_s": 0.0},
        {"t_s": 1.0, "vx_m_s": 0.4, "vy_m_s": 0.1, "omega_rad_s": 0.3},
        {"t_s": 2.5, "vx_m_s": -0.2, "vy_m_s": 0.3, "omega_rad_s": -0.5},
        {"t_s": 3.0, "vx_m_s": 0.0, "vy_m_s": 0.0, "omega_rad_s": 0.0}
    ]}))
    .unwrap();
    check("commanded", &robot, &commanded, FrictionModel::Contact);
}

#[test]
fn the_driver_s_limit_is_counted_over_every_chunk() {
    // The geared skid's 1 A limit is exceeded in many samples: the warning's count is
    // the whole run's, not the last chunk's.
    let skid = Robot::from_json(&json!({"name": "field skid", "mass_kg": 50.0,
        "layout": {"type": "skid_rect", "lx_m": 0.255, "ly_m": 0.275,
            "wheel_radius_m": 0.165, "wheel_mass_kg": 1.5},
        "motor": {"kt_nm_per_a": 0.05, "gear_ratio": 24.0, "current_limit_a": 1.0}}))
    .unwrap();
    let diff = Trajectory::from_json(&square("differential")).unwrap();
    let options = QuasiStaticOptions {
        friction: FrictionModel::Seed,
        sample_hz: 1000.0,
        supply_v: 12.0,
    };
    let whole = quasistatic::run(&skid, &diff, &options).unwrap();
    let limit_warning = |w: &[String]| {
        w.iter()
            .find(|w| w.contains("driver's limit"))
            .cloned()
            .expect("the limit is exceeded")
    };
    let expected = limit_warning(&whole.warnings);
    let (_, warnings) =
        quasistatic::run_chunked(&skid, &diff, &options, 333, &mut Scratch::default(), |_| {})
            .unwrap();
    assert_eq!(limit_warning(&warnings), expected);
}

/// A series of `len` samples with `motors` current columns and `wheels` rate columns of
/// signed, sign-changing values on an irregular time grid (a pseudo-random sequence, so
/// no two columns are alike).
fn synthetic_series(len: usize, motors: usize, wheels: usize) -> Series {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut series = Series::with_capacity(wheels, motors, len);
    let mut t = 0.0;
    for k in 0..len {
        series.t_s.push(t);
        t += 1e-3 * (1.0 + next());
        series.x_m.push(k as f64 * 1e-3 + 1e-4 * next());
        series.y_m.push(1e-4 * next());
        series.theta_rad.push(0.0);
        for c in &mut series.current_a {
            c.push(3.0 * next());
        }
        for c in &mut series.torque_nm {
            c.push(next());
        }
        for w in &mut series.wheel_rad_s {
            w.push(20.0 * next());
        }
        series.power_w.push(0.0);
    }
    series
}

/// The rows `range` of `series`, as a chunk.
fn rows(series: &Series, range: std::ops::Range<usize>) -> Series {
    let cut = |c: &Vec<f64>| c[range.clone()].to_vec();
    Series {
        t_s: cut(&series.t_s),
        x_m: cut(&series.x_m),
        y_m: cut(&series.y_m),
        theta_rad: cut(&series.theta_rad),
        wheel_rad_s: series.wheel_rad_s.iter().map(cut).collect(),
        torque_nm: series.torque_nm.iter().map(cut).collect(),
        current_a: series.current_a.iter().map(cut).collect(),
        power_w: cut(&series.power_w),
        ..Series::default()
    }
}

/// The summary of `series` accumulated `chunk` rows at a time, at `supply_v`.
fn accumulated(
    series: &Series,
    chunk: usize,
    supply_v: f64,
) -> omnisim::analysis::summary::Summary {
    let mut acc = SummaryAccumulator::new(&[]);
    for start in (0..series.len()).step_by(chunk) {
        acc.push(&rows(series, start..(start + chunk).min(series.len())));
    }
    acc.finish(supply_v, CostWeights::default())
}

/// The accumulator integrates its columns several at a time: with more motors and wheels
/// than one pass takes (6 and 7 here, and 1 to 5), any chunking still gives
/// `summarize`'s bits.
#[test]
fn many_motors_and_wheels_accumulate_to_the_one_pass_summary_bit_for_bit() {
    for (motors, wheels) in [(1, 1), (2, 3), (4, 4), (5, 5), (6, 7)] {
        let series = synthetic_series(1000, motors, wheels);
        let whole = json_of(&summarize(&series, 24.0, CostWeights::default()));
        for chunk in [1, 3, 256, 999, 1000, 4096] {
            let streamed = json_of(&accumulated(&series, chunk, 24.0));
            assert_eq!(
                streamed, whole,
                "{motors} motors, {wheels} wheels, chunk {chunk}"
            );
        }
    }
}

/// A scratch that keeps the sampled motion between runs (sweeps) gives every run the
/// summary of a fresh run: when consecutive runs share the trajectory and rate (the
/// cached motion is used), when the trajectory, its mode or the rate changes (it is
/// sampled again), when only a zero's sign differs (0.0 and −0.0 are not the same bits),
/// and for a run too long to keep (it streams).
#[test]
fn a_scratch_that_keeps_the_motion_gives_every_run_a_fresh_run_s_summary() {
    let mut requests: Vec<(String, SimRequest)> = Vec::new();
    // Consecutive runs change the robot only, the trajectory only (another scenario at
    // the same rate, or the same path driven in another mode), or the rate only.
    for hz in [1000.0, 777.0] {
        for sc in scenarios::all().into_iter().take(4) {
            for (mass, mode) in [
                (20.0, None),
                (35.5, None),
                (35.5, Some(DrivingMode::Differential)),
            ] {
                let mut r = sc.request();
                r.model = Some(ModelKind::QuasiStatic);
                r.sample_hz = Some(hz);
                r.mode = mode;
                r.robot["mass_kg"] = json!(mass);
                requests.push((format!("{} {mass} {mode:?} {hz}", sc.name), r));
            }
        }
    }
    // The same path from a start of −0.0 and of 0.0, then one over the cache's length.
    let mut zero = requests[0].1.clone();
    zero.trajectory["start"] = json!({"x_m": 0.0, "y_m": 0.0, "theta_deg": 0.0});
    let mut negative = zero.clone();
    negative.trajectory["start"]["theta_deg"] = json!(-0.0);
    requests.push(("start 0.0".into(), zero.clone()));
    requests.push(("start -0.0".into(), negative));
    requests.push(("start 0.0 again".into(), zero.clone()));
    let mut slower = zero;
    slower.sample_hz = Some(777.0);
    requests.push(("start 0.0 at 777 Hz".into(), slower));
    let mut long = requests[0].1.clone();
    long.sample_hz = Some(20_000.0);
    requests.push(("long".into(), long));
    requests.push(requests[0].clone());

    let mut scratch = Scratch::caching_motion();
    for (name, request) in &requests {
        let prepared = omnisim::simulation::prepare(request).unwrap();
        let samples = prepared.trajectory.sample_count(prepared.sample_hz);
        if name == "long" {
            assert!(samples > quasistatic::MOTION_CACHE_MAX_SAMPLES, "{samples}");
        }
        let cached =
            omnisim::simulation::run_summary_with(prepared, &Default::default(), &mut scratch)
                .unwrap()
                .unwrap();
        let fresh = simulate_summary(request).unwrap();
        assert_eq!(json_of(&cached.summary), json_of(&fresh.summary), "{name}");
        assert_eq!(cached.samples, fresh.samples, "{name}");
        assert_eq!(cached.warnings, fresh.warnings, "{name}");
    }
}

/// Bit-for-bit equality of trajectories: a copy is the same, a different zero's sign or
/// a different number is not.
#[test]
fn trajectories_are_the_same_only_to_the_last_bit() {
    let square = Trajectory::from_json(&json!({"mode": "differential",
        "segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0},
                     {"type": "rotate", "angle_deg": 90.0},
                     {"type": "arc", "radius_m": 0.5, "angle_deg": 45.0}]}))
    .unwrap();
    assert!(square.same_bits(&square.clone()));
    let at = |theta: f64| {
        Trajectory::from_json(
            &json!({"start": {"x_m": 0.0, "y_m": 0.0, "theta_deg": theta},
            "segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}]}),
        )
        .unwrap()
    };
    assert!(at(0.0).same_bits(&at(0.0)));
    assert!(!at(0.0).same_bits(&at(-0.0)));
    assert!(!at(0.0).same_bits(&at(1e-300)));
    let line = |mode: &str| {
        Trajectory::from_json(&json!({"mode": mode,
            "segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}]}))
        .unwrap()
    };
    assert!(line("omni").same_bits(&line("omni")));
    assert!(!line("omni").same_bits(&line("differential")));
    assert!(!line("omni").same_bits(&square));
}

/// Peaks are found four samples at a time: with zeros of both signs and a NaN among the
/// currents the accumulated summary is still `summarize`'s, number for number (compared
/// by their `Debug` text, which tells −0.0 and NaN apart).
#[test]
fn peaks_over_signed_zeros_and_nan_are_the_one_pass_peaks() {
    let mut series = synthetic_series(300, 4, 4);
    for (i, current) in series.current_a.iter_mut().enumerate() {
        for (k, c) in current.iter_mut().enumerate() {
            match (k + i) % 7 {
                0 => *c = -0.0,
                1 => *c = 0.0,
                _ => {}
            }
        }
    }
    series.current_a[2][150] = f64::NAN;
    let mut quiet = synthetic_series(40, 2, 2);
    for current in &mut quiet.current_a {
        current
            .iter_mut()
            .enumerate()
            .for_each(|(k, c)| *c = if k % 2 == 0 { -0.0 } else { 0.0 });
    }
    for series in [series, quiet] {
        let whole = format!("{:?}", summarize(&series, 12.0, CostWeights::default()));
        for chunk in [1, 5, 64, 300] {
            let streamed = format!("{:?}", accumulated(&series, chunk, 12.0));
            assert_eq!(streamed, whole, "chunk {chunk}");
        }
    }
}
