//! Issue 16's fuzz target for the robot and trajectory documents: arbitrary JSON built
//! from the documents' own field names, and valid documents with one field replaced by
//! an extreme value, go through `prepare` (the validation every route calls) and, when
//! accepted and small, through both models. Never a panic; every refusal names a path;
//! every accepted run gives finite numbers.

use omnisim::model::watch::Watch;
use omnisim::simulation::{ModelKind, SimRequest, prepare, run_watched};
use proptest::prelude::*;
use serde_json::{Map, Value, json};

/// The field names and tags of the documents, so that generated objects reach deep.
const KEYS: &[&str] = &[
    "name",
    "mass_kg",
    "yaw_inertia_kgm2",
    "size_m",
    "length_m",
    "width_m",
    "layout",
    "type",
    "count",
    "lx_m",
    "ly_m",
    "wheel_radius_m",
    "mount_radius_m",
    "wheels",
    "x_m",
    "y_m",
    "radius_m",
    "roller_angle_deg",
    "drive_angle_deg",
    "motor",
    "motors",
    "kt_nm_per_a",
    "resistance_ohm",
    "gear_ratio",
    "constants_at",
    "friction",
    "mu_rolling",
    "supply_v",
    "mode",
    "limits",
    "v_max_m_s",
    "a_max_m_s2",
    "segments",
    "dx_m",
    "dy_m",
    "angle_deg",
    "duration_s",
    "commanded",
    "t_s",
    "vx_m_s",
    "vy_m_s",
    "omega_rad_s",
    "start",
    "modes",
];
const TAGS: &[&str] = &[
    "mecanum_rect",
    "skid_rect",
    "omni_x",
    "omni_ring",
    "line",
    "rotate",
    "arc",
    "hold",
    "omni",
    "differential",
    "per_side",
    "motor",
    "wheel",
];

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>().prop_map(Value::from), // NaN and infinities become null
        prop::sample::select(vec![
            0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, 2e9, 1e19, 1e17, 0.05, 45.0, 90.0, 1e6,
        ])
        .prop_map(Value::from),
    ]
}

fn arbitrary_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        number(),
        prop::sample::select(TAGS).prop_map(|s| Value::String(s.to_string())),
        "[ -~]{0,8}".prop_map(Value::String),
    ];
    leaf.prop_recursive(5, 96, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
            prop::collection::vec((prop::sample::select(KEYS), inner), 0..8).prop_map(|kv| {
                Value::Object(
                    kv.into_iter()
                        .map(|(k, v)| (k.to_string(), v))
                        .collect::<Map<_, _>>(),
                )
            }),
        ]
    })
}

fn robot() -> Value {
    json!({
        "mass_kg": 23.0,
        "layout": {"type": "mecanum_rect", "lx_m": 0.19, "ly_m": 0.2, "wheel_radius_m": 0.05},
        "friction": {"mu_rolling": 0.05, "mu_sliding": 0.3, "mu_roller": 0.03},
        "motor": {"kt_nm_per_a": 0.573, "resistance_ohm": 0.94, "no_load_current_a": 0.1},
        "supply_v": 12.0
    })
}

fn trajectory() -> Value {
    json!({
        "mode": "omni",
        "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0},
        "segments": [
            {"type": "line", "dx_m": 1.0, "dy_m": 0.0},
            {"type": "rotate", "angle_deg": 90.0},
            {"type": "arc", "radius_m": 0.5, "angle_deg": 45.0},
            {"type": "hold", "duration_s": 0.5}
        ]
    })
}

/// Every leaf path of a document, for mutation.
fn leaf_paths(value: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                prefix.push(k.clone());
                leaf_paths(v, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                prefix.push(i.to_string());
                leaf_paths(v, prefix, out);
                prefix.pop();
            }
        }
        _ => out.push(prefix.clone()),
    }
}

fn set_path(value: &mut Value, path: &[String], new: Value) {
    let pointer = format!("/{}", path.join("/"));
    if let Some(slot) = value.pointer_mut(&pointer) {
        *slot = new;
    }
}

/// The property: validation never panics and names a path when it refuses; an accepted
/// small request runs in both models to finite numbers.
fn check(robot: Value, trajectory: Value, models: &[ModelKind]) -> Result<(), TestCaseError> {
    for &model in models {
        let request = SimRequest {
            robot: robot.clone(),
            trajectory: trajectory.clone(),
            model: Some(model),
            friction: None,
            supply_v: None,
            sample_hz: Some(20.0),
            mode: None,
            dynamic: None,
        };
        match prepare(&request) {
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                // Nothing here is the request's fault at its root but a missing document.
                let path = e.path().to_string();
                prop_assert!(
                    path.starts_with("robot")
                        || path.starts_with("trajectory")
                        || path.starts_with("sample_hz")
                        || path.starts_with("supply_v")
                        || path.starts_with("dynamic"),
                    "refusal without a path into the request: {path:?} {e}"
                );
            }
            Ok(p) => {
                // Only what runs in well under a second in a debug build.
                if p.trajectory.duration_s() > 60.0 || p.robot.wheel_count() > 16 {
                    continue;
                }
                if model == ModelKind::Dynamic && p.trajectory.duration_s() > 10.0 {
                    continue;
                }
                // A time budget, as the server gives every job (`--job-time-limit-s`): a
                // run that would take minutes is stopped, which is not a failure here
                // (the model bounds its steps; what must not happen is a panic or a
                // non-finite answer).
                let watch = std::sync::Arc::new(Watch::default());
                let budget = {
                    let watch = watch.clone();
                    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
                    let timer = std::thread::spawn(move || {
                        if done_rx
                            .recv_timeout(std::time::Duration::from_secs(15))
                            .is_err()
                        {
                            watch.cancel();
                        }
                    });
                    (done_tx, timer)
                };
                let outcome = run_watched(p, &watch);
                drop(budget.0);
                budget.1.join().expect("the budget timer");
                if let Ok(Some(result)) = outcome {
                    let total = &result.summary.total;
                    prop_assert!(total.mean_abs_current_a.is_finite(), "{total:?}");
                    prop_assert!(total.energy_j.is_finite(), "{total:?}");
                }
            }
        }
    }
    Ok(())
}

const BOTH: &[ModelKind] = &[ModelKind::QuasiStatic, ModelKind::Dynamic];

/// A valid robot or trajectory with one leaf replaced.
fn mutated(which: prop::sample::Index, in_robot: bool, new: Value) -> (Value, Value) {
    let (mut r, mut t) = (robot(), trajectory());
    let target = if in_robot { &mut r } else { &mut t };
    let mut paths = Vec::new();
    leaf_paths(target, &mut Vec::new(), &mut paths);
    let path = which.get(&paths).clone();
    set_path(target, &path, new);
    (r, t)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_robot_documents_never_panic(doc in arbitrary_json()) {
        check(doc, trajectory(), BOTH)?;
    }

    #[test]
    fn arbitrary_trajectory_documents_never_panic(doc in arbitrary_json()) {
        check(robot(), doc, BOTH)?;
    }

    #[test]
    fn one_extreme_field_never_panics_quasi_static(
        which in any::<prop::sample::Index>(),
        in_robot in any::<bool>(),
        new in prop_oneof![number(), arbitrary_json()],
    ) {
        let (r, t) = mutated(which, in_robot, new);
        check(r, t, &[ModelKind::QuasiStatic])?;
    }
}

proptest! {
    // The dynamic model costs ~0.5 s a case in a debug build.
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn one_extreme_field_never_panics_dynamic(
        which in any::<prop::sample::Index>(),
        in_robot in any::<bool>(),
        new in number(),
    ) {
        let (r, t) = mutated(which, in_robot, new);
        check(r, t, &[ModelKind::Dynamic])?;
    }
}
