//! Parameter sweeps (issue 18 item 3): a base request, the paths varied in it and their
//! values (a grid's cartesian product or a seeded uniform sample), expanded into one
//! checked run request at a time, and the table of the runs' summaries. Pure: the service
//! resolves the base against its scenario and queues the runs; `omnisim sweep` runs them.

use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Value, json};

use crate::model::error::ModelError;
use crate::model::robot::Robot;
use crate::model::trajectory::Trajectory;
use crate::simulation::{self, Prepared, SimRequest};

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

/// A sweep the core refuses: a 422 at `path` (the grid value, the random range or
/// `base.…` that made it so), with what the service adds to its error body's `details`.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepError {
    /// `invalid_field`, `invalid_document` or `not_drivable`.
    pub code: &'static str,
    /// The request's path of the bad value (`grid.robot.mass_kg[2]`).
    pub path: String,
    /// The whole message (`grid: give at least one path`).
    pub message: String,
    /// The message at `path` alone (the error body's `errors[0].message`).
    pub reason: String,
    /// More members of the error body's `details` (`run`, `values`, `request_path`).
    pub details: serde_json::Map<String, Value>,
}

impl SweepError {
    fn invalid(path: &str, reason: impl Into<String>) -> SweepError {
        let reason = reason.into();
        SweepError {
            code: "invalid_field",
            path: path.to_string(),
            message: format!("{path}: {reason}"),
            reason,
            details: Default::default(),
        }
    }
}

impl std::fmt::Display for SweepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SweepError {}

#[derive(Debug, Clone, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// How many runs (1..=100 000).
    pub n: usize,
    /// Path → `[lo, hi]`: each run's value is drawn uniformly in it.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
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
pub fn planned_runs(varied: Varied<'_>) -> Result<usize, SweepError> {
    match (varied.grid, varied.random) {
        (Some(_), Some(_)) => Err(SweepError::invalid(
            "random",
            "give a `grid` or a `random` sample, not both",
        )),
        (None, None) => Err(SweepError::invalid(
            "grid",
            "give a `grid` (path → values) or a `random` sample",
        )),
        (Some(grid), None) => {
            if grid.0.is_empty() {
                return Err(SweepError::invalid("grid", "give at least one path"));
            }
            if grid.0.len() > MAX_SWEEP_PATHS {
                return Err(SweepError::invalid(
                    "grid",
                    format!("at most {MAX_SWEEP_PATHS} paths, got {}", grid.0.len()),
                ));
            }
            let mut product: usize = 1;
            for (path, values) in &grid.0 {
                if values.is_empty() {
                    return Err(SweepError::invalid(
                        &format!("grid.{path}"),
                        "give at least one value",
                    ));
                }
                product = product.saturating_mul(values.len());
            }
            if product > MAX_SWEEP_RUNS {
                let sizes: Vec<String> = grid.0.iter().map(|(_, v)| v.len().to_string()).collect();
                return Err(SweepError::invalid(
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
                return Err(SweepError::invalid(
                    "random.n",
                    format!("must be between 1 and {MAX_SWEEP_RUNS}, got {}", random.n),
                ));
            }
            if random.ranges.0.is_empty() {
                return Err(SweepError::invalid(
                    "random.ranges",
                    "give at least one path",
                ));
            }
            if random.ranges.0.len() > MAX_SWEEP_PATHS {
                return Err(SweepError::invalid(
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
                        return Err(SweepError::invalid(
                            &at,
                            "must be [lo, hi] with finite lo ≤ hi",
                        ));
                    }
                    _ => return Err(SweepError::invalid(&at, "must be [lo, hi]")),
                }
            }
            Ok(random.n)
        }
    }
}

/// The varied paths with where they came from, parsed.
fn varied_paths(varied: Varied<'_>) -> Result<Vec<(String, Vec<Part>, Source)>, SweepError> {
    let names: Vec<(String, Source)> = match (varied.grid, varied.random) {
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
            let parts = parse_path(&path)
                .map_err(|m| SweepError::invalid(&source_path(source, &path), m))?;
            Ok((path, parts, source))
        })
        .collect()
}

/// A sweep's runs, built one at a time (`omnisim sweep` holds one run's request per
/// thread, not all of them): the base document, the varied paths and each run's values.
pub struct Plan {
    paths: Vec<(String, Vec<Part>, Source)>,
    template: Value,
    /// Each run's values and, for a grid, the index of each value in its list.
    combos: Vec<(Vec<Value>, Vec<usize>)>,
    /// The random sample's seed, when there is one.
    pub seed: Option<u64>,
    /// The base's robot parsed once, when it parses and no path goes into it: every run
    /// has the same robot document, so it is parsed once, not once per run.
    base_robot: Option<Robot>,
    /// The base's trajectory parsed once (with its `mode`), when it parses and no path
    /// goes into it or into `mode`.
    base_trajectory: Option<Trajectory>,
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
    pub fn request(&self, k: usize) -> Result<(SimRequest, Prepared), SweepError> {
        let (mut request, prepared) = self.build(k)?;
        // The documents left out of the run's deserialisation (the base's, unchanged).
        if self.base_robot.is_some() {
            request.robot = self.template["robot"].clone();
        }
        if self.base_trajectory.is_some() {
            request.trajectory = self.template["trajectory"].clone();
        }
        Ok((request, prepared))
    }

    /// Run k checked and prepared as [`Plan::request`] does it (the same result and
    /// error), without building its whole request: what `omnisim sweep` runs.
    pub fn prepared(&self, k: usize) -> Result<Prepared, SweepError> {
        Ok(self.build(k)?.1)
    }

    /// Run k's request with the documents that no path goes into (and that parse) left
    /// null, and its prepared inputs: the varied values set in the base and deserialised
    /// (a robot or trajectory document no path goes into is the base's, already parsed),
    /// then [`simulation::prepare_parsed`]'s checks. The errors are those of
    /// deserialising and validating the whole request: a null document deserialises as
    /// any other, and the parse it skips is one that succeeded on the same document.
    fn build(&self, k: usize) -> Result<(SimRequest, Prepared), SweepError> {
        let (values, index) = &self.combos[k];
        let mut doc = match &self.template {
            Value::Object(template) => Value::Object(
                template
                    .iter()
                    .map(|(key, v)| {
                        let cached = match key.as_str() {
                            "robot" => self.base_robot.is_some(),
                            "trajectory" => self.base_trajectory.is_some(),
                            _ => false,
                        };
                        (key.clone(), if cached { Value::Null } else { v.clone() })
                    })
                    .collect(),
            ),
            other => other.clone(),
        };
        for ((path, parts, source), value) in self.paths.iter().zip(values) {
            // A path that does not fit the documents fails for every value alike: the
            // path is named, not the value.
            set_path(&mut doc, parts, value.clone())
                .map_err(|m| SweepError::invalid(&source_path(*source, path), m))?;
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
        let fail = |e| run_error(e, &self.paths, index, k, values);
        let robot = match &self.base_robot {
            Some(robot) => robot.clone(),
            None => simulation::parse_robot(&request).map_err(fail)?,
        };
        let trajectory = match &self.base_trajectory {
            Some(trajectory) => trajectory.clone(),
            None => simulation::parse_trajectory(&request).map_err(fail)?,
        };
        let prepared = simulation::prepare_parsed(&request, robot, trajectory).map_err(fail)?;
        Ok((request, prepared))
    }
}

/// What a sweep varies: a grid (path → values, the cartesian product, the first path
/// slowest) or a random sample (path → `[lo, hi]`); exactly one of them.
#[derive(Debug, Clone, Copy)]
pub struct Varied<'a> {
    pub grid: Option<&'a OrderedMap<Vec<Value>>>,
    pub random: Option<&'a RandomSpec>,
}

/// A sweep's plan: the runs' values over `template` (the base request, resolved and
/// serialised), none of the runs built yet. Checks the sizes (at most [`MAX_SWEEP_RUNS`]
/// runs of [`MAX_SWEEP_PATHS`] paths, [`MAX_SWEEP_REQUEST_BYTES`] of requests) and the
/// paths; each run's request is checked by [`Plan::request`].
pub fn plan(varied: Varied<'_>, template: Value) -> Result<Plan, SweepError> {
    let n = planned_runs(varied)?;
    let paths = varied_paths(varied)?;
    // Bounded memory before expanding: runs × the size of one stored request.
    let one = template.to_string().len() + 256;
    if n.saturating_mul(one) > MAX_SWEEP_REQUEST_BYTES {
        return Err(SweepError::invalid(
            if varied.grid.is_some() {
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
    let combos: Vec<(Vec<Value>, Vec<usize>)> = match (varied.grid, varied.random) {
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
    // The documents no path goes into, parsed once (None when they do not parse: each
    // run then parses them and fails with its own error).
    let varies = |roots: &[&str]| {
        paths.iter().any(|(_, parts, _)| {
            matches!(parts.first(), Some(Part::Key(root)) if roots.contains(&root.as_str()))
        })
    };
    let base: Option<SimRequest> = serde_json::from_value(template.clone()).ok();
    let base_robot = base
        .as_ref()
        .filter(|_| !varies(&["robot"]))
        .and_then(|b| simulation::parse_robot(b).ok());
    let base_trajectory = base
        .as_ref()
        .filter(|_| !varies(&["trajectory", "mode"]))
        .and_then(|b| simulation::parse_trajectory(b).ok());
    Ok(Plan {
        paths,
        template,
        combos,
        seed: varied.random.map(|r| r.seed.unwrap_or(0)),
        base_robot,
        base_trajectory,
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
) -> SweepError {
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
    let mut details = serde_json::Map::new();
    details.insert("run".into(), json!(run));
    details.insert("values".into(), Value::Object(named));
    details.insert("request_path".into(), json!(at));
    SweepError {
        code,
        path,
        reason: message.clone(),
        message,
        details,
    }
}

/// The results table: the columns and one row per run.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Table {
    /// `run_id`, `status`, the varied paths, then the summary's scalar fields
    /// (`duration_s`, `distance_m`, `total.…`, `cost.value`, `M1.…` per motor,
    /// `tracking.…`, `supply.…`), named with their unit as the series columns are.
    pub columns: Vec<String>,
    /// One per run, in expansion order; a value is null where the run has none (not done).
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<Object>>))]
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
