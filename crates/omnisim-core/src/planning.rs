//! The driving-mode planner (issue 6, MODEL.md 6 and 8): paper B says a trajectory "can
//! be divided into several sectors" with a mode each; this does it. Each segment is
//! simulated in both modes, the fuzzy system decides per segment, and the mixed-mode
//! trajectory is simulated and compared with the pure plans.
//!
//! The fuzzy system's `energy` and `time` inputs describe the omni mode on the segment:
//! its energy (time) divided by the larger of the two modes' energies (times). 1 means the
//! omni mode is no cheaper than the differential one; 0.25 that it needs a quarter. The
//! `precision` and `maneuverability` inputs are the user's preferences for the whole path.
//! An `undecided` segment takes the mode of lower cost.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::analysis::cost::CostWeights;
use crate::analysis::decision::{DEFAULT_MARGIN, Decision, Recommendation, decide};
use crate::analysis::fuzzy::{FuzzySystem, Rule};
use crate::model::error::{Checker, ModelError, from_json_value};
use crate::model::friction::FrictionModel;
use crate::model::trajectory::{DrivingMode, PoseDoc, Trajectory, TrajectoryDoc};
use crate::simulation::{
    DEFAULT_SAMPLE_HZ, MAX_SAMPLE_MOTORS, ModelKind, SimRequest, SimResult, simulate,
};

/// A mode-plan request (`POST /api/mode-plans`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModePlanRequest {
    pub robot: serde_json::Value,
    pub trajectory: serde_json::Value,
    /// Desired precision, in [0, 1].
    pub precision: f64,
    /// Desired maneuverability, in [0, 1].
    pub maneuverability: f64,
    #[serde(default)]
    pub friction: Option<FrictionModel>,
    #[serde(default)]
    pub supply_v: Option<f64>,
    #[serde(default)]
    pub sample_hz: Option<f64>,
    #[serde(default)]
    pub weights: Option<CostWeights>,
    /// Replaces paper B's fuzzy system.
    #[serde(default)]
    pub system: Option<serde_json::Value>,
    #[serde(default)]
    pub margin: Option<f64>,
}

/// One mode's figures on a segment or a whole path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanFigures {
    pub energy_j: f64,
    pub duration_s: f64,
    pub cost: f64,
    pub mean_power_w: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentPlan {
    pub segment: usize,
    pub omni: PlanFigures,
    pub differential: PlanFigures,
    /// The four fuzzy inputs used for this segment.
    pub inputs: FuzzyInputs,
    pub decision: Decision,
    pub mode: DrivingMode,
    /// Why this mode (issue 29 item 8).
    pub reason: SegmentReason,
}

/// Why a segment got its mode (issue 29 item 8): the rule that decided and the criteria
/// whose grades set its strength, the strongest rule for the other mode, every input's
/// memberships, and whether the choice costs more energy *and* more time than the other
/// mode on the segment (possible: the user's precision and maneuverability count too).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentReason {
    /// The criteria (fuzzy inputs, or `cost` for an undecided segment) that decided.
    pub decided_by: Vec<String>,
    /// The strongest rule for the chosen mode.
    pub deciding_rule: Option<RuleFiring>,
    /// The strongest rule for the other mode.
    pub strongest_against: Option<RuleFiring>,
    /// Each input's grade in each of its terms: `{"energy": {"LOW": 0.2, "HIGH": 0}}`.
    pub memberships: BTreeMap<String, BTreeMap<String, f64>>,
    /// The chosen mode uses more energy and more time than the other on this segment.
    pub worse_on_both: bool,
    /// The same in one sentence.
    pub text: String,
}

/// A rule that fired, the mode its consequent favours and its clauses in words.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RuleFiring {
    pub id: u32,
    pub strength: f64,
    pub favours: DrivingMode,
    /// `maneuverability LOW`, … (the antecedent, in words).
    pub clauses: Vec<String>,
    /// The antecedent clauses whose grade is the rule's strength (the binding ones).
    pub binding: Vec<String>,
}

/// The mode a rule's consequent favours: omni_drive up or differential_drive down is the
/// omni mode, the reverse the differential one; a mixed or foreign consequent none.
fn favours(system: &FuzzySystem, rule: &Rule) -> Option<DrivingMode> {
    let mut out = None;
    for cl in &rule.consequent {
        let up = system.pushes_up(cl)?;
        let mode = match (cl.variable.as_str(), up) {
            ("omni_drive", true) | ("differential_drive", false) => DrivingMode::Omni,
            ("omni_drive", false) | ("differential_drive", true) => DrivingMode::Differential,
            _ => return None,
        };
        if out.is_some_and(|m| m != mode) {
            return None;
        }
        out = Some(mode);
    }
    out
}

fn mode_name(mode: DrivingMode) -> &'static str {
    match mode {
        DrivingMode::Omni => "omni",
        DrivingMode::Differential => "differential",
    }
}

fn other(mode: DrivingMode) -> DrivingMode {
    match mode {
        DrivingMode::Omni => DrivingMode::Differential,
        DrivingMode::Differential => DrivingMode::Omni,
    }
}

/// The strongest fired rule for `mode` (the first of equals, in rule order).
fn strongest_for(
    system: &FuzzySystem,
    inputs: &[f64],
    decision: &Decision,
    mode: DrivingMode,
) -> Option<RuleFiring> {
    let mut best: Option<RuleFiring> = None;
    for (rule, firing) in system.rules.iter().zip(&decision.rules) {
        if firing.strength <= 0.0 || favours(system, rule) != Some(mode) {
            continue;
        }
        if best.as_ref().is_some_and(|b| b.strength >= firing.strength) {
            continue;
        }
        let grades = system.clause_grades(rule, inputs);
        let words = |(v, t, _): &(String, String, f64)| format!("{v} {t}");
        // The rule's strength is its weight times the combined grade: the binding clauses
        // are those whose grade is the combined one (the min for AND, the max for OR).
        let combined = firing.strength / rule.weight.max(f64::MIN_POSITIVE);
        let binding = grades
            .iter()
            .filter(|(_, _, g)| (g - combined).abs() <= 1e-9)
            .map(words)
            .collect();
        best = Some(RuleFiring {
            id: rule.id,
            strength: firing.strength,
            favours: mode,
            clauses: grades.iter().map(words).collect(),
            binding,
        });
    }
    best
}

fn percent_less(a: f64, b: f64) -> f64 {
    if b > 0.0 { (b - a) / b * 100.0 } else { 0.0 }
}

/// Says why `mode` was chosen on a segment (see [`SegmentReason`]).
fn explain(
    system: &FuzzySystem,
    inputs: &[f64],
    decision: &Decision,
    mode: DrivingMode,
    omni: &PlanFigures,
    differential: &PlanFigures,
) -> SegmentReason {
    let memberships = system
        .memberships(inputs)
        .into_iter()
        .map(|(v, terms)| (v, terms.into_iter().collect()))
        .collect();
    let (chosen, alternative) = match mode {
        DrivingMode::Omni => (omni, differential),
        DrivingMode::Differential => (differential, omni),
    };
    // Strictly more of both, beyond rounding: an equal figure is not "worse".
    let worse = |a: f64, b: f64| a > b * (1.0 + 1e-9) + 1e-12;
    let worse_on_both = worse(chosen.energy_j, alternative.energy_j)
        && worse(chosen.duration_s, alternative.duration_s);
    let deciding_rule = strongest_for(system, inputs, decision, mode);
    let strongest_against = strongest_for(system, inputs, decision, other(mode));
    let (name, other_name) = (mode_name(mode), mode_name(other(mode)));
    let rule_words = |r: &RuleFiring| {
        format!(
            "rule {} ({} → {}) fired at {:.2}",
            r.id,
            r.clauses.join(", "),
            mode_name(r.favours),
            r.strength
        )
    };
    let (decided_by, mut text) = if decision.recommendation == Recommendation::Undecided {
        (
            vec!["cost".to_string()],
            format!(
                "{name}: the fuzzy system did not decide ({}), so the mode of lower cost \
                 ({:.4} against {:.4})",
                decision.notes.join("; "),
                chosen.cost,
                alternative.cost
            ),
        )
    } else {
        let by: Vec<String> = deciding_rule
            .as_ref()
            .map(|r| {
                let mut v: Vec<String> = r
                    .binding
                    .iter()
                    .filter_map(|c| c.split(' ').next().map(str::to_string))
                    .collect();
                v.dedup();
                v
            })
            .unwrap_or_default();
        // "time = 0.547 (HIGH 0.09)": each binding clause with its input and grade.
        let value_of = |v: &str| {
            system
                .inputs
                .iter()
                .zip(inputs)
                .find(|(var, _)| var.name == v)
                .map(|(_, x)| *x)
        };
        let described: Vec<String> = deciding_rule
            .as_ref()
            .map(|r| {
                r.binding
                    .iter()
                    .filter_map(|c| {
                        let (v, t) = c.split_once(' ')?;
                        Some(format!("{v} = {:.3} ({t} {:.2})", value_of(v)?, r.strength))
                    })
                    .collect()
            })
            .unwrap_or_default();
        let mut text = match &deciding_rule {
            Some(r) => format!(
                "{name}: decided by {} ({})",
                if described.is_empty() {
                    "its rules".to_string()
                } else {
                    described.join(" and ")
                },
                rule_words(r)
            ),
            None => format!("{name}: the defuzzified outputs favour it, no single rule for it"),
        };
        match (&deciding_rule, &strongest_against) {
            (Some(d), Some(r)) if d.strength >= r.strength => {
                text += &format!(", stronger than {}", rule_words(r))
            }
            (_, Some(r)) => {
                text += &format!(
                    "; {} is weaker than the rules for {name} taken together",
                    rule_words(r)
                )
            }
            (_, None) => text += &format!(", and no rule for {other_name} fired"),
        }
        (by, text)
    };
    if worse_on_both {
        text += &format!(
            "; {other_name} would use {:.1} % less energy and {:.1} % less time on this segment",
            percent_less(alternative.energy_j, chosen.energy_j),
            percent_less(alternative.duration_s, chosen.duration_s)
        );
    }
    SegmentReason {
        decided_by,
        deciding_rule,
        strongest_against,
        memberships,
        worse_on_both,
        text,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FuzzyInputs {
    pub precision: f64,
    pub energy: f64,
    pub maneuverability: f64,
    pub time: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plans {
    pub differential: PlanFigures,
    pub omni: PlanFigures,
    pub mixed: PlanFigures,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModePlan {
    pub segments: Vec<SegmentPlan>,
    pub plans: Plans,
    /// The mixed-mode trajectory, ready to submit as a run.
    pub mixed_trajectory: TrajectoryDoc,
    /// Cost reduction of the mixed plan against each pure plan, %.
    pub mixed_reduction_pct: ReductionPct,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReductionPct {
    pub vs_differential: f64,
    pub vs_omni: f64,
}

fn figures(r: &SimResult, weights: CostWeights) -> PlanFigures {
    let s = &r.summary;
    // Paper B's rotations term counts the wheels' turns (MODEL.md 8), whatever the motors.
    let revolutions: f64 = r
        .series
        .wheel_rad_s
        .iter()
        .map(|w| crate::analysis::cost::integrate_abs(&r.series.t_s, w))
        .sum::<f64>()
        / (2.0 * std::f64::consts::PI);
    PlanFigures {
        energy_j: s.total.energy_j,
        duration_s: s.duration_s,
        cost: weights.current * s.total.charge_as
            + weights.rotations * revolutions
            + weights.time * s.duration_s,
        mean_power_w: s.total.mean_power_w,
    }
}

/// omni / max(omni, differential), 1 when both are zero.
fn relative(omni: f64, differential: f64) -> f64 {
    let top = omni.max(differential);
    if top > 0.0 {
        (omni / top).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Plans the modes of a trajectory; `progress` is told the fraction done.
pub fn plan(request: &ModePlanRequest, progress: impl FnMut(f64)) -> Result<ModePlan, ModelError> {
    let plan = plan_watched(request, progress, &crate::model::watch::Watch::default())?;
    Ok(plan.expect("a plan nobody can cancel is not cancelled"))
}

/// [`plan`], stopping (`Ok(None)`) before its next segment once `watch` is cancelled.
pub fn plan_watched(
    request: &ModePlanRequest,
    mut progress: impl FnMut(f64),
    watch: &crate::model::watch::Watch,
) -> Result<Option<ModePlan>, ModelError> {
    let mut check = Checker::default();
    for (name, v) in [
        ("precision", request.precision),
        ("maneuverability", request.maneuverability),
    ] {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            check.fail(name, format!("must lie in [0, 1], got {v}"));
        }
    }
    check.finish()?;
    let system = match &request.system {
        Some(v) => FuzzySystem::from_json(v).map_err(|e| e.prefixed("system"))?,
        None => FuzzySystem::paper_b(),
    };
    let margin = request.margin.unwrap_or(DEFAULT_MARGIN);
    let weights = request.weights.unwrap_or_default();
    // Sizes and ranges before serde builds anything (issue 16); the planner simulates each
    // segment twice, so it takes fewer segments than a run.
    let mut limits = Checker::default();
    if !crate::model::limits::check_trajectory(&request.trajectory, &mut limits) {
        return Err(limits.into_error().prefixed("trajectory"));
    }
    let doc: TrajectoryDoc =
        from_json_value(&request.trajectory).map_err(|e| e.prefixed("trajectory"))?;
    if doc.segments.len() > crate::model::limits::MAX_PLAN_SEGMENTS {
        return Err(ModelError::invalid(
            "trajectory.segments",
            format!(
                "has {} segments; the mode planner takes at most {}",
                doc.segments.len(),
                crate::model::limits::MAX_PLAN_SEGMENTS
            ),
        ));
    }
    if doc.commanded.is_some() {
        return Err(ModelError::invalid(
            "trajectory.commanded",
            "the mode planner needs segments, not a commanded series",
        ));
    }
    let robot = crate::model::Robot::from_json(&request.robot).map_err(|e| e.prefixed("robot"))?;
    if !robot.is_holonomic() {
        return Err(ModelError::invalid(
            "robot",
            format!(
                "a {} robot can only drive differentially; the mode planner needs a Mecanum or omni robot",
                robot.architecture.as_str()
            ),
        ));
    }

    let run = |trajectory: &TrajectoryDoc| -> Result<SimResult, ModelError> {
        simulate(&SimRequest {
            robot: request.robot.clone(),
            trajectory: serde_json::to_value(trajectory).expect("trajectory serialises"),
            model: Some(ModelKind::QuasiStatic),
            friction: request.friction,
            supply_v: request.supply_v,
            sample_hz: request.sample_hz,
            mode: None,
            dynamic: None,
        })
    };
    let pure = |mode: DrivingMode| TrajectoryDoc {
        mode,
        modes: None,
        ..doc.clone()
    };
    let pure_diff = pure(DrivingMode::Differential);
    let pure_omni = pure(DrivingMode::Omni);
    let planned_diff = Trajectory::from_doc(&pure_diff).map_err(|e| e.prefixed("trajectory"))?;
    let planned_omni = Trajectory::from_doc(&pure_omni).map_err(|e| e.prefixed("trajectory"))?;
    // Every segment is simulated in both modes: the work is the whole path's samples,
    // which one run's cap bounds (each segment's own run checks only itself).
    let sample_hz = request.sample_hz.unwrap_or(DEFAULT_SAMPLE_HZ);
    for planned in [&planned_diff, &planned_omni] {
        let samples = planned.sample_count(sample_hz);
        if samples.saturating_mul(robot.wheel_count()) > MAX_SAMPLE_MOTORS {
            return Err(ModelError::invalid(
                "trajectory",
                format!(
                    "{:.1} s at {sample_hz} Hz is {samples} samples of {} motors in each mode, \
                     more than the {MAX_SAMPLE_MOTORS} sample-motor cells a plan may compute; \
                     lower sample_hz or split the path",
                    planned.duration_s(),
                    robot.wheel_count()
                ),
            ));
        }
    }

    let total_steps = doc.segments.len() * 2 + 3;
    let mut done = 0usize;
    let mut step = |progress: &mut dyn FnMut(f64)| {
        done += 1;
        progress(done as f64 / total_steps as f64);
    };

    let mut segments = Vec::with_capacity(doc.segments.len());
    let mut modes = Vec::with_capacity(doc.segments.len());
    for (i, seg) in doc.segments.iter().enumerate() {
        if watch.is_cancelled() {
            return Ok(None);
        }
        let (Some(start_diff), Some(start_omni)) = (
            planned_diff.segment_start_pose(i),
            planned_omni.segment_start_pose(i),
        ) else {
            // A segment that does not move keeps the path's mode.
            modes.push(doc.mode);
            continue;
        };
        let one = |mode: DrivingMode, start: [f64; 3]| TrajectoryDoc {
            mode,
            limits: doc.limits,
            start: PoseDoc {
                x_m: start[0],
                y_m: start[1],
                theta_deg: start[2].to_degrees(),
            },
            segments: vec![*seg],
            commanded: None,
            restore_heading: false,
            modes: None,
        };
        let omni = figures(
            &run(&one(DrivingMode::Omni, start_omni))
                .map_err(|e| e.prefixed(&format!("trajectory.segments[{i}]")))?,
            weights,
        );
        step(&mut progress);
        let differential = figures(
            &run(&one(DrivingMode::Differential, start_diff))
                .map_err(|e| e.prefixed(&format!("trajectory.segments[{i}]")))?,
            weights,
        );
        step(&mut progress);
        let inputs = FuzzyInputs {
            precision: request.precision,
            energy: relative(omni.energy_j, differential.energy_j),
            maneuverability: request.maneuverability,
            time: relative(omni.duration_s, differential.duration_s),
        };
        let named = [
            ("precision", inputs.precision),
            ("energy", inputs.energy),
            ("maneuverability", inputs.maneuverability),
            ("time", inputs.time),
        ]
        .map(|(n, v)| (n.to_string(), v));
        let decision = decide(&system, &named, margin).map_err(|e| e.prefixed("system"))?;
        let mode = match decision.recommendation {
            Recommendation::Omni => DrivingMode::Omni,
            Recommendation::Differential => DrivingMode::Differential,
            Recommendation::Undecided => {
                if omni.cost <= differential.cost {
                    DrivingMode::Omni
                } else {
                    DrivingMode::Differential
                }
            }
        };
        modes.push(mode);
        // The inputs in the system's order (`decide` has checked them already).
        let values = system
            .check_inputs(&named)
            .map_err(|e| e.prefixed("system"))?;
        let reason = explain(&system, &values, &decision, mode, &omni, &differential);
        segments.push(SegmentPlan {
            segment: i,
            omni,
            differential,
            inputs,
            decision,
            mode,
            reason,
        });
    }
    let mixed_trajectory = TrajectoryDoc {
        modes: Some(modes),
        ..doc.clone()
    };
    let diff_run = run(&pure_diff).map_err(|e| e.prefixed("trajectory"))?;
    step(&mut progress);
    let omni_run = run(&pure_omni).map_err(|e| e.prefixed("trajectory"))?;
    step(&mut progress);
    let mixed_run = run(&mixed_trajectory).map_err(|e| e.prefixed("trajectory"))?;
    step(&mut progress);
    let plans = Plans {
        differential: figures(&diff_run, weights),
        omni: figures(&omni_run, weights),
        mixed: figures(&mixed_run, weights),
    };
    let reduction = |base: f64| {
        if base > 0.0 {
            (base - plans.mixed.cost) / base * 100.0
        } else {
            0.0
        }
    };
    let mut warnings = mixed_run.warnings.clone();
    warnings.sort();
    warnings.dedup();
    let worse: Vec<String> = segments
        .iter()
        .filter(|s| s.reason.worse_on_both)
        .map(|s| (s.segment + 1).to_string())
        .collect();
    if !worse.is_empty() {
        warnings.push(format!(
            "segment{} {} chose a mode that uses more energy and more time than the other there \
             (the fuzzy rules decided, not the figures: see each segment's reason)",
            if worse.len() > 1 { "s" } else { "" },
            worse.join(", ")
        ));
    }
    Ok(Some(ModePlan {
        mixed_reduction_pct: ReductionPct {
            vs_differential: reduction(plans.differential.cost),
            vs_omni: reduction(plans.omni.cost),
        },
        segments,
        plans,
        mixed_trajectory,
        warnings,
    }))
}
