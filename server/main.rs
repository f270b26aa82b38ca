//! The omnisim command line: `omnisim simulate FILE|NAME` runs one simulation and prints
//! its SUMMARY as JSON.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use omnisim::model::friction::FrictionModel;
use omnisim::scenarios::{self, Scenario};
use omnisim::simulation::{self, ModelKind, SimResult};

#[derive(Parser)]
#[command(
    name = "omnisim",
    version,
    about = "Current, power and energy of four-wheel mobile robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario (a file, or the name of a bundled scenario) and print its summary.
    Simulate {
        /// A scenario JSON file, or a bundled scenario's name (see `omnisim scenarios`).
        scenario: String,
        /// Which model computes the currents.
        #[arg(long, value_enum)]
        model: Option<ModelArg>,
        /// Friction law: the papers' `seed` law or the per-wheel `contact` model.
        #[arg(long, value_enum)]
        friction: Option<FrictionArg>,
        /// Supply voltage, V (default: the robot's).
        #[arg(long)]
        supply_v: Option<f64>,
        /// Sampling rate, Hz.
        #[arg(long)]
        sample_hz: Option<f64>,
        /// Also write the time series as CSV to this file.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print a short human-readable table instead of JSON.
        #[arg(long)]
        table: bool,
    },
    /// List the bundled scenarios.
    Scenarios,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ModelArg {
    QuasiStatic,
    Dynamic,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum FrictionArg {
    Seed,
    Contact,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn load_scenario(arg: &str) -> anyhow::Result<Scenario> {
    let path = std::path::Path::new(arg);
    if path.is_file() {
        let text = std::fs::read_to_string(path)?;
        return Scenario::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()));
    }
    scenarios::find(arg).ok_or_else(|| {
        anyhow::anyhow!(
            "`{arg}` is neither a file nor a bundled scenario; bundled: {}",
            scenarios::file_names().join(", ")
        )
    })
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Scenarios => {
            for s in scenarios::all() {
                println!("{:40} {}", s.name, s.title);
            }
            Ok(())
        }
        Command::Simulate {
            scenario,
            model,
            friction,
            supply_v,
            sample_hz,
            csv,
            table,
        } => {
            let sc = load_scenario(&scenario)?;
            let mut request = sc.request();
            if let Some(m) = model {
                request.model = Some(match m {
                    ModelArg::QuasiStatic => ModelKind::QuasiStatic,
                    ModelArg::Dynamic => ModelKind::Dynamic,
                });
            }
            if let Some(f) = friction {
                request.friction = Some(match f {
                    FrictionArg::Seed => FrictionModel::Seed,
                    FrictionArg::Contact => FrictionModel::Contact,
                });
            }
            request.supply_v = supply_v.or(request.supply_v);
            request.sample_hz = sample_hz.or(request.sample_hz);
            let result = simulation::simulate(&request)?;
            if let Some(path) = csv {
                let mut file = std::io::BufWriter::new(std::fs::File::create(&path)?);
                result.series.write_csv(&mut file)?;
            }
            if table {
                print_table(&sc.name, &result);
            } else {
                let out = serde_json::json!({
                    "scenario": sc.name,
                    "model": result.model,
                    "friction": result.friction,
                    "supply_v": result.supply_v,
                    "sample_hz": result.sample_hz,
                    "warnings": result.warnings,
                    "summary": result.summary,
                });
                println!("{}", serde_json::to_string_pretty(&out)?);
            }
            Ok(())
        }
    }
}

fn print_table(name: &str, r: &SimResult) {
    let s = &r.summary;
    println!(
        "{name}: {:.2} s, {:.3} m, {} model, {} friction, {} V",
        s.duration_s,
        s.distance_m,
        serde_json::to_value(r.model)
            .unwrap_or_default()
            .as_str()
            .unwrap_or(""),
        r.friction.as_str(),
        r.supply_v
    );
    println!(
        "{:6} {:>12} {:>10} {:>10} {:>10} {:>8} {:>12} {:>10}",
        "motor", "mean|I| (A)", "RMS (A)", "peak (A)", "Q (A·s)", "rev", "P mean (W)", "E (J)"
    );
    for m in &s.motors {
        println!(
            "{:6} {:>12.3} {:>10.3} {:>10.3} {:>10.3} {:>8.2} {:>12.2} {:>10.1}",
            m.motor,
            m.mean_abs_current_a,
            m.rms_current_a,
            m.peak_current_a,
            m.charge_as,
            m.revolutions,
            m.mean_power_w,
            m.energy_j
        );
    }
    let t = &s.total;
    println!(
        "{:6} {:>12.3} {:>10} {:>10} {:>10.3} {:>8} {:>12.2} {:>10.1}",
        "total", t.mean_abs_current_a, "", "", t.charge_as, "", t.mean_power_w, t.energy_j
    );
    println!(
        "peak power {:.2} W, cost {:.2}",
        t.peak_power_w, s.cost.value
    );
    for w in &r.warnings {
        println!("warning: {w}");
    }
}
