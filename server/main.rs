//! The omnisim command line: `omnisim` (or `omnisim serve`) runs the web service;
//! `omnisim simulate FILE|NAME` runs one simulation and prints its SUMMARY as JSON;
//! `omnisim healthcheck` asks a running server whether it is healthy (for containers);
//! `omnisim backup FILE` copies the store while a server runs, `omnisim restore FILE`
//! puts a backup back while none does, `omnisim check` checks its integrity; `omnisim migrate` applies the store's migrations
//! and exits.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use omnisim::config::ServeConfig;
use omnisim::model::friction::FrictionModel;
use omnisim::scenarios::{self, Scenario};
use omnisim::simulation::{self, ModelKind, SummaryResult};

#[derive(Parser)]
#[command(
    name = "omnisim",
    version,
    about = "Current, power and energy of four-wheel mobile robots"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// With no subcommand, `serve` with these flags.
    #[command(flatten)]
    serve: ServeConfig,
}

// Parsed once at start: the size of `Serve`'s config costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Serve the REST API (the default command).
    Serve(ServeConfig),
    /// Exit 0 if the server at ADDR answers `GET /api/health` with 200, else 1.
    Healthcheck {
        /// host:port of the server.
        #[arg(long, env = "OMNISIM_ADDR", default_value = "127.0.0.1:8080")]
        addr: String,
        /// Seconds to wait for the answer.
        #[arg(long, default_value_t = 3.0)]
        timeout_s: f64,
    },
    /// Apply the store's migrations (SQLite or PostgreSQL) and exit; `serve` also
    /// applies them at start.
    Migrate {
        /// sqlx URL of the store: `sqlite://FILE` or `postgres://USER@HOST/DB`.
        #[arg(long, env = "OMNISIM_DB", default_value = "sqlite://omnisim.db")]
        db: String,
    },
    /// Copy the store to FILE (a consistent online copy: a server may keep running).
    Backup {
        /// The new backup file (must not exist).
        file: PathBuf,
        /// sqlx SQLite URL of the store.
        #[arg(long, env = "OMNISIM_DB", default_value = "sqlite://omnisim.db")]
        db: String,
    },
    /// Check the whole SQLite store (`PRAGMA quick_check`, also while a server runs on
    /// it): exit 0 and print `ok`, or exit 1 saying what is damaged and how to recover.
    /// A server runs the same check in the background after it starts (`GET
    /// /api/health`'s `integrity`).
    Check {
        /// sqlx SQLite URL of the store.
        #[arg(long, env = "OMNISIM_DB", default_value = "sqlite://omnisim.db")]
        db: String,
    },
    /// Replace the store with the backup FILE (no server may be using the store); the
    /// replaced store is kept beside it as `DB.before-restore-TIME`.
    Restore {
        /// A file written by `omnisim backup`.
        file: PathBuf,
        /// sqlx SQLite URL of the store.
        #[arg(long, env = "OMNISIM_DB", default_value = "sqlite://omnisim.db")]
        db: String,
    },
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
    /// Fit robot parameters to measured logs or published means (MODEL.md 10) and print
    /// the result as JSON: FILE is a `POST /api/calibrations` body whose cases give
    /// `log_file` (a CSV, relative to FILE) or `measured` instead of `experiment_id`.
    Calibrate {
        /// The calibration request (JSON).
        file: PathBuf,
    },
    /// Run a parameter sweep in this process and print its table as CSV (one row per
    /// run: its index, status, the varied values, then the summary's fields); FILE is a
    /// `POST /api/sweeps` body. Progress goes to stderr.
    Sweep {
        /// The sweep request (JSON).
        file: PathBuf,
        /// Simulation threads (default: the machine's cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// List the bundled scenarios.
    Scenarios,
    /// List the catalogue robots (issue 26): name, architecture, title.
    Robots,
    /// What a log file is (issue 25): its format by its magic bytes, and a ROS bag's,
    /// MCAP's or ULog's topics with type, messages, rate and duration.
    Inspect { file: std::path::PathBuf },
    /// List the catalogue motors and gearboxes.
    Motors,
    /// A robot document from a URDF file (issue 26): prints `{robot, to_fill, guesses}`.
    RobotFromUrdf { file: std::path::PathBuf },
    /// Paper B's fuzzy driving-mode decision for four inputs in [0, 1] (MODEL.md 8).
    Decide {
        #[arg(long)]
        precision: f64,
        #[arg(long)]
        energy: f64,
        #[arg(long)]
        maneuverability: f64,
        #[arg(long)]
        time: f64,
        /// A fuzzy system JSON file replacing paper B's (see `GET /api/decisions/system`).
        #[arg(long)]
        system: Option<PathBuf>,
        /// `undecided` when the outputs differ by less than this.
        #[arg(long, default_value_t = omnisim::analysis::decision::DEFAULT_MARGIN)]
        margin: f64,
    },
    /// Plan the driving mode per segment of a scenario's path (Mecanum or omni robots).
    Plan {
        /// A scenario JSON file, or a bundled scenario's name.
        scenario: String,
        #[arg(long)]
        precision: f64,
        #[arg(long)]
        maneuverability: f64,
    },
    /// The energy-optimal speed profile of a scenario's path (issue 27, MODEL.md 11):
    /// prints the summary as JSON, and the profile as CSV with `--csv FILE`.
    Optimize {
        /// A scenario JSON file, or a bundled scenario's name.
        scenario: String,
        /// The time budget, s (default: none, the energy-optimal T*).
        #[arg(long)]
        time_s: Option<f64>,
        /// Points of the energy-time front (default 10).
        #[arg(long)]
        front: Option<usize>,
        /// Write the optimal profile (t_s, vx_m_s, vy_m_s, omega_rad_s) here.
        #[arg(long)]
        csv: Option<std::path::PathBuf>,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ModelArg {
    /// The papers' method; `quasi_static` as the documents spell it is accepted too.
    #[value(alias = "quasi_static")]
    QuasiStatic,
    Dynamic,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum FrictionArg {
    Seed,
    Contact,
}

/// `omnisim inspect FILE`: the format and, for a binary log, `ros2 bag info`-like lines.
fn inspect(file: &std::path::Path) -> anyhow::Result<()> {
    use omnisim::analysis::logformats::{self, DecodeOptions, Format};
    use std::io::Read;
    let cannot = |e: std::io::Error| anyhow::anyhow!("cannot read {}: {e}", file.display());
    // A ROS 1 bag or MCAP is read from the file a chunk at a time, whatever its size.
    let mut head = Vec::new();
    std::fs::File::open(file)
        .and_then(|f| f.take(64).read_to_end(&mut head))
        .map_err(cannot)?;
    let format = logformats::detect(&head);
    if matches!(format, Format::Ros1Bag | Format::Mcap) {
        let reader =
            std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(file).map_err(cannot)?);
        let log = if format == Format::Mcap {
            logformats::decode_mcap_stream(reader, &DecodeOptions::default())
        } else {
            logformats::decode_ros1_stream(reader, &DecodeOptions::default())
        }
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        println!("{}", logformats::info_text(&log));
        for (role, series) in logformats::suggest_roles(&log) {
            println!("  recognised {role:14} {series}");
        }
        return Ok(());
    }
    let bytes = std::fs::read(file).map_err(cannot)?;
    match logformats::detect(&bytes) {
        Format::Csv => {
            let log = omnisim::analysis::csvlog::preview_log(
                &bytes[..],
                &omnisim::analysis::csvlog::LogOptions::default(),
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            println!(
                "format: CSV, {} columns, {} samples over {:.3} s",
                log.column_info.len(),
                log.samples(),
                log.duration_s()
            );
            for (role, header) in &log.columns {
                println!("  {role:8} {header}");
            }
            Ok(())
        }
        Format::Unknown => anyhow::bail!(
            "{}: not a log omnisim reads (CSV, ROS 1 bag, MCAP, ROS 2 bag (db3), PX4 ULog, JSON, gzip of these)",
            file.display()
        ),
        format => {
            let log = omnisim::rosbag2::decode(&bytes, format, &DecodeOptions::default())
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            println!("{}", logformats::info_text(&log));
            for (role, series) in logformats::suggest_roles(&log) {
                println!("  recognised {role:14} {series}");
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // `omnisim simulate ... | head`: the reader has gone, nothing is left to say.
        Err(e) if is_closed_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Whether an error is a write to a pipe whose reader has closed it.
fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Writes `text` and a newline to stdout. Unlike `println!`, a closed pipe is an error
/// the caller returns (and `main` ends quietly on), not a panic.
fn emit(text: impl std::fmt::Display) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")?;
    out.flush()?;
    Ok(())
}

fn calibrate(file: &std::path::Path) -> anyhow::Result<()> {
    use omnisim::analysis::calibration::{CalibrationRequest, Monitor, Progress};
    use omnisim::analysis::csvlog::{LogOptions, parse_log};
    use omnisim::model::error::ModelError;
    let text =
        std::fs::read_to_string(file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let request: CalibrationRequest = omnisim::model::error::from_json_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let base = file.parent().unwrap_or(std::path::Path::new("."));
    let problem = request
        .into_problem(|kind, name, path| {
            if kind != "file" {
                return Err(ModelError::invalid(
                    path,
                    "the command line reads logs from files: give `log_file`",
                ));
            }
            let log_path = base.join(name);
            let reader = std::fs::File::open(&log_path)
                .map(std::io::BufReader::new)
                .map_err(|e| ModelError::invalid(path, format!("{}: {e}", log_path.display())))?;
            parse_log(reader, &LogOptions::default())
                .map_err(|e| ModelError::invalid(path, format!("{}: {e}", log_path.display())))
        })
        .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let on_progress = |p: Progress| {
        eprintln!(
            "iteration {:>3}: cost {:.6e} ({} model runs)",
            p.iteration, p.cost, p.evaluations
        );
    };
    let monitor = Monitor {
        on_progress: &on_progress,
        cancel: &cancel,
    };
    let result = omnisim::analysis::calibration::calibrate(&problem, &monitor)
        .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?
        .ok_or_else(|| anyhow::anyhow!("cancelled"))?;
    emit(serde_json::to_string_pretty(&result)?)?;
    Ok(())
}

fn sweep(file: &std::path::Path, threads: Option<usize>) -> anyhow::Result<()> {
    use omnisim::sweep::{csv_cell, csv_quote, flatten_summary};
    use omnisim::sweep_request::CreateParamSweep;
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let text =
        std::fs::read_to_string(file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    // Straight from the text: the grid's paths keep their order.
    let mut de = serde_json::Deserializer::from_str(&text);
    let body: CreateParamSweep = serde_path_to_error::deserialize(&mut de)
        .map_err(|e| anyhow::anyhow!("{}: {}: {}", file.display(), e.path(), e.inner()))?;
    let refused = |e: omnisim::error::ApiError| {
        let path = e.path().unwrap_or("").to_string();
        anyhow::anyhow!("{} (at `{path}`): {e}", file.display())
    };
    // The runs are built one at a time (memory flat in the run count): every run is
    // checked first, so that a sweep the server would refuse runs nothing here either.
    let plan = omnisim::sweep_request::plan(&body).map_err(refused)?;
    let n = plan.len();
    for k in 0..n {
        plan.prepared(k).map_err(refused)?;
    }
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |t| t.get()))
        .clamp(1, 256);
    eprintln!("{n} runs on {threads} threads");
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let started = std::time::Instant::now();
    // Each run's summary, flattened as the table's: the field names once per distinct
    // list (a "shape": one for almost every sweep), the numbers per run.
    let shapes: Mutex<Vec<Vec<String>>> = Mutex::new(Vec::new());
    type Row = Result<(usize, Box<[f64]>), String>;
    let mut results: Vec<Option<Row>> = (0..n).map(|_| None).collect();
    std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    // The model's buffers, kept from run to run on this thread, with
                    // the sampled motion while consecutive runs share it.
                    let mut scratch = omnisim::model::quasistatic::Scratch::caching_motion();
                    loop {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        if k >= n {
                            return mine;
                        }
                        let outcome = plan
                            .prepared(k)
                            .map_err(|e| e.to_string())
                            .and_then(|prepared| {
                                simulation::run_summary_with(
                                    prepared,
                                    &Default::default(),
                                    &mut scratch,
                                )
                                .map_err(|e| e.to_string())
                            })
                            .and_then(|r| {
                                let r = r.expect("a run nobody can cancel is not cancelled");
                                serde_json::to_value(&r.summary).map_err(|e| e.to_string())
                            })
                            .map(|summary| {
                                let (names, values): (Vec<String>, Vec<f64>) =
                                    flatten_summary(&summary).into_iter().unzip();
                                let mut shapes = shapes.lock().expect("shapes");
                                let shape = match shapes.iter().position(|s| *s == names) {
                                    Some(i) => i,
                                    None => {
                                        shapes.push(names);
                                        shapes.len() - 1
                                    }
                                };
                                (shape, values.into_boxed_slice())
                            });
                        mine.push((k, outcome));
                        let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
                        if done == n || done % (n / 100).max(1) == 0 {
                            eprintln!("{done}/{n} runs ({:.1} s)", started.elapsed().as_secs_f64());
                        }
                    }
                })
            })
            .collect();
        for worker in workers {
            for (k, outcome) in worker.join().expect("a sweep thread") {
                results[k] = Some(outcome);
            }
        }
    });
    let shapes = shapes.into_inner().expect("shapes");
    // The table of `GET /api/sweeps/{id}/table?format=csv` (`build_table`, `table_csv`),
    // written row by row: the summary columns are every done run's fields in the order
    // they first appear.
    let mut summary_columns: Vec<String> = Vec::new();
    let mut position: std::collections::HashMap<String, usize> = Default::default();
    let mut seen = vec![false; shapes.len()];
    let mut failed = 0;
    for (k, r) in results.iter().enumerate() {
        if let Some(Err(e)) = r {
            failed += 1;
            eprintln!("run {k} failed: {e}");
        }
    }
    let done_shapes = results.iter().filter_map(|r| match r {
        Some(Ok((shape, _))) => Some(*shape),
        _ => None,
    });
    for shape in done_shapes {
        if std::mem::replace(&mut seen[shape], true) {
            continue;
        }
        for name in &shapes[shape] {
            if !position.contains_key(name) {
                position.insert(name.clone(), summary_columns.len());
                summary_columns.push(name.clone());
            }
        }
    }
    let shape_positions: Vec<Vec<usize>> = shapes
        .iter()
        .map(|names| names.iter().map(|name| position[name]).collect())
        .collect();
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut header = vec!["run_id".to_string(), "status".to_string()];
    header.extend(plan.runs.path_names());
    header.extend(summary_columns.iter().cloned());
    let header: Vec<String> = header.iter().map(|c| csv_quote(c)).collect();
    writeln!(out, "{}", header.join(","))?;
    let mut summary = vec![serde_json::Value::Null; summary_columns.len()];
    for (k, r) in results.iter().enumerate() {
        let status = match r {
            Some(Ok(_)) => "done",
            _ => "failed",
        };
        let mut cells = vec![csv_quote(&k.to_string()), csv_quote(status)];
        cells.extend(plan.runs.values(k).iter().map(csv_cell));
        summary.fill(serde_json::Value::Null);
        if let Some(Ok((shape, values))) = r {
            for (&at, x) in shape_positions[*shape].iter().zip(values.iter()) {
                summary[at] = serde_json::json!(x);
            }
        }
        cells.extend(summary.iter().map(csv_cell));
        writeln!(out, "{}", cells.join(","))?;
    }
    out.flush()?;
    if failed > 0 {
        anyhow::bail!("{failed} of {n} runs failed");
    }
    Ok(())
}

fn load_scenario(arg: &str) -> anyhow::Result<Scenario> {
    let path = std::path::Path::new(arg);
    if path.is_file() {
        let text = std::fs::read_to_string(path)?;
        let mut sc =
            Scenario::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        // A user's own file needs only `robot` and `trajectory`.
        if sc.name.is_empty() {
            sc.name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
        }
        return Ok(sc);
    }
    scenarios::find(arg).ok_or_else(|| {
        anyhow::anyhow!(
            "`{arg}` is neither a file nor a bundled scenario; bundled: {}",
            scenarios::file_names().join(", ")
        )
    })
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let command = cli.command.unwrap_or(Command::Serve(cli.serve));
    match command {
        Command::Serve(config) => serve(config),
        Command::Healthcheck { addr, timeout_s } => healthcheck(&addr, timeout_s),
        Command::Migrate { db } => store_command(async move {
            let store = omnisim::db::Db::connect(&db).await?;
            let kind = store.store.as_str();
            store.close().await;
            println!("migrated the {kind} store {}", omnisim::db::redact(&db));
            Ok(())
        }),
        Command::Backup { file, db } => store_command(async move {
            let bytes = omnisim::db::backup(&db, &file).await?;
            println!("backed up {db} to {} ({bytes} bytes)", file.display());
            Ok(())
        }),
        Command::Check { db } => store_command(async move {
            omnisim::db::check_store(&db).await?;
            println!("ok: {db} passes PRAGMA quick_check");
            Ok(())
        }),
        Command::Restore { file, db } => store_command(async move {
            let kept = omnisim::db::restore(&db, &file).await?;
            println!("restored {db} from {}", file.display());
            if let Some(old) = kept {
                println!("the replaced store is kept as {}", old.display());
            }
            Ok(())
        }),
        Command::Calibrate { file } => calibrate(&file),
        Command::Sweep { file, threads } => sweep(&file, threads),
        Command::Scenarios => {
            for s in scenarios::all() {
                emit(format_args!("{:40} {}", s.name, s.title))?;
            }
            Ok(())
        }
        Command::Inspect { file } => inspect(&file),
        Command::RobotFromUrdf { file } => {
            let text = std::fs::read_to_string(&file)
                .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", file.display()))?;
            let import = omnisim::urdf::robot_from_urdf(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
            let out = serde_json::json!({
                "robot": import.robot, "to_fill": import.to_fill, "guesses": import.guesses,
            });
            emit(format_args!("{}", serde_json::to_string_pretty(&out)?))?;
            Ok(())
        }
        Command::Robots => {
            for r in omnisim::catalogue::robots() {
                emit(format_args!(
                    "{:24} {:13} {}",
                    r.name, r.architecture, r.title
                ))?;
            }
            Ok(())
        }
        Command::Motors => {
            for m in omnisim::catalogue::motors() {
                emit(format_args!("{:40} {}", m.name, m.title))?;
            }
            Ok(())
        }
        Command::Decide {
            precision,
            energy,
            maneuverability,
            time,
            system,
            margin,
        } => {
            let system = match system {
                Some(path) => {
                    let value: serde_json::Value =
                        serde_json::from_str(&std::fs::read_to_string(&path)?)?;
                    omnisim::analysis::fuzzy::FuzzySystem::from_json(&value)
                        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?
                }
                None => omnisim::analysis::fuzzy::FuzzySystem::paper_b(),
            };
            let inputs = [
                ("precision", precision),
                ("energy", energy),
                ("maneuverability", maneuverability),
                ("time", time),
            ]
            .map(|(n, v)| (n.to_string(), v));
            let decision = omnisim::analysis::decision::decide(&system, &inputs, margin)?;
            emit(serde_json::to_string_pretty(&decision)?)?;
            Ok(())
        }
        Command::Plan {
            scenario,
            precision,
            maneuverability,
        } => {
            let sc = load_scenario(&scenario)?;
            let request = omnisim::planning::ModePlanRequest {
                robot: sc.robot,
                trajectory: sc.trajectory,
                precision,
                maneuverability,
                friction: sc.friction,
                supply_v: sc.supply_v,
                sample_hz: sc.sample_hz,
                weights: None,
                system: None,
                margin: None,
            };
            let plan = omnisim::planning::plan(&request, |_| {})?;
            emit(serde_json::to_string_pretty(&plan)?)?;
            Ok(())
        }
        Command::Optimize {
            scenario,
            time_s,
            front,
            csv,
        } => {
            let sc = load_scenario(&scenario)?;
            let request = omnisim::optimal::PlanRequest {
                robot: omnisim::catalogue::expand(&sc.robot, "robot")?,
                path: sc.trajectory,
                limits: None,
                time_s,
                front_points: front,
                friction: sc.friction,
                sample_hz: sc.sample_hz,
                dynamic_check: None,
                heading: None,
            };
            let plan = omnisim::optimal::optimise(&request, &|_| {})?;
            if let Some(path) = csv {
                let mut out = String::from("t_s,vx_m_s,vy_m_s,omega_rad_s\n");
                for row in plan.trajectory["commanded"]
                    .as_array()
                    .into_iter()
                    .flatten()
                {
                    let f = |k: &str| row[k].as_f64().unwrap_or(0.0);
                    out.push_str(&format!(
                        "{},{},{},{}\n",
                        f("t_s"),
                        f("vx_m_s"),
                        f("vy_m_s"),
                        f("omega_rad_s")
                    ));
                }
                std::fs::write(&path, out)
                    .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
            }
            let mut summary = serde_json::to_value(&plan)?;
            if let Some(o) = summary.as_object_mut() {
                o.remove("trajectory");
            }
            emit(serde_json::to_string_pretty(&summary)?)?;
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
            // Without `--csv` nobody reads the series: the run keeps its summary only
            // (quasi-static: computed in chunks, memory flat in the sample count).
            let result = match csv {
                Some(path) => {
                    let result = simulation::simulate(&request)?;
                    let mut file = std::io::BufWriter::new(std::fs::File::create(&path)?);
                    result.series.write_csv(&mut file)?;
                    simulation::SummaryResult::from(result)
                }
                None => simulation::simulate_summary(&request)?,
            };
            if table {
                emit(table_text(&sc.name, &result))?;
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
                emit(serde_json::to_string_pretty(&out)?)?;
            }
            Ok(())
        }
    }
}

fn table_text(name: &str, r: &SummaryResult) -> String {
    use std::fmt::Write;
    let s = &r.summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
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
    let _ = writeln!(
        out,
        "{:6} {:>12} {:>10} {:>10} {:>10} {:>8} {:>12} {:>10}",
        "motor", "mean|I| (A)", "RMS (A)", "peak (A)", "Q (A·s)", "rev", "P mean (W)", "E (J)"
    );
    for m in &s.motors {
        let _ = writeln!(
            out,
            "{:6} {:>12.3} {:>10.3} {:>10.3} {:>10.3} {:>8.2} {:>12.2} {:>10.1}",
            m.name,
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
    let _ = writeln!(
        out,
        "{:6} {:>12.3} {:>10} {:>10} {:>10.3} {:>8} {:>12.2} {:>10.1}",
        "total", t.mean_abs_current_a, "", "", t.charge_as, "", t.mean_power_w, t.energy_j
    );
    let _ = writeln!(
        out,
        "peak power {:.2} W, cost {:.2}",
        t.peak_power_w, s.cost.value
    );
    for w in &r.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    out.trim_end().to_string()
}

fn store_command(
    work: impl std::future::Future<Output = anyhow::Result<()>>,
) -> anyhow::Result<()> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?
        .block_on(work)
}

fn serve(config: ServeConfig) -> anyhow::Result<()> {
    fixed_mmap_threshold();
    omnisim::telemetry::init();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let app = omnisim::startup::Application::build(config).await?;
        // The first line on stdout, for scripts and tests that start us on port 0.
        {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            writeln!(out, "listening on http://{}", app.local_addr())?;
            out.flush()?;
        }
        tracing::info!(addr = %app.local_addr(), "listening");
        app.run_until(omnisim::startup::shutdown_signal()).await
    })
}

/// glibc's allocator raises its mmap threshold, up to 32 MiB, each time a large block is
/// freed, and from then on keeps blocks of that size in its per-thread arenas after they
/// are freed: four runs of ~200 MB of series, one after the other on two workers, left
/// the server at 411 MB resident when idle (VmHWM 420 MB), under the memory budget's
/// accounting but not in fact (issue 30 item 1). A fixed threshold of 1 MiB gives every
/// block of a series back to the system when it is freed (VmHWM 230 MB, 47 MB once idle,
/// debug binary). Each thread that allocates also gets an arena of its own, up to 8 per
/// core: twelve parallel uploads parsed on twelve blocking threads left each arena with
/// its freed pieces (a peak of 568 MiB once, 380 MiB still resident after, in the test
/// of a 192 MiB budget on a loaded machine); one arena per core keeps that in bounds.
/// Both are read from the environment when the process starts, so `serve` sets
/// `MALLOC_MMAP_THRESHOLD_` and `MALLOC_ARENA_MAX` and executes itself again (same pid,
/// same arguments), unless the first is set already (or `GLIBC_TUNABLES` is). Not on
/// other C libraries.
fn fixed_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::os::unix::process::CommandExt;
        if std::env::var_os("MALLOC_MMAP_THRESHOLD_").is_some()
            || std::env::var_os("GLIBC_TUNABLES").is_some()
        {
            return;
        }
        let Ok(exe) = std::env::current_exe() else {
            return;
        };
        let arenas = std::thread::available_parallelism().map_or(2, |n| n.get().max(2));
        let mut args = std::env::args_os();
        let arg0 = args.next().unwrap_or_else(|| exe.clone().into_os_string());
        let error = std::process::Command::new(&exe)
            .arg0(arg0)
            .args(args)
            .env("MALLOC_MMAP_THRESHOLD_", "1048576")
            .env("MALLOC_ARENA_MAX", arenas.to_string())
            .exec();
        // Serve on with glibc's default threshold.
        eprintln!(
            "warning: could not set MALLOC_MMAP_THRESHOLD_ ({error}); freed memory may stay resident"
        );
    }
}

/// A minimal HTTP/1.1 GET of /api/health, so a container image needs no curl.
fn healthcheck(addr: &str, timeout_s: f64) -> anyhow::Result<()> {
    use std::io::{Read, Write};
    use std::net::ToSocketAddrs;
    let timeout = std::time::Duration::from_secs_f64(timeout_s.max(0.1));
    let target = addr
        .to_socket_addrs()?
        .next()
        .ok_or_else(|| anyhow::anyhow!("`{addr}` resolves to no address"))?;
    let mut stream = std::net::TcpStream::connect_timeout(&target, timeout)?;
    stream.set_read_timeout(Some(timeout))?;
    stream.set_write_timeout(Some(timeout))?;
    write!(
        stream,
        "GET /api/health HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )?;
    let mut answer = String::new();
    stream.read_to_string(&mut answer)?;
    let status_line = answer.lines().next().unwrap_or("");
    if status_line.split_whitespace().nth(1) == Some("200") {
        emit("ok")
    } else {
        anyhow::bail!("unhealthy: {status_line}")
    }
}
