//! Energy-optimal motion (MODEL.md 11, issue 27): on a path, within a time, the speed
//! profile of least **bus energy** (MODEL.md 5: `∫ U Σ d_i I_i dt`, per PWM driver
//! `U d I = (Ke φ̇ + R I) I`, clipped at 0 per motor unless the driver regenerates), with
//! the currents of the quasi-static model (MODEL.md 4).
//!
//! What it does:
//! - each piece of the path (a line, arc or rotation of `model::trajectory`, in the path's
//!   driving mode, so a `differential` path keeps its inserted turns) runs rest to rest, as
//!   in section 6, and is re-timed on its own (see `segment` for the discretisation and the
//!   solver); holds keep their duration;
//! - a time budget T is met by a price λ on time shared by all pieces, found by a
//!   safeguarded secant (Illinois) on ln λ so that the pieces' times add up to T; without a
//!   budget, or with one longer than the energy-optimal time T*, λ = 0 and the plan takes T*
//!   (waiting at rest costs nothing in the quasi-static model, driving slower does);
//! - every figure reported (the plan, the baseline, each point of the front) is the
//!   quasi-static model's own, run on the sampled commanded trajectory, with the bus power
//!   above integrated by the trapezoidal rule: the optimiser's internal model only chooses;
//! - the baseline is the section-6 trapezoid of the same path, time-scaled to the plan's T
//!   (speeds × k, accelerations × k², holds / k);
//! - the dynamic check runs the plan through the dynamic model (MODEL.md 5) and compares its
//!   `supply.bus_energy_j` with the quasi-static figure.
//!
//! - a holonomic robot's heading per segment (held, mode `omni`, or facing the motion,
//!   mode `differential`) is chosen by least energy at the budget (`optimise_cancellable`),
//!   which is also the driving mode per segment of robots that have both.
//!
//! What it does not do (yet): turn while translating (a heading varying along a line),
//! flow through smooth corners; the front is the winning assignment's, not the lower
//! envelope over assignments.

pub mod dual;
pub mod segment;

use serde::{Deserialize, Serialize};

use self::segment::{Bind, Drive, Physics, Piece, kinematic_limits};
use crate::model::error::{Checker, ModelError, from_json_value};
use crate::model::friction::FrictionModel;
use crate::model::quasistatic::{self, QuasiStaticOptions, check_drivable};
use crate::model::robot::Robot;
use crate::model::series::Series;
use crate::model::trajectory::{
    CommandDoc, DrivingMode, Geometry, Limits, Primitive, SegmentDoc, Trajectory, TrajectoryDoc,
};
use crate::model::watch::Watch;
use crate::simulation::{
    DEFAULT_SAMPLE_HZ, MAX_SAMPLE_HZ, MAX_SAMPLES, ModelKind, SimRequest, prepare, run_watched,
};
use std::sync::atomic::{AtomicBool, Ordering};

/// The limits of MODEL.md 11.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyLimits {
    pub v_max_m_s: f64,
    pub a_max_m_s2: f64,
    pub omega_max_rad_s: f64,
    pub alpha_max_rad_s2: f64,
    /// Each motor's |I| bound, A. Default: the motor's `current_limit_a` (none if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_current_a: Option<f64>,
    /// Whether braking energy returns to the supply. With `limits` absent: the motor's
    /// `regeneration`.
    #[serde(default)]
    pub regeneration: bool,
}

/// An energy-optimal plan request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    pub robot: serde_json::Value,
    /// A trajectory document: its segments' geometry and driving mode; its speed profiles
    /// are ignored (its limits are the default `limits`).
    pub path: serde_json::Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<EnergyLimits>,
    /// The time budget, s. Default: none (the plan takes T*).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// Points of the energy-time front, from the fastest feasible time to T*. Default 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_points: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionModel>,
    /// Sampling of the commanded trajectory and of the evaluations, Hz. Default 1000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_hz: Option<f64>,
    /// Whether to run the dynamic check. Default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_check: Option<bool>,
    /// The heading along the path of a holonomic robot: `best` (default) chooses per
    /// segment between the path's heading held (mode `omni`) and the tangent heading
    /// (mode `differential`: turn in place to face the line, follow an arc's tangent) by
    /// least energy; `path` keeps the path's modes. A robot that is not holonomic has one
    /// way to drive: the path's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingChoice>,
}

/// How the heading (and with it the driving mode) of each segment is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeadingChoice {
    /// Per segment, the heading of least energy (MODEL.md 11, second bullet).
    #[default]
    Best,
    /// The path's own modes and headings.
    Path,
}

/// The heading decision of a plan: the modes chosen per segment and every assignment tried.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingReport {
    /// Per document segment, the driving mode of the plan (`omni`: heading held,
    /// `differential`: tangent heading).
    pub modes: Vec<DrivingMode>,
    /// Per document segment, the path's own mode.
    pub path_modes: Vec<DrivingMode>,
    /// Every assignment evaluated at the plan's budget, least energy first (an infeasible
    /// one, slower than the budget at its fastest, is left out).
    pub candidates: Vec<HeadingCandidate>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingCandidate {
    pub modes: Vec<DrivingMode>,
    pub energy_j: f64,
    pub time_s: f64,
}

/// The section-6 trapezoid at the plan's time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    pub energy_j: f64,
    pub time_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrontPoint {
    pub time_s: f64,
    pub energy_j: f64,
}

/// The plan run through the dynamic model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DynamicCheck {
    /// `supply.bus_energy_j` of the dynamic run, J.
    pub energy_j: f64,
    /// (dynamic − quasi-static) / quasi-static · 100.
    pub deviation_pct: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyPlan {
    /// Bus energy of the plan (MODEL.md 5), quasi-static, J.
    pub energy_j: f64,
    pub time_s: f64,
    /// The papers' `U Σ ∫|I| dt` of the same plan, J (reported, never optimised).
    pub papers_estimate_j: f64,
    /// The energy-optimal total time (no budget), s.
    pub t_star_s: f64,
    /// The fastest feasible total time within the limits, s.
    pub fastest_s: f64,
    /// The plan as a commanded trajectory (MODEL.md 6), as `POST /api/runs` accepts it.
    pub trajectory: serde_json::Value,
    pub baseline: Baseline,
    /// (E_base − E_opt) / E_base · 100.
    pub saving_pct: f64,
    pub front: Vec<FrontPoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_check: Option<DynamicCheck>,
    /// How the heading was chosen (holonomic robots; absent with `heading: path`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingReport>,
    /// The plan and the baseline as the quasi-static model runs them, thinned for a page:
    /// speed, pose and each motor's current and bus power.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profiles: Option<PlanProfiles>,
    pub warnings: Vec<String>,
}

/// Most samples of each profile in [`EnergyPlan::profiles`].
pub const PROFILE_POINTS: usize = 600;

/// The plan and the section-6 baseline side by side (for the dashboard, issue 27 item 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanProfiles {
    /// The motors in column order (`current_a[k]`, `power_w[k]`).
    pub motors: Vec<String>,
    pub plan: ProfileSeries,
    pub baseline: ProfileSeries,
}

/// One profile's quasi-static run, every `stride`-th sample and the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ProfileSeries {
    pub t_s: Vec<f64>,
    /// |(vx, vy)| of the commanded twist, m/s.
    pub speed_m_s: Vec<f64>,
    pub omega_rad_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub theta_rad: Vec<f64>,
    /// Per motor, the current, A.
    pub current_a: Vec<Vec<f64>>,
    /// Per motor, the bus power `Ke φ̇ I + R I²` (MODEL.md 5; clipped at 0 without
    /// regeneration, as the energy is), W.
    pub power_w: Vec<Vec<f64>>,
}

/// Most points a front may ask for.
pub const MAX_FRONT_POINTS: usize = 200;
/// Default points of the front.
pub const DEFAULT_FRONT_POINTS: usize = 10;

/// One block of the plan in time: a re-timed piece or a hold.
#[derive(Debug, Clone, Copy)]
enum Block {
    Piece(usize),
    Hold(f64),
}

/// The validated request.
struct Setup {
    robot: Robot,
    robot_doc: serde_json::Value,
    doc: TrajectoryDoc,
    limits: EnergyLimits,
    friction: FrictionModel,
    sample_hz: f64,
    drive: Drive,
    pieces: Vec<Piece>,
    blocks: Vec<Block>,
    hold_s: f64,
    /// The section-6 trajectory under `limits` (the baseline before scaling).
    trapezoid_s: f64,
    warnings: Vec<String>,
}

/// Pieces already built in this plan, by primitive (the heading candidates share most).
type PieceCache = std::cell::RefCell<Vec<(Primitive, Piece)>>;

impl Setup {
    fn new_cached(request: &PlanRequest, cache: &PieceCache) -> Result<Setup, ModelError> {
        let robot_doc = crate::catalogue::expand(&request.robot, "robot")?;
        let robot = Robot::from_json(&robot_doc).map_err(|e| e.prefixed("robot"))?;
        let mut doc: TrajectoryDoc =
            from_json_value(&request.path).map_err(|e| e.prefixed("path"))?;
        if doc.commanded.is_some() {
            return Err(ModelError::invalid(
                "path.commanded",
                "a commanded time series has no geometry to re-time; give the path as segments",
            ));
        }
        let m = &robot.motor;
        let limits = request.limits.unwrap_or(EnergyLimits {
            v_max_m_s: doc.limits.v_max_m_s,
            a_max_m_s2: doc.limits.a_max_m_s2,
            omega_max_rad_s: doc.limits.omega_max_rad_s,
            alpha_max_rad_s2: doc.limits.alpha_max_rad_s2,
            peak_current_a: None,
            regeneration: m.regeneration,
        });
        let sample_hz = request.sample_hz.unwrap_or(DEFAULT_SAMPLE_HZ);
        let mut check = Checker::default();
        check.positive("limits.v_max_m_s", limits.v_max_m_s);
        check.positive("limits.a_max_m_s2", limits.a_max_m_s2);
        check.positive("limits.omega_max_rad_s", limits.omega_max_rad_s);
        check.positive("limits.alpha_max_rad_s2", limits.alpha_max_rad_s2);
        if let Some(i) = limits.peak_current_a {
            check.positive("limits.peak_current_a", i);
        }
        check.positive("sample_hz", sample_hz);
        if sample_hz > MAX_SAMPLE_HZ {
            check.fail(
                "sample_hz",
                format!("must be at most {MAX_SAMPLE_HZ} Hz, got {sample_hz}"),
            );
        }
        if let Some(t) = request.time_s {
            check.positive("time_s", t);
        }
        if let Some(n) = request.front_points
            && n > MAX_FRONT_POINTS
        {
            check.fail(
                "front_points",
                format!("at most {MAX_FRONT_POINTS} points, got {n}"),
            );
        }
        check.finish()?;
        doc.limits = Limits {
            v_max_m_s: limits.v_max_m_s,
            a_max_m_s2: limits.a_max_m_s2,
            omega_max_rad_s: limits.omega_max_rad_s,
            alpha_max_rad_s2: limits.alpha_max_rad_s2,
        };
        let value = serde_json::to_value(&doc).expect("a trajectory document serialises");
        let trajectory = Trajectory::from_json(&value).map_err(|e| e.prefixed("path"))?;
        check_drivable(&robot, &trajectory).map_err(|e| e.prefixed("path"))?;
        let drive = Drive {
            kt: m.kt_nm_per_a,
            ke: m.ke(),
            r: m.resistance_ohm,
            i0: m.no_load_current_a,
            b: m.viscous_nm_s_per_rad,
            eta: m.gear_efficiency,
            i_peak: limits
                .peak_current_a
                .or(m.current_limit_a)
                .unwrap_or(f64::INFINITY),
            u: robot.supply_v,
            regen: limits.regeneration,
        };
        let friction = request.friction.unwrap_or_default();
        let physics = Physics {
            robot: &robot,
            friction,
            supply_v: robot.supply_v,
            drive,
        };
        let mut pieces = Vec::new();
        let mut blocks = Vec::new();
        let mut hold_s = 0.0;
        let mut warnings = Vec::new();
        for prim in trajectory.primitives() {
            if prim.duration_s <= 0.0 {
                continue;
            }
            if let Geometry::Hold { .. } = prim.geometry {
                hold_s += prim.duration_s;
                blocks.push(Block::Hold(prim.duration_s));
                continue;
            }
            let (v_lim, a_lim, rotation) = kinematic_limits(
                &prim.geometry,
                limits.v_max_m_s,
                limits.a_max_m_s2,
                limits.omega_max_rad_s,
                limits.alpha_max_rad_s2,
            );
            let cached = cache
                .borrow()
                .iter()
                .find(|(p, _)| {
                    p.geometry == prim.geometry
                        && p.profile == prim.profile
                        && p.segment == prim.segment
                })
                .map(|(_, piece)| piece.clone());
            let piece = match cached {
                Some(piece) => piece,
                None => {
                    let piece = Piece::new(prim, v_lim, a_lim, rotation, &physics)
                        .map_err(|e| e.prefixed(&format!("path.segments[{}]", prim.segment)))?;
                    cache.borrow_mut().push((*prim, piece.clone()));
                    piece
                }
            };
            if piece.misfit > 1e-6 {
                warnings.push(format!(
                    "segment {}: the quasi-static torques are not affine in (a, v², v) there \
                     (misfit {:.2} %, e.g. a wheel unloaded by load transfer); the optimum is \
                     approximate",
                    prim.segment,
                    100.0 * piece.misfit
                ));
            }
            blocks.push(Block::Piece(pieces.len()));
            pieces.push(piece);
        }
        if pieces.is_empty() {
            return Err(ModelError::invalid(
                "path.segments",
                "the path does not move: nothing to optimise",
            ));
        }
        if robot.is_holonomic()
            && pieces.iter().any(|p| {
                !p.rotation
                    && matches!(
                        p.geometry,
                        Geometry::Translate { .. }
                            | Geometry::Arc {
                                follow_tangent: false,
                                ..
                            }
                    )
            })
        {
            warnings.push(
                "the heading along each segment is the path's: turning while translating is \
                 not optimised"
                    .into(),
            );
        }
        Ok(Setup {
            trapezoid_s: trajectory.duration_s(),
            robot,
            robot_doc,
            doc,
            limits,
            friction,
            sample_hz,
            drive,
            pieces,
            blocks,
            hold_s,
            warnings,
        })
    }

    fn segment_of_piece(&self, p: usize) -> usize {
        self.pieces[p].segment
    }
}

/// The profiles of all pieces at one price on time, warm-started from the last.
struct Profiles<'a> {
    pieces: &'a [Piece],
    hold_s: f64,
    b: Vec<Vec<f64>>,
    solved: bool,
    evaluations: usize,
    /// True once the caller wants the optimiser stopped: no piece is solved any more (the
    /// searches then end in a few cheap steps and the caller sees the flag).
    cancelled: &'a dyn Fn() -> bool,
}

/// Barrier weights relative to a piece's energy scale.
const MU_START: f64 = 1e-3;
const MU_END: f64 = 1e-9;

impl Profiles<'_> {
    /// Solves every piece at price λ; the total time.
    fn at(&mut self, lambda: f64) -> f64 {
        for (piece, b) in self.pieces.iter().zip(&mut self.b) {
            if (self.cancelled)() {
                return self.time();
            }
            // Warm from the last price at the final barrier weight; where that is slow (the
            // profile has to leave or reach a limit), follow the barrier path down again.
            let warm = self.solved && piece.solve(b, lambda, MU_END, MU_END, 12).1;
            if !warm {
                piece.solve(b, lambda, MU_START, MU_END, 40);
            }
        }
        self.solved = true;
        self.evaluations += 1;
        self.time()
    }

    fn time(&self) -> f64 {
        self.hold_s
            + self
                .pieces
                .iter()
                .zip(&self.b)
                .map(|(p, b)| p.time(b))
                .sum::<f64>()
    }
}

/// Blends of two profile sets, `θ x + (1 − θ) y`, and their time.
fn blend(x: &[Vec<f64>], y: &[Vec<f64>], theta: f64) -> Vec<Vec<f64>> {
    x.iter()
        .zip(y)
        .map(|(x, y)| {
            x.iter()
                .zip(y)
                .map(|(a, b)| theta * a + (1.0 - theta) * b)
                .collect()
        })
        .collect()
}

fn total_time(pieces: &[Piece], b: &[Vec<f64>], hold_s: f64) -> f64 {
    hold_s + pieces.iter().zip(b).map(|(p, b)| p.time(b)).sum::<f64>()
}

/// Finds the profiles whose total time is `target` (between the fastest and T*).
struct Search {
    /// λ = exp(w) − lambda_s: w = ln(lambda_s) is λ = 0.
    lambda_s: f64,
    /// The last root: (w, total time).
    last: (f64, f64),
}

impl Search {
    fn lambda(&self, w: f64) -> f64 {
        (w.exp() - self.lambda_s).max(0.0)
    }

    /// The profiles at `target` in `profiles.b`; the fastest profiles for targets too close
    /// to the fastest time for the barrier to reach.
    fn find(&mut self, profiles: &mut Profiles, fastest: &[Vec<f64>], target: f64) {
        let tol = 1e-9 * target;
        let (mut w_lo, mut t_lo) = self.last;
        if t_lo < target {
            // The last root was faster than this target: restart from λ = 0 side.
            w_lo = self.lambda_s.ln();
            t_lo = profiles.at(0.0);
        }
        // Bracket: raise the price until the plan is fast enough.
        let mut step = 1.0;
        let mut w_hi = w_lo + step;
        let mut t_hi = profiles.at(self.lambda(w_hi));
        let w_max = w_lo.max(self.lambda_s.ln()) + 60.0;
        while t_hi > target {
            w_lo = w_hi;
            t_lo = t_hi;
            step *= 1.5;
            w_hi += step;
            if w_hi > w_max {
                // Too close to the fastest time: blend the last profiles with the fastest.
                let slowest = profiles.b.clone();
                let (mut lo, mut hi) = (0.0, 1.0); // θ of `slowest`
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    let b = blend(&slowest, fastest, mid);
                    if total_time(profiles.pieces, &b, profiles.hold_s) > target {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                profiles.b = blend(&slowest, fastest, lo);
                profiles.solved = false;
                return;
            }
            t_hi = profiles.at(self.lambda(w_hi));
        }
        if (t_hi - target).abs() <= tol {
            self.last = (w_hi, t_hi);
            return;
        }
        // Illinois on h(w) = T(w) − target, decreasing in w: h(w_lo) > 0 > h(w_hi).
        let (mut h_lo, mut h_hi) = (t_lo - target, t_hi - target);
        let mut side = 0;
        for _ in 0..100 {
            let w = w_hi - h_hi * (w_hi - w_lo) / (h_hi - h_lo);
            let t = profiles.at(self.lambda(w));
            let h = t - target;
            self.last = (w, t);
            if h.abs() <= tol || (w_hi - w_lo).abs() < 1e-14 {
                return;
            }
            if h > 0.0 {
                w_lo = w;
                h_lo = h;
                if side == -1 {
                    h_hi *= 0.5;
                }
                side = -1;
            } else {
                w_hi = w;
                h_hi = h;
                if side == 1 {
                    h_lo *= 0.5;
                }
                side = 1;
            }
        }
    }
}

/// Bus energy and the papers' estimate of a quasi-static run.
#[derive(Debug, Clone, Copy)]
struct Figures {
    bus_j: f64,
    papers_j: f64,
}

/// `∫ Σ_k P_k dt`, `P_k = Ke φ̇_k I_k + R I_k²` (clipped at 0 without regeneration), and
/// `U Σ ∫|I_k| dt`, both by the trapezoidal rule.
fn figures(series: &Series, robot: &Robot, regen: bool) -> Figures {
    let (ke, r, u) = (robot.motor.ke(), robot.motor.resistance_ohm, robot.supply_v);
    let t = &series.t_s;
    let mut bus = 0.0;
    let mut papers = 0.0;
    for (k, current) in series.current_a.iter().enumerate() {
        let rate = series.motor_wheel_rad_s(k);
        let power = |i: usize| {
            let p = ke * rate[i] * current[i] + r * current[i] * current[i];
            if regen { p } else { p.max(0.0) }
        };
        for i in 1..t.len() {
            let dt = t[i] - t[i - 1];
            bus += 0.5 * (power(i - 1) + power(i)) * dt;
            papers += 0.5 * u * (current[i - 1].abs() + current[i].abs()) * dt;
        }
    }
    Figures {
        bus_j: bus,
        papers_j: papers,
    }
}

fn evaluate(
    setup: &Setup,
    trajectory: &Trajectory,
    warnings: &mut Vec<String>,
) -> Result<Figures, ModelError> {
    evaluate_run(setup, trajectory, warnings).map(|(f, _)| f)
}

/// [`evaluate`] with the run's series.
fn evaluate_run(
    setup: &Setup,
    trajectory: &Trajectory,
    warnings: &mut Vec<String>,
) -> Result<(Figures, Series), ModelError> {
    let options = QuasiStaticOptions {
        friction: setup.friction,
        sample_hz: setup.sample_hz,
        supply_v: setup.robot.supply_v,
    };
    let run = quasistatic::run(&setup.robot, trajectory, &options)?;
    for w in run.warnings {
        if !warnings.contains(&w) {
            warnings.push(w);
        }
    }
    let f = figures(&run.series, &setup.robot, setup.limits.regeneration);
    Ok((f, run.series))
}

/// A run's series thinned to at most [`PROFILE_POINTS`] samples (every k-th and the last),
/// with the commanded speed and each motor's bus power as [`figures`] integrates it.
fn profile_series(
    series: &Series,
    trajectory: &Trajectory,
    robot: &Robot,
    regen: bool,
) -> ProfileSeries {
    let n = series.len();
    if n == 0 {
        return ProfileSeries::default();
    }
    let stride = n.div_ceil(PROFILE_POINTS - 1).max(1);
    let mut picks: Vec<usize> = (0..n).step_by(stride).collect();
    if picks.last() != Some(&(n - 1)) {
        picks.push(n - 1);
    }
    let (ke, r) = (robot.motor.ke(), robot.motor.resistance_ohm);
    let pick = |col: &[f64]| picks.iter().map(|&i| col[i]).collect::<Vec<f64>>();
    let t_s = pick(&series.t_s);
    let twists: Vec<[f64; 3]> = t_s.iter().map(|&t| trajectory.twist_at(t)).collect();
    ProfileSeries {
        speed_m_s: twists.iter().map(|w| w[0].hypot(w[1])).collect(),
        omega_rad_s: twists.iter().map(|w| w[2]).collect(),
        x_m: pick(&series.x_m),
        y_m: pick(&series.y_m),
        theta_rad: pick(&series.theta_rad),
        current_a: series.current_a.iter().map(|c| pick(c)).collect(),
        power_w: (0..series.current_a.len())
            .map(|k| {
                let (current, rate) = (&series.current_a[k], series.motor_wheel_rad_s(k));
                picks
                    .iter()
                    .map(|&i| {
                        let p = ke * rate[i] * current[i] + r * current[i] * current[i];
                        if regen { p } else { p.max(0.0) }
                    })
                    .collect()
            })
            .collect(),
        t_s,
    }
}

/// The profiles as a commanded trajectory document: samples at `sample_hz` and at every
/// block boundary (where the robot is at rest), the body twist along each piece.
fn commanded(setup: &Setup, b: &[Vec<f64>]) -> TrajectoryDoc {
    struct Timed {
        t0: f64,
        duration: f64,
        /// Station times (pieces only).
        times: Vec<f64>,
        block: Block,
    }
    let mut timed = Vec::with_capacity(setup.blocks.len());
    let mut t = 0.0;
    for block in &setup.blocks {
        let (duration, times) = match *block {
            Block::Hold(d) => (d, Vec::new()),
            Block::Piece(p) => {
                let piece = &setup.pieces[p];
                let bp = &b[p];
                let mut times = Vec::with_capacity(bp.len());
                let mut acc = 0.0;
                times.push(0.0);
                for j in 0..bp.len() - 1 {
                    acc += 2.0 * (piece.s[j + 1] - piece.s[j])
                        / (bp[j].max(0.0).sqrt() + bp[j + 1].max(0.0).sqrt());
                    times.push(acc);
                }
                (acc, times)
            }
        };
        timed.push(Timed {
            t0: t,
            duration,
            times,
            block: *block,
        });
        t += duration;
    }
    let total = t;
    let hz = setup.sample_hz;
    // The grid k / hz, with the block boundaries (the robot at rest) as knots; a boundary
    // within rounding of a grid instant is that instant, so that the sample there sees the
    // next block's acceleration, as the section-6 trajectory's does.
    let steps = (total * hz - 1e-9).ceil().max(0.0) as usize;
    let mut instants: Vec<f64> = (0..steps).map(|k| k as f64 / hz).collect();
    for block in &timed[1..] {
        let tb = block.t0;
        let k = instants.partition_point(|&x| x < tb);
        let near = |i: usize| instants.get(i).is_some_and(|&x| (x - tb).abs() <= 1e-9);
        if !(near(k) || (k > 0 && near(k - 1))) {
            instants.insert(k, tb);
        }
    }
    // The end: at rest, with a last knot at rest just before it, so that the end sample
    // has no acceleration (MODEL.md 4: the deceleration ends at the segment's last instant).
    let eps = 1e-7;
    if instants.last().is_some_and(|&x| x < total - 2.0 * eps) {
        instants.push(total - eps);
    }
    instants.push(total);
    let mut cursor = 0;
    let samples = instants
        .iter()
        .map(|&tk| {
            while cursor + 1 < timed.len() && tk >= timed[cursor + 1].t0 {
                cursor += 1;
            }
            let block = &timed[cursor];
            let twist = match block.block {
                Block::Hold(..) => [0.0; 3],
                Block::Piece(p) => {
                    let piece = &setup.pieces[p];
                    let bp = &b[p];
                    let tau = (tk - block.t0).clamp(0.0, block.duration);
                    let j = block
                        .times
                        .partition_point(|&x| x <= tau)
                        .clamp(1, bp.len() - 1)
                        - 1;
                    let (v0, v1) = (bp[j].max(0.0).sqrt(), bp[j + 1].max(0.0).sqrt());
                    let ds = piece.s[j + 1] - piece.s[j];
                    let a = (bp[j + 1] - bp[j]) / (2.0 * ds);
                    let dt = tau - block.times[j];
                    let v = (v0 + a * dt).clamp(v0.min(v1), v0.max(v1));
                    let s = (piece.s[j] + v0 * dt + 0.5 * a * dt * dt)
                        .clamp(piece.s[j], piece.s[j + 1]);
                    piece.geometry.state(s, v, a).1
                }
            };
            let twist = if tk >= total - 1.5 * eps {
                [0.0; 3]
            } else {
                twist
            };
            CommandDoc {
                t_s: tk,
                vx_m_s: twist[0],
                vy_m_s: twist[1],
                omega_rad_s: twist[2],
            }
        })
        .collect();
    TrajectoryDoc {
        mode: setup.doc.mode,
        limits: setup.doc.limits,
        start: setup.doc.start,
        segments: Vec::new(),
        commanded: Some(samples),
        restore_heading: setup.doc.restore_heading,
        modes: None,
    }
}

/// The section-6 trajectory of the path time-scaled to `time_s`.
fn baseline_doc(setup: &Setup, time_s: f64) -> TrajectoryDoc {
    let k = setup.trapezoid_s / time_s;
    let mut doc = setup.doc.clone();
    let l = &mut doc.limits;
    l.v_max_m_s *= k;
    l.a_max_m_s2 *= k * k;
    l.omega_max_rad_s *= k;
    l.alpha_max_rad_s2 *= k * k;
    for seg in &mut doc.segments {
        if let SegmentDoc::Hold { duration_s } = seg {
            *duration_s /= k;
        }
    }
    doc
}

fn limit_name(setup: &Setup, bind: Bind, rotation: bool) -> String {
    let l = &setup.limits;
    match bind {
        Bind::Speed if rotation => format!(
            "angular speed limit (omega_max {} rad/s)",
            l.omega_max_rad_s
        ),
        Bind::Speed => format!("speed limit (v_max {} m/s)", l.v_max_m_s),
        Bind::Accel if rotation => format!(
            "angular acceleration limit (alpha_max {} rad/s²)",
            l.alpha_max_rad_s2
        ),
        Bind::Accel => format!("acceleration limit (a_max {} m/s²)", l.a_max_m_s2),
        Bind::Current(k) => format!(
            "peak current limit ({} A, motor {})",
            setup.drive.i_peak, setup.robot.motors[k].name
        ),
        Bind::Voltage(k) => format!(
            "supply voltage (|Ke φ̇ + R I| ≤ {} V, motor {})",
            setup.robot.supply_v, setup.robot.motors[k].name
        ),
    }
}

/// The limits that hold the fastest plan back, by the share of its time each binds, with
/// the segment where each binds longest: "the acceleration limit (a_max 1 m/s²) binds on
/// segment 2 for 60 % of the fastest plan, the peak current limit (…) on segment 0 for 40 %".
fn binding(setup: &Setup, fastest: &[Vec<f64>], binds: &[Vec<Bind>]) -> String {
    use std::collections::BTreeMap;
    // (kind, rotation) → time; (kind, rotation, segment) → time.
    let mut by_kind: BTreeMap<(Bind, bool), f64> = BTreeMap::new();
    let mut by_segment: BTreeMap<(Bind, bool, usize), f64> = BTreeMap::new();
    let mut total = 0.0;
    for (p, piece) in setup.pieces.iter().enumerate() {
        let b = &fastest[p];
        for (j, bind) in binds[p].iter().enumerate() {
            let dt = 2.0 * (piece.s[j + 1] - piece.s[j]) / (b[j].sqrt() + b[j + 1].sqrt());
            total += dt;
            *by_kind.entry((*bind, piece.rotation)).or_default() += dt;
            *by_segment
                .entry((*bind, piece.rotation, setup.segment_of_piece(p)))
                .or_default() += dt;
        }
    }
    let mut kinds: Vec<((Bind, bool), f64)> = by_kind.into_iter().collect();
    kinds.sort_by(|a, b| b.1.total_cmp(&a.1));
    let parts: Vec<String> = kinds
        .iter()
        .filter(|(_, t)| *t >= 0.01 * total)
        .enumerate()
        .map(|(i, &((bind, rotation), t))| {
            let segment = by_segment
                .iter()
                .filter(|((k, r, _), _)| *k == bind && *r == rotation)
                .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.2.cmp(&a.0.2)))
                .map(|((_, _, s), _)| *s)
                .unwrap_or(0);
            let share = 100.0 * t / total;
            if i == 0 {
                format!(
                    "the {} binds on segment {segment} ({share:.0} % of the fastest plan's time)",
                    limit_name(setup, bind, rotation)
                )
            } else {
                format!(
                    "the {} on segment {segment} ({share:.0} %)",
                    limit_name(setup, bind, rotation)
                )
            }
        })
        .collect();
    if parts.is_empty() {
        "no limit binds".into()
    } else {
        parts.join(", ")
    }
}

/// The energy-optimal plan of MODEL.md 11. `progress` is called with the fraction done.
pub fn optimise(request: &PlanRequest, progress: &dyn Fn(f64)) -> Result<EnergyPlan, ModelError> {
    let plan = optimise_cancellable(request, progress, &|| false)?;
    Ok(plan.expect("never cancelled"))
}

/// Most segments whose modes are all enumerated (2^n assignments); beyond, one pass of
/// coordinate descent from the better uniform choice.
const ENUMERATE_UP_TO: usize = 4;

/// [`optimise`] that stops once `cancelled()` turns true (None then): it is asked between
/// the pieces of every solve, so a cancel is seen within one piece's Newton steps
/// (milliseconds), not at the end of the front.
///
/// For a holonomic robot with `heading: best`, each segment that moves along a line given
/// by `dx/dy` or an arc may hold the path's heading (mode `omni`) or face its tangent
/// (mode `differential`, with the turns in place that needs); every assignment (up to
/// 2^4; beyond, the better uniform one improved segment by segment) is optimised at the
/// budget and the least energy wins, so the plan is never worse than any fixed choice at
/// the same time. The baseline stays the path's own section-6 trapezoid. The front is the
/// winner's.
pub fn optimise_cancellable(
    request: &PlanRequest,
    progress: &dyn Fn(f64),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<EnergyPlan>, ModelError> {
    let cache = PieceCache::default();
    let base = Setup::new_cached(request, &cache)?;
    let choosable = choosable_segments(&base);
    if request.heading.unwrap_or_default() == HeadingChoice::Path
        || !base.robot.is_holonomic()
        || choosable.is_empty()
    {
        return optimise_fixed(base, request, progress, cancelled);
    }
    let segments = base.doc.segments.len();
    let path_modes: Vec<DrivingMode> = (0..segments)
        .map(|i| {
            base.doc
                .modes
                .as_ref()
                .and_then(|m| m.get(i).copied())
                .unwrap_or(base.doc.mode)
        })
        .collect();
    // One assignment at the budget: its energy and time (None: infeasible).
    let probe = |modes: &[DrivingMode]| -> Result<Option<HeadingCandidate>, ModelError> {
        // The section-6 trapezoid is the fastest under the speed and acceleration limits
        // (the current and voltage limits only slow it): slower than the budget, the
        // assignment is infeasible, known without building its pieces.
        if let Some(t) = request.time_s {
            let mut doc = base.doc.clone();
            doc.modes = Some(modes.to_vec());
            if Trajectory::from_doc(&doc)?.duration_s() > t * (1.0 + 1e-9) {
                return Ok(None);
            }
        }
        let r = with_modes(request, &base.doc, modes);
        let setup = Setup::new_cached(&r, &cache)?;
        match optimise_with(setup, &r, &|_| {}, cancelled, true) {
            Ok(Some(plan)) => Ok(Some(HeadingCandidate {
                modes: modes.to_vec(),
                energy_j: plan.energy_j,
                time_s: plan.time_s,
            })),
            Ok(None) => Ok(None),
            Err(e) if e.path() == "time_s" => Ok(None),
            Err(e) => Err(e),
        }
    };
    let flip = |m: DrivingMode| match m {
        DrivingMode::Omni => DrivingMode::Differential,
        DrivingMode::Differential => DrivingMode::Omni,
    };
    let mut tried: Vec<HeadingCandidate> = Vec::new();
    // The motions tried: two assignments may drive the same (facing a side the robot
    // already faces is holding its heading there), and are tried once.
    let mut seen: Vec<Vec<Primitive>> = Vec::new();
    let mut consider =
        |modes: Vec<DrivingMode>, tried: &mut Vec<HeadingCandidate>| -> Result<(), ModelError> {
            let mut doc = base.doc.clone();
            doc.modes = Some(modes.clone());
            let motion = Trajectory::from_doc(&doc)?.primitives().to_vec();
            if seen.contains(&motion) {
                return Ok(());
            }
            seen.push(motion);
            if let Some(c) = probe(&modes)? {
                tried.push(c);
            }
            Ok(())
        };
    // Every assignment, when few enough to enumerate.
    let all: Vec<Vec<DrivingMode>> = if choosable.len() <= ENUMERATE_UP_TO {
        (0..(1usize << choosable.len()))
            .map(|mask| {
                let mut modes = path_modes.clone();
                for (bit, &seg) in choosable.iter().enumerate() {
                    if mask & (1 << bit) != 0 {
                        modes[seg] = flip(modes[seg]);
                    }
                }
                modes
            })
            .collect()
    } else {
        Vec::new()
    };
    // With a budget, often one assignment alone is fast enough (its trapezoid within the
    // budget): it is the plan, solved once.
    let mut only: Option<Vec<DrivingMode>> = None;
    if let Some(t) = request.time_s
        && !all.is_empty()
    {
        // Fast enough, and distinct as motions (facing a side the robot already faces
        // is holding its heading there).
        let mut fast: Vec<(Vec<DrivingMode>, Vec<Primitive>)> = Vec::new();
        for modes in &all {
            let mut doc = base.doc.clone();
            doc.modes = Some(modes.clone());
            let trajectory = Trajectory::from_doc(&doc)?;
            if trajectory.duration_s() <= t * (1.0 + 1e-9)
                && !fast
                    .iter()
                    .any(|(_, p)| p.as_slice() == trajectory.primitives())
            {
                fast.push((modes.clone(), trajectory.primitives().to_vec()));
            }
        }
        if fast.len() == 1 {
            only = fast.pop().map(|(modes, _)| modes);
        }
    }
    if only.is_some() {
        // Nothing to compare.
    } else if choosable.len() <= ENUMERATE_UP_TO {
        consider(path_modes.clone(), &mut tried)?;
        for mask in 0..(1usize << choosable.len()) {
            let mut modes = path_modes.clone();
            for (bit, &seg) in choosable.iter().enumerate() {
                if mask & (1 << bit) != 0 {
                    modes[seg] = flip(modes[seg]);
                }
            }
            consider(modes, &mut tried)?;
            progress(0.5 * (mask + 1) as f64 / (1usize << choosable.len()) as f64);
            if cancelled() {
                return Ok(None);
            }
        }
    } else {
        consider(path_modes.clone(), &mut tried)?;
        for uniform in [DrivingMode::Omni, DrivingMode::Differential] {
            let mut modes = path_modes.clone();
            for &seg in &choosable {
                modes[seg] = uniform;
            }
            consider(modes, &mut tried)?;
        }
        let least = |tried: &[HeadingCandidate]| {
            tried
                .iter()
                .min_by(|a, b| a.energy_j.total_cmp(&b.energy_j))
                .map(|c| c.modes.clone())
        };
        if let Some(mut current) = least(&tried) {
            for (k, &seg) in choosable.iter().enumerate() {
                let mut modes = current.clone();
                modes[seg] = flip(modes[seg]);
                consider(modes, &mut tried)?;
                current = least(&tried).unwrap_or(current);
                progress(0.5 * (k + 1) as f64 / choosable.len() as f64);
                if cancelled() {
                    return Ok(None);
                }
            }
        }
    }
    if cancelled() {
        return Ok(None);
    }
    tried.sort_by(|a, b| a.energy_j.total_cmp(&b.energy_j));
    let Some(best) = only
        .clone()
        .or_else(|| tried.first().map(|c| c.modes.clone()))
    else {
        // Every assignment is infeasible at the budget: the path's own says why.
        return optimise_fixed(base, request, progress, cancelled);
    };
    let r = with_modes(request, &base.doc, &best);
    let setup = Setup::new_cached(&r, &cache)?;
    let later = |f: f64| progress(0.5 + 0.5 * f);
    let Some(mut plan) = optimise_fixed(setup, &r, &later, cancelled)? else {
        return Ok(None);
    };
    // The baseline is the path's own trapezoid at the plan's time.
    let base_traj = Trajectory::from_doc(&baseline_doc(&base, plan.time_s))?;
    let mut warnings = plan.warnings.clone();
    let (figures, series) = evaluate_run(&base, &base_traj, &mut warnings)?;
    plan.baseline = Baseline {
        energy_j: figures.bus_j,
        time_s: base_traj.duration_s(),
    };
    plan.saving_pct = (figures.bus_j - plan.energy_j) / figures.bus_j.abs().max(1e-12) * 100.0;
    if let Some(p) = &mut plan.profiles {
        p.baseline = profile_series(&series, &base_traj, &base.robot, base.limits.regeneration);
    }
    warnings.retain(|w| !w.starts_with("the heading along each segment is the path's"));
    if best != path_modes {
        let changed: Vec<String> = (0..segments)
            .filter(|&i| best[i] != path_modes[i])
            .map(|i| format!("{i} ({})", best[i].as_str()))
            .collect();
        warnings.push(format!(
            "the heading differs from the path's on segment(s) {}: `differential` faces the \
             direction of motion, `omni` holds the heading",
            changed.join(", ")
        ));
    }
    plan.warnings = warnings;
    if only.is_some() {
        tried = vec![HeadingCandidate {
            modes: best.clone(),
            energy_j: plan.energy_j,
            time_s: plan.time_s,
        }];
    }
    plan.heading = Some(HeadingReport {
        modes: best,
        path_modes,
        candidates: tried,
    });
    Ok(Some(plan))
}

/// The document segments whose heading a holonomic robot may choose: lines given as a
/// world displacement, and arcs (a `length_m` line is along the heading whatever the mode;
/// rotations and holds have no heading to choose).
fn choosable_segments(setup: &Setup) -> Vec<usize> {
    setup
        .doc
        .segments
        .iter()
        .enumerate()
        .filter(|(_, seg)| match **seg {
            SegmentDoc::Line {
                length_m: None,
                dx_m,
                dy_m,
            } => dx_m.unwrap_or(0.0).hypot(dy_m.unwrap_or(0.0)) > 0.0,
            SegmentDoc::Arc { angle_deg, .. } => angle_deg != 0.0,
            _ => false,
        })
        .map(|(i, _)| i)
        .collect()
}

/// `request` with the path's segments driven in `modes`.
fn with_modes(request: &PlanRequest, doc: &TrajectoryDoc, modes: &[DrivingMode]) -> PlanRequest {
    let mut doc = doc.clone();
    doc.modes = Some(modes.to_vec());
    let mut r = request.clone();
    r.path = serde_json::to_value(&doc).expect("a trajectory document serialises");
    r.heading = Some(HeadingChoice::Path);
    r
}

/// The plan with the path's modes as they are.
fn optimise_fixed(
    setup: Setup,
    request: &PlanRequest,
    progress: &dyn Fn(f64),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<EnergyPlan>, ModelError> {
    optimise_with(setup, request, progress, cancelled, false)
}

/// `lean`: only the plan's energy and time (a heading candidate): no baseline, front,
/// profiles or dynamic check.
fn optimise_with(
    setup: Setup,
    request: &PlanRequest,
    progress: &dyn Fn(f64),
    cancelled: &(dyn Fn() -> bool + Sync),
    lean: bool,
) -> Result<Option<EnergyPlan>, ModelError> {
    let mut warnings = setup.warnings.clone();
    progress(0.05);

    // The fastest feasible plan.
    let mut fastest = Vec::with_capacity(setup.pieces.len());
    let mut binds = Vec::with_capacity(setup.pieces.len());
    for (p, piece) in setup.pieces.iter().enumerate() {
        match piece.fastest() {
            Ok((b, bind)) => {
                fastest.push(b);
                binds.push(bind);
            }
            Err((_, bind)) => {
                return Err(ModelError::invalid(
                    format!("path.segments[{}]", setup.segment_of_piece(p)),
                    format!(
                        "cannot be driven at any speed within the {}",
                        limit_name(&setup, bind, piece.rotation)
                    ),
                ));
            }
        }
    }
    let fastest_s = total_time(&setup.pieces, &fastest, setup.hold_s);
    if let Some(t) = request.time_s
        && t < fastest_s * (1.0 - 1e-9)
    {
        return Err(ModelError::invalid(
            "time_s",
            format!(
                "{t} s is below the fastest feasible {fastest_s:.2} s: {}",
                binding(&setup, &fastest, &binds)
            ),
        ));
    }

    // T*: no price on time.
    let mut profiles = Profiles {
        pieces: &setup.pieces,
        hold_s: setup.hold_s,
        b: setup
            .pieces
            .iter()
            .zip(&fastest)
            .map(|(p, f)| p.start(f))
            .collect(),
        solved: false,
        evaluations: 0,
        cancelled,
    };
    let t_star = profiles.at(0.0);
    if cancelled() {
        return Ok(None);
    }
    let star = profiles.b.clone();
    let e_star: f64 = setup
        .pieces
        .iter()
        .zip(&star)
        .map(|(p, b)| p.energy_time(b).0)
        .sum();
    if t_star > 50.0 * fastest_s {
        warnings.push(format!(
            "the energy-optimal time is {t_star:.0} s, over 50 times the fastest: nothing on \
             this path costs energy per second (no friction, no no-load current)"
        ));
    }
    progress(0.2);
    let mut search = Search {
        lambda_s: 1e-3 * (e_star / t_star).abs().max(1e-12),
        last: (0.0, t_star),
    };
    search.last.0 = search.lambda_s.ln();

    let at_time = |target: f64, profiles: &mut Profiles, search: &mut Search| -> Vec<Vec<f64>> {
        if target >= t_star {
            star.clone()
        } else if target <= fastest_s * (1.0 + 1e-9) {
            fastest.clone()
        } else {
            search.find(profiles, &fastest, target);
            profiles.b.clone()
        }
    };

    // The plan.
    let budget = request.time_s;
    if let Some(t) = budget
        && t > t_star * (1.0 + 1e-6)
    {
        warnings.push(format!(
            "the budget of {t} s is longer than the energy-optimal {t_star:.2} s: the plan \
             arrives at T* (driving slower would cost more; resting costs nothing)"
        ));
    }
    let plan_target = budget.unwrap_or(t_star).min(t_star);
    check_samples(plan_target.max(t_star), setup.sample_hz)?;
    let plan_b = at_time(plan_target, &mut profiles, &mut search);
    if cancelled() {
        return Ok(None);
    }
    let plan_doc = commanded(&setup, &plan_b);
    let plan_traj = Trajectory::from_doc(&plan_doc)?;
    let time_s = plan_traj.duration_s();
    let (plan, plan_series) = evaluate_run(&setup, &plan_traj, &mut warnings)?;
    if lean {
        return Ok(Some(EnergyPlan {
            energy_j: plan.bus_j,
            time_s,
            papers_estimate_j: plan.papers_j,
            t_star_s: t_star,
            fastest_s,
            trajectory: serde_json::Value::Null,
            baseline: Baseline {
                energy_j: f64::NAN,
                time_s,
            },
            saving_pct: f64::NAN,
            front: Vec::new(),
            dynamic_check: None,
            heading: None,
            profiles: None,
            warnings,
        }));
    }
    let base_traj = Trajectory::from_doc(&baseline_doc(&setup, time_s))?;
    let (base, base_series) = evaluate_run(&setup, &base_traj, &mut warnings)?;
    let regen = setup.limits.regeneration;
    let profiles_view = PlanProfiles {
        motors: (0..plan_series.motor_count())
            .map(|k| {
                setup
                    .robot
                    .motors
                    .get(k)
                    .map_or_else(|| format!("M{}", k + 1), |m| m.name.clone())
            })
            .collect(),
        plan: profile_series(&plan_series, &plan_traj, &setup.robot, regen),
        baseline: profile_series(&base_series, &base_traj, &setup.robot, regen),
    };
    progress(0.4);

    // The front, from T* down to the fastest time (λ rising, each solve warm).
    let points = request.front_points.unwrap_or(DEFAULT_FRONT_POINTS);
    let mut front = Vec::with_capacity(points);
    search.last = (search.lambda_s.ln(), t_star);
    for i in 0..points {
        let target = if points == 1 {
            t_star
        } else {
            t_star - (t_star - fastest_s) * i as f64 / (points - 1) as f64
        };
        let b = at_time(target, &mut profiles, &mut search);
        if cancelled() {
            return Ok(None);
        }
        let traj = Trajectory::from_doc(&commanded(&setup, &b))?;
        let f = evaluate(&setup, &traj, &mut warnings)?;
        front.push(FrontPoint {
            time_s: traj.duration_s(),
            energy_j: f.bus_j,
        });
        progress(0.4 + 0.4 * (i + 1) as f64 / points as f64);
    }
    front.reverse();

    let trajectory = serde_json::to_value(&plan_doc).expect("a trajectory document serialises");
    let dynamic_check = if request.dynamic_check.unwrap_or(true) {
        let mut robot = setup.robot_doc.clone();
        if let Some(motor) = robot.get_mut("motor").and_then(|m| m.as_object_mut()) {
            motor.insert(
                "regeneration".into(),
                serde_json::Value::Bool(setup.limits.regeneration),
            );
        }
        let prepared = prepare(&SimRequest {
            robot,
            trajectory: trajectory.clone(),
            model: Some(ModelKind::Dynamic),
            friction: Some(setup.friction),
            supply_v: None,
            sample_hz: Some(setup.sample_hz),
            mode: None,
            dynamic: None,
        })?;
        // The dynamic model stops at its watch: a helper thread carries the caller's
        // cancel over to it while it integrates.
        let watch = Watch::default();
        let finished = AtomicBool::new(false);
        let run = std::thread::scope(|scope| {
            scope.spawn(|| {
                while !finished.load(Ordering::Relaxed) {
                    if cancelled() {
                        watch.cancel();
                        return;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
            });
            let run = run_watched(prepared, &watch);
            finished.store(true, Ordering::Relaxed);
            run
        })?;
        let Some(run) = run else {
            return Ok(None);
        };
        run.summary.supply.map(|s| DynamicCheck {
            energy_j: s.bus_energy_j,
            deviation_pct: (s.bus_energy_j - plan.bus_j) / plan.bus_j.abs().max(1e-12) * 100.0,
        })
    } else {
        None
    };
    if cancelled() {
        return Ok(None);
    }
    progress(1.0);
    Ok(Some(EnergyPlan {
        energy_j: plan.bus_j,
        time_s,
        papers_estimate_j: plan.papers_j,
        t_star_s: t_star,
        fastest_s,
        trajectory,
        baseline: Baseline {
            energy_j: base.bus_j,
            time_s: base_traj.duration_s(),
        },
        saving_pct: (base.bus_j - plan.bus_j) / base.bus_j.abs().max(1e-12) * 100.0,
        front,
        dynamic_check,
        heading: None,
        profiles: Some(profiles_view),
        warnings,
    }))
}

fn check_samples(time_s: f64, sample_hz: f64) -> Result<(), ModelError> {
    let samples = time_s * sample_hz;
    let cap = (MAX_SAMPLES as f64).min(crate::model::limits::MAX_COMMANDED_SAMPLES as f64 - 1e4);
    if samples > cap {
        return Err(ModelError::invalid(
            "sample_hz",
            format!(
                "{time_s:.1} s at {sample_hz} Hz is {samples:.0} samples, more than the {cap:.0} \
                 a plan may hold; lower sample_hz"
            ),
        ));
    }
    Ok(())
}
