//! Issue 6's targets: one fuzzy decision ≤ 50 µs (the dashboard's sliders call it live)
//! and a mode plan of the paper B square ≤ 100 ms with the quasi-static model. Run with
//! `cargo bench --bench decisions`. Baselines in the same command: one quasi-static run of
//! the paper B square (the unit of work a plan repeats) against the plan, and a
//! JSON round trip of the inputs against the decision.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use omnisim::analysis::decision::decide;
use omnisim::analysis::fuzzy::FuzzySystem;
use omnisim::planning::{ModePlanRequest, plan};
use omnisim::scenarios;
use omnisim::simulation::simulate;

fn bench(c: &mut Criterion) {
    let system = FuzzySystem::paper_b();
    let inputs: Vec<(String, f64)> = [
        ("precision", 0.2),
        ("energy", 0.1),
        ("maneuverability", 0.9),
        ("time", 0.3),
    ]
    .iter()
    .map(|(n, v)| (n.to_string(), *v))
    .collect();
    let mut g = c.benchmark_group("decision");
    g.bench_function("baseline_inputs_json_round_trip", |b| {
        b.iter(|| {
            let v = serde_json::to_value(black_box(&inputs)).unwrap();
            black_box(serde_json::from_value::<Vec<(String, f64)>>(v).unwrap())
        })
    });
    g.bench_function("paper_b_system", |b| {
        b.iter(|| black_box(decide(&system, black_box(&inputs), 0.05).unwrap()))
    });
    g.finish();

    let square = scenarios::find("paperB-mecanum-square-omni").unwrap();
    let request = ModePlanRequest {
        robot: square.robot.clone(),
        trajectory: square.trajectory.clone(),
        precision: 0.5,
        maneuverability: 0.8,
        friction: None,
        supply_v: None,
        sample_hz: None,
        weights: None,
        system: None,
        margin: None,
    };
    let mut g = c.benchmark_group("mode_plan_paperB_square");
    g.sample_size(20);
    g.bench_function("baseline_one_quasi_static_run", |b| {
        b.iter(|| black_box(simulate(&square.request()).unwrap()))
    });
    g.bench_function("plan", |b| {
        b.iter(|| black_box(plan(&request, |_| {}).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
