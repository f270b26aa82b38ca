//! The layering a reader relies on (issue 17), checked on the sources themselves: the
//! physics and the analysis know nothing of the web server, the database or the runtime,
//! and the modules of the model depend on each other without a circle (the wheel type in
//! one place, the kinematics built from it, the robot from both).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(sources(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out.sort();
    out
}

/// The service crate's sources.
fn server() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("server")
}

/// The core crate's sources (issue 28): the physics, the analysis, the log readers.
fn core() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/omnisim-core/src")
}

/// The names of a manifest's `[dependencies]` (not dev-dependencies), each with whether
/// it is optional (behind a feature).
fn dependencies(manifest: &Path) -> Vec<(String, bool)> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut names = Vec::new();
    let mut in_deps = false;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_deps = line == "[dependencies]"
                || line.ends_with(".dependencies]") && !line.contains("dev-");
            continue;
        }
        if in_deps && !line.starts_with('#') {
            if let Some((name, spec)) = line.split_once('=') {
                let optional = spec.replace(' ', "").contains("optional=true");
                names.push((name.trim().to_string(), optional));
            }
        }
    }
    names
}

/// The layer rule is Cargo's: the core crate cannot name the web server, the database or
/// the runtime because it does not depend on them. utoipa is allowed only as the optional
/// dependency of the `openapi` feature (schemas of the core's documents, for the service).
#[test]
fn the_core_crate_depends_on_no_web_database_or_runtime_crate() {
    let manifest = core().parent().unwrap().join("Cargo.toml");
    let deps = dependencies(&manifest);
    assert!(deps.iter().any(|(d, _)| d == "nalgebra"), "{deps:?}");
    let forbidden = [
        "axum",
        "sqlx",
        "tokio",
        "hyper",
        "tower",
        "tower-http",
        "utoipa-axum",
    ];
    let found: Vec<&(String, bool)> = deps
        .iter()
        .filter(|(d, optional)| forbidden.contains(&d.as_str()) || d == "utoipa" && !optional)
        .collect();
    assert!(found.is_empty(), "the core depends on {found:?}");
}

/// The code of a file without its comments (a comment may name anything).
fn code(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_model_and_the_analysis_know_no_web_database_or_runtime_types() {
    let forbidden = [
        "axum",
        "sqlx",
        "tokio",
        "hyper",
        "crate::routes",
        "crate::db",
        "crate::jobs",
        "crate::state",
    ];
    let mut found = Vec::new();
    // Every file of the core crate: the manifest keeps the crates out, this keeps out a
    // path back into the service (which a dependency cycle would also refuse).
    let files = sources(&core());
    assert!(files.len() > 20, "{} files", files.len());
    for file in files {
        let text = code(&file);
        for word in forbidden {
            if text.contains(word) {
                found.push(format!("{} uses {word}", file.display()));
            }
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

/// `use super::x` and `crate::model::x` edges between the top modules of the core's `model`.
fn model_graph() -> BTreeMap<String, BTreeSet<String>> {
    let dir = core().join("model");
    let module_of = |path: &Path| -> String {
        let rel = path.strip_prefix(&dir).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        first.trim_end_matches(".rs").to_string()
    };
    let files = sources(&dir);
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(f)).collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let from = module_of(file);
        if from == "mod" {
            continue;
        }
        // Inside a directory module (`dynamic/`), `super::` is the module itself.
        let nested = file.parent() != Some(dir.as_path());
        let text = code(file);
        for m in &modules {
            if *m == from || m == "mod" {
                continue;
            }
            let via_crate = text.contains(&format!("crate::model::{m}"));
            let via_super = !nested && text.contains(&format!("super::{m}"));
            let via_super2 = nested && text.contains(&format!("super::super::{m}"));
            if via_crate || via_super || via_super2 {
                graph.entry(from.clone()).or_default().insert(m.clone());
            }
        }
    }
    graph
}

/// A circle in an import graph, if there is one: a depth-first search for a back edge.
fn find_circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = stack.iter().position(|n| n == node) {
            let mut cycle = stack[at..].to_vec();
            cycle.push(node.to_string());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        stack.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, graph, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut Vec::new(), &mut done))
}

#[test]
fn the_model_modules_import_each_other_without_a_circle() {
    let graph = model_graph();
    assert!(
        graph.get("robot").is_some_and(|d| d.contains("kinematics")),
        "the robot is built with its kinematics: {graph:?}"
    );
    let cycle = find_circle(&graph);
    assert!(cycle.is_none(), "a circle: {cycle:?} in {graph:?}");
}

/// The layers below the routes (the series layer, the store, the workers and the state
/// they share) never reach up into `routes`: the worker keeps a computed series through
/// `AppState`, not through a route module.
#[test]
fn nothing_below_the_routes_imports_them() {
    let root = server();
    let mut files = Vec::new();
    for dir in ["series", "db", "jobs"] {
        files.extend(sources(&root.join(dir)));
    }
    files.push(root.join("state.rs"));
    assert!(files.len() > 10, "{} files", files.len());
    let found: Vec<String> = files
        .iter()
        .filter(|f| code(f).contains("crate::routes"))
        .map(|f| f.display().to_string())
        .collect();
    assert!(found.is_empty(), "{found:#?}");
}

/// No `static` cache hides state that `AppState` does not show: the series layer keeps
/// its caches in values the state owns.
#[test]
fn the_series_layer_keeps_no_process_wide_state() {
    for file in sources(&server().join("series")) {
        let text = code(&file);
        assert!(
            !text.contains("static ") && !text.contains("OnceLock"),
            "{} has a static",
            file.display()
        );
    }
}

/// `super::<route>` references between the route modules (not `common`, the HTTP helpers
/// they share, `schemas`, the OpenAPI documents, nor `mod.rs`).
fn sideways_route_imports() -> BTreeSet<(String, String)> {
    let dir = server().join("routes");
    let files = sources(&dir);
    let modules: Vec<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().to_string())
        .filter(|m| !["mod", "common"].contains(&m.as_str()))
        .collect();
    let mut edges = BTreeSet::new();
    for file in &files {
        let from = file.file_stem().unwrap().to_string_lossy().to_string();
        if from == "mod" {
            continue;
        }
        let text = code(file);
        for m in &modules {
            if *m != from
                && (text.contains(&format!("super::{m}::"))
                    || text.contains(&format!("super::{m}::{{"))
                    || text.contains(&format!("crate::routes::{m}::")))
            {
                edges.insert((from.clone(), m.clone()));
            }
        }
    }
    edges
}

/// Route modules share through the layers below (`run_request`, `series`, `simulation`,
/// `scenarios`) or `routes/common.rs`, never through each other: a route module that
/// needs another's function is the sign that the function belongs a layer down.
#[test]
fn no_route_module_imports_another_route_module() {
    let found = sideways_route_imports();
    assert!(
        found.is_empty(),
        "route modules importing route modules: {found:?}"
    );
}

/// No process-wide mutable state: state lives in `AppState`, where a reader sees it.
/// What stays global is immutable once made: the bundled scenarios parsed once, the
/// plot font registered once with plotters, the embedded migrations.
#[test]
fn no_process_wide_mutable_state() {
    let allowed = [
        "run_request.rs: static SCENARIOS",
        "plot/mod.rs: static REGISTERED",
    ];
    let mut found = Vec::new();
    for root in [server(), core()] {
        for file in sources(&root) {
            let rel = file.strip_prefix(&root).unwrap().display().to_string();
            for line in code(&file).lines() {
                let line = line.trim();
                let is_static = line.starts_with("static ") || line.starts_with("pub static ");
                let mutable = [
                    "OnceLock",
                    "Mutex",
                    "RwLock",
                    "Atomic",
                    "Cell",
                    "static mut",
                ]
                .iter()
                .any(|w| line.contains(w));
                if is_static && mutable {
                    let name = line.split(':').next().unwrap_or(line);
                    let entry = format!("{rel}: {}", name.trim_start_matches("pub "));
                    if !allowed.contains(&entry.as_str()) {
                        found.push(entry);
                    }
                }
            }
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

/// The readers of files users send (URDF, binary logs) take bytes or text and open no
/// file or socket of their own: the service decides what they read.
#[test]
fn the_file_readers_take_bytes_and_open_nothing() {
    let root = core();
    let mut files = sources(&root.join("urdf"));
    files.extend(sources(&root.join("analysis/logformats")));
    let mut found = Vec::new();
    for file in files {
        let text = code(&file);
        for word in ["std::fs", "std::net", "File::open"] {
            if text.contains(word) {
                found.push(format!("{} uses {word}", file.display()));
            }
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

/// Outside `routes/`, only `startup.rs` names the routes, and only `routes::router`: what
/// the command line, the workers or the store need of a route's work belongs a layer
/// down (issue 28 item 2: sweep expansion in the core, the calibration runner in
/// `jobs/calibrations.rs`, comparison planning in `run_request.rs`).
#[test]
fn only_startup_names_the_routes_and_only_their_router() {
    let root = server();
    let mut found = Vec::new();
    for file in sources(&root) {
        let rel = file.strip_prefix(&root).unwrap();
        if rel.starts_with("routes") {
            continue;
        }
        let text = code(&file);
        for (at, _) in text.match_indices("routes::") {
            let rest = &text[at + "routes::".len()..];
            let allowed = rel == Path::new("startup.rs") && rest.starts_with("router(");
            if !allowed {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                found.push(format!("{} names routes::{name}", rel.display()));
            }
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

/// A route module's public items are its handlers (`pub async fn`) and their request and
/// response types: no public helper function, constant or static (those go a layer down,
/// or stay private). `mod.rs` (the router) and `common.rs` (the HTTP helpers the
/// handlers share) are the exceptions.
#[test]
fn a_route_module_exports_only_handlers_and_their_types() {
    let dir = server().join("routes");
    let files = sources(&dir);
    assert!(files.len() > 8, "{} route files", files.len());
    let mut found = Vec::new();
    for file in files {
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        if name == "mod.rs" || name == "common.rs" {
            continue;
        }
        for line in code(&file).lines() {
            let line = line.trim_start();
            let exported = [
                "pub fn ",
                "pub const ",
                "pub static ",
                "pub(crate) fn ",
                "pub mod ",
                "pub use ",
            ]
            .iter()
            .any(|p| line.starts_with(p));
            if exported {
                found.push(format!("{name}: {}", line.trim_end_matches('{').trim()));
            }
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

/// The layers below the state take the pieces they use (`&Db`, a `SeriesStore`, the
/// guard's own `GuardState`, the job runners' `JobContext`), not the whole `AppState`
/// (issue 28 item 3): only the routes, `startup.rs` (which builds it) and `state.rs` name it.
#[test]
fn only_the_routes_and_startup_take_the_app_state() {
    let root = server();
    let files = sources(&root);
    assert!(files.len() > 40, "{} files", files.len());
    let found: Vec<String> = files
        .iter()
        .filter(|f| {
            let rel = f.strip_prefix(&root).unwrap();
            !(rel.starts_with("routes")
                || rel == Path::new("startup.rs")
                || rel == Path::new("state.rs")
                || rel == Path::new("main.rs"))
        })
        .filter(|f| {
            let text = code(f);
            text.contains("crate::state") || text.contains("AppState")
        })
        .map(|f| f.strip_prefix(&root).unwrap().display().to_string())
        .collect();
    assert!(found.is_empty(), "{found:#?}");
}

/// `crate::x` edges between the service's top modules (`db`, `series`, `jobs`, `state`,
/// `routes`, ...; the core's re-exported modules left out).
fn service_graph() -> BTreeMap<String, BTreeSet<String>> {
    let root = server();
    let core_modules: BTreeSet<String> = std::fs::read_dir(core())
        .unwrap()
        .map(|e| {
            let name = e.unwrap().file_name().to_string_lossy().to_string();
            name.trim_end_matches(".rs").to_string()
        })
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in sources(&root) {
        let rel = file.strip_prefix(&root).unwrap();
        let from = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let from = from.trim_end_matches(".rs").to_string();
        if from == "main" || from == "lib" {
            continue;
        }
        let text = code(&file);
        for (at, _) in text.match_indices("crate::") {
            let name: String = text[at + "crate::".len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if name != from && !name.is_empty() && !core_modules.contains(&name) {
                graph.entry(from.clone()).or_default().insert(name);
            }
        }
    }
    graph
}

/// No import circle between the service's top modules (issue 28 item 3: `state.rs` ↔
/// `jobs/long.rs` ↔ `security.rs` was one): each layer imports only those below it.
#[test]
fn the_service_modules_import_each_other_without_a_circle() {
    let graph = service_graph();
    assert!(
        graph.get("state").is_some_and(|d| d.contains("jobs")),
        "the state holds the jobs' pieces: {graph:?}"
    );
    let cycle = find_circle(&graph);
    assert!(cycle.is_none(), "a circle: {cycle:?} in {graph:?}");
}

/// The circle search itself finds a circle, so the two tests above can fail.
#[test]
fn the_circle_search_finds_a_circle_and_none_in_a_chain() {
    let graph = |edges: &[(&str, &str)]| {
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
        }
        g
    };
    let circle = find_circle(&graph(&[("a", "b"), ("b", "c"), ("c", "a")]));
    assert_eq!(circle.map(|c| c.len()), Some(4));
    assert_eq!(
        find_circle(&graph(&[("a", "b"), ("b", "c"), ("a", "c")])),
        None
    );
}
