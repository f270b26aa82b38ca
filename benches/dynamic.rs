//! Issue 5's performance target: the paper C Mecanum square (10 s, 1 kHz output) with the
//! dynamic model at the accuracy of tests/dynamic.rs (the automatic step, 1 ms for this
//! robot: halving it changes mean currents by < 0.5 %) in ≤ 10 ms per run on one core.
//! Run with `cargo bench --bench dynamic`. The quasi-static run of the same scenario is
//! the baseline in the same command, so the ratio survives a noisy machine.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use omnisim::model::dynamic::{DynamicOptions, DynamicRunOptions, ReferenceKind, run};
use omnisim::model::friction::FrictionModel;
use omnisim::model::quasistatic::{self, QuasiStaticOptions};
use omnisim::scenarios;
use omnisim::simulation::prepare;

fn bench(c: &mut Criterion) {
    let scenario = scenarios::find("paperC-mecanum-square").expect("bundled scenario");
    let prepared = prepare(&scenario.request()).expect("valid scenario");
    let (robot, trajectory) = (&prepared.robot, &prepared.trajectory);
    let quasi = QuasiStaticOptions {
        friction: FrictionModel::Seed,
        sample_hz: 1000.0,
        supply_v: 12.0,
    };
    let profiled = DynamicRunOptions {
        friction: FrictionModel::Seed,
        sample_hz: 1000.0,
        supply_v: 12.0,
        dynamic: DynamicOptions::default(),
    };
    let step = DynamicRunOptions {
        dynamic: DynamicOptions {
            reference: ReferenceKind::Step,
            ..DynamicOptions::default()
        },
        ..profiled
    };
    let contact = DynamicRunOptions {
        friction: FrictionModel::Contact,
        ..profiled
    };
    let h = run(robot, trajectory, &profiled).unwrap().supply.step_s;
    eprintln!("dynamic step: {h} s");

    let mut group = c.benchmark_group("paperC_mecanum_square_10s_1kHz");
    group.bench_function("baseline_quasi_static_seed", |b| {
        b.iter(|| black_box(quasistatic::run(robot, trajectory, &quasi).unwrap()))
    });
    group.bench_function("dynamic_pi_profiled_seed", |b| {
        b.iter(|| black_box(run(robot, trajectory, &profiled).unwrap()))
    });
    group.bench_function("dynamic_pi_step_seed", |b| {
        b.iter(|| black_box(run(robot, trajectory, &step).unwrap()))
    });
    group.bench_function("dynamic_pi_profiled_contact", |b| {
        b.iter(|| black_box(run(robot, trajectory, &contact).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
