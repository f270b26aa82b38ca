//! Issue 27's performance targets for energy-optimal motion (MODEL.md 11) on paper C's
//! square, both robots, one thread: a 20-point energy-time front ≤ 2 s, a single optimum
//! (one time budget, no front, no dynamic check) ≤ 0.2 s. The baseline measured in the same
//! command is one quasi-static simulation of the scenario (10 s at 1 kHz, its own friction
//! law): the ratios survive a noisy machine. Also timed: the front with the path's heading
//! only (no heading candidates) and the dynamic check.
//! `cargo bench --bench optimal`; `OMNISIM_BENCH_RUNS=N` repeats each N times (default 5).

use std::hint::black_box;
use std::time::Instant;

use omnisim::optimal::{HeadingChoice, PlanRequest, optimise};
use omnisim::scenarios;
use omnisim::simulation::simulate;

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

fn time(runs: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..runs)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn main() {
    // Test runners list tests first (nextest: `--list --format terse`): there are none.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    // `cargo test --benches` and nextest run this without `--bench`: one round as a smoke
    // test (a debug build is far slower than the targets, which are the release bench's).
    let smoke = !std::env::args().any(|a| a == "--bench");
    let runs: usize = if smoke {
        1
    } else {
        std::env::var("OMNISIM_BENCH_RUNS")
            .ok()
            .and_then(|r| r.parse().ok())
            .unwrap_or(5)
    };
    for name in ["paperC-omni-square", "paperC-mecanum-square"] {
        let scenario = scenarios::find(name).expect("bundled scenario");
        let baseline_s = time(4 * runs, || {
            black_box(simulate(&scenario.request()).unwrap());
        });
        let request = |time_s: Option<f64>, points: usize, dynamic: bool| PlanRequest {
            heading: None,
            robot: scenario.robot.clone(),
            path: scenario.trajectory.clone(),
            limits: None,
            time_s,
            front_points: Some(points),
            friction: scenario.friction,
            sample_hz: Some(1000.0),
            dynamic_check: Some(dynamic),
        };
        let single = request(Some(12.0), 0, false);
        let single_s = time(runs, || {
            black_box(optimise(&single, &|_| {}).unwrap());
        });
        let front = request(None, 20, false);
        let mut plan = None;
        let front_s = time(runs, || {
            plan = Some(optimise(&front, &|_| {}).unwrap());
        });
        // The heading held as the path has it (no candidates: issue 27 before item 1).
        let held = PlanRequest {
            heading: Some(HeadingChoice::Path),
            ..request(None, 20, false)
        };
        let held_s = time(runs, || {
            black_box(optimise(&held, &|_| {}).unwrap());
        });
        let checked = request(Some(12.0), 0, true);
        let checked_s = time(runs.min(3), || {
            black_box(optimise(&checked, &|_| {}).unwrap());
        });
        let plan = plan.expect("a plan");
        println!("{name}:");
        println!(
            "  baseline: one quasi-static simulation  {:8.2} ms",
            1e3 * baseline_s
        );
        println!(
            "  single optimum at 12 s                 {:8.2} ms  ({:5.1} × baseline; target ≤ 200 ms: {})",
            1e3 * single_s,
            single_s / baseline_s,
            if single_s <= 0.2 { "met" } else { "MISSED" }
        );
        println!(
            "  T* plan with a 20-point front          {:8.2} ms  ({:5.1} × baseline; target ≤ 2000 ms: {})",
            1e3 * front_s,
            front_s / baseline_s,
            if front_s <= 2.0 { "met" } else { "MISSED" }
        );
        println!(
            "  the same, the path's heading only      {:8.2} ms  ({:5.1} × baseline)",
            1e3 * held_s,
            held_s / baseline_s
        );
        println!(
            "  single optimum + dynamic check         {:8.2} ms  ({:5.1} × baseline)",
            1e3 * checked_s,
            checked_s / baseline_s
        );
        println!(
            "  fastest {:.2} s, T* {:.2} s: {:.3} J (trapezoid at T* {:.3} J, saving {:.2} %)",
            plan.fastest_s, plan.t_star_s, plan.energy_j, plan.baseline.energy_j, plan.saving_pct
        );
    }
}
