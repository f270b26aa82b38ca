//! The largest value every field of a robot or trajectory document may take, and the
//! longest its lists may be (issue 16: bounded work for every request).
//!
//! The documents are checked against these tables on their JSON form, before serde
//! builds anything from them: a `layout.count` of 2e9 must be refused before a vector of
//! 2e9 wheels is allocated, and a `length_m` of 1e300 before its profile overflows to a
//! run of no samples. The sign rules (a mass is positive, a friction coefficient not
//! negative) stay with the documents' own checks (`robot.rs`, `trajectory.rs`), so one
//! bad value gets one message. The same tables give the OpenAPI document's `minimum` and
//! `maximum` of each field (`schema`), so what is documented is what is enforced.
//!
//! The ranges are physical, generous by an order of magnitude or more than any wheeled
//! platform: a 100 t vehicle, a 10 m wheel, 100 m/s. Beyond them the model's arithmetic
//! loses meaning (1e300 kg gives `null` currents), so they are refused, not clamped.

use serde_json::{Map, Value, json};

use super::error::Checker;

/// Most characters of a label (of a run, comparison, sweep or calibration).
pub const MAX_LABEL_CHARS: usize = 200;

/// A free label of a run, comparison, sweep or calibration: at most
/// [`MAX_LABEL_CHARS`] characters. It parses where the document is read (serde), so a
/// longer one is refused at its own path (`label`, `base.label`) and no route checks it
/// again. Serialised as its text.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Label(String);

/// Why a label is refused; the 422's message at its path.
pub const LABEL_ERROR: &str = "must be at most 200 characters";

impl Label {
    pub fn parse(text: String) -> Result<Label, &'static str> {
        if text.chars().count() > MAX_LABEL_CHARS {
            return Err(LABEL_ERROR);
        }
        Ok(Label(text))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl TryFrom<String> for Label {
    type Error = &'static str;
    fn try_from(text: String) -> Result<Label, &'static str> {
        Label::parse(text)
    }
}

impl From<Label> for String {
    fn from(label: Label) -> String {
        label.0
    }
}

impl std::ops::Deref for Label {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

/// Most wheels a robot may have (and most motor groups). The cost of every model step
/// grows with it; 64 is eight times the largest platform we know of.
pub const MAX_WHEELS: usize = 64;
/// Most segments of a profiled trajectory.
pub const MAX_SEGMENTS: usize = 10_000;
/// Most segments the mode planner takes (it simulates every segment twice, so its cost
/// is segments × samples; 20 000 segments took 14 s and 2 GB before this limit).
pub const MAX_PLAN_SEGMENTS: usize = 1_000;
/// Most samples of a commanded (t, vx, vy, ω) series.
pub const MAX_COMMANDED_SAMPLES: usize = 1_000_000;
/// Most cases of one calibration (issue 30 item 1): each costs its log, its motion and a
/// run's series per evaluation thread (~8 MB for a 20 s log at 1 kHz); 5 000 cases of a
/// 0.57 MB body grew past 4.8 GB before this limit.
pub const MAX_CALIBRATION_CASES: usize = 32;
/// Longest trajectory, s (11.6 days; the sample cap usually bites first).
pub const MAX_DURATION_S: f64 = 1e6;
/// Most (sample, motor) cells of one run's series: the memory of a run is proportional
/// to samples × motors, so the cap is on the product (6 M samples of a four-motor robot,
/// about 800 MB of columns).
pub const MAX_SAMPLE_MOTORS: usize = 24_000_000;

/// Most runs one voltage sweep may ask for (motions × voltages).
pub const MAX_VOLTAGE_SWEEP_RUNS: usize = 64;

/// One numeric field: its path in the document (`[]` stands for every element of a
/// list), the largest magnitude it may have, whether it may be negative, and its unit.
#[derive(Debug, Clone, Copy)]
pub struct FieldLimit {
    pub path: &'static str,
    /// |value| ≤ max.
    pub max: f64,
    /// The smallest positive value (0: any). A wheel of 1e-308 m is positive but makes
    /// every wheel rate overflow; values ≤ 0 are the document's own checks' to refuse.
    pub min_positive: f64,
    /// Whether negative values are meaningful (a position) or refused by the document's
    /// own check (a mass).
    pub signed: bool,
    pub unit: &'static str,
}

/// One list: its path and its longest length.
#[derive(Debug, Clone, Copy)]
pub struct ListLimit {
    pub path: &'static str,
    pub max_len: usize,
}

const fn signed(path: &'static str, max: f64, unit: &'static str) -> FieldLimit {
    FieldLimit {
        path,
        max,
        min_positive: 0.0,
        signed: true,
        unit,
    }
}

const fn unsigned(path: &'static str, max: f64, unit: &'static str) -> FieldLimit {
    FieldLimit {
        path,
        max,
        min_positive: 0.0,
        signed: false,
        unit,
    }
}

/// A positive quantity in [min, max] (a size, a constant that divides).
const fn positive(path: &'static str, min: f64, max: f64, unit: &'static str) -> FieldLimit {
    FieldLimit {
        path,
        max,
        min_positive: min,
        signed: false,
        unit,
    }
}

/// The robot document (MODEL.md 1, 3, 4, 5).
/// (`wheels[].roller_angle_deg` has bounds of its own in `robot.rs`: [−90°, 90°].)
pub const ROBOT_FIELDS: &[FieldLimit] = &[
    positive("mass_kg", 1e-3, 1e5, "kg"),
    positive("yaw_inertia_kgm2", 1e-9, 1e7, "kg·m²"),
    positive("size_m.length_m", 1e-3, 100.0, "m"),
    positive("size_m.width_m", 1e-3, 100.0, "m"),
    unsigned("size_m.height_m", 100.0, "m"),
    signed("com_offset_x_m", 100.0, "m"),
    signed("com_offset_y_m", 100.0, "m"),
    unsigned("com_height_m", 100.0, "m"),
    unsigned("layout.count", MAX_WHEELS as f64, "wheels"),
    positive("layout.lx_m", 1e-3, 100.0, "m"),
    positive("layout.ly_m", 1e-3, 100.0, "m"),
    positive("layout.mount_radius_m", 1e-3, 100.0, "m"),
    positive("layout.wheel_radius_m", 1e-3, 10.0, "m"),
    unsigned("layout.wheel_mass_kg", 1e4, "kg"),
    signed("layout.first_angle_deg", 3600.0, "deg"),
    signed("wheels[].x_m", 100.0, "m"),
    signed("wheels[].y_m", 100.0, "m"),
    signed("wheels[].drive_angle_deg", 3600.0, "deg"),
    positive("wheels[].radius_m", 1e-3, 10.0, "m"),
    unsigned("wheels[].mass_kg", 1e4, "kg"),
    unsigned("friction.mu_rolling", 10.0, ""),
    unsigned("friction.mu_sliding", 10.0, ""),
    unsigned("friction.mu_roller", 10.0, ""),
    unsigned("friction.mu_caster", 10.0, ""),
    unsigned("friction.viscous_nm_s_per_rad", 1e4, "N·m·s/rad"),
    positive("motor.kt_nm_per_a", 1e-6, 1e4, "N·m/A"),
    positive("motor.ke_v_s_per_rad", 1e-6, 1e4, "V·s/rad"),
    positive("motor.resistance_ohm", 1e-6, 1e6, "Ω"),
    positive("motor.inductance_h", 1e-9, 1e3, "H"),
    unsigned("motor.no_load_current_a", 1e4, "A"),
    unsigned("motor.viscous_nm_s_per_rad", 1e4, "N·m·s/rad"),
    positive("motor.current_limit_a", 1e-6, 1e6, "A"),
    positive("motor.gear_ratio", 1e-3, 1e6, ""),
    unsigned("motor.rotor_inertia_kgm2", 1e3, "kg·m²"),
    positive("motor.gear_efficiency", 1e-3, 1.0, ""),
    positive("supply_v", MIN_SUPPLY_V, MAX_SUPPLY_V, "V"),
];

/// Highest supply voltage a document or a voltage sweep may give, V.
pub const MAX_SUPPLY_V: f64 = 1e5;
/// Lowest supply voltage, V (1 mV; 1e-300 V gave currents of 0 and a meaningless
/// efficiency).
pub const MIN_SUPPLY_V: f64 = 1e-3;
/// Highest sampling rate of a run, Hz.
pub const MAX_SAMPLE_HZ: f64 = 100_000.0;
/// Lowest sampling rate of a run, Hz: below one sample a second, a profiled segment of
/// a second falls between two samples and the energy ∫ p dt (MODEL.md 4 step 6) is that
/// of a straight line between them (`sample_hz` 1e-300 gave 2 samples and a wrong energy).
pub const MIN_SAMPLE_HZ: f64 = 1.0;

/// The numbers of a request that are not inside its robot or trajectory document: the
/// top-level `supply_v` and `sample_hz` of `POST /api/runs` and of everything that
/// queues runs through it (comparisons, their rows, sweep grids, voltage sweeps'
/// `voltages_v[]`), and the `supply_v` of validations and experiment metadata. One table
/// every route checks through [`check_request_number`], and the OpenAPI schema's bounds.
pub const REQUEST_FIELDS: &[FieldLimit] = &[
    positive("supply_v", MIN_SUPPLY_V, MAX_SUPPLY_V, "V"),
    positive("sample_hz", MIN_SAMPLE_HZ, MAX_SAMPLE_HZ, "Hz"),
];

/// The limit of a request number by name (`supply_v`, `sample_hz`).
pub fn request_limit(name: &str) -> &'static FieldLimit {
    REQUEST_FIELDS
        .iter()
        .find(|f| f.path == name)
        .unwrap_or_else(|| panic!("`{name}` is not in REQUEST_FIELDS"))
}

/// Checks a request number `x` (the field `name` of [`REQUEST_FIELDS`]) where it enters,
/// failing at `path` (`supply_v`, `rows[2].supply_v`, `options.supply_v`): it must be
/// finite, positive and within the field's range. Returns whether it is.
pub fn check_request_number(name: &str, path: &str, x: f64, check: &mut Checker) -> bool {
    let limit = request_limit(name);
    if !(x.is_finite() && x > 0.0) {
        check.fail(path, format!("must be a finite number > 0, got {x}"));
        return false;
    }
    check_number(limit, path, x, check)
}

/// The bounds of one number: at least `min_positive` when positive, |x| ≤ `max` (or
/// x ≤ `max` when unsigned). Signs are the caller's to check.
fn check_number(field: &FieldLimit, path: &str, x: f64, check: &mut Checker) -> bool {
    let unit = if field.unit.is_empty() {
        String::new()
    } else {
        format!(" {}", field.unit)
    };
    if x > 0.0 && x < field.min_positive {
        check.fail(
            path,
            format!("must be at least {}{unit}, got {x}", field.min_positive),
        );
        return false;
    }
    let out = if field.signed {
        x.abs() > field.max
    } else {
        x > field.max
    };
    if out {
        let range = if field.signed {
            format!("within ±{}{unit}", field.max)
        } else {
            format!("at most {}{unit}", field.max)
        };
        check.fail(path, format!("must be {range}, got {x}"));
        return false;
    }
    true
}

pub const ROBOT_LISTS: &[ListLimit] = &[
    ListLimit {
        path: "wheels",
        max_len: MAX_WHEELS,
    },
    ListLimit {
        path: "motors",
        max_len: MAX_WHEELS,
    },
    ListLimit {
        path: "motors[].wheels",
        max_len: MAX_WHEELS,
    },
];

/// The trajectory document (MODEL.md 6).
pub const TRAJECTORY_FIELDS: &[FieldLimit] = &[
    positive("limits.v_max_m_s", 1e-4, 100.0, "m/s"),
    positive("limits.a_max_m_s2", 1e-4, 1e3, "m/s²"),
    positive("limits.omega_max_rad_s", 1e-4, 1e3, "rad/s"),
    positive("limits.alpha_max_rad_s2", 1e-4, 1e4, "rad/s²"),
    signed("start.x_m", 1e6, "m"),
    signed("start.y_m", 1e6, "m"),
    signed("start.theta_deg", 1e6, "deg"),
    unsigned("segments[].length_m", 1e6, "m"),
    signed("segments[].dx_m", 1e6, "m"),
    signed("segments[].dy_m", 1e6, "m"),
    signed("segments[].angle_deg", 1e6, "deg"),
    positive("segments[].radius_m", 1e-3, 1e6, "m"),
    unsigned("segments[].duration_s", MAX_DURATION_S, "s"),
    // Commanded times may be Unix-epoch-like (1.7e9 s) when they come from a log.
    signed("commanded[].t_s", 1e10, "s"),
    signed("commanded[].vx_m_s", 100.0, "m/s"),
    signed("commanded[].vy_m_s", 100.0, "m/s"),
    signed("commanded[].omega_rad_s", 1e3, "rad/s"),
];

pub const TRAJECTORY_LISTS: &[ListLimit] = &[
    ListLimit {
        path: "segments",
        max_len: MAX_SEGMENTS,
    },
    ListLimit {
        path: "modes",
        max_len: MAX_SEGMENTS,
    },
    ListLimit {
        path: "commanded",
        max_len: MAX_COMMANDED_SAMPLES,
    },
];

/// Checks a robot document's JSON against [`ROBOT_FIELDS`] and [`ROBOT_LISTS`].
/// Returns whether it is within them (nothing may be built from it otherwise).
pub fn check_robot(value: &Value, check: &mut Checker) -> bool {
    check_document(value, ROBOT_FIELDS, ROBOT_LISTS, check)
}

/// Checks a trajectory document's JSON against [`TRAJECTORY_FIELDS`] and
/// [`TRAJECTORY_LISTS`]. Returns whether it is within them.
pub fn check_trajectory(value: &Value, check: &mut Checker) -> bool {
    check_document(value, TRAJECTORY_FIELDS, TRAJECTORY_LISTS, check)
}

fn check_document(
    value: &Value,
    fields: &[FieldLimit],
    lists: &[ListLimit],
    check: &mut Checker,
) -> bool {
    let mut ok = true;
    for list in lists {
        visit(value, list.path, String::new(), &mut |path, v| {
            if let Value::Array(items) = v
                && items.len() > list.max_len
            {
                ok = false;
                check.fail(
                    path,
                    format!(
                        "has {} entries; at most {} are accepted",
                        items.len(),
                        list.max_len
                    ),
                );
            }
        });
    }
    // Lists within their lengths bound the walk below.
    if !ok {
        return false;
    }
    for field in fields {
        visit(value, field.path, String::new(), &mut |path, v| {
            let Some(x) = v.as_f64() else { return };
            if !check_number(field, &path, x, check) {
                ok = false;
            }
        });
    }
    ok
}

/// Calls `found` with the path and value of every node that `pattern` names
/// (`a.b`, `a[].b`: every element of the list `a`).
fn visit(value: &Value, pattern: &str, prefix: String, found: &mut dyn FnMut(String, &Value)) {
    let (head, rest) = match pattern.split_once('.') {
        Some((h, r)) => (h, Some(r)),
        None => (pattern, None),
    };
    let (name, each) = match head.strip_suffix("[]") {
        Some(name) => (name, true),
        None => (head, false),
    };
    let Some(node) = value.get(name) else { return };
    let path = if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    };
    match (each, rest) {
        (false, None) => found(path, node),
        (false, Some(rest)) => visit(node, rest, path, found),
        (true, rest) => {
            let Value::Array(items) = node else { return };
            for (i, item) in items.iter().enumerate() {
                let item_path = format!("{path}[{i}]");
                match rest {
                    None => found(item_path, item),
                    Some(rest) => visit(item, rest, item_path, found),
                }
            }
        }
    }
}

/// A JSON Schema of a document's limited fields (`minimum`, `maximum`, `maxItems`), for
/// the OpenAPI document. Fields that are not limited are not listed; the schema allows
/// them (the documents' own checks refuse unknown ones).
pub fn schema(fields: &[FieldLimit], lists: &[ListLimit], description: &str) -> Value {
    let mut root = json!({"type": "object", "description": description});
    for list in lists {
        let node = schema_node(&mut root, list.path);
        node["type"] = json!("array");
        node["maxItems"] = json!(list.max_len);
    }
    for field in fields {
        let node = schema_node(&mut root, field.path);
        node["type"] = json!("number");
        node["maximum"] = json!(field.max);
        node["minimum"] = json!(if field.signed {
            -field.max
        } else {
            field.min_positive
        });
        if field.min_positive > 0.0 {
            node["exclusiveMinimum"] = json!(0.0);
        }
        if !field.unit.is_empty() {
            node["description"] = json!(format!("unit: {}", field.unit));
        }
    }
    root
}

/// The schema node of `path` inside `root`, created as objects and arrays on the way.
fn schema_node<'a>(root: &'a mut Value, path: &str) -> &'a mut Value {
    let mut node = root;
    for part in path.split('.') {
        let (name, each) = match part.strip_suffix("[]") {
            Some(name) => (name, true),
            None => (part, false),
        };
        if node.get("type").is_none() {
            node["type"] = json!("object");
        }
        let properties = node
            .as_object_mut()
            .expect("schema nodes are objects")
            .entry("properties")
            .or_insert_with(|| Value::Object(Map::new()));
        node = properties
            .as_object_mut()
            .expect("properties is an object")
            .entry(name)
            .or_insert_with(|| json!({}));
        if each {
            node["type"] = json!("array");
            node = node
                .as_object_mut()
                .expect("schema nodes are objects")
                .entry("items")
                .or_insert_with(|| json!({"type": "object"}));
        }
    }
    node
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_of_200_characters_parses_and_one_more_is_refused_at_its_path() {
        #[derive(Debug, serde::Deserialize)]
        struct Doc {
            #[allow(dead_code)]
            label: Option<Label>,
        }
        // Characters, not bytes: 200 two-byte letters are a label.
        let ok: Doc = serde_json::from_value(json!({"label": "é".repeat(200)})).unwrap();
        assert_eq!(ok.label.as_deref().map(|l| l.chars().count()), Some(200));
        let long = json!({"label": "x".repeat(201)});
        let e = serde_path_to_error::deserialize::<_, Doc>(long).unwrap_err();
        assert_eq!(e.path().to_string(), "label");
        assert_eq!(e.inner().to_string(), LABEL_ERROR);
        // Stored as its text.
        let label = Label::parse("lab A".into()).unwrap();
        assert_eq!(serde_json::to_value(&label).unwrap(), json!("lab A"));
    }

    fn errors(value: Value, robot: bool) -> Vec<String> {
        let mut check = Checker::default();
        let ok = if robot {
            check_robot(&value, &mut check)
        } else {
            check_trajectory(&value, &mut check)
        };
        match check.finish() {
            Ok(()) => {
                assert!(ok);
                vec![]
            }
            Err(e) => {
                assert!(!ok);
                match e {
                    super::super::ModelError::Invalid(list) => {
                        list.into_iter().map(|f| f.path).collect()
                    }
                    other => panic!("unexpected {other:?}"),
                }
            }
        }
    }

    #[test]
    fn every_bound_names_its_path() {
        assert_eq!(
            errors(
                json!({"mass_kg": 1e300, "layout": {"count": 2_000_000_000u64}}),
                true
            ),
            ["mass_kg", "layout.count"]
        );
        assert_eq!(
            errors(json!({"wheels": [{"x_m": 0.1}, {"x_m": -1e9}]}), true),
            ["wheels[1].x_m"]
        );
        assert_eq!(
            errors(
                json!({"segments": [{"type": "line", "length_m": 1e300}], "commanded": [{"t_s": 1e17}]}),
                false
            ),
            ["segments[0].length_m", "commanded[0].t_s"]
        );
    }

    #[test]
    fn values_in_range_and_signs_left_to_the_document_pass() {
        assert!(errors(json!({"mass_kg": 23.0, "com_offset_x_m": -0.02}), true).is_empty());
        // A negative mass is the robot check's to refuse, with its own message.
        assert!(errors(json!({"mass_kg": -5.0}), true).is_empty());
        assert!(errors(json!({"start": {"x_m": -1e5}}), false).is_empty());
    }

    #[test]
    fn a_long_list_is_refused_before_its_elements_are_walked() {
        let wheels: Vec<Value> = (0..MAX_WHEELS + 1).map(|_| json!({"x_m": 1e9})).collect();
        assert_eq!(errors(json!({"wheels": wheels}), true), ["wheels"]);
    }

    #[test]
    fn the_schema_carries_the_bounds() {
        let s = schema(ROBOT_FIELDS, ROBOT_LISTS, "robot");
        assert_eq!(s["properties"]["mass_kg"]["maximum"], json!(1e5));
        assert_eq!(
            s["properties"]["layout"]["properties"]["count"]["maximum"],
            json!(64.0)
        );
        assert_eq!(
            s["properties"]["wheels"]["items"]["properties"]["x_m"]["minimum"],
            json!(-100.0)
        );
        assert_eq!(s["properties"]["wheels"]["maxItems"], json!(MAX_WHEELS));
    }
}
