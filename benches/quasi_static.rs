//! Issue 2's performance target: the paper C Mecanum square (10 s at 1 kHz, quasi-static,
//! seed friction) in ≤ 0.5 ms per run on one core. Run with
//! `cargo bench --bench quasi_static`. The baseline in the same command, sampling the
//! trajectory alone (the model's first stage), shows what the physics costs on top of
//! it, so the ratio survives a noisy machine.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use omnisim::analysis::cost::CostWeights;
use omnisim::analysis::summary::{SummaryAccumulator, summarize};
use omnisim::model::friction::FrictionModel;
use omnisim::model::quasistatic::{
    DEFAULT_CHUNK_SAMPLES, QuasiStaticOptions, Scratch, run, run_chunked,
};
use omnisim::scenarios;
use omnisim::simulation::{prepare, simulate, simulate_summary};

fn bench(c: &mut Criterion) {
    let scenario = scenarios::find("paperC-mecanum-square").expect("bundled scenario");
    let request = scenario.request();
    let prepared = prepare(&request).expect("valid scenario");
    let (robot, trajectory) = (&prepared.robot, &prepared.trajectory);
    let seed = QuasiStaticOptions {
        friction: FrictionModel::Seed,
        sample_hz: 1000.0,
        supply_v: 12.0,
    };
    let contact = QuasiStaticOptions {
        friction: FrictionModel::Contact,
        ..seed
    };

    let mut group = c.benchmark_group("paperC_mecanum_square_10s_1kHz");
    group.bench_function("baseline_sample_trajectory_only", |b| {
        b.iter(|| black_box(trajectory.sample_columns(1000.0)))
    });
    group.bench_function("quasi_static_seed", |b| {
        b.iter(|| black_box(run(robot, trajectory, &seed).unwrap()))
    });
    group.bench_function("quasi_static_contact", |b| {
        b.iter(|| black_box(run(robot, trajectory, &contact).unwrap()))
    });
    group.bench_function("quasi_static_seed_with_summary", |b| {
        b.iter(|| {
            let out = run(robot, trajectory, &seed).unwrap();
            black_box(summarize(&out.series, 12.0, CostWeights::default()))
        })
    });
    // Issue 31: the summary-only run, in chunks into buffers kept from run to run (what a
    // sweep's run and `omnisim simulate` without `--csv` do), against the two above: the
    // whole series then `summarize`.
    let mut scratch = Scratch::default();
    group.bench_function("quasi_static_seed_summary_only_chunked", |b| {
        b.iter(|| {
            let mut acc = SummaryAccumulator::new(&robot.motors);
            run_chunked(
                robot,
                trajectory,
                &seed,
                DEFAULT_CHUNK_SAMPLES,
                &mut scratch,
                |chunk| acc.push(chunk),
            )
            .unwrap();
            black_box(acc.finish(12.0, CostWeights::default()))
        })
    });
    group.bench_function("simulate_from_json_request", |b| {
        b.iter(|| black_box(simulate(&request).unwrap()))
    });
    group.bench_function("simulate_summary_from_json_request", |b| {
        b.iter(|| black_box(simulate_summary(&request).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
