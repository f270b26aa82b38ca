//! Trajectories and driving modes (MODEL.md section 6): segments with trapezoidal or
//! triangular speed profiles under v, a, ω, α limits, or a commanded (t, vx, vy, ω) time
//! series, sampled at a chosen rate into world pose, body twist and body acceleration.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::error::{Checker, ModelError, from_json_value};

/// How a robot drives a path (MODEL.md 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum DrivingMode {
    /// Holonomic: translate along each side with the heading held.
    #[default]
    Omni,
    /// Rotate in place to face the next side, then drive forward.
    Differential,
}

impl DrivingMode {
    pub fn as_str(self) -> &'static str {
        match self {
            DrivingMode::Omni => "omni",
            DrivingMode::Differential => "differential",
        }
    }
}

/// Motion limits of the profiles. Defaults: the square benchmark of papers B and C.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    #[serde(default = "default_v_max")]
    pub v_max_m_s: f64,
    #[serde(default = "default_a_max")]
    pub a_max_m_s2: f64,
    #[serde(default = "default_omega_max")]
    pub omega_max_rad_s: f64,
    #[serde(default = "default_alpha_max")]
    pub alpha_max_rad_s2: f64,
}

fn default_v_max() -> f64 {
    0.5
}
fn default_a_max() -> f64 {
    1.0
}
fn default_omega_max() -> f64 {
    1.0
}
fn default_alpha_max() -> f64 {
    2.0
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            v_max_m_s: default_v_max(),
            a_max_m_s2: default_a_max(),
            omega_max_rad_s: default_omega_max(),
            alpha_max_rad_s2: default_alpha_max(),
        }
    }
}

/// A world pose.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PoseDoc {
    #[serde(default)]
    pub x_m: f64,
    #[serde(default)]
    pub y_m: f64,
    #[serde(default)]
    pub theta_deg: f64,
}

/// One piece of a path. Each starts and ends at rest.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SegmentDoc {
    /// A straight line: `length_m` forward along the current heading, or the world-frame
    /// displacement (`dx_m`, `dy_m`) from the current position.
    Line {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        length_m: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        dx_m: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        dy_m: Option<f64>,
    },
    /// Rotation in place; positive is counter-clockwise.
    Rotate { angle_deg: f64 },
    /// A circular arc starting tangent to the current heading, turning left for a positive
    /// angle. In `differential` mode the heading follows the tangent; in `omni` mode it is held.
    Arc { radius_m: f64, angle_deg: f64 },
    /// Standing still.
    Hold { duration_s: f64 },
}

/// One commanded body twist.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CommandDoc {
    pub t_s: f64,
    #[serde(default)]
    pub vx_m_s: f64,
    #[serde(default)]
    pub vy_m_s: f64,
    #[serde(default)]
    pub omega_rad_s: f64,
}

/// The trajectory as a user writes it: `segments` or `commanded`, not both.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryDoc {
    #[serde(default)]
    pub mode: DrivingMode,
    #[serde(default)]
    pub limits: Limits,
    #[serde(default)]
    pub start: PoseDoc,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentDoc>,
    /// A commanded body-twist time series, linearly interpolated between samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commanded: Option<Vec<CommandDoc>>,
    /// In `differential` mode, when turns were inserted to face `dx/dy` lines, turn back to
    /// the start heading at the end (so the square turns four times, MODEL.md 6).
    #[serde(default = "yes")]
    pub restore_heading: bool,
    /// A driving mode per segment (a mixed-mode trajectory, e.g. from the mode planner);
    /// `mode` applies where this is absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<Vec<DrivingMode>>,
}

fn yes() -> bool {
    true
}

/// Arc length, heading speed and acceleration of a segment's profile over time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    pub distance: f64,
    pub peak_speed: f64,
    pub accel: f64,
    /// Duration of the acceleration (= deceleration) phase, s.
    pub accel_time_s: f64,
    /// Duration of the cruise phase, s (0 for a triangular profile).
    pub cruise_time_s: f64,
}

impl Profile {
    /// The time-optimal trapezoid (or triangle when the distance is too short to reach
    /// `v_max`) covering `distance` from rest to rest.
    pub fn new(distance: f64, v_max: f64, a_max: f64) -> Profile {
        let distance = distance.abs();
        if distance * a_max >= v_max * v_max {
            Profile {
                distance,
                peak_speed: v_max,
                accel: a_max,
                accel_time_s: v_max / a_max,
                cruise_time_s: (distance - v_max * v_max / a_max) / v_max,
            }
        } else {
            let peak = (distance * a_max).sqrt();
            Profile {
                distance,
                peak_speed: peak,
                accel: a_max,
                accel_time_s: peak / a_max,
                cruise_time_s: 0.0,
            }
        }
    }

    pub fn duration_s(&self) -> f64 {
        2.0 * self.accel_time_s + self.cruise_time_s
    }

    /// (s, ṡ, s̈) at local time τ.
    #[inline]
    pub fn at(&self, tau: f64) -> (f64, f64, f64) {
        let (ta, tc, a) = (self.accel_time_s, self.cruise_time_s, self.accel);
        if tau < ta {
            (0.5 * a * tau * tau, a * tau, a)
        } else if tau < ta + tc {
            (
                0.5 * a * ta * ta + self.peak_speed * (tau - ta),
                self.peak_speed,
                0.0,
            )
        } else if tau < self.duration_s() {
            let rest = self.duration_s() - tau;
            (self.distance - 0.5 * a * rest * rest, a * rest, -a)
        } else {
            // MODEL.md 4: the deceleration ends at the segment's last instant, where the
            // robot is at rest; reporting −a there put a false current spike at every
            // run's end.
            (self.distance, 0.0, 0.0)
        }
    }
}

/// The path of one primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geometry {
    /// Translation along the world unit vector `dir` with the heading held.
    Translate {
        start: [f64; 2],
        dir: [f64; 2],
        heading: f64,
        /// `dir` in the body frame, Rᵀ(θ) dir (computed once).
        body_dir: [f64; 2],
    },
    /// Rotation in place by `sign` × s.
    Rotate {
        pos: [f64; 2],
        heading: f64,
        sign: f64,
    },
    /// Arc about `center`; the angle about the centre is `phi0 + sign s / radius`.
    Arc {
        center: [f64; 2],
        radius: f64,
        phi0: f64,
        sign: f64,
        heading: f64,
        follow_tangent: bool,
    },
    /// Standing still.
    Hold { pos: [f64; 2], heading: f64 },
}

impl Geometry {
    /// Pose, body twist, twist rate and body acceleration at arc length (or angle) `s`
    /// with speed `sd` and acceleration `sdd` along it (MODEL.md 6): how any speed profile
    /// along the geometry (the section-6 trapezoid, or another one) moves the robot.
    pub fn state(&self, s: f64, sd: f64, sdd: f64) -> ([f64; 3], [f64; 3], [f64; 3], [f64; 2]) {
        match *self {
            Geometry::Translate {
                start,
                dir,
                heading,
                body_dir: body,
            } => (
                [start[0] + dir[0] * s, start[1] + dir[1] * s, heading],
                [body[0] * sd, body[1] * sd, 0.0],
                [body[0] * sdd, body[1] * sdd, 0.0],
                [body[0] * sdd, body[1] * sdd],
            ),
            Geometry::Rotate { pos, heading, sign } => (
                [pos[0], pos[1], heading + sign * s],
                [0.0, 0.0, sign * sd],
                [0.0, 0.0, sign * sdd],
                [0.0, 0.0],
            ),
            Geometry::Arc {
                center,
                radius,
                phi0,
                sign,
                heading,
                follow_tangent,
            } => {
                let phi = phi0 + sign * s / radius;
                let (sp, cp) = phi.sin_cos();
                let tangent = [-sign * sp, sign * cp];
                let vel_w = [sd * tangent[0], sd * tangent[1]];
                let acc_w = [
                    sdd * tangent[0] - sd * sd / radius * cp,
                    sdd * tangent[1] - sd * sd / radius * sp,
                ];
                let (theta, omega, omega_dot) = if follow_tangent {
                    (
                        heading + sign * s / radius,
                        sign * sd / radius,
                        sign * sdd / radius,
                    )
                } else {
                    (heading, 0.0, 0.0)
                };
                let (st, ct) = theta.sin_cos();
                let to_body = |v: [f64; 2]| [ct * v[0] + st * v[1], -st * v[0] + ct * v[1]];
                let vb = to_body(vel_w);
                let ab = to_body(acc_w);
                let twist = [vb[0], vb[1], omega];
                // v̇_b = a_b − ω × v_b
                let rate = [ab[0] + omega * vb[1], ab[1] - omega * vb[0], omega_dot];
                (
                    [center[0] + radius * cp, center[1] + radius * sp, theta],
                    twist,
                    rate,
                    ab,
                )
            }
            Geometry::Hold { pos, heading } => {
                ([pos[0], pos[1], heading], [0.0; 3], [0.0; 3], [0.0; 2])
            }
        }
    }
}

/// A profiled piece of motion, `t0_s` to `t0_s + profile.duration_s()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    pub t0_s: f64,
    pub duration_s: f64,
    pub profile: Profile,
    pub geometry: Geometry,
    /// Index into the document's `segments` (inserted turns carry their line's index).
    pub segment: usize,
}

/// The kinematic state at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionState {
    pub t_s: f64,
    /// World pose (x, y, θ).
    pub pose: [f64; 3],
    /// Body twist q̇ = (vx, vy, ω).
    pub twist: [f64; 3],
    /// Time derivative of the body twist components, (v̇x, v̇y, ω̇): what φ̈ = H q̈ needs.
    pub twist_rate: [f64; 3],
    /// Body-frame acceleration of the centre, Rᵀ(θ) a_world (MODEL.md 4 step 1).
    pub accel_body: [f64; 2],
    /// The document segment (or commanded sample) this instant belongs to.
    pub segment: usize,
}

/// Sampled motion, one vector per quantity (see `MotionState` for the meanings).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MotionColumns {
    pub t_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub theta_rad: Vec<f64>,
    /// Body twist (vx, vy, ω).
    pub twist: [Vec<f64>; 3],
    /// Its time derivative (v̇x, v̇y, ω̇).
    pub twist_rate: [Vec<f64>; 3],
    /// Body-frame acceleration (a_x, a_y).
    pub accel_body: [Vec<f64>; 2],
}

impl MotionColumns {
    fn zeroed(n: usize) -> MotionColumns {
        let col = || vec![0.0; n];
        MotionColumns {
            t_s: col(),
            x_m: col(),
            y_m: col(),
            theta_rad: col(),
            twist: [col(), col(), col()],
            twist_rate: [col(), col(), col()],
            accel_body: [col(), col()],
        }
    }

    #[inline]
    fn set(&mut self, k: usize, s: &MotionState) {
        self.t_s[k] = s.t_s;
        self.x_m[k] = s.pose[0];
        self.y_m[k] = s.pose[1];
        self.theta_rad[k] = s.pose[2];
        for c in 0..3 {
            self.twist[c][k] = s.twist[c];
            self.twist_rate[c][k] = s.twist_rate[c];
        }
        self.accel_body[0][k] = s.accel_body[0];
        self.accel_body[1][k] = s.accel_body[1];
    }

    /// Appends one sample (a chunked run refills its buffers this way).
    #[inline]
    pub fn push(&mut self, s: &MotionState) {
        self.t_s.push(s.t_s);
        self.x_m.push(s.pose[0]);
        self.y_m.push(s.pose[1]);
        self.theta_rad.push(s.pose[2]);
        for c in 0..3 {
            self.twist[c].push(s.twist[c]);
            self.twist_rate[c].push(s.twist_rate[c]);
        }
        self.accel_body[0].push(s.accel_body[0]);
        self.accel_body[1].push(s.accel_body[1]);
    }

    /// Empties every column, keeping the buffers.
    pub fn clear(&mut self) {
        for c in [
            &mut self.t_s,
            &mut self.x_m,
            &mut self.y_m,
            &mut self.theta_rad,
        ]
        .into_iter()
        .chain(&mut self.twist)
        .chain(&mut self.twist_rate)
        .chain(&mut self.accel_body)
        {
            c.clear();
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The body twist at sample k.
    #[inline]
    pub fn twist_at(&self, k: usize) -> [f64; 3] {
        [self.twist[0][k], self.twist[1][k], self.twist[2][k]]
    }
}

impl MotionColumns {
    /// Samples `range` of the columns, borrowed.
    pub fn view<'a>(&'a self, range: std::ops::Range<usize>) -> MotionView<'a> {
        fn cut<'a>(c: &'a [f64], range: &std::ops::Range<usize>) -> &'a [f64] {
            &c[range.clone()]
        }
        let cut = |c: &'a Vec<f64>| cut(c, &range);
        MotionView {
            t_s: cut(&self.t_s),
            x_m: cut(&self.x_m),
            y_m: cut(&self.y_m),
            theta_rad: cut(&self.theta_rad),
            twist: self.twist.each_ref().map(cut),
            twist_rate: self.twist_rate.each_ref().map(cut),
            accel_body: self.accel_body.each_ref().map(cut),
        }
    }
}

/// The length of the path through the points (x, y), m: Σ of the segments' lengths in
/// order, from `.sum()`'s start (the run summary's `distance_m`).
pub fn path_length_m(x_m: &[f64], y_m: &[f64]) -> f64 {
    x_m.windows(2)
        .zip(y_m.windows(2))
        .map(|(x, y)| (x[1] - x[0]).hypot(y[1] - y[0]))
        .sum()
}

/// A run of consecutive samples of [`MotionColumns`] (what the quasi-static model
/// computes one chunk from): every slice has the same length.
#[derive(Debug, Clone, Copy)]
pub struct MotionView<'a> {
    pub t_s: &'a [f64],
    pub x_m: &'a [f64],
    pub y_m: &'a [f64],
    pub theta_rad: &'a [f64],
    pub twist: [&'a [f64]; 3],
    pub twist_rate: [&'a [f64]; 3],
    pub accel_body: [&'a [f64]; 2],
}

impl MotionView<'_> {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The body twist at sample k.
    #[inline]
    pub fn twist_at(&self, k: usize) -> [f64; 3] {
        [self.twist[0][k], self.twist[1][k], self.twist[2][k]]
    }
}

/// A validated trajectory, ready to sample.
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub mode: DrivingMode,
    pub start: [f64; 3],
    kind: Kind,
}

#[derive(Debug, Clone)]
enum Kind {
    Profiled(Vec<Primitive>),
    /// Commanded samples (t, vx, vy, ω), strictly increasing t.
    Commanded(Vec<[f64; 4]>),
}

impl Trajectory {
    /// Whether `other` is this trajectory to the last bit of every number (so sampling
    /// both at one rate gives the same bits: `==` on f64 would take 0.0 for −0.0). What
    /// lets a sweep whose runs share a trajectory sample it once.
    pub fn same_bits(&self, other: &Trajectory) -> bool {
        let start = |t: &Trajectory| t.start.map(f64::to_bits);
        if self.mode != other.mode || start(self) != start(other) {
            return false;
        }
        match (&self.kind, &other.kind) {
            (Kind::Profiled(a), Kind::Profiled(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.words() == q.words())
            }
            (Kind::Commanded(a), Kind::Commanded(b)) => {
                a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(p, q)| p.map(f64::to_bits) == q.map(f64::to_bits))
            }
            _ => false,
        }
    }
}

impl Primitive {
    /// Every number of the primitive as bits, and its geometry's kind (for
    /// [`Trajectory::same_bits`]).
    fn words(&self) -> [u64; 16] {
        let mut w = [0u64; 16];
        let p = &self.profile;
        let head = [
            self.t0_s,
            self.duration_s,
            p.distance,
            p.peak_speed,
            p.accel,
            p.accel_time_s,
            p.cruise_time_s,
        ];
        for (slot, x) in w.iter_mut().zip(head) {
            *slot = x.to_bits();
        }
        w[7] = self.segment as u64;
        let (kind, numbers): (u64, [f64; 7]) = match self.geometry {
            Geometry::Translate {
                start,
                dir,
                heading,
                body_dir,
            } => (
                0,
                [
                    start[0],
                    start[1],
                    dir[0],
                    dir[1],
                    heading,
                    body_dir[0],
                    body_dir[1],
                ],
            ),
            Geometry::Rotate { pos, heading, sign } => {
                (1, [pos[0], pos[1], heading, sign, 0.0, 0.0, 0.0])
            }
            Geometry::Arc {
                center,
                radius,
                phi0,
                sign,
                heading,
                follow_tangent,
            } => (
                2 + u64::from(follow_tangent),
                [center[0], center[1], radius, phi0, sign, heading, 0.0],
            ),
            Geometry::Hold { pos, heading } => (4, [pos[0], pos[1], heading, 0.0, 0.0, 0.0, 0.0]),
        };
        w[8] = kind;
        for (slot, x) in w[9..16].iter_mut().zip(numbers) {
            *slot = x.to_bits();
        }
        w
    }
}

impl Trajectory {
    pub fn from_json(value: &serde_json::Value) -> Result<Trajectory, ModelError> {
        // Sizes and ranges before serde builds anything (issue 16).
        let mut limits = Checker::default();
        if !super::limits::check_trajectory(value, &mut limits) {
            return Err(limits.into_error());
        }
        let doc: TrajectoryDoc = from_json_value(value)?;
        Trajectory::from_doc(&doc)
    }

    pub fn from_doc(doc: &TrajectoryDoc) -> Result<Trajectory, ModelError> {
        let mut check = Checker::default();
        let l = &doc.limits;
        check.positive("limits.v_max_m_s", l.v_max_m_s);
        check.positive("limits.a_max_m_s2", l.a_max_m_s2);
        check.positive("limits.omega_max_rad_s", l.omega_max_rad_s);
        check.positive("limits.alpha_max_rad_s2", l.alpha_max_rad_s2);
        check.finite("start.x_m", doc.start.x_m);
        check.finite("start.y_m", doc.start.y_m);
        check.finite("start.theta_deg", doc.start.theta_deg);
        let start = [
            doc.start.x_m,
            doc.start.y_m,
            doc.start.theta_deg.to_radians(),
        ];
        match (&doc.commanded, doc.segments.is_empty()) {
            (Some(_), false) => {
                check.fail(
                    "commanded",
                    "give either `segments` or `commanded`, not both",
                );
                Err(check.into_error())
            }
            (None, true) => {
                check.fail(
                    "segments",
                    "the trajectory has no segments and no commanded series",
                );
                Err(check.into_error())
            }
            (Some(commands), true) => {
                if commands.len() > super::limits::MAX_COMMANDED_SAMPLES {
                    check.fail(
                        "commanded",
                        format!(
                            "has {} samples; at most {} are accepted",
                            commands.len(),
                            super::limits::MAX_COMMANDED_SAMPLES
                        ),
                    );
                    return Err(check.into_error());
                }
                let samples = check_commands(commands, &mut check);
                check.finish()?;
                let span = samples[samples.len() - 1][0] - samples[0][0];
                if span > super::limits::MAX_DURATION_S {
                    return Err(ModelError::invalid(
                        "commanded",
                        format!(
                            "lasts {span:e} s; at most {:e} s are accepted",
                            super::limits::MAX_DURATION_S
                        ),
                    ));
                }
                Ok(Trajectory {
                    mode: doc.mode,
                    start,
                    kind: Kind::Commanded(samples),
                })
            }
            (None, false) => {
                if doc.segments.len() > super::limits::MAX_SEGMENTS {
                    check.fail(
                        "segments",
                        format!(
                            "has {} segments; at most {} are accepted",
                            doc.segments.len(),
                            super::limits::MAX_SEGMENTS
                        ),
                    );
                    return Err(check.into_error());
                }
                for (i, seg) in doc.segments.iter().enumerate() {
                    check_segment(i, seg, &mut check);
                }
                if let Some(modes) = &doc.modes
                    && modes.len() != doc.segments.len()
                {
                    check.fail(
                        "modes",
                        format!(
                            "gives {} modes for {} segments; give one per segment",
                            modes.len(),
                            doc.segments.len()
                        ),
                    );
                }
                check.finish()?;
                let primitives = plan(doc, start);
                if primitives.iter().all(|p| p.duration_s <= 0.0) {
                    return Err(ModelError::invalid(
                        "segments",
                        "the trajectory does not move and lasts no time",
                    ));
                }
                let trajectory = Trajectory {
                    mode: doc.mode,
                    start,
                    kind: Kind::Profiled(primitives),
                };
                // Each segment is within its own limits, but their sum may not be.
                let duration = trajectory.duration_s();
                if duration.is_nan() || duration > super::limits::MAX_DURATION_S {
                    return Err(ModelError::invalid(
                        "segments",
                        format!(
                            "the trajectory lasts {duration:e} s; at most {:e} s are accepted",
                            super::limits::MAX_DURATION_S
                        ),
                    ));
                }
                Ok(trajectory)
            }
        }
    }

    pub fn duration_s(&self) -> f64 {
        match &self.kind {
            Kind::Profiled(p) => p.last().map(|p| p.t0_s + p.duration_s).unwrap_or(0.0),
            Kind::Commanded(c) => c[c.len() - 1][0] - c[0][0],
        }
    }

    /// The planned primitives (empty for a commanded series).
    pub fn primitives(&self) -> &[Primitive] {
        match &self.kind {
            Kind::Profiled(p) => p,
            Kind::Commanded(_) => &[],
        }
    }

    /// The pose where document segment `segment` begins (before any turn inserted for it),
    /// or None for a commanded series or a segment that does not move.
    pub fn segment_start_pose(&self, segment: usize) -> Option<[f64; 3]> {
        let p = self.primitives().iter().find(|p| p.segment == segment)?;
        Some(eval_primitive(p, p.t0_s).pose)
    }

    /// JSON path of the piece a sample belongs to, for error messages.
    pub fn segment_path(&self, segment: usize) -> String {
        match &self.kind {
            Kind::Profiled(_) => format!("segments[{segment}]"),
            Kind::Commanded(_) => format!("commanded[{segment}]"),
        }
    }

    /// Number of samples at `sample_hz`: t_k = k / hz for k < N, and t_N = T.
    pub fn sample_count(&self, sample_hz: f64) -> usize {
        // `as` saturates a huge (or NaN) product; the callers compare with their caps.
        let steps = (self.duration_s() * sample_hz - 1e-9).ceil().max(1.0) as usize;
        steps.saturating_add(1)
    }

    /// Samples the trajectory at `sample_hz`, calling `visit` once per instant in order.
    pub fn sample(&self, sample_hz: f64, mut visit: impl FnMut(&MotionState)) {
        let total = self.duration_s();
        let count = self.sample_count(sample_hz);
        let time = |k: usize| {
            if k + 1 == count {
                total
            } else {
                k as f64 / sample_hz
            }
        };
        match &self.kind {
            Kind::Profiled(prims) => {
                let mut cursor = 0;
                for k in 0..count {
                    let t = time(k);
                    while cursor + 1 < prims.len() && t >= prims[cursor + 1].t0_s {
                        cursor += 1;
                    }
                    visit(&eval_primitive(&prims[cursor], t));
                }
            }
            Kind::Commanded(cmds) => {
                let t0 = cmds[0][0];
                let mut pose = self.start;
                let mut cursor = 0;
                let mut last_t = 0.0;
                let mut last_twist = [cmds[0][1], cmds[0][2], cmds[0][3]];
                for k in 0..count {
                    let t = time(k);
                    let abs_t = t0 + t;
                    while cursor + 2 < cmds.len() && abs_t >= cmds[cursor + 1][0] {
                        cursor += 1;
                    }
                    let (a, b) = (cmds[cursor], cmds[cursor + 1]);
                    let span = b[0] - a[0];
                    let w = ((abs_t - a[0]) / span).clamp(0.0, 1.0);
                    let twist = [
                        a[1] + w * (b[1] - a[1]),
                        a[2] + w * (b[2] - a[2]),
                        a[3] + w * (b[3] - a[3]),
                    ];
                    let rate = [
                        (b[1] - a[1]) / span,
                        (b[2] - a[2]) / span,
                        (b[3] - a[3]) / span,
                    ];
                    if k > 0 {
                        // Midpoint rule on the interpolated twist.
                        let dt = t - last_t;
                        let mid = [
                            0.5 * (twist[0] + last_twist[0]),
                            0.5 * (twist[1] + last_twist[1]),
                            0.5 * (twist[2] + last_twist[2]),
                        ];
                        let theta_mid = pose[2] + 0.5 * mid[2] * dt;
                        let (s, c) = theta_mid.sin_cos();
                        pose[0] += (c * mid[0] - s * mid[1]) * dt;
                        pose[1] += (s * mid[0] + c * mid[1]) * dt;
                        pose[2] += mid[2] * dt;
                    }
                    last_t = t;
                    last_twist = twist;
                    visit(&MotionState {
                        t_s: t,
                        pose,
                        twist,
                        twist_rate: rate,
                        accel_body: accel_from_rate(twist, rate),
                        segment: cursor,
                    });
                }
            }
        }
    }

    /// All samples as columns, the layout the models compute on.
    pub fn sample_columns(&self, sample_hz: f64) -> MotionColumns {
        let count = self.sample_count(sample_hz);
        let mut c = MotionColumns::zeroed(count);
        match &self.kind {
            // The hot path of the benchmark: write in place, no per-sample push.
            Kind::Profiled(prims) => {
                let total = self.duration_s();
                let mut cursor = 0;
                let MotionColumns {
                    t_s,
                    x_m,
                    y_m,
                    theta_rad,
                    twist,
                    twist_rate,
                    accel_body,
                } = &mut c;
                let [vx, vy, om] = twist;
                let [dvx, dvy, dom] = twist_rate;
                let [ax, ay] = accel_body;
                let rows = t_s
                    .iter_mut()
                    .zip(x_m.iter_mut().zip(y_m.iter_mut().zip(theta_rad.iter_mut())))
                    .zip(vx.iter_mut().zip(vy.iter_mut().zip(om.iter_mut())))
                    .zip(dvx.iter_mut().zip(dvy.iter_mut().zip(dom.iter_mut())))
                    .zip(ax.iter_mut().zip(ay.iter_mut()));
                for (k, ((((t, (x, (y, th))), (v0, (v1, v2))), (d0, (d1, d2))), (a0, a1))) in
                    rows.enumerate()
                {
                    let time = if k + 1 == count {
                        total
                    } else {
                        k as f64 / sample_hz
                    };
                    while cursor + 1 < prims.len() && time >= prims[cursor + 1].t0_s {
                        cursor += 1;
                    }
                    let s = eval_primitive(&prims[cursor], time);
                    *t = s.t_s;
                    (*x, *y, *th) = (s.pose[0], s.pose[1], s.pose[2]);
                    (*v0, *v1, *v2) = (s.twist[0], s.twist[1], s.twist[2]);
                    (*d0, *d1, *d2) = (s.twist_rate[0], s.twist_rate[1], s.twist_rate[2]);
                    (*a0, *a1) = (s.accel_body[0], s.accel_body[1]);
                }
            }
            Kind::Commanded(_) => {
                let mut k = 0;
                self.sample(sample_hz, |s| {
                    c.set(k, s);
                    k += 1;
                });
            }
        }
        c
    }

    /// All samples in a vector (tests and plots; the simulation streams instead).
    pub fn samples(&self, sample_hz: f64) -> Vec<MotionState> {
        let mut out = Vec::with_capacity(self.sample_count(sample_hz));
        self.sample(sample_hz, |s| out.push(*s));
        out
    }

    /// The reference body twist (vx, vy, ω) at any time t_s in [0, T], for integrators
    /// whose stages fall between samples (the dynamic model, MODEL.md 5). Commanded
    /// series are interpolated linearly, as `sample` does.
    pub fn twist_at(&self, t_s: f64) -> [f64; 3] {
        match &self.kind {
            Kind::Profiled(prims) => {
                // The last primitive starting at or before t (binary search: stages are
                // not monotonic across calls from different runs, so keep no cursor).
                let k = prims.partition_point(|p| p.t0_s <= t_s).saturating_sub(1);
                eval_primitive(&prims[k], t_s).twist
            }
            Kind::Commanded(cmds) => {
                let abs_t = cmds[0][0] + t_s;
                let k = cmds
                    .partition_point(|c| c[0] <= abs_t)
                    .clamp(1, cmds.len() - 1);
                let (a, b) = (cmds[k - 1], cmds[k]);
                let w = ((abs_t - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
                [
                    a[1] + w * (b[1] - a[1]),
                    a[2] + w * (b[2] - a[2]),
                    a[3] + w * (b[3] - a[3]),
                ]
            }
        }
    }

    /// The same path with every piece's speed applied at once (MODEL.md 5's step
    /// reference): each primitive runs at its profile's peak speed for distance / peak,
    /// from the same start time, then rests for the rest of its slot. The path, the start
    /// times and the end pose are the profiled ones; only the speed profile changes. A
    /// commanded series already is a list of commanded speeds and is returned unchanged.
    pub fn step_reference(&self) -> Trajectory {
        let kind = match &self.kind {
            Kind::Profiled(prims) => Kind::Profiled(
                prims
                    .iter()
                    .map(|p| {
                        let mut q = *p;
                        if p.profile.peak_speed > 0.0 && p.profile.distance > 0.0 {
                            q.profile = Profile {
                                distance: p.profile.distance,
                                peak_speed: p.profile.peak_speed,
                                accel: 0.0,
                                accel_time_s: 0.0,
                                cruise_time_s: p.profile.distance / p.profile.peak_speed,
                            };
                        }
                        q
                    })
                    .collect(),
            ),
            Kind::Commanded(c) => Kind::Commanded(c.clone()),
        };
        Trajectory {
            mode: self.mode,
            start: self.start,
            kind,
        }
    }

    /// Representative body twists of each piece (unit speed), to check that a robot can
    /// drive them before simulating: (segment, twist direction).
    pub fn twist_directions(&self) -> Vec<(usize, [f64; 3])> {
        match &self.kind {
            Kind::Profiled(prims) => prims
                .iter()
                .filter(|p| p.duration_s > 0.0)
                .flat_map(|p| {
                    let mid = p.t0_s + 0.5 * p.duration_s;
                    let probes = [
                        p.t0_s + 0.25 * p.duration_s,
                        mid,
                        p.t0_s + 0.75 * p.duration_s,
                    ];
                    probes.map(|t| (p.segment, eval_primitive(p, t).twist))
                })
                .collect(),
            Kind::Commanded(cmds) => cmds
                .iter()
                .enumerate()
                .map(|(i, c)| (i, [c[1], c[2], c[3]]))
                .collect(),
        }
    }
}

/// a_b = v̇_b + ω × v_b in the plane: (v̇x − ω vy, v̇y + ω vx).
#[inline]
fn accel_from_rate(twist: [f64; 3], rate: [f64; 3]) -> [f64; 2] {
    [rate[0] - twist[2] * twist[1], rate[1] + twist[2] * twist[0]]
}

fn check_commands(commands: &[CommandDoc], check: &mut Checker) -> Vec<[f64; 4]> {
    if commands.len() < 2 {
        check.fail(
            "commanded",
            format!("needs at least 2 samples, got {}", commands.len()),
        );
    }
    let mut out = Vec::with_capacity(commands.len());
    for (i, c) in commands.iter().enumerate() {
        check.finite(format!("commanded[{i}].t_s"), c.t_s);
        check.finite(format!("commanded[{i}].vx_m_s"), c.vx_m_s);
        check.finite(format!("commanded[{i}].vy_m_s"), c.vy_m_s);
        check.finite(format!("commanded[{i}].omega_rad_s"), c.omega_rad_s);
        if i > 0
            && c.t_s.is_finite()
            && commands[i - 1].t_s.is_finite()
            && c.t_s <= commands[i - 1].t_s
        {
            check.fail(
                format!("commanded[{i}].t_s"),
                format!(
                    "time must increase: {} s follows {} s",
                    c.t_s,
                    commands[i - 1].t_s
                ),
            );
        }
        out.push([c.t_s, c.vx_m_s, c.vy_m_s, c.omega_rad_s]);
    }
    out
}

fn check_segment(i: usize, seg: &SegmentDoc, check: &mut Checker) {
    let p = |field: &str| format!("segments[{i}].{field}");
    match *seg {
        SegmentDoc::Line {
            length_m,
            dx_m,
            dy_m,
        } => match (length_m, dx_m.is_some() || dy_m.is_some()) {
            (Some(_), true) => check.fail(
                format!("segments[{i}]"),
                "a line takes `length_m` or `dx_m`/`dy_m`, not both",
            ),
            (None, false) => check.fail(
                format!("segments[{i}].length_m"),
                "missing: give `length_m` or `dx_m`/`dy_m`",
            ),
            (Some(len), false) => check.non_negative(p("length_m"), len),
            (None, true) => {
                check.finite(p("dx_m"), dx_m.unwrap_or(0.0));
                check.finite(p("dy_m"), dy_m.unwrap_or(0.0));
            }
        },
        SegmentDoc::Rotate { angle_deg } => check.finite(p("angle_deg"), angle_deg),
        SegmentDoc::Arc {
            radius_m,
            angle_deg,
        } => {
            check.positive(p("radius_m"), radius_m);
            check.finite(p("angle_deg"), angle_deg);
        }
        SegmentDoc::Hold { duration_s } => check.non_negative(p("duration_s"), duration_s),
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// Headings closer than this are the same (no turn inserted), rad.
const HEADING_TOLERANCE_RAD: f64 = 1e-9;

/// Builds the timed primitives of a document, keeping the pose reached so far.
struct Planner {
    limits: Limits,
    out: Vec<Primitive>,
    t: f64,
    pos: [f64; 2],
    heading: f64,
}

impl Planner {
    fn push(&mut self, profile: Profile, geometry: Geometry, segment: usize) {
        let duration_s = profile.duration_s();
        self.out.push(Primitive {
            t0_s: self.t,
            duration_s,
            profile,
            geometry,
            segment,
        });
        self.t += duration_s;
    }

    fn rotate(&mut self, angle: f64, segment: usize) {
        if angle.abs() <= HEADING_TOLERANCE_RAD {
            return;
        }
        let profile = Profile::new(
            angle,
            self.limits.omega_max_rad_s,
            self.limits.alpha_max_rad_s2,
        );
        let geometry = Geometry::Rotate {
            pos: self.pos,
            heading: self.heading,
            sign: angle.signum(),
        };
        self.push(profile, geometry, segment);
        self.heading += angle;
    }

    fn translate(&mut self, dir: [f64; 2], length: f64, segment: usize) {
        let profile = Profile::new(length, self.limits.v_max_m_s, self.limits.a_max_m_s2);
        let (sin, cos) = self.heading.sin_cos();
        let geometry = Geometry::Translate {
            start: self.pos,
            dir,
            heading: self.heading,
            body_dir: [cos * dir[0] + sin * dir[1], -sin * dir[0] + cos * dir[1]],
        };
        self.push(profile, geometry, segment);
        self.pos = [self.pos[0] + dir[0] * length, self.pos[1] + dir[1] * length];
    }

    fn arc(&mut self, radius: f64, angle: f64, follow_tangent: bool, segment: usize) {
        let l = self.limits;
        let sign = angle.signum();
        // With the heading following the tangent, ω = v / R and ω̇ = a / R are limited too.
        let (v_lim, a_lim) = if follow_tangent {
            (
                l.v_max_m_s.min(l.omega_max_rad_s * radius),
                l.a_max_m_s2.min(l.alpha_max_rad_s2 * radius),
            )
        } else {
            (l.v_max_m_s, l.a_max_m_s2)
        };
        let (sh, ch) = self.heading.sin_cos();
        let center = [
            self.pos[0] - sign * radius * sh,
            self.pos[1] + sign * radius * ch,
        ];
        let phi0 = (self.pos[1] - center[1]).atan2(self.pos[0] - center[0]);
        let geometry = Geometry::Arc {
            center,
            radius,
            phi0,
            sign,
            heading: self.heading,
            follow_tangent,
        };
        self.push(
            Profile::new(radius * angle.abs(), v_lim, a_lim),
            geometry,
            segment,
        );
        let phi1 = phi0 + angle;
        self.pos = [
            center[0] + radius * phi1.cos(),
            center[1] + radius * phi1.sin(),
        ];
        if follow_tangent {
            self.heading += angle;
        }
    }

    fn hold(&mut self, duration_s: f64, segment: usize) {
        let profile = Profile {
            distance: 0.0,
            peak_speed: 0.0,
            accel: 0.0,
            accel_time_s: 0.0,
            cruise_time_s: duration_s,
        };
        let geometry = Geometry::Hold {
            pos: self.pos,
            heading: self.heading,
        };
        self.push(profile, geometry, segment);
    }
}

/// Turns the document into timed primitives (MODEL.md 6's driving modes).
fn plan(doc: &TrajectoryDoc, start: [f64; 3]) -> Vec<Primitive> {
    let mode_of = |i: usize| {
        doc.modes
            .as_ref()
            .and_then(|m| m.get(i).copied())
            .unwrap_or(doc.mode)
    };
    let mut p = Planner {
        limits: doc.limits,
        out: Vec::new(),
        t: 0.0,
        pos: [start[0], start[1]],
        heading: start[2],
    };
    let mut turned = false;
    for (i, seg) in doc.segments.iter().enumerate() {
        let differential = mode_of(i) == DrivingMode::Differential;
        match *seg {
            SegmentDoc::Line {
                length_m: Some(len),
                ..
            } => {
                if len > 0.0 {
                    p.translate([p.heading.cos(), p.heading.sin()], len, i);
                }
            }
            SegmentDoc::Line { dx_m, dy_m, .. } => {
                let (dx, dy) = (dx_m.unwrap_or(0.0), dy_m.unwrap_or(0.0));
                let len = dx.hypot(dy);
                if len == 0.0 {
                    continue;
                }
                if differential {
                    let turn = wrap_angle(dy.atan2(dx) - p.heading);
                    if turn.abs() > HEADING_TOLERANCE_RAD {
                        p.rotate(turn, i);
                        turned = true;
                    }
                }
                p.translate([dx / len, dy / len], len, i);
            }
            SegmentDoc::Rotate { angle_deg } => p.rotate(angle_deg.to_radians(), i),
            SegmentDoc::Arc {
                radius_m,
                angle_deg,
            } => {
                if angle_deg != 0.0 {
                    p.arc(radius_m, angle_deg.to_radians(), differential, i);
                }
            }
            SegmentDoc::Hold { duration_s } => {
                if duration_s > 0.0 {
                    p.hold(duration_s, i);
                }
            }
        }
    }
    if turned && doc.restore_heading {
        let back = wrap_angle(start[2] - p.heading);
        p.rotate(back, doc.segments.len().saturating_sub(1));
    }
    p.out
}

#[inline]
fn eval_primitive(p: &Primitive, t: f64) -> MotionState {
    // At or past the end exactly the profile's duration, so that the end of a segment
    // is at rest however t0 + duration rounds.
    let tau = if t >= p.t0_s + p.duration_s {
        p.duration_s
    } else {
        (t - p.t0_s).clamp(0.0, p.duration_s)
    };
    let (s, sd, sdd) = p.profile.at(tau);
    let (pose, twist, rate, accel_body) = p.geometry.state(s, sd, sdd);
    MotionState {
        t_s: t,
        pose,
        twist,
        twist_rate: rate,
        accel_body,
        segment: p.segment,
    }
}
