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
use omnisim::model::trajectory::Trajectory;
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
