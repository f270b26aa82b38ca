//! `/api/sweeps` (issue 18 item 3, issue 16 item 2): a base run request and a grid (the
//! cartesian product of values at paths into it) or a seeded random sample of ranges,
//! expanded into ordinary queued runs of low priority. Every expanded request is checked
//! before anything is stored, and the sweep is stored with all its runs in one
//! transaction; workers claim interactive runs first, so a sweep never makes a run
//! submitted by hand wait. A restart loses nothing: the sweep's runs are queued rows.

use axum::extract::{Path, RawQuery, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::value::RawValue;
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};

use super::ApiJsonOrdered;
use crate::db::sweeps;
use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::pool::Budgeted;
use crate::model::error::ModelError;
use crate::model::limits::Label;
use crate::run_request::{self, CreateRun, StoredRequest};
use crate::simulation::SimRequest;
use crate::state::AppState;

/// Most runs one sweep may expand into (checked on the grid's product before expanding).
pub const MAX_SWEEP_RUNS: usize = 100_000;
/// Most varied paths in one sweep.
pub const MAX_SWEEP_PATHS: usize = 16;
/// Most bytes of stored requests one sweep may queue (runs × the size of one request):
/// a sweep of large inline trajectories is refused before it is expanded.
pub const MAX_SWEEP_REQUEST_BYTES: usize = 512 << 20;

/// The first part a path may start with: the fields of a resolved run request.
const ROOTS: [&str; 8] = [
    "robot",
    "trajectory",
    "model",
    "friction",
    "supply_v",
    "sample_hz",
    "mode",
    "dynamic",
];

/// `POST /api/sweeps`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateParamSweep {
    /// A run request, as `POST /api/runs` takes (`scenario`, or `robot` and `trajectory`,
    /// and overrides).
    #[schema(value_type = Object)]
    pub base: Value,
    /// Path → values: one run per combination (the cartesian product; the first path
    /// varies slowest). Paths go into the resolved request: `robot.mass_kg`,
    /// `robot.wheels[0].radius_m`, `supply_v`, `friction`, `model`, `sample_hz`, `mode`,
    /// `trajectory.…`, `dynamic.…`.
    #[schema(value_type = Option<Object>)]
    pub grid: Option<OrderedMap<Vec<Value>>>,
    /// Or `n` runs with values drawn uniformly from `ranges` (path → `[lo, hi]`).
    pub random: Option<RandomSpec>,
    /// Store each run's series (default false: summaries only; a run's series is
    /// recomputed on demand, which is exact: a request always gives the same result).
    pub store_series: Option<bool>,
    // Text here, parsed as a `Label` by `plan`: this body is read from its text to keep
    // the grid's order, and serde_json would add its line and column to the label's error.
    /// A label for the sweep and its runs (at most 200 characters).
    pub label: Option<String>,
}

#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// How many runs (1..=100 000).
    pub n: usize,
    /// Path → `[lo, hi]`: each run's value is drawn uniformly in it.
    #[schema(value_type = Object)]
    pub ranges: OrderedMap<Vec<f64>>,
    /// The generator's seed (default 0): the same seed gives the same values.
    pub seed: Option<u64>,
}

/// A JSON object whose members keep the order they were written in (serde_json's own
/// map sorts them); a key given twice is refused.
#[derive(Debug, Clone)]
pub struct OrderedMap<V>(pub Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for OrderedMap<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V2<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for V2<V> {
            type Value = OrderedMap<V>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of path → values")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                let mut out: Vec<(String, V)> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    if out.iter().any(|(k, _)| *k == key) {
                        return Err(serde::de::Error::custom(format!(
                            "the path `{key}` is given twice"
                        )));
                    }
                    let value = map.next_value::<V>()?;
                    out.push((key, value));
                }
                Ok(OrderedMap(out))
            }
        }
        d.deserialize_map(V2(std::marker::PhantomData))
    }
}

/// One part of a path: a member or an index.
#[derive(Debug, Clone, PartialEq)]
enum Part {
    Key(String),
    Index(usize),
}

/// `robot.wheels[0].radius_m` → its parts; the first must be a field of a run request.
fn parse_path(path: &str) -> std::result::Result<Vec<Part>, String> {
    let mut parts = Vec::new();
    for piece in path.split('.') {
        let (name, mut rest) = match piece.find('[') {
            Some(k) => (&piece[..k], &piece[k..]),
            None => (piece, ""),
        };
        if name.is_empty() {
            return Err(format!("`{path}` has an empty part"));
        }
        parts.push(Part::Key(name.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("`{path}`: an index is written `[k]`"))?;
            let k: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("`{path}`: `{}` is not an index", &rest[1..close]))?;
            parts.push(Part::Index(k));
            rest = &rest[close + 1..];
        }
    }
    match parts.first() {
        Some(Part::Key(root)) if ROOTS.contains(&root.as_str()) => Ok(parts),
        _ => Err(format!(
            "`{path}` is not a path into a run request: it starts with one of {}",
            ROOTS.join(", ")
        )),
    }
}

/// Sets the value at `parts` in a resolved request; a missing member of an object is
/// created (an override not given in the base), a missing index is an error.
fn set_path(doc: &mut Value, parts: &[Part], value: Value) -> std::result::Result<(), String> {
    let mut node = doc;
    for (k, part) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        node = match part {
            Part::Key(key) => {
                if node.is_null() {
                    *node = Value::Object(Default::default());
                }
                let Some(object) = node.as_object_mut() else {
                    return Err(format!("`{key}` is not inside an object"));
                };
                if last {
                    object.insert(key.clone(), value);
                    return Ok(());
                }
                object.entry(key.clone()).or_insert(Value::Null)
            }
            Part::Index(i) => {
                let Some(array) = node.as_array_mut() else {
                    return Err(format!("[{i}] is not inside a list"));
                };
                let len = array.len();
                let Some(item) = array.get_mut(*i) else {
                    return Err(format!("[{i}] is beyond the list's {len} items"));
                };
                if last {
                    *item = value;
                    return Ok(());
                }
                item
            }
        };
    }
    Err("an empty path".into())
}

/// Where each varied path came from in the request, for error paths.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    Grid,
    Random,
}

/// A sweep expanded and checked: its paths and one resolved request per run.
pub struct Expanded {
    pub paths: Vec<String>,
    /// Each run's values (in path order) and its resolved request.
    pub runs: Vec<(Vec<Value>, SimRequest)>,
    pub scenario: Option<String>,
    pub label: Option<String>,
    pub store_series: bool,
    /// The random sample's seed, when there is one.
    pub seed: Option<u64>,
    /// What the runs' series will take in the store, bytes, when they are stored
    /// (`store_series`; estimated before the sweep is accepted, charged to the quota).
    pub series_bytes: u64,
}

/// xorshift64* (a documented, fixed generator: the same seed gives the same sample on
/// every machine and version).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        // splitmix64 of the seed: never the zero state, and nearby seeds differ at once.
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Rng((z ^ (z >> 31)) | 1)
    }

    /// Uniform in [0, 1).
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The request's path of a varied path (`grid.robot.mass_kg`, `random.ranges.supply_v`).
fn source_path(source: Source, path: &str) -> String {
    match source {
        Source::Grid => format!("grid.{path}"),
        Source::Random => format!("random.ranges.{path}"),
    }
}

/// Checks the sizes of a sweep without expanding it: the run count (the grid's product),
/// the paths and their values. Returns the run count.
fn planned_runs(body: &CreateParamSweep) -> Result<usize> {
    match (&body.grid, &body.random) {
        (Some(_), Some(_)) => Err(ApiError::invalid(
            "random",
            "give a `grid` or a `random` sample, not both",
        )),
        (None, None) => Err(ApiError::invalid(
            "grid",
            "give a `grid` (path → values) or a `random` sample",
        )),
        (Some(grid), None) => {
            if grid.0.is_empty() {
                return Err(ApiError::invalid("grid", "give at least one path"));
            }
            if grid.0.len() > MAX_SWEEP_PATHS {
                return Err(ApiError::invalid(
                    "grid",
                    format!("at most {MAX_SWEEP_PATHS} paths, got {}", grid.0.len()),
                ));
            }
            let mut product: usize = 1;
            for (path, values) in &grid.0 {
                if values.is_empty() {
                    return Err(ApiError::invalid(
                        &format!("grid.{path}"),
                        "give at least one value",
                    ));
                }
                product = product.saturating_mul(values.len());
            }
            if product > MAX_SWEEP_RUNS {
                let sizes: Vec<String> = grid.0.iter().map(|(_, v)| v.len().to_string()).collect();
                return Err(ApiError::invalid(
                    "grid",
                    format!(
                        "{} = {product} runs is more than the {MAX_SWEEP_RUNS} one sweep may hold",
                        sizes.join(" × ")
                    ),
                ));
            }
            Ok(product)
        }
        (None, Some(random)) => {
            if !(1..=MAX_SWEEP_RUNS).contains(&random.n) {
                return Err(ApiError::invalid(
                    "random.n",
                    format!("must be between 1 and {MAX_SWEEP_RUNS}, got {}", random.n),
                ));
            }
            if random.ranges.0.is_empty() {
                return Err(ApiError::invalid("random.ranges", "give at least one path"));
            }
            if random.ranges.0.len() > MAX_SWEEP_PATHS {
                return Err(ApiError::invalid(
                    "random.ranges",
                    format!(
                        "at most {MAX_SWEEP_PATHS} paths, got {}",
                        random.ranges.0.len()
                    ),
                ));
            }
            for (path, range) in &random.ranges.0 {
                let at = format!("random.ranges.{path}");
                match range.as_slice() {
                    [lo, hi] if lo.is_finite() && hi.is_finite() && lo <= hi => {}
                    [_, _] => {
                        return Err(ApiError::invalid(
                            &at,
                            "must be [lo, hi] with finite lo ≤ hi",
                        ));
                    }
                    _ => return Err(ApiError::invalid(&at, "must be [lo, hi]")),
                }
            }
            Ok(random.n)
        }
    }
}

/// The varied paths with where they came from, parsed.
fn varied_paths(body: &CreateParamSweep) -> Result<Vec<(String, Vec<Part>, Source)>> {
    let names: Vec<(String, Source)> = match (&body.grid, &body.random) {
        (Some(grid), _) => grid
            .0
            .iter()
            .map(|(p, _)| (p.clone(), Source::Grid))
            .collect(),
        (None, Some(random)) => random
            .ranges
            .0
            .iter()
            .map(|(p, _)| (p.clone(), Source::Random))
            .collect(),
        (None, None) => Vec::new(),
    };
    names
        .into_iter()
        .map(|(path, source)| {
            let parts =
                parse_path(&path).map_err(|m| ApiError::invalid(&source_path(source, &path), m))?;
            Ok((path, parts, source))
        })
        .collect()
}

/// The base request, resolved (a scenario's documents and options, then the base's):
/// the documents the paths go into. 422 at `base.…` for a bad base.
pub fn resolve_base(base: &Value) -> Result<(CreateRun, SimRequest)> {
    let body: CreateRun = serde_path_to_error::deserialize(base.clone()).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." {
            "base".to_string()
        } else {
            format!("base.{path}")
        };
        ApiError::invalid(&path, e.inner().to_string())
    })?;
    if body
        .trajectory
        .as_ref()
        .is_some_and(|t| t.get("from_experiment").is_some())
    {
        return Err(ApiError::invalid(
            "base.trajectory.from_experiment",
            "a sweep's base takes a trajectory document or a scenario, not a stored log's motion",
        ));
    }
    let request = run_request::resolve(&body).map_err(|e| match e {
        ApiError::Invalid { .. } => e.prefixed("base"),
        other => other,
    })?;
    Ok((body, request))
}

/// Expands a sweep into its runs and checks every one of them (CPU work: call it off
/// the async threads). A run that the core refuses is a 422 at the grid value (or the
/// random range) that made it invalid, or at `base.…` when the error is elsewhere, with
/// the run's index and values in `details`.
pub fn expand(body: &CreateParamSweep) -> Result<Expanded> {
    expand_until(body, &|| false, f64::INFINITY).map(|e| e.expect("an expansion nobody stops"))
}

/// [`expand`], checking `stop` between runs: None once it says to stop (the client went
/// away, or the job's time budget is spent); each run within `memory_limit_mb`
/// (`--job-memory-limit-mb`, 422 at `base.sample_hz` beyond).
pub fn expand_until(
    body: &CreateParamSweep,
    stop: &dyn Fn() -> bool,
    memory_limit_mb: f64,
) -> Result<Option<Expanded>> {
    let plan = plan(body)?;
    let mut runs = Vec::with_capacity(plan.len());
    let mut series_bytes = 0u64;
    for k in 0..plan.len() {
        if k % 256 == 0 && stop() {
            return Ok(None);
        }
        let (request, prepared) = plan.request(k)?;
        run_request::check_memory(&prepared, memory_limit_mb).map_err(|e| e.prefixed("base"))?;
        // The stored channels: the series' columns of f64, half the memory estimate (which
        // counts the series and its encoded copy).
        series_bytes = series_bytes.saturating_add(run_request::estimated_bytes(&prepared) / 2);
        runs.push((plan.values(k).to_vec(), request));
    }
    let Plan {
        paths,
        scenario,
        label,
        store_series,
        seed,
        ..
    } = plan;
    Ok(Some(Expanded {
        paths: paths.into_iter().map(|(p, _, _)| p).collect(),
        runs,
        scenario,
        label,
        store_series,
        seed,
        series_bytes: if store_series { series_bytes } else { 0 },
    }))
}

/// A sweep's runs, built one at a time (`omnisim sweep` holds one run's request per
/// thread, not all of them): the base document, the varied paths and each run's values.
pub struct Plan {
    paths: Vec<(String, Vec<Part>, Source)>,
    template: Value,
    /// Each run's values and, for a grid, the index of each value in its list.
    combos: Vec<(Vec<Value>, Vec<usize>)>,
    pub scenario: Option<String>,
    pub label: Option<String>,
    pub store_series: bool,
    pub seed: Option<u64>,
}

impl Plan {
    /// How many runs.
    pub fn len(&self) -> usize {
        self.combos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.combos.is_empty()
    }

    /// The varied paths, in order.
    pub fn path_names(&self) -> Vec<String> {
        self.paths.iter().map(|(p, _, _)| p.clone()).collect()
    }

    /// Run k's values, in path order.
    pub fn values(&self, k: usize) -> &[Value] {
        &self.combos[k].0
    }

    /// Run k's request, checked by the core (the error is [`expand`]'s for that run).
    pub fn request(&self, k: usize) -> Result<(SimRequest, crate::simulation::Prepared)> {
        let (values, index) = &self.combos[k];
        let mut doc = self.template.clone();
        for ((path, parts, source), value) in self.paths.iter().zip(values) {
            // A path that does not fit the documents fails for every value alike: the
            // path is named, not the value.
            set_path(&mut doc, parts, value.clone())
                .map_err(|m| ApiError::invalid(&source_path(*source, path), m))?;
        }
        let request: SimRequest = serde_path_to_error::deserialize(doc).map_err(|e| {
            let at = e.path().to_string();
            run_error(
                ModelError::invalid(&at, e.inner().to_string()),
                &self.paths,
                index,
                k,
                values,
            )
        })?;
        let prepared = run_request::validate(&request)
            .map_err(|e| run_error(e, &self.paths, index, k, values))?;
        Ok((request, prepared))
    }
}

/// A sweep's plan: its base resolved and its runs' values, none of them built yet (see
/// [`expand`] for the checks and errors).
pub fn plan(body: &CreateParamSweep) -> Result<Plan> {
    let n = planned_runs(body)?;
    let label = body.label.clone().map(Label::parse).transpose();
    let label = label.map_err(|m| ApiError::invalid("label", m))?;
    let paths = varied_paths(body)?;
    let (base, resolved) = resolve_base(&body.base)?;
    let template = serde_json::to_value(&resolved).map_err(|e| ApiError::Internal(e.into()))?;
    // Bounded memory before expanding: runs × the size of one stored request.
    let one = template.to_string().len() + 256;
    if n.saturating_mul(one) > MAX_SWEEP_REQUEST_BYTES {
        return Err(ApiError::invalid(
            if body.grid.is_some() {
                "grid"
            } else {
                "random.n"
            },
            format!(
                "{n} runs of a {one}-byte request is more than the {MAX_SWEEP_REQUEST_BYTES} \
                 bytes one sweep may queue"
            ),
        ));
    }
    let combos: Vec<(Vec<Value>, Vec<usize>)> = match (&body.grid, &body.random) {
        (Some(grid), _) => {
            let lists: Vec<&Vec<Value>> = grid.0.iter().map(|(_, v)| v).collect();
            let mut out = Vec::with_capacity(n);
            let mut index = vec![0usize; lists.len()];
            for _ in 0..n {
                out.push((
                    index
                        .iter()
                        .zip(&lists)
                        .map(|(&i, l)| l[i].clone())
                        .collect(),
                    index.clone(),
                ));
                // The last path varies fastest.
                for d in (0..lists.len()).rev() {
                    index[d] += 1;
                    if index[d] < lists[d].len() {
                        break;
                    }
                    index[d] = 0;
                }
            }
            out
        }
        (None, Some(random)) => {
            let mut rng = Rng::new(random.seed.unwrap_or(0));
            (0..n)
                .map(|_| {
                    let values = random
                        .ranges
                        .0
                        .iter()
                        .map(|(_, r)| json!(r[0] + (r[1] - r[0]) * rng.next_f64()))
                        .collect();
                    (values, Vec::new())
                })
                .collect()
        }
        (None, None) => Vec::new(),
    };
    Ok(Plan {
        paths,
        template,
        combos,
        scenario: base.scenario,
        label: label.or(base.label).map(String::from),
        store_series: body.store_series.unwrap_or(false),
        seed: body.random.as_ref().map(|r| r.seed.unwrap_or(0)),
    })
}

/// `grid.robot.mass_kg[2]` (a grid value) or `random.ranges.robot.mass_kg`.
fn value_path(source: Source, path: &str, index: Option<usize>) -> String {
    match (source, index) {
        (Source::Grid, Some(i)) => format!("grid.{path}[{i}]"),
        _ => source_path(source, path),
    }
}

/// A run the core refused, named at the value that made it so.
fn run_error(
    e: ModelError,
    paths: &[(String, Vec<Part>, Source)],
    index: &[usize],
    run: usize,
    values: &[Value],
) -> ApiError {
    let at = e.path().to_string();
    // The varied path the error is at or under (`robot.wheels[0]` for an error at
    // `robot.wheels[0].radius_m` counts too).
    let varied = paths.iter().enumerate().find(|(_, (p, _, _))| {
        at == *p || at.starts_with(&format!("{p}.")) || at.starts_with(&format!("{p}["))
    });
    let path = match varied {
        Some((d, (p, _, source))) => value_path(*source, p, index.get(d).copied()),
        None if at.is_empty() => "base".to_string(),
        None => format!("base.{at}"),
    };
    let named: serde_json::Map<String, Value> = paths
        .iter()
        .zip(values)
        .map(|((p, _, _), v)| (p.clone(), v.clone()))
        .collect();
    let code = match &e {
        ModelError::NotDrivable { .. } => "not_drivable",
        ModelError::Parse { .. } => "invalid_document",
        ModelError::Invalid(_) => "invalid_field",
    };
    let message = format!(
        "run {run} of the sweep ({}): {e}",
        Value::Object(named.clone())
    );
    ApiError::Invalid {
        code,
        details: json!({
            "path": path,
            "errors": [{"path": path, "message": message}],
            "run": run,
            "values": named,
            "request_path": at,
        }),
        message,
    }
}

#[derive(Serialize, ToSchema)]
pub struct SweepCreated {
    pub id: String,
    /// How many runs were queued.
    pub runs: usize,
    /// Always `queued`.
    pub status: String,
}

/// Queue a parameter sweep.
#[utoipa::path(post, path = "/api/sweeps", tag = "sweeps", request_body = CreateParamSweep,
    responses(
        (status = 202, description = "Queued with all its runs", body = SweepCreated,
         headers(("Location" = String, description = "/api/sweeps/{id}"))),
        (status = 404, description = "Unknown scenario in `base`", body = ErrorBody),
        (status = 422, description = "Invalid field, a run the core refuses (`details.path` at the grid value, `details.run`, `details.values`), or more than 100 000 runs", body = ErrorBody),
        (status = 429, description = "The sweep runs' queue is full; see Retry-After", body = ErrorBody),
    ))]
pub async fn create_param_sweep(
    State(state): State<AppState>,
    ApiJsonOrdered(body): ApiJsonOrdered<CreateParamSweep>,
) -> Result<Response> {
    if *state.shutdown.borrow() {
        return Err(ApiError::ShuttingDown);
    }
    // The sizes first, cheaply, on this thread: a 10¹⁰-run grid is refused before any
    // expansion.
    let n = planned_runs(&body)?;
    let request_text = serde_json::to_string(&json!({
        "base": body.base,
        "grid": body.grid.as_ref().map(|g| ordered_json(&g.0)),
        "random": body.random.as_ref().map(|r| json!({
            "n": r.n,
            "ranges": ordered_json(&r.ranges.0),
            "seed": r.seed.unwrap_or(0),
        })),
        "store_series": body.store_series.unwrap_or(false),
        "label": body.label,
    }))
    .map_err(|e| ApiError::Internal(e.into()))?;
    // Expanding, checking and serialising up to 100 000 requests is long work: on the
    // long-work thread, within the job budget, stopped if the client goes away.
    let budget = state.config.job_time_limit();
    let memory_limit_mb = state.config.job_memory_limit_mb;
    let prepared = state
        .queue
        .heavy
        .run_budgeted(budget, move |watch| -> Result<Option<Prepared>> {
            let Some(expanded) = expand_until(&body, &|| watch.is_cancelled(), memory_limit_mb)?
            else {
                return Ok(None);
            };
            let serialised = |e: serde_json::Error| ApiError::Internal(e.into());
            let new_runs = expanded
                .runs
                .iter()
                .map(|(values, request)| {
                    Ok(sweeps::NewSweepRun {
                        id: uuid::Uuid::now_v7().to_string(),
                        label: expanded.label.clone(),
                        scenario: expanded.scenario.clone(),
                        request: serde_json::to_string(&StoredRequest {
                            scenario: expanded.scenario.as_deref(),
                            label: expanded.label.as_deref(),
                            sim: request,
                        })
                        .map_err(serialised)?,
                        values: serde_json::to_string(values).map_err(serialised)?,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            // What the sweep writes: each run's row (its request and values, and about
            // 2 KiB of summary once done), and its series when they are stored.
            let rows_bytes: u64 = new_runs
                .iter()
                .map(|r| (r.request.len() + r.values.len() + SUMMARY_BYTES) as u64)
                .sum();
            Ok(Some(Prepared {
                paths: serde_json::to_string(&expanded.paths).map_err(serialised)?,
                label: expanded.label,
                store_series: expanded.store_series,
                new_runs,
                store_bytes: rows_bytes.saturating_add(expanded.series_bytes),
            }))
        })
        .await
        .map_err(|e| ApiError::Internal(e.into()))?;
    let prepared = match prepared {
        Budgeted::Done(Ok(Some(p))) => p,
        Budgeted::Done(Err(e)) => return Err(e),
        Budgeted::Done(Ok(None)) | Budgeted::OverBudget => {
            return Err(ApiError::over_budget("sweep expansion", budget));
        }
    };
    debug_assert_eq!(prepared.new_runs.len(), n);
    // Charged before it is accepted: a sweep just under the quota stored 8.29× it.
    crate::security::check_quota(&state, prepared.store_bytes).await?;
    let id = uuid::Uuid::now_v7().to_string();
    state.queue.reserve_sweep(n)?;
    let stored = sweeps::insert(
        &state.db.writer,
        &sweeps::NewSweep {
            id: &id,
            label: prepared.label.as_deref(),
            request: &request_text,
            paths: &prepared.paths,
            store_series: prepared.store_series,
        },
        &prepared.new_runs,
    )
    .await;
    if let Err(e) = stored {
        state.queue.release_sweep(n);
        return Err(e.into());
    }
    state.queue.notify(n);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, format!("/api/sweeps/{id}"))],
        axum::Json(SweepCreated {
            id,
            runs: n,
            status: "queued".into(),
        }),
    )
        .into_response())
}

/// A sweep ready to store: its runs serialised as the queue keeps them.
struct Prepared {
    paths: String,
    label: Option<String>,
    store_series: bool,
    new_runs: Vec<sweeps::NewSweepRun>,
    /// What storing it and its results will take, bytes (estimated).
    store_bytes: u64,
}

/// A run's stored summary, bytes (about 2 KiB for four motors), charged per sweep run.
const SUMMARY_BYTES: usize = 2048;

/// An ordered map as a JSON object (serde_json's map would sort it: the order is kept in
/// the text instead, which is what is stored).
fn ordered_json<V: Serialize>(entries: &[(String, V)]) -> Box<RawValue> {
    let mut text = String::from("{");
    for (k, (key, value)) in entries.iter().enumerate() {
        if k > 0 {
            text.push(',');
        }
        text.push_str(&serde_json::to_string(key).unwrap_or_default());
        text.push(':');
        text.push_str(&serde_json::to_string(value).unwrap_or_default());
    }
    text.push('}');
    RawValue::from_string(text)
        .unwrap_or_else(|_| RawValue::from_string("{}".into()).expect("an empty object is JSON"))
}

/// A sweep's status from its runs' counts.
pub fn status_of(c: &sweeps::Counts, cancelled: bool) -> &'static str {
    if c.queued > 0 || c.running > 0 {
        if c.running == 0 && c.finished() == 0 {
            "queued"
        } else {
            "running"
        }
    } else if cancelled {
        "cancelled"
    } else if c.done == 0 && c.failed > 0 {
        "failed"
    } else {
        "done"
    }
}

/// A sweep without its rows (`GET /api/sweeps` items).
#[derive(Serialize, ToSchema)]
pub struct SweepView {
    pub id: String,
    pub created_at: String,
    pub label: Option<String>,
    /// `queued` (no run started), `running`, `done` (every run finished, some may have
    /// failed: see `failed`), `failed` (every run failed), `cancelled`.
    pub status: String,
    /// Finished runs (done, failed or cancelled) over all runs.
    pub progress: f64,
    pub runs: i64,
    pub queued: i64,
    pub running: i64,
    pub done: i64,
    pub failed: i64,
    pub cancelled: i64,
    pub store_series: bool,
    /// The varied paths, in the request's order.
    pub paths: Vec<String>,
    /// The request as received.
    #[schema(value_type = Object)]
    pub request: Box<RawValue>,
    /// One per run, in expansion order (left out with `rows=false`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<SweepRowView>>,
}

#[derive(Serialize, ToSchema)]
pub struct SweepRowView {
    pub run_id: String,
    #[schema(value_type = crate::schemas::RunStatusSchema)]
    pub status: String,
    /// Path → the run's value.
    #[schema(value_type = Object)]
    pub values: serde_json::Map<String, Value>,
    /// The run's SUMMARY once done.
    #[schema(value_type = Option<crate::schemas::SummarySchema>)]
    pub summary: Option<Box<RawValue>>,
    /// The error of a failed run.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<crate::error::ErrorObject>)]
    pub error: Option<Box<RawValue>>,
}

fn raw(text: String) -> Box<RawValue> {
    RawValue::from_string(text)
        .unwrap_or_else(|_| RawValue::from_string("null".into()).expect("null is JSON"))
}

fn paths_of(row: &sweeps::SweepRow) -> Vec<String> {
    serde_json::from_str(&row.paths).unwrap_or_default()
}

fn values_of(paths: &[String], values: Option<&str>) -> Vec<Value> {
    let values: Vec<Value> = values
        .and_then(|v| serde_json::from_str(v).ok())
        .unwrap_or_default();
    paths
        .iter()
        .enumerate()
        .map(|(k, _)| values.get(k).cloned().unwrap_or(Value::Null))
        .collect()
}

async fn view(state: &AppState, row: sweeps::SweepRow, with_rows: bool) -> Result<SweepView> {
    let counts = sweeps::counts(&state.db.reader, &row.id).await?;
    let paths = paths_of(&row);
    let rows = if with_rows {
        let runs = sweeps::runs_of(&state.db.reader, &row.id).await?;
        Some(
            runs.into_iter()
                .map(|r| SweepRowView {
                    values: paths
                        .iter()
                        .cloned()
                        .zip(values_of(&paths, r.sweep_values.as_deref()))
                        .collect(),
                    run_id: r.id,
                    status: r.status,
                    summary: r.summary.map(raw),
                    error: r.error.map(raw),
                })
                .collect(),
        )
    } else {
        None
    };
    // Runs deleted one by one no longer count.
    let total = counts.total();
    Ok(SweepView {
        status: status_of(&counts, row.cancelled_at.is_some()).into(),
        progress: if total > 0 {
            counts.finished() as f64 / total as f64
        } else {
            1.0
        },
        runs: row.runs,
        queued: counts.queued,
        running: counts.running,
        done: counts.done,
        failed: counts.failed,
        cancelled: counts.cancelled,
        store_series: row.store_series,
        paths,
        request: raw(row.request),
        id: row.id,
        created_at: row.created_at,
        label: row.label,
        rows,
    })
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct SweepParams {
    /// Include the rows (default true); `false` gives the status and counts alone.
    pub rows: Option<bool>,
}

/// A sweep: status, progress, counts and one row per run.
#[utoipa::path(get, path = "/api/sweeps/{id}", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id"), SweepParams),
    responses((status = 200, body = SweepView), (status = 404, body = ErrorBody)))]
pub async fn get_param_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> Result<axum::Json<SweepView>> {
    let params: SweepParams = super::common::parse_query(query.as_deref())?;
    let row = sweeps::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    Ok(axum::Json(
        view(&state, row, params.rows.unwrap_or(true)).await?,
    ))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListParams {
    /// Page size, 1..=500 (default 50).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

#[derive(Serialize, ToSchema)]
pub struct SweepPage {
    /// Newest first, without rows.
    pub items: Vec<SweepView>,
    pub next_cursor: Option<String>,
}

/// List sweeps, newest first (without their rows).
#[utoipa::path(get, path = "/api/sweeps", tag = "sweeps", params(ListParams),
    responses((status = 200, body = SweepPage), (status = 400, description = "Bad parameter", body = ErrorBody)))]
pub async fn list_param_sweeps(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
) -> Result<axum::Json<SweepPage>> {
    let params: ListParams = super::common::parse_query(query.as_deref())?;
    let limit = super::common::page_limit(params.limit, 50, 500)?;
    let cursor = super::common::uuid_cursor(params.cursor.as_deref())?;
    let rows = sweeps::list(&state.db.reader, cursor, limit + 1).await?;
    let more = rows.len() as i64 > limit;
    let mut items = Vec::new();
    for row in rows.into_iter().take(limit as usize) {
        items.push(view(&state, row, false).await?);
    }
    let next_cursor = if more {
        items.last().map(|s| s.id.clone())
    } else {
        None
    };
    Ok(axum::Json(SweepPage { items, next_cursor }))
}

/// Cancel a sweep: its queued runs are cancelled, its running ones stopped.
#[utoipa::path(post, path = "/api/sweeps/{id}/cancel", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id")),
    responses((status = 200, description = "The sweep, without rows", body = SweepView),
              (status = 404, body = ErrorBody),
              (status = 409, description = "Every run has already finished", body = ErrorBody)))]
pub async fn cancel_param_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<SweepView>> {
    let cancelled = sweeps::cancel(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    if cancelled.queued == 0 && cancelled.running.is_empty() {
        return Err(ApiError::Conflict {
            code: "sweep_finished",
            message: "every run of the sweep has already finished".into(),
            details: json!({ "id": id }),
        });
    }
    state.queue.release_sweep(cancelled.queued as usize);
    for run in &cancelled.running {
        state.queue.interrupt(run);
        state.queue.publish(run, crate::jobs::EventKind::Cancelled);
    }
    let row = sweeps::get(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    Ok(axum::Json(view(&state, row, false).await?))
}

/// Delete a sweep with its runs (running ones are stopped) and their series.
#[utoipa::path(delete, path = "/api/sweeps/{id}", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody)))]
pub async fn delete_param_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode> {
    let deleted = sweeps::delete(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    for run in &deleted.run_ids {
        state.queue.interrupt(run);
        state.forget_run(run);
    }
    state.queue.release_sweep(deleted.queued as usize);
    Ok(StatusCode::NO_CONTENT)
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct TableParams {
    /// `json` (default) or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<crate::series::answer::Format>,
}

/// The results table: the columns and one row per run.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Table {
    /// `run_id`, `status`, the varied paths, then the summary's scalar fields
    /// (`duration_s`, `distance_m`, `total.…`, `cost.value`, `M1.…` per motor,
    /// `tracking.…`, `supply.…`), named with their unit as the series columns are.
    pub columns: Vec<String>,
    /// One per run, in expansion order; a value is null where the run has none (not done).
    #[schema(value_type = Vec<Vec<Object>>)]
    pub rows: Vec<Vec<Value>>,
}

/// One run for the table: its id, status, values and SUMMARY (JSON text).
pub struct TableInput<'a> {
    pub run_id: &'a str,
    pub status: &'a str,
    pub values: Vec<Value>,
    pub summary: Option<&'a str>,
}

/// The summary's scalar fields, flattened in a fixed order: the top-level numbers, the
/// totals, the cost's value, each motor's fields under its `motor` (`M1.…`), tracking and
/// supply. The cost's weights (inputs, not results) and names are left out.
pub fn flatten_summary(summary: &Value) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    let Some(object) = summary.as_object() else {
        return out;
    };
    fn numbers(prefix: &str, v: &Value, out: &mut Vec<(String, f64)>) {
        match v {
            Value::Number(n) => {
                if let Some(x) = n.as_f64() {
                    out.push((prefix.to_string(), x));
                }
            }
            Value::Object(o) => {
                for (k, v) in o {
                    let name = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    numbers(&name, v, out);
                }
            }
            _ => {}
        }
    }
    for key in ["duration_s", "distance_m"] {
        if let Some(v) = object.get(key) {
            numbers(key, v, &mut out);
        }
    }
    if let Some(total) = object.get("total") {
        numbers("total", total, &mut out);
    }
    if let Some(value) = object.get("cost").and_then(|c| c.get("value")) {
        numbers("cost.value", value, &mut out);
    }
    for (k, motor) in object
        .get("motors")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let name = motor
            .get("motor")
            .and_then(Value::as_str)
            .map_or_else(|| format!("M{}", k + 1), str::to_string);
        numbers(&name, motor, &mut out);
    }
    for key in ["tracking", "supply"] {
        if let Some(v) = object.get(key) {
            numbers(key, v, &mut out);
        }
    }
    out
}

/// Builds the table of a sweep's runs; the summary columns are those of every done run
/// (a column a run lacks is null in its row).
pub fn build_table(paths: &[String], runs: &[TableInput<'_>]) -> Table {
    let mut summary_columns: Vec<String> = Vec::new();
    let mut position: std::collections::HashMap<String, usize> = Default::default();
    let flat: Vec<Vec<(String, f64)>> = runs
        .iter()
        .map(|r| {
            r.summary
                .and_then(|s| serde_json::from_str::<Value>(s).ok())
                .map(|s| flatten_summary(&s))
                .unwrap_or_default()
        })
        .collect();
    for row in &flat {
        for (name, _) in row {
            if !position.contains_key(name) {
                position.insert(name.clone(), summary_columns.len());
                summary_columns.push(name.clone());
            }
        }
    }
    let mut columns = vec!["run_id".to_string(), "status".to_string()];
    columns.extend(paths.iter().cloned());
    columns.extend(summary_columns.iter().cloned());
    let rows = runs
        .iter()
        .zip(flat)
        .map(|(r, fields)| {
            let mut row = Vec::with_capacity(columns.len());
            row.push(json!(r.run_id));
            row.push(json!(r.status));
            row.extend((0..paths.len()).map(|k| r.values.get(k).cloned().unwrap_or(Value::Null)));
            let mut summary = vec![Value::Null; summary_columns.len()];
            for (name, x) in fields {
                summary[position[&name]] = json!(x);
            }
            row.extend(summary);
            row
        })
        .collect();
    Table { columns, rows }
}

/// The table as CSV: a header row, then one row per run; numbers in the shortest form
/// that reads back to the same f64, text quoted when it must be, null empty.
pub fn table_csv(table: &Table) -> String {
    let mut out = String::new();
    let header: Vec<String> = table.columns.iter().map(|c| csv_quote(c)).collect();
    out.push_str(&header.join(","));
    out.push('\n');
    for row in &table.rows {
        let cells: Vec<String> = row.iter().map(csv_cell).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// One cell of [`table_csv`]: a number in the shortest form that reads back to the same
/// f64, text quoted when it must be, null empty.
pub fn csv_cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => format!("{x}"),
            _ => n.to_string(),
        },
        Value::String(s) => csv_quote(s),
        Value::Bool(b) => b.to_string(),
        other => csv_quote(&other.to_string()),
    }
}

/// Text as a CSV field of [`table_csv`]: quoted when it holds a comma, quote or newline.
pub fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The results table of a sweep, as JSON (`Table`) or CSV.
#[utoipa::path(get, path = "/api/sweeps/{id}/table", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id"), TableParams),
    responses(
        (status = 200, description = "JSON (`Table`) or CSV with a header row",
         content((Table = "application/json"), (String = "text/csv"))),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn get_param_sweep_table(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let params: TableParams = super::common::parse_query(query.as_deref())?;
    let format = params.format.unwrap_or_default();
    let row = sweeps::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    let paths = paths_of(&row);
    let runs = sweeps::runs_of(&state.db.reader, &id).await?;
    let body = tokio::task::spawn_blocking(move || -> Result<Vec<u8>> {
        let inputs: Vec<TableInput<'_>> = runs
            .iter()
            .map(|r| TableInput {
                run_id: &r.id,
                status: &r.status,
                values: values_of(&paths, r.sweep_values.as_deref()),
                summary: r.summary.as_deref(),
            })
            .collect();
        let table = build_table(&paths, &inputs);
        if format.is_csv() {
            Ok(table_csv(&table).into_bytes())
        } else {
            crate::series::encode::to_json(&table)
        }
    })
    .await
    .map_err(|e| ApiError::Internal(e.into()))??;
    Ok(crate::series::encode::series_response(format, body))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_into_members_and_indices() {
        assert_eq!(
            parse_path("robot.wheels[2].radius_m").unwrap(),
            vec![
                Part::Key("robot".into()),
                Part::Key("wheels".into()),
                Part::Index(2),
                Part::Key("radius_m".into())
            ]
        );
        assert!(parse_path("supply_v").is_ok());
        assert!(parse_path("robots.mass_kg").is_err());
        assert!(parse_path("robot..mass_kg").is_err());
        assert!(parse_path("robot.wheels[x]").is_err());
        assert!(parse_path("robot.wheels[1").is_err());
    }

    #[test]
    fn a_value_is_set_at_its_path_and_a_missing_index_is_an_error() {
        let mut doc =
            json!({"robot": {"wheels": [{"radius_m": 1.0}, {"radius_m": 2.0}]}, "supply_v": null});
        set_path(
            &mut doc,
            &parse_path("robot.wheels[1].radius_m").unwrap(),
            json!(3.0),
        )
        .unwrap();
        set_path(&mut doc, &parse_path("supply_v").unwrap(), json!(24.0)).unwrap();
        assert_eq!(doc["robot"]["wheels"][1]["radius_m"], json!(3.0));
        assert_eq!(doc["robot"]["wheels"][0]["radius_m"], json!(1.0));
        assert_eq!(doc["supply_v"], json!(24.0));
        assert!(
            set_path(
                &mut doc,
                &parse_path("robot.wheels[5].radius_m").unwrap(),
                json!(1)
            )
            .is_err()
        );
    }

    #[test]
    fn the_generator_is_uniform_in_the_unit_interval_and_repeatable() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<f64> = (0..20_000).map(|_| a.next_f64()).collect();
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        assert!(
            xs.iter()
                .zip((0..20_000).map(|_| b.next_f64()))
                .all(|(x, y)| *x == y)
        );
        // Mean 1/2 and variance 1/12 of the uniform law, within 5 standard errors.
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        assert!((mean - 0.5).abs() < 5.0 * (1.0 / 12.0 / n).sqrt(), "{mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.01, "{var}");
        assert_ne!(Rng::new(8).next_f64(), Rng::new(7).next_f64());
    }
}
