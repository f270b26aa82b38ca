//! Issue 31 item 1's CLI target: a 10 000-run `omnisim sweep` on one thread (the paper C
//! omni square at 1 kHz, 10 000 samples a run, contact friction, the robot's mass varied
//! from 20 to 30 kg) at least 4× faster than the code the issue measured, with the same
//! table. The baseline is that code's release binary, run in the same command, round
//! after round with this tree's (`OMNISIM_BASELINE_BIN=PATH`; build it with
//! `git worktree add ../base 9e364e5 && cd ../base && cargo build --release`). Each
//! round runs both, each under `/usr/bin/time` when it exists (user and system CPU, peak
//! RSS), checks the tables are the same bytes, and the medians and their ratio are
//! printed.
//!
//! `OMNISIM_BASELINE_BIN=… cargo bench --bench sweep_cli` (`OMNISIM_BENCH_RUNS=N` runs,
//! default 10 000; `OMNISIM_BENCH_ROUNDS=K` rounds, default 3). Without the baseline it
//! times this tree's binary alone. Without `--bench` (nextest, `cargo test --benches`)
//! a 20-run smoke test of the table.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use serde_json::json;

/// What one sweep process took: wall, user and system CPU (s), peak RSS (kB), and its
/// table.
struct Timing {
    wall_s: f64,
    cpu: Option<(f64, f64, u64)>,
    table: Vec<u8>,
}

fn sweep_file(dir: &Path, runs: usize) -> PathBuf {
    let masses: Vec<f64> = (0..runs)
        .map(|i| 20.0 + 10.0 * i as f64 / (runs.max(2) - 1) as f64)
        .collect();
    let body = json!({"base": {"scenario": "paperC-omni-square"},
        "grid": {"robot.mass_kg": masses}});
    let path = dir.join(format!("sweep{runs}.json"));
    std::fs::write(&path, body.to_string()).unwrap();
    path
}

fn run(bin: &Path, file: &Path, dir: &Path) -> Timing {
    let timed = Path::new("/usr/bin/time").exists();
    let report = dir.join("time.txt");
    let mut command = if timed {
        let mut c = Command::new("/usr/bin/time");
        c.arg("-o").arg(&report).arg("-f").arg("%U %S %M").arg(bin);
        c
    } else {
        Command::new(bin)
    };
    command.args(["sweep", "--threads", "1"]).arg(file);
    let t0 = Instant::now();
    let out = command.output().expect("the sweep runs");
    let wall_s = t0.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{} failed: {}",
        bin.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let cpu = timed.then(|| {
        let text = std::fs::read_to_string(&report).unwrap();
        let f: Vec<&str> = text.split_whitespace().collect();
        (
            f[0].parse().unwrap(),
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
        )
    });
    Timing {
        wall_s,
        cpu,
        table: out.stdout,
    }
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

/// Medians over rounds: wall, user + system CPU, peak RSS (MB).
fn summary(name: &str, t: &[Timing]) -> (f64, Option<f64>) {
    let wall = median(t.iter().map(|t| t.wall_s).collect());
    let cpu = t[0].cpu.map(|_| {
        let user = median(t.iter().map(|t| t.cpu.unwrap().0).collect());
        let system = median(t.iter().map(|t| t.cpu.unwrap().1).collect());
        let rss = median(t.iter().map(|t| t.cpu.unwrap().2 as f64).collect()) / 1000.0;
        println!(
            "{name}: wall {wall:.2} s (rounds: {}); CPU {user:.2} s user + {system:.2} s system; peak RSS {rss:.0} MB",
            t.iter()
                .map(|t| format!("{:.2}", t.wall_s))
                .collect::<Vec<_>>()
                .join(", ")
        );
        user + system
    });
    if cpu.is_none() {
        println!("{name}: wall {wall:.2} s (no /usr/bin/time: no CPU figures)");
    }
    (wall, cpu)
}

fn bench(runs: usize, rounds: usize) {
    let dir = std::env::temp_dir().join(format!("omnisim-sweep-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = sweep_file(&dir, runs);
    let ours = PathBuf::from(env!("CARGO_BIN_EXE_omnisim"));
    let baseline = std::env::var_os("OMNISIM_BASELINE_BIN").map(PathBuf::from);
    println!(
        "omnisim sweep, {runs} runs of paperC-omni-square (mass 20-30 kg), one thread, {rounds} rounds, load {}",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    let (mut mine, mut theirs) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        if let Some(base) = &baseline {
            theirs.push(run(base, &file, &dir));
        }
        mine.push(run(&ours, &file, &dir));
    }
    let rows = mine[0].table.iter().filter(|b| **b == b'\n').count();
    assert_eq!(rows, runs + 1, "a header and a row per run");
    for t in &mine {
        assert_eq!(t.table, mine[0].table, "the same table every round");
    }
    let (wall, cpu) = summary("this tree", &mine);
    if baseline.is_some() {
        for t in &theirs {
            assert!(t.table == mine[0].table, "the baseline's table differs");
        }
        let (base_wall, base_cpu) = summary("baseline", &theirs);
        println!("tables: the same bytes ({rows} lines)");
        println!("wall: {:.2}x faster than the baseline", base_wall / wall);
        if let (Some(c), Some(b)) = (cpu, base_cpu) {
            println!("CPU: {:.2}x less than the baseline", b / c);
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let var = |name: &str, default: usize| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    if !std::env::args().any(|a| a == "--bench") {
        bench(20, 1);
        return;
    }
    bench(
        var("OMNISIM_BENCH_RUNS", 10_000),
        var("OMNISIM_BENCH_ROUNDS", 3).max(1),
    );
}
