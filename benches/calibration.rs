//! Issue 14's performance target: a 4-parameter waveform fit (μroller, I0, Kt and the
//! lag) of one 10 s, 1 kHz log of the paper C Mecanum square, on one thread: ≤ 0.5 s
//! with the quasi-static model, ≤ 10 s with the dynamic one. Prints the iterations, the
//! model evaluations and, as the baseline measured in the same command, the time of one
//! model evaluation.
//!
//! Issue 31 item 5 (fewer model evaluations): also paper C's joint fit of the published
//! means (`tests/data/paperC-joint-fit.json`: three parameters, two with priors, two
//! passes) and the same with every loss shared and Kt fitted (μr and I0 end at their
//! lower bounds: the approach to a bound), each with its evaluation count, iterations,
//! time and why the optimiser stopped. Every problem is fitted by the optimiser before
//! issue 31 (`Solver::SineMinpack`) and today's (`Solver::Projected`), alternately, in
//! the same command: the baseline.
//!
//! `cargo bench --bench calibration`; `OMNISIM_BENCH_ONLY=quasi_static`, `dynamic` or
//! `paper_c` runs one part (`scipy`: scipy's `least_squares` on the same residual
//! functions, with its model runs against ours; `OMNISIM_BENCH_SCIPY_QUICK=1` leaves the
//! dynamic fit out); `OMNISIM_BENCH_RUNS=N` fits each N times (default 5, 2 and 5).

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde_json::{Value, json};

use omnisim::analysis::calibration::{
    Calibration, CalibrationRequest, Case, CaseData, FitOptions, Monitor, Objective, ObjectiveKind,
    ParameterSpec, Problem, ResidualFunction, Solver, apply_path, calibrate,
};
use omnisim::analysis::csvlog::{LogOptions, parse_log};
use omnisim::analysis::validation::ValidationOptions;
use omnisim::model::error::ModelError;
use omnisim::model::friction::FrictionModel;
use omnisim::scenarios;
use omnisim::simulation::{ModelKind, SimRequest, simulate};

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

/// The log: the model at the true values, 30 ms late, with a deterministic pseudo-noise
/// of about 0.03 A rms.
fn log_of(request: &SimRequest) -> omnisim::analysis::csvlog::ParsedLog {
    let run = simulate(request).expect("the true model runs");
    let t = &run.series.t_s;
    let lag = 30usize; // samples at 1 kHz
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut csv = String::from("time_s,M1,M2,M3,M4\n");
    for (k, tk) in t.iter().enumerate() {
        csv.push_str(&format!("{tk}"));
        for m in 0..4 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            let noise = 0.03 * 3f64.sqrt() * (2.0 * u - 1.0);
            let s = run.series.current_a[m][k.saturating_sub(lag)];
            csv.push_str(&format!(",{}", s + noise));
        }
        csv.push('\n');
    }
    parse_log(csv.as_bytes(), &LogOptions::default()).expect("the log parses")
}

/// Fits `problem` `runs` times with each optimiser, alternating (before, after, before…)
/// so that the machine's load weighs on both alike: the times and the last fit of each.
fn fit_both(problem: &Problem, runs: usize) -> [(Vec<f64>, Calibration); 2] {
    let cancel = AtomicBool::new(false);
    let on_progress = |_| {};
    let monitor = Monitor {
        on_progress: &on_progress,
        cancel: &cancel,
    };
    let solvers = [Solver::SineMinpack, Solver::Projected];
    let mut times = [Vec::new(), Vec::new()];
    let mut last = [None, None];
    for _ in 0..runs {
        for (k, solver) in solvers.iter().enumerate() {
            let mut problem = problem.clone();
            problem.options.solver = *solver;
            let t0 = Instant::now();
            let fit = calibrate(&problem, &monitor).unwrap().unwrap();
            times[k].push(t0.elapsed().as_secs_f64());
            last[k] = Some(fit);
        }
    }
    let [a, b] = last;
    let [ta, tb] = times;
    [
        (ta, a.expect("at least one run")),
        (tb, b.expect("at least one run")),
    ]
}

/// "before (sine transform, MINPACK)" / "after (projected)".
const SOLVER_NAMES: [&str; 2] = [
    "before (sine transform, MINPACK at 30 eps)",
    "after (projected steps, tol 1e-8)",
];

/// The 4-parameter waveform fit of one 10 s, 1 kHz log of the paper C Mecanum square
/// (a simulated log of known parameters) and the start request.
fn waveform_problem(model: ModelKind) -> (Problem, SimRequest) {
    let scenario = scenarios::find("paperC-mecanum-square").expect("bundled");
    let mut truth = scenario.request();
    truth.model = Some(model);
    truth.friction = Some(FrictionModel::Contact);
    truth.sample_hz = Some(1000.0);
    for (path, v) in [
        ("friction.mu_roller", 0.06),
        ("motor.no_load_current_a", 0.08),
        ("motor.kt_nm_per_a", 0.62),
    ] {
        apply_path(&mut truth.robot, path, v).unwrap();
    }
    let log = log_of(&truth);
    let mut start = scenario.request();
    start.model = Some(model);
    start.friction = Some(FrictionModel::Contact);
    start.sample_hz = Some(1000.0);
    let param = |path: &str, min: f64, max: f64, start: f64| ParameterSpec {
        shared: Some(true),
        ..ParameterSpec::new(path, min, max, Some(start))
    };
    let problem = Problem {
        cases: vec![Case {
            name: "bench".into(),
            experiment_id: None,
            robot: start.robot.clone(),
            trajectory: start.trajectory.clone(),
            model,
            friction: FrictionModel::Contact,
            supply_v: None,
            sample_hz: Some(1000.0),
            dynamic: None,
            data: CaseData::Log(Box::new(log)),
            holdout: false,
        }],
        parameters: vec![
            param("friction.mu_roller", 0.0, 0.2, 0.04),
            param("motor.no_load_current_a", 0.0, 0.3, 0.03),
            param("motor.kt_nm_per_a", 0.3, 1.0, 0.55),
            param("lag_s", 0.0, 0.1, 0.01),
        ],
        ties: Vec::new(),
        objective: Objective::Kind(ObjectiveKind::Waveform),
        options: FitOptions {
            validation: ValidationOptions {
                max_lag_s: 0.1,
                ..ValidationOptions::default()
            },
            threads: 1,
            ..FitOptions::default()
        },
    };
    (problem, start)
}

fn bench_model(model: ModelKind, runs: usize) {
    let (problem, start) = waveform_problem(model);
    // Baseline: one model evaluation at the start values.
    let evals: Vec<f64> = (0..if model == ModelKind::Dynamic { 5 } else { 20 })
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(simulate(&start).unwrap());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    let one_eval_s = median(evals);
    println!(
        "{model:?}: 4-parameter waveform fit of 10 s at 1 kHz, one thread; baseline, one \
         model evaluation alone: {:.2} ms",
        1e3 * one_eval_s
    );
    for ((times, fit), name) in fit_both(&problem, runs).into_iter().zip(SOLVER_NAMES) {
        let values: Vec<String> = fit
            .parameters
            .iter()
            .map(|p| {
                format!(
                    "{} {:.5} ± {:.1e}",
                    p.path,
                    p.value,
                    p.std_error.unwrap_or(f64::NAN)
                )
            })
            .collect();
        let t = median(times.clone());
        println!(
            "  {name}: median {:.3} s (min {:.3} s, {runs} runs); {} iterations, {} model \
             evaluations ({:.2} ms each in the fit); fit / evaluation = {:.0}; termination {}",
            t,
            times.iter().cloned().fold(f64::INFINITY, f64::min),
            fit.iterations,
            fit.evaluations,
            1e3 * t / fit.evaluations as f64,
            t / one_eval_s,
            fit.termination
        );
        println!(
            "    fitted: {} (truth 0.06, 0.08, 0.62, 0.030)",
            values.join(", ")
        );
    }
}

/// Paper C's joint fit of Tables 5-6 (the request the bundled scenarios came from);
/// `shared`: every loss shared by both robots, no priors, Kt fitted too.
fn paper_c_problem(shared: bool) -> Problem {
    let request: CalibrationRequest =
        serde_json::from_str(include_str!("../tests/data/paperC-joint-fit.json"))
            .expect("the bundled request parses");
    let mut problem = request
        .into_problem(|_, _, path| Err(ModelError::invalid(path, "no log")))
        .expect("a problem of published means");
    if shared {
        for p in &mut problem.parameters {
            p.shared = Some(true);
            p.prior = None;
        }
        problem.parameters.push(ParameterSpec {
            shared: Some(true),
            ..ParameterSpec::new("motor.kt_nm_per_a", 0.2, 1.5, Some(0.573))
        });
    }
    problem.options.threads = 1;
    problem
}

fn bench_paper_c(shared: bool, runs: usize) {
    let problem = paper_c_problem(shared);
    println!(
        "paper C joint fit of Tables 5-6{}, one thread:",
        if shared {
            ", every loss shared + Kt (μr, I0 end at their bounds)"
        } else {
            " (tests/data/paperC-joint-fit.json)"
        }
    );
    for ((times, fit), name) in fit_both(&problem, runs).into_iter().zip(SOLVER_NAMES) {
        let values: Vec<String> = fit
            .parameters
            .iter()
            .map(|p| {
                format!(
                    "{} ({}) {:.5} ± {:.1e}{}",
                    p.path,
                    p.of,
                    p.value,
                    p.std_error.unwrap_or(f64::NAN),
                    if p.at_bound { " at bound" } else { "" }
                )
            })
            .collect();
        println!(
            "  {name}: median {:.4} s (min {:.4} s, {runs} runs); {} iterations, {} model \
             evaluations; cost {:.4} -> {:.6}, verdict {}; termination {}",
            median(times.clone()),
            times.iter().cloned().fold(f64::INFINITY, f64::min),
            fit.iterations,
            fit.evaluations,
            fit.cost.start,
            fit.cost.end,
            fit.verdict,
            fit.termination
        );
        println!("    fitted: {}", values.join(", "));
    }
}

/// scipy's `least_squares` (trf, 2-point Jacobian, tolerances 1e-8 as ours) on the
/// problem's own residual function ([`ResidualFunction`]), through
/// `benches/scipy_least_squares.py` on pipes: the model runs it needed (the start's
/// counted as ours counts them), its data cost Σr² at its end, and its status. `None`
/// when Python or scipy is missing.
fn scipy_fit(problem: &Problem, x_scale: Value) -> Option<(usize, usize, f64, String)> {
    let cancel = AtomicBool::new(false);
    let on_progress = |_| {};
    let monitor = Monitor {
        on_progress: &on_progress,
        cancel: &cancel,
    };
    let f = ResidualFunction::new(problem, &monitor).unwrap().unwrap();
    let python = std::env::var("OMNISIM_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/scipy_least_squares.py"
    );
    let mut child = Command::new(&python)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .ok()?;
    let mut to = child.stdin.take().unwrap();
    let mut from = BufReader::new(child.stdout.take().unwrap());
    let (lower, upper) = f.bounds();
    writeln!(
        to,
        "{}",
        json!({"x0": f.start(), "lower": lower, "upper": upper, "x_scale": x_scale})
    )
    .ok()?;
    let mut calls = 0;
    loop {
        let mut line = String::new();
        if from.read_line(&mut line).ok()? == 0 {
            // Python ended without an answer: scipy is not installed.
            child.wait().ok();
            return None;
        }
        let message: Value = serde_json::from_str(&line).unwrap();
        if message["done"] == json!(true) {
            let x: Vec<f64> = serde_json::from_value(message["x"].clone()).unwrap();
            let runs = f.model_runs();
            let r = f
                .residuals(&x)
                .expect("scipy's end is a point the model runs at");
            let cost: f64 = r[..f.data_count(&r)].iter().map(|v| v * v).sum();
            child.wait().ok();
            return Some((
                runs,
                calls,
                cost,
                format!(
                    "nfev {} + njev {}; status {} ({})",
                    message["nfev"],
                    message["njev"],
                    message["status"],
                    message["message"].as_str().unwrap_or("")
                ),
            ));
        }
        calls += 1;
        let x: Vec<f64> = serde_json::from_value(message["x"].clone()).unwrap();
        writeln!(to, "{}", json!({"r": f.residuals(&x)})).ok()?;
    }
}

/// Issue 31 item 5: our fit's model runs against scipy's on each problem of this bench.
fn bench_scipy() {
    let problems = [
        (
            "quasi-static waveform (4 parameters)",
            waveform_problem(ModelKind::QuasiStatic).0,
        ),
        (
            "paper C means (tests/data/paperC-joint-fit.json)",
            paper_c_problem(false),
        ),
        (
            "paper C means, every loss shared + Kt",
            paper_c_problem(true),
        ),
        (
            "dynamic waveform (4 parameters)",
            waveform_problem(ModelKind::Dynamic).0,
        ),
    ];
    let only_quick = std::env::var("OMNISIM_BENCH_SCIPY_QUICK").is_ok();
    for (name, problem) in problems {
        if only_quick && name.starts_with("dynamic") {
            continue;
        }
        let cancel = AtomicBool::new(false);
        let on_progress = |_| {};
        let monitor = Monitor {
            on_progress: &on_progress,
            cancel: &cancel,
        };
        let ours = calibrate(&problem, &monitor).unwrap().unwrap();
        println!("{name}:");
        println!(
            "  omnisim (projected LM): {} model runs, {} iterations, data cost {:.6e}, {}",
            ours.evaluations, ours.iterations, ours.cost.end, ours.termination
        );
        for x_scale in [json!(1.0), json!("jac")] {
            match scipy_fit(&problem, x_scale.clone()) {
                Some((runs, calls, cost, how)) => println!(
                    "  scipy least_squares trf, x_scale {x_scale}: {runs} model runs ({calls} \
                     residual calls), data cost {cost:.6e}, {how}; omnisim/scipy runs = {:.2}",
                    ours.evaluations as f64 / runs as f64
                ),
                None => {
                    println!(
                        "  scipy: not available (python3 -m pip install scipy, or set OMNISIM_PYTHON)"
                    );
                    return;
                }
            }
        }
    }
}

fn main() {
    // Test runners list tests first (nextest: `--list --format terse`): there are none.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    // `cargo test --benches` and nextest run this without `--bench`: one quasi-static fit
    // as a smoke test (the dynamic fit takes ~40 s in a debug build).
    if !std::env::args().any(|a| a == "--bench") {
        bench_model(ModelKind::QuasiStatic, 1);
        bench_paper_c(false, 1);
        bench_paper_c(true, 1);
        return;
    }
    let only = std::env::var("OMNISIM_BENCH_ONLY").unwrap_or_default();
    let runs: Option<usize> = std::env::var("OMNISIM_BENCH_RUNS")
        .ok()
        .and_then(|r| r.parse().ok());
    if only.is_empty() || only == "quasi_static" {
        bench_model(ModelKind::QuasiStatic, runs.unwrap_or(5));
    }
    if only.is_empty() || only == "paper_c" {
        bench_paper_c(false, runs.unwrap_or(5));
        bench_paper_c(true, runs.unwrap_or(5));
    }
    if only.is_empty() || only == "dynamic" {
        bench_model(ModelKind::Dynamic, runs.unwrap_or(2));
    }
    if only == "scipy" {
        bench_scipy();
    }
}
