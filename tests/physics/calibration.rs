//! Calibration (MODEL.md 10): parameters recovered from logs that the dynamic model made
//! with known values (noise, offsets, a lag, dropped samples), standard errors that shrink
//! as the log lengthens, the identifiability warning for a collinear pair, and paper C's
//! joint fit of one floor and motor set for both robots.

use std::sync::atomic::AtomicBool;

use omnisim::analysis::calibration::{
    Calibration, CalibrationRequest, Case, CaseData, CaseMetrics, FitOptions, Monitor, Objective,
    ObjectiveKind, ParameterSpec, Prior, Problem, Progress, apply_path, calibrate,
};
use omnisim::analysis::csvlog::{LogOptions, ParsedLog, parse_log};
use omnisim::analysis::validation::{ValidationOptions, ValidationResult};
use omnisim::model::friction::FrictionModel;
use omnisim::scenarios;
use omnisim::simulation::{ModelKind, SimRequest, simulate};
use serde_json::{Value, json};

/// A small deterministic generator (xorshift64*) with Box-Muller normals.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// What a real log adds to the model: measured at t shows the model at t − lag, plus an
/// offset per channel and white noise; some samples are dropped.
struct LogSpec {
    lag_s: f64,
    offsets_a: [f64; 4],
    noise_a: f64,
    drop_fraction: f64,
    seed: u64,
}

fn interpolate(t: &[f64], y: &[f64], x: f64) -> f64 {
    if x <= t[0] {
        return y[0];
    }
    let k = t.partition_point(|&ti| ti <= x);
    if k >= t.len() {
        return y[y.len() - 1];
    }
    let w = (x - t[k - 1]) / (t[k] - t[k - 1]);
    y[k - 1] + w * (y[k] - y[k - 1])
}

/// A CSV log of `request` run with the true robot, read back by the project's parser.
fn make_log(request: &SimRequest, spec: &LogSpec) -> ParsedLog {
    let run = simulate(request).expect("the true model runs");
    let t = &run.series.t_s;
    let mut rng = Rng(spec.seed);
    let mut csv = String::from("time_s,M1,M2,M3,M4\n");
    for &tk in t {
        if rng.uniform() < spec.drop_fraction {
            continue;
        }
        csv.push_str(&format!("{tk}"));
        for m in 0..4 {
            let s = interpolate(t, &run.series.current_a[m], tk - spec.lag_s);
            let v = s + spec.offsets_a[m] + spec.noise_a * rng.normal();
            csv.push_str(&format!(",{v}"));
        }
        csv.push('\n');
    }
    parse_log(csv.as_bytes(), &LogOptions::default()).expect("the log parses")
}

fn mecanum() -> scenarios::Scenario {
    scenarios::find("paperC-mecanum-square").expect("bundled")
}

fn robot_with(base: &Value, values: &[(&str, f64)]) -> Value {
    let mut doc = base.clone();
    for (path, v) in values {
        apply_path(&mut doc, path, *v).unwrap();
    }
    doc
}

fn param(path: &str, min: f64, max: f64, start: f64) -> ParameterSpec {
    ParameterSpec {
        shared: Some(true),
        ..ParameterSpec::new(path, min, max, Some(start))
    }
}

fn run_problem(problem: &Problem) -> (Calibration, Vec<Progress>) {
    let cancel = AtomicBool::new(false);
    let seen = std::sync::Mutex::new(Vec::new());
    let on_progress = |p: Progress| seen.lock().unwrap().push(p);
    let monitor = Monitor {
        on_progress: &on_progress,
        cancel: &cancel,
    };
    let out = calibrate(problem, &monitor)
        .expect("the fit runs")
        .expect("not cancelled");
    (out, seen.into_inner().unwrap())
}

fn value(c: &Calibration, path: &str) -> (f64, f64) {
    let p = c
        .parameters
        .iter()
        .find(|p| p.path == path)
        .unwrap_or_else(|| panic!("{path} fitted"));
    (p.value, p.std_error.expect("determined"))
}

/// The truth of the recovery tests: a Mecanum robot under the contact law, whose rollers
/// spin only on the lateral sides, so μroller, I0 and Kt act on different parts of the
/// square.
const TRUTH: [(&str, f64); 3] = [
    ("friction.mu_roller", 0.06),
    ("motor.no_load_current_a", 0.08),
    ("motor.kt_nm_per_a", 0.62),
];

fn square_request(robot: Value, model: ModelKind, laps: usize) -> SimRequest {
    let s = mecanum();
    let mut trajectory = s.trajectory.clone();
    let sides = trajectory["segments"].as_array().unwrap().clone();
    let mut segments = vec![json!({"type": "hold", "duration_s": 0.3})];
    for _ in 0..laps {
        segments.extend(sides.iter().cloned());
    }
    segments.push(json!({"type": "hold", "duration_s": 0.3}));
    trajectory["segments"] = Value::Array(segments);
    SimRequest {
        robot,
        trajectory,
        model: Some(model),
        friction: Some(FrictionModel::Contact),
        supply_v: None,
        sample_hz: Some(500.0),
        mode: None,
        dynamic: None,
    }
}

fn log_case(request: &SimRequest, start_robot: Value, log: ParsedLog) -> Case {
    Case {
        name: "synthetic".into(),
        experiment_id: None,
        robot: start_robot,
        trajectory: request.trajectory.clone(),
        model: request.model.unwrap(),
        friction: request.friction.unwrap(),
        supply_v: None,
        sample_hz: request.sample_hz,
        dynamic: None,
        data: CaseData::Log(Box::new(log)),
        holdout: false,
    }
}

fn waveform_problem(cases: Vec<Case>, parameters: Vec<ParameterSpec>) -> Problem {
    Problem {
        cases,
        parameters,
        ties: Vec::new(),
        objective: Objective::Kind(ObjectiveKind::Waveform),
        options: FitOptions {
            validation: ValidationOptions {
                max_lag_s: 0.2,
                ..ValidationOptions::default()
            },
            threads: 2,
            ..FitOptions::default()
        },
    }
}

#[test]
fn the_dynamic_models_own_noisy_lagged_offset_log_is_fitted_back_within_two_standard_errors() {
    let base = mecanum().robot;
    let truth = robot_with(&base, &TRUTH);
    let request = square_request(truth, ModelKind::Dynamic, 1);
    let spec = LogSpec {
        lag_s: 0.046,
        offsets_a: [0.05, -0.03, 0.02, 0.04],
        noise_a: 0.03,
        drop_fraction: 0.05,
        seed: 7,
    };
    let log = make_log(&request, &spec);
    // Start away from the truth.
    let start = robot_with(
        &base,
        &[
            ("friction.mu_roller", 0.03),
            ("motor.no_load_current_a", 0.03),
            ("motor.kt_nm_per_a", 0.5),
        ],
    );
    let mut parameters = vec![
        param("friction.mu_roller", 0.0, 0.2, 0.03),
        param("motor.no_load_current_a", 0.0, 0.3, 0.03),
        param("motor.kt_nm_per_a", 0.3, 1.0, 0.5),
        param("lag_s", 0.0, 0.15, 0.02),
    ];
    for m in 1..=4 {
        parameters.push(param(&format!("offset.M{m}"), -0.2, 0.2, 0.0));
    }
    let problem = waveform_problem(vec![log_case(&request, start, log)], parameters);
    let (fit, progress) = run_problem(&problem);
    let mut truths: Vec<(String, f64)> = TRUTH.iter().map(|(p, v)| (p.to_string(), *v)).collect();
    truths.push(("lag_s".into(), spec.lag_s));
    for (m, o) in spec.offsets_a.iter().enumerate() {
        truths.push((format!("offset.M{}", m + 1), *o));
    }
    for (path, truth) in &truths {
        let (v, se) = value(&fit, path);
        assert!(
            (v - truth).abs() <= 2.0 * se,
            "{path}: fitted {v} ± {se}, truth {truth} ({:.1} standard errors off)",
            (v - truth).abs() / se
        );
        assert!(se < 0.1 * truth.abs().max(0.01), "{path}: σ {se} too wide");
    }
    // σ̂ from the residuals is the noise put in (white noise: an honest estimate).
    assert!(
        (fit.sigma - spec.noise_a).abs() < 0.1 * spec.noise_a,
        "σ̂ {}",
        fit.sigma
    );
    assert!(fit.cost.end < fit.cost.start);
    // The progress reports the cost falling to the end value.
    assert!(!progress.is_empty());
    assert!(progress.last().unwrap().cost <= progress[0].cost);
    // After the fit the waveform agrees to the noise.
    let omnisim::analysis::calibration::CaseMetrics::Validation(after) = &fit.cases[0].after else {
        panic!("a log case is validated");
    };
    for m in &after.motors {
        assert!(m.rmse_a < 1.2 * spec.noise_a, "{}: {}", m.motor, m.rmse_a);
    }
    // The fitted robot document carries the values.
    let robot = &fit.cases[0].robot;
    assert_eq!(
        robot["motor"]["kt_nm_per_a"].as_f64().unwrap(),
        value(&fit, "motor.kt_nm_per_a").0
    );
}

/// The standard errors of the quasi-static fit of `laps` laps of the square.
fn standard_errors(laps: usize) -> Vec<f64> {
    let base = mecanum().robot;
    let request = square_request(robot_with(&base, &TRUTH), ModelKind::QuasiStatic, laps);
    let spec = LogSpec {
        lag_s: 0.0,
        offsets_a: [0.0; 4],
        noise_a: 0.03,
        drop_fraction: 0.0,
        seed: 11 + laps as u64,
    };
    let log = make_log(&request, &spec);
    let problem = Problem {
        options: FitOptions {
            validation: ValidationOptions {
                max_lag_s: 0.0,
                ..ValidationOptions::default()
            },
            threads: 2,
            ..FitOptions::default()
        },
        ..waveform_problem(
            vec![log_case(&request, base.clone(), log)],
            vec![
                param("friction.mu_roller", 0.0, 0.2, 0.03),
                param("motor.no_load_current_a", 0.0, 0.3, 0.03),
                param("motor.kt_nm_per_a", 0.3, 1.0, 0.5),
            ],
        )
    };
    let (fit, _) = run_problem(&problem);
    for (path, truth) in TRUTH {
        let (v, se) = value(&fit, path);
        assert!(
            (v - truth).abs() <= 3.0 * se,
            "{laps} laps, {path}: {v} ± {se} vs {truth}"
        );
    }
    TRUTH.iter().map(|(p, _)| value(&fit, p).1).collect()
}

#[test]
fn standard_errors_shrink_as_the_log_lengthens() {
    let one = standard_errors(1);
    let four = standard_errors(4);
    for ((path, _), (a, b)) in TRUTH.iter().zip(one.iter().zip(&four)) {
        // Four times the samples: half the standard error (white noise), within 25 %.
        let ratio = b / a;
        assert!(
            (0.375..0.625).contains(&ratio),
            "{path}: σ {a} over one lap, {b} over four (ratio {ratio})"
        );
    }
}

/// μr 0.03 and I0 0.05 A on a constant-speed straight line, quasi-static: both add a
/// constant current, so the model cannot tell them apart. The fit starts at 0.05 and 0.1.
fn constant_speed_line_problem() -> Problem {
    let base = mecanum().robot;
    let truth = robot_with(
        &base,
        &[
            ("friction.mu_rolling", 0.03),
            ("motor.no_load_current_a", 0.05),
        ],
    );
    let commanded: Vec<Value> = (0..=50)
        .map(|k| json!({"t_s": k as f64 * 0.1, "vx_m_s": 0.4, "vy_m_s": 0.0, "omega_rad_s": 0.0}))
        .collect();
    let request = SimRequest {
        robot: truth,
        trajectory: json!({"commanded": commanded}),
        model: Some(ModelKind::QuasiStatic),
        friction: Some(FrictionModel::Contact),
        supply_v: None,
        sample_hz: Some(200.0),
        mode: None,
        dynamic: None,
    };
    let spec = LogSpec {
        lag_s: 0.0,
        offsets_a: [0.0; 4],
        noise_a: 0.03,
        drop_fraction: 0.0,
        seed: 3,
    };
    let log = make_log(&request, &spec);
    let mut problem = waveform_problem(
        vec![log_case(&request, base, log)],
        vec![
            param("friction.mu_rolling", 0.0, 0.2, 0.05),
            param("motor.no_load_current_a", 0.0, 0.3, 0.1),
        ],
    );
    problem.options.validation.max_lag_s = 0.0;
    problem
}

#[test]
fn rolling_resistance_and_no_load_current_on_a_constant_speed_line_are_flagged_as_not_identifiable()
{
    let problem = constant_speed_line_problem();
    let (fit, _) = run_problem(&problem);
    assert!(
        fit.warnings
            .iter()
            .any(|w| w.contains("near singular") || w.contains("correlated")),
        "{:?}",
        fit.warnings
    );
    // What the data do determine is the constant current both make: the fit reproduces it.
    let omnisim::analysis::calibration::CaseMetrics::Validation(after) = &fit.cases[0].after else {
        panic!()
    };
    for m in &after.motors {
        assert!(m.bias_a.abs() < 0.01, "{}: bias {}", m.motor, m.bias_a);
    }
}

fn figures() -> Value {
    serde_json::from_str(include_str!("../data/seed-figures.json")).unwrap()
}

fn measured(table: &str) -> Vec<f64> {
    let f = figures();
    ["M1", "M2", "M3", "M4"]
        .iter()
        .map(|m| f[table]["measured_current_A"][m].as_f64().unwrap())
        .collect()
}

/// Paper C's joint fit as the scenarios record it (`omnisim calibrate
/// tests/data/paperC-joint-fit.json`): one contact law, one floor and motor set, fitted to
/// both robots' measured per-motor means of Tables 5-6 (checked against the seed figures
/// below), each weighed with a 2 % uncertainty of its robot's mean.
pub fn paper_c_problem() -> Problem {
    let request: CalibrationRequest =
        serde_json::from_str(include_str!("../data/paperC-joint-fit.json")).unwrap();
    for (case, table) in request.cases.iter().zip([
        "paperC_table5_omni_balance",
        "paperC_table6_mecanum_balance",
    ]) {
        let m = case.measured.as_ref().unwrap();
        assert_eq!(m.mean_abs_current_a, measured(table), "{table}");
        let mean = m.mean_abs_current_a.iter().sum::<f64>() / 4.0;
        assert!((m.uncertainty_a - 0.02 * mean).abs() < 1e-4);
    }
    request
        .into_problem(|_, _, path| Err(omnisim::model::error::ModelError::invalid(path, "no log")))
        .unwrap()
}

#[test]
fn the_bundled_paper_c_scenarios_carry_the_fit_of_their_own_wheel_type_and_one_friction_law() {
    let (fit, _) = run_problem(&paper_c_problem());
    for (case, name) in fit
        .cases
        .iter()
        .zip(["paperC-omni-square", "paperC-mecanum-square"])
    {
        let s = scenarios::find(name).unwrap();
        assert_eq!(s.friction, Some(FrictionModel::Contact), "{name}");
        for p in &fit.parameters {
            let fitted = omnisim::analysis::calibration::read_path(&case.robot, &p.path).unwrap();
            let v = omnisim::analysis::calibration::read_path(&s.robot, &p.path).unwrap();
            assert!(
                (v - fitted).abs() <= 1e-3 * fitted.abs() + 1e-5,
                "{name} {}: scenario {v}, fit {fitted}",
                p.path
            );
            let why = s.assumptions[&format!("robot.{}", p.path)]
                .as_str()
                .unwrap();
            assert!(
                why.contains("paperC-joint-fit.json"),
                "{name} {}: {why}",
                p.path
            );
            assert!(why.contains('±'), "{name} {}: the σ is said: {why}", p.path);
        }
    }
}

/// The omni/Mecanum current ratio of the paper C square under one contact law.
fn omni_over_mecanum(values: &[(&str, f64)]) -> f64 {
    let total = |name: &str| {
        let s = scenarios::find(name).unwrap();
        let mut r = s.request();
        r.robot = robot_with(&s.robot, values);
        r.friction = Some(FrictionModel::Contact);
        r.model = Some(ModelKind::QuasiStatic);
        simulate(&r).unwrap().summary.total.mean_abs_current_a
    };
    total("paperC-omni-square") / total("paperC-mecanum-square")
}

/// Why the joint fit cannot reach 2 % on both robots (MODEL.md 2-4): on the square, an
/// omni X wheel turns at v/(√2 r) where a Mecanum wheel turns at v/r, so per unit of
/// body force or of roller loss its torque, hence its current, is at most √2 times the
/// Mecanum wheel's (virtual work: τ·φ̇ = F·q̇); rolling resistance, I0 and viscous terms
/// give a ratio of 1 or less, and an omni wheel's friction and inertia partly cancel
/// while it brakes. Paper C measured 2.16 / 1.48 = 1.46 A/A.
#[test]
fn no_floor_and_motor_set_of_one_contact_law_gives_omni_over_mecanum_above_root_two() {
    let mut highest: f64 = 0.0;
    for mu_rolling in [0.0, 0.05] {
        for mu_roller in [0.0, 0.03, 0.06, 0.15] {
            for i0 in [0.0, 0.1] {
                for kt in [0.3, 0.9] {
                    let ratio = omni_over_mecanum(&[
                        ("friction.mu_rolling", mu_rolling),
                        ("friction.mu_roller", mu_roller),
                        ("motor.no_load_current_a", i0),
                        ("motor.kt_nm_per_a", kt),
                    ]);
                    assert!(
                        ratio <= std::f64::consts::SQRT_2,
                        "μr {mu_rolling}, μroller {mu_roller}, I0 {i0}, Kt {kt}: ratio {ratio}"
                    );
                    highest = highest.max(ratio);
                }
            }
        }
    }
    assert!(highest < 2.16 / 1.48, "highest ratio {highest}");
}

/// Paper C's problem with every loss shared by both robots (the old "one parameter set":
/// μr, μroller, I0 and Kt, no priors): it stays under the √2 ceiling above, so it cannot
/// reach both measured totals, and it pushes μr and I0 to their bounds (MODEL.md 10).
#[test]
fn paper_c_with_every_loss_shared_stays_under_the_root_two_ceiling_and_fails() {
    let mut problem = paper_c_problem();
    for p in &mut problem.parameters {
        p.shared = Some(true);
        p.prior = None;
    }
    problem
        .parameters
        .push(param("motor.kt_nm_per_a", 0.2, 1.5, 0.573));
    let (fit, _) = run_problem(&problem);
    let errors: Vec<f64> = fit
        .cases
        .iter()
        .map(|case| {
            let omnisim::analysis::calibration::CaseMetrics::Means(after) = &case.after else {
                panic!("a means case")
            };
            after.total.balance.current_error_pct.unwrap()
        })
        .collect();
    // Error = (measured − simulated)/measured: the omni robot under-, the Mecanum robot
    // over-estimated, by about the same share (the fit weighs them alike).
    assert!(errors[0] > 0.0 && errors[1] < 0.0, "{errors:?}");
    let ratio_sim = 2.16 * (1.0 - errors[0] / 100.0) / (1.48 * (1.0 - errors[1] / 100.0));
    assert!(ratio_sim <= std::f64::consts::SQRT_2 + 1e-6, "{ratio_sim}");
    // 1.46 measured against at most √2: at least one total misses by more than 1.5 %.
    assert!(errors[0].abs().max(errors[1].abs()) > 1.5, "{errors:?}");
    assert_eq!(fit.verdict, "failed", "{:?}", fit.verdict_reasons);
    assert!(
        fit.parameters.iter().any(|p| p.at_bound),
        "{:?}",
        fit.parameters
    );
    let (a, b) = (&fit.cases[0].robot, &fit.cases[1].robot);
    assert_eq!(a["friction"], b["friction"]);
    assert_eq!(a["motor"], b["motor"]);
}

/// Paper C with physical values under one law (MODEL.md 10): the floor (μr) and the
/// motor (I0, with a data sheet's prior) shared, μroller per wheel type, the contact law
/// for both robots: both measured totals of Tables 5-6 within 2 %, every fitted value
/// inside its bounds, every σ finite, and the verdict `ok`.
#[test]
fn paper_c_fits_both_totals_within_two_percent_with_physical_values_under_one_law() {
    let (fit, _) = run_problem(&paper_c_problem());
    let f = figures();
    for (case, table) in fit.cases.iter().zip([
        "paperC_table5_omni_balance",
        "paperC_table6_mecanum_balance",
    ]) {
        let total = f[table]["measured_current_A"]["total"].as_f64().unwrap();
        let omnisim::analysis::calibration::CaseMetrics::Means(after) = &case.after else {
            panic!("a means case")
        };
        let sim = after.total.balance.simulated_mean_abs_a;
        assert!(
            (sim - total).abs() / total < 0.02,
            "{}: {sim} A vs measured {total} A",
            case.name
        );
    }
    assert_eq!(fit.verdict, "ok", "{:?}", fit.verdict_reasons);
    for p in &fit.parameters {
        assert!(
            !p.at_bound,
            "{} ({}) at its bound: {}",
            p.path, p.of, p.value
        );
        assert!(
            p.value > 0.0,
            "{} ({}) is not physical: {}",
            p.path,
            p.of,
            p.value
        );
        let se = p
            .std_error
            .unwrap_or_else(|| panic!("{} ({}) has a σ", p.path, p.of));
        assert!(se.is_finite() && se > 0.0);
        // The interval never crosses into negative values.
        assert!(p.ci95.unwrap()[0] >= 0.0, "{:?}", p.ci95);
    }
    // What belongs to what: one floor, one motor, two wheel types.
    let owner = |path: &str| -> Vec<(String, String)> {
        fit.parameters
            .iter()
            .filter(|p| p.path == path)
            .map(|p| (p.belongs_to.clone(), p.of.clone()))
            .collect()
    };
    assert_eq!(owner("friction.mu_rolling").len(), 1);
    assert_eq!(owner("friction.mu_rolling")[0].0, "floor");
    assert_eq!(owner("motor.no_load_current_a")[0].0, "motor");
    let rollers = owner("friction.mu_roller");
    assert_eq!(rollers.len(), 2, "{rollers:?}");
    assert!(rollers.contains(&("wheel_type".into(), "omni".into())));
    assert!(rollers.contains(&("wheel_type".into(), "mecanum".into())));
    let (a, b) = (&fit.cases[0].robot, &fit.cases[1].robot);
    assert_eq!(a["motor"], b["motor"]);
    assert_eq!(a["friction"]["mu_rolling"], b["friction"]["mu_rolling"]);
    assert_ne!(a["friction"]["mu_roller"], b["friction"]["mu_roller"]);
    // Ke follows Kt (the tie), so the robot stays an SI motor.
    assert_eq!(a["motor"]["ke_v_s_per_rad"], a["motor"]["kt_nm_per_a"]);
    // The prior is reported apart from the data's cost.
    assert!(fit.prior_cost.is_finite());
    assert!(fit.parameters.iter().any(|p| p.prior.is_some()));
}

/// Published means are per motor: a two-motor skid-steer robot (each side's motor drives
/// both wheels of its side) is fitted to two means, and its no-load current comes back
/// from the means its own quasi-static run at a known value gives.
#[test]
fn a_two_motor_robot_is_fitted_to_two_published_means() {
    let s = scenarios::find("example-skid2-field-square").expect("bundled");
    let mut truth = s.request();
    truth.model = Some(ModelKind::QuasiStatic);
    apply_path(&mut truth.robot, "motor.no_load_current_a", 0.35).unwrap();
    let run = simulate(&truth).expect("the true model runs");
    let means: Vec<f64> = run
        .summary
        .motors
        .iter()
        .map(|m| m.mean_abs_current_a)
        .collect();
    assert_eq!(means.len(), 2, "two motors for four wheels");
    let case = Case {
        name: "skid2".into(),
        experiment_id: None,
        robot: s.request().robot,
        trajectory: truth.trajectory.clone(),
        model: ModelKind::QuasiStatic,
        friction: truth.friction.unwrap_or(FrictionModel::Seed),
        supply_v: None,
        sample_hz: truth.sample_hz,
        dynamic: None,
        data: CaseData::Means(omnisim::analysis::calibration::MeasuredMeans {
            mean_abs_current_a: means,
            uncertainty_a: 0.01,
        }),
        holdout: false,
    };
    let problem = Problem {
        cases: vec![case],
        parameters: vec![param("motor.no_load_current_a", 0.0, 2.0, 0.1)],
        ties: Vec::new(),
        objective: Objective::Kind(ObjectiveKind::Means),
        options: FitOptions::default(),
    };
    let (fit, _) = run_problem(&problem);
    let (i0, _) = value(&fit, "motor.no_load_current_a");
    assert!((i0 - 0.35).abs() < 1e-3, "I0 = {i0} A, truth 0.35 A");
}

/// `make_log` with sensors that report |I| (the common case of real logs, MODEL.md 7),
/// their white noise added after the magnitude (the ADC's). A sensor that rectifies its
/// own noise, |I + ε|, reads high near every zero crossing: that bias (μroller 0.5 % high
/// here at σ = 30 mA) is not in the model, and the fit would carry it.
fn make_unsigned_log(request: &SimRequest, noise_a: f64, seed: u64) -> ParsedLog {
    let run = simulate(request).expect("the true model runs");
    let mut rng = Rng(seed);
    let mut csv = String::from("time_s,M1,M2,M3,M4\n");
    for (k, tk) in run.series.t_s.iter().enumerate() {
        csv.push_str(&format!("{tk}"));
        for m in 0..4 {
            let v = run.series.current_a[m][k].abs() + noise_a * rng.normal();
            csv.push_str(&format!(",{v}"));
        }
        csv.push('\n');
    }
    parse_log(csv.as_bytes(), &LogOptions::default()).expect("the log parses")
}

fn start_robot() -> Value {
    robot_with(
        &mecanum().robot,
        &[
            ("friction.mu_roller", 0.03),
            ("motor.no_load_current_a", 0.03),
            ("motor.kt_nm_per_a", 0.5),
        ],
    )
}

fn truth_parameters() -> Vec<ParameterSpec> {
    vec![
        param("friction.mu_roller", 0.0, 0.2, 0.03),
        param("motor.no_load_current_a", 0.0, 0.3, 0.03),
        param("motor.kt_nm_per_a", 0.3, 1.0, 0.5),
    ]
}

fn after_validation(c: &omnisim::analysis::calibration::CaseResult) -> &ValidationResult {
    match &c.after {
        CaseMetrics::Validation(v) => v,
        CaseMetrics::Means(_) => panic!("a log case is validated"),
    }
}

fn before_validation(c: &omnisim::analysis::calibration::CaseResult) -> &ValidationResult {
    match &c.before {
        CaseMetrics::Validation(v) => v,
        CaseMetrics::Means(_) => panic!("a log case is validated"),
    }
}

/// Issue 24, item 1: the fit's residual takes the validation's sign. A log of known
/// parameters whose sensors report |I| (the Mecanum square reverses every wheel) is
/// fitted back to the truth within ±2σ, with the mean current within 2 %; compared signed
/// (the old residual) the same fit does not find the truth.
#[test]
fn an_unsigned_log_of_known_parameters_is_fitted_back_to_the_truth() {
    let truth = robot_with(&mecanum().robot, &TRUTH);
    let request = square_request(truth, ModelKind::QuasiStatic, 1);
    let log = make_unsigned_log(&request, 0.03, 5);
    let mut problem = waveform_problem(
        vec![log_case(&request, start_robot(), log.clone())],
        truth_parameters(),
    );
    problem.options.validation.max_lag_s = 0.0;
    let (fit, _) = run_problem(&problem);
    let after = after_validation(&fit.cases[0]);
    assert_eq!(after.current_sign, "magnitude", "{:?}", after.warnings);
    for (path, truth) in TRUTH {
        let (v, se) = value(&fit, path);
        assert!(
            (v - truth).abs() <= 2.0 * se,
            "{path}: fitted {v} ± {se}, truth {truth}"
        );
    }
    let err = after.total.balance.current_error_pct.unwrap();
    assert!(err.abs() < 2.0, "mean current off by {err} %");
    assert_eq!(fit.verdict, "ok", "{:?}", fit.verdict_reasons);

    // The same log compared as signed values: the residual s − m of a reversing motor
    // against |I| cannot vanish, and the fit misses the truth.
    problem.options.validation.current_sign = omnisim::analysis::validation::CurrentSign::Signed;
    let (signed, _) = run_problem(&problem);
    let missed = TRUTH.iter().any(|(path, truth)| {
        let p = signed.parameters.iter().find(|p| p.path == *path).unwrap();
        p.at_bound
            || p.std_error
                .is_none_or(|se| (p.value - truth).abs() > 2.0 * se)
    });
    assert!(missed, "{:?}", signed.parameters);
}

/// Issue 24, item 4: one robot, four parameters, four published means that the model
/// makes equal: the data determine one combination. No parameter gets a standard error,
/// the rank says 1, and the determined combination is reported with a finite σ.
#[test]
fn a_rank_deficient_fit_reports_no_standard_error_and_the_determined_combination() {
    let mut problem = paper_c_problem();
    problem.cases.truncate(1);
    problem.ties.clear();
    problem.parameters = vec![
        param("friction.mu_rolling", 0.0, 0.2, 0.02),
        param("friction.mu_roller", 0.0, 0.3, 0.04),
        param("motor.no_load_current_a", 0.0, 0.6, 0.1),
        param("motor.kt_nm_per_a", 0.2, 1.5, 0.573),
    ];
    let (fit, _) = run_problem(&problem);
    assert_eq!(fit.rank, 1, "{:?}", fit.warnings);
    for p in &fit.parameters {
        assert!(p.std_error.is_none(), "{}: σ {:?}", p.path, p.std_error);
        assert!(p.ci95.is_none());
    }
    assert!(!fit.combinations.is_empty(), "{:?}", fit.warnings);
    for c in &fit.combinations {
        assert!(c.std_error.is_finite() && c.std_error > 0.0, "{c:?}");
        assert!(c.parameters.len() >= 2, "{c:?}");
        // The combination holds at the fitted values.
        let at: f64 = c
            .parameters
            .iter()
            .zip(&c.coefficients)
            .map(|(name, w)| w * value_of(&fit, name))
            .sum();
        assert!(
            (at - c.value).abs() <= 1e-9 * c.value.abs().max(1.0),
            "{c:?}"
        );
    }
    assert!(
        fit.warnings.iter().any(|w| w.contains("do not determine")),
        "{:?}",
        fit.warnings
    );
}

fn value_of(fit: &Calibration, label: &str) -> f64 {
    fit.parameters
        .iter()
        .find(|p| p.path == label)
        .map(|p| p.value)
        .unwrap_or_else(|| panic!("{label}"))
}

/// The constant-speed line (μr and I0 both a constant current): exactly collinear in the
/// quasi-static model. Alone, neither is determined and their combination is; with a
/// prior on I0 (a data sheet's value) both are determined and μr comes back.
#[test]
fn a_prior_determines_what_the_data_alone_cannot() {
    let mut problem = constant_speed_line_problem();
    let (alone, _) = run_problem(&problem);
    assert_eq!(alone.rank, 1, "{:?}", alone.warnings);
    assert!(alone.parameters.iter().all(|p| p.std_error.is_none()));
    let combination = alone
        .combinations
        .iter()
        .find(|c| c.parameters.len() == 2)
        .expect("the determined combination");
    assert!(combination.std_error.is_finite());

    problem.parameters[1].prior = Some(Prior {
        mean: 0.05,
        sd: 0.005,
        source: Some("a data sheet".into()),
    });
    let (with_prior, _) = run_problem(&problem);
    assert_eq!(with_prior.rank, 2, "{:?}", with_prior.warnings);
    let (mu, se) = value(&with_prior, "friction.mu_rolling");
    assert!((mu - 0.03).abs() <= 2.0 * se, "μr {mu} ± {se}");
    let (i0, se_i0) = value(&with_prior, "motor.no_load_current_a");
    // The prior's σ bounds what the posterior can know of I0.
    assert!(se_i0 <= 0.005 * 1.0001, "{i0} ± {se_i0}");
    assert!(with_prior.prior_cost.is_finite());
    assert_eq!(with_prior.verdict, "ok", "{:?}", with_prior.verdict_reasons);
}

/// A prior that contradicts the data (a wrong data sheet, tightly stated) pulls the fit
/// away from what the log says: the fitted case ends worse than it began, and the answer
/// says so in words with a failed verdict instead of "converged".
#[test]
fn a_fit_that_ends_worse_on_its_data_than_it_began_fails_in_plain_words() {
    let truth = robot_with(&mecanum().robot, &TRUTH);
    let request = square_request(truth.clone(), ModelKind::QuasiStatic, 1);
    let log = make_log(
        &request,
        &LogSpec {
            lag_s: 0.0,
            offsets_a: [0.0; 4],
            noise_a: 0.03,
            drop_fraction: 0.0,
            seed: 21,
        },
    );
    let mut parameters = truth_parameters();
    for (p, (_, v)) in parameters.iter_mut().zip(TRUTH) {
        p.start = Some(v);
    }
    parameters[1].prior = Some(Prior {
        mean: 0.25,
        sd: 0.001,
        source: None,
    });
    let mut problem = waveform_problem(vec![log_case(&request, truth, log)], parameters);
    problem.options.validation.max_lag_s = 0.0;
    let (fit, _) = run_problem(&problem);
    assert_eq!(fit.verdict, "failed");
    assert!(
        fit.verdict_reasons.iter().any(|r| r.contains("worse")),
        "{:?}",
        fit.verdict_reasons
    );
    let (b, a) = (
        before_validation(&fit.cases[0]),
        after_validation(&fit.cases[0]),
    );
    assert!(a.motors[0].rmse_a > b.motors[0].rmse_a);
}

/// Issue 24, item 5 and 7: several runs of one robot (known parameters, unsigned
/// sensors). Fitted on one, the others are predicted: held out, not fitted, and the
/// prediction with the fitted values is better than before and agrees to about the
/// noise.
#[test]
fn a_fit_on_one_run_predicts_the_held_out_runs_of_the_same_robot() {
    let truth = robot_with(&mecanum().robot, &TRUTH);
    let square = square_request(truth.clone(), ModelKind::QuasiStatic, 1);
    let mut diagonal = square.clone();
    diagonal.trajectory["segments"] = json!([
        {"type": "hold", "duration_s": 0.3},
        {"type": "line", "dx_m": 0.8, "dy_m": 0.5},
        {"type": "line", "dx_m": -0.8, "dy_m": -0.5},
        {"type": "hold", "duration_s": 0.3}
    ]);
    let mut turn = square.clone();
    turn.trajectory["segments"] = json!([
        {"type": "hold", "duration_s": 0.3},
        {"type": "rotate", "angle_deg": 170.0},
        {"type": "line", "dx_m": 0.0, "dy_m": 0.7},
        {"type": "hold", "duration_s": 0.3}
    ]);
    let mut cases = Vec::new();
    for (k, request) in [&square, &diagonal, &turn].into_iter().enumerate() {
        let log = make_unsigned_log(request, 0.03, 40 + k as u64);
        let mut case = log_case(request, start_robot(), log);
        case.name = format!("run {k}");
        case.holdout = k > 0;
        cases.push(case);
    }
    let mut problem = waveform_problem(cases, truth_parameters());
    problem.options.validation.max_lag_s = 0.0;
    let (fit, _) = run_problem(&problem);
    assert_eq!(fit.verdict, "ok", "{:?}", fit.verdict_reasons);
    for (path, truth) in TRUTH {
        let (v, se) = value(&fit, path);
        assert!(
            (v - truth).abs() <= 2.0 * se,
            "{path}: {v} ± {se} vs {truth}"
        );
    }
    assert!(!fit.cases[0].holdout);
    for case in &fit.cases[1..] {
        assert!(case.holdout, "{}", case.name);
        let (b, a) = (before_validation(case), after_validation(case));
        for (mb, ma) in b.motors.iter().zip(&a.motors) {
            assert!(
                ma.rmse_a < mb.rmse_a,
                "{} {}: {} → {}",
                case.name,
                ma.motor,
                mb.rmse_a,
                ma.rmse_a
            );
            assert!(
                ma.rmse_a < 1.5 * 0.03,
                "{} {}: {}",
                case.name,
                ma.motor,
                ma.rmse_a
            );
        }
        let err = a.total.balance.current_error_pct.unwrap();
        assert!(err.abs() < 2.0, "{}: {err} %", case.name);
        // The held-out robot carries the fitted values.
        assert_eq!(case.robot["motor"], fit.cases[0].robot["motor"]);
    }
}

/// `ties`: Ke follows a fitted Kt, so the fitted robot is an SI motor and its dynamic run
/// has no "Ke differs from Kt" warning.
#[test]
fn a_tied_back_emf_constant_follows_the_fitted_torque_constant() {
    let truth = robot_with(&mecanum().robot, &TRUTH);
    let request = square_request(truth, ModelKind::QuasiStatic, 1);
    let log = make_unsigned_log(&request, 0.03, 8);
    let mut start = start_robot();
    apply_path(&mut start, "motor.ke_v_s_per_rad", 0.5).unwrap();
    let mut problem = waveform_problem(vec![log_case(&request, start, log)], truth_parameters());
    problem.options.validation.max_lag_s = 0.0;
    problem.ties = vec![
        omnisim::analysis::calibration::Tie::parse("motor.ke_v_s_per_rad = motor.kt_nm_per_a")
            .unwrap(),
    ];
    let (fit, _) = run_problem(&problem);
    let robot = &fit.cases[0].robot;
    assert_eq!(
        robot["motor"]["ke_v_s_per_rad"],
        robot["motor"]["kt_nm_per_a"]
    );
    assert!((robot["motor"]["kt_nm_per_a"].as_f64().unwrap() - 0.5).abs() > 0.01);
    let mut dynamic = request.clone();
    dynamic.robot = robot.clone();
    dynamic.model = Some(ModelKind::Dynamic);
    let run = simulate(&dynamic).unwrap();
    assert!(
        !run.warnings.iter().any(|w| w.contains("Ke differs")),
        "{:?}",
        run.warnings
    );
}

/// Bounds come from physics (MODEL.md 10): a friction coefficient's or a no-load
/// current's lower bound below zero is refused, naming the field.
#[test]
fn bounds_below_the_physical_floor_are_refused_with_their_path() {
    let truth = robot_with(&mecanum().robot, &TRUTH);
    let request = square_request(truth, ModelKind::QuasiStatic, 1);
    let log = make_unsigned_log(&request, 0.03, 9);
    let mut parameters = truth_parameters();
    parameters[0].min = -0.1;
    let problem = waveform_problem(vec![log_case(&request, start_robot(), log)], parameters);
    let err = problem.check().unwrap_err().to_string();
    assert!(err.contains("parameters[0].min"), "{err}");
}

/// Robot documents may name their floor, motor and wheel type (MODEL.md 10): two robots on
/// two named floors get a μr each, one motor by name is shared even where the documents
/// differ in a field that is not fitted, and `group` names its cases explicitly.
#[test]
fn named_floors_motors_and_groups_decide_what_is_shared() {
    let mut problem = paper_c_problem();
    problem.cases[0].robot["floor"] = json!("linoleum");
    problem.cases[1].robot["floor"] = json!("carpet");
    for case in &mut problem.cases {
        case.robot["motor"]["name"] = json!("37 mm 12 V gearmotor");
    }
    problem.cases[1].robot["motor"]["inductance_h"] = json!(0.003);
    let (fit, _) = run_problem(&problem);
    let of = |path: &str| -> Vec<String> {
        fit.parameters
            .iter()
            .filter(|p| p.path == path)
            .map(|p| p.of.clone())
            .collect()
    };
    assert_eq!(of("friction.mu_rolling"), ["linoleum", "carpet"]);
    assert_eq!(of("motor.no_load_current_a"), ["37 mm 12 V gearmotor"]);
    let i0 = fit
        .parameters
        .iter()
        .find(|p| p.path == "motor.no_load_current_a")
        .unwrap();
    assert_eq!(i0.cases, [0, 1]);
    assert_eq!(
        fit.cases[0].robot["motor"]["no_load_current_a"],
        fit.cases[1].robot["motor"]["no_load_current_a"]
    );
    // Without names, motors that differ in a field that is not fitted are two motors.
    let mut unnamed = paper_c_problem();
    unnamed.cases[1].robot["motor"]["inductance_h"] = json!(0.003);
    let (fit, _) = run_problem(&unnamed);
    assert_eq!(
        fit.parameters
            .iter()
            .filter(|p| p.path == "motor.no_load_current_a")
            .count(),
        2
    );
    // An explicit group: μroller of the Mecanum case only; the omni robot keeps its own.
    let mut grouped = paper_c_problem();
    grouped.parameters[1].group = Some(vec![1]);
    let (fit, _) = run_problem(&grouped);
    let roller: Vec<_> = fit
        .parameters
        .iter()
        .filter(|p| p.path == "friction.mu_roller")
        .collect();
    assert_eq!(roller.len(), 1);
    assert_eq!(roller[0].belongs_to, "group");
    assert_eq!(roller[0].cases, [1]);
    assert_eq!(
        fit.cases[0].robot["friction"]["mu_roller"],
        grouped.cases[0].robot["friction"]["mu_roller"]
    );
}
