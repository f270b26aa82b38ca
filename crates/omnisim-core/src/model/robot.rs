//! The robot document (MODEL.md section 1, parameters of sections 3-5 and 9) and its
//! validated form. A robot is a rigid body on n ≥ 3 wheels, each described by the same
//! four numbers (contact point, drive angle β, signed roller angle γ, radius), so one
//! code path serves skid-steer, Mecanum, omni and any other wheel set. Motors drive one
//! wheel each, or a group of wheels that turn together (MODEL.md 1, `motors`); a gearbox's
//! motor-side constants are converted to the wheel here, once (`MotorParams::at_wheel`).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{Checker, ModelError, from_json_value, join_path};
use super::kinematics::Kinematics;
pub use super::wheel::{ROLLER_EPS_RAD, Wheel};

/// Gravity, m/s². The papers' value (paper A: G = 29.43 N for 3 kg), not the standard
/// 9.80665, so that their arithmetic is reproduced exactly.
pub const GRAVITY_M_S2: f64 = 9.81;

/// The robot as a user writes it. Exactly one of `layout` and `wheels` is given.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The floor it runs on, by name: calibration shares μr and μs between the cases
    /// whose robots name the same floor (MODEL.md 10). Default: one floor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<String>,
    /// Its kind of wheel, by name (`"omni-100mm-aluminium"`): calibration shares μroller
    /// between the cases whose robots name the same one. Default: the architecture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_type: Option<String>,
    /// Total mass including wheels, kg.
    pub mass_kg: f64,
    /// Yaw moment of inertia about the centre, kg·m². Default: a uniform box of `size_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_inertia_kgm2: Option<f64>,
    /// Body size, used for the default yaw inertia. Default: the wheels' bounding box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<BoxSize>,
    /// Centre of mass offset from the geometric centre, forward, m.
    #[serde(default)]
    pub com_offset_x_m: f64,
    /// Centre of mass offset from the geometric centre, to the left, m.
    #[serde(default)]
    pub com_offset_y_m: f64,
    /// Height of the centre of mass above the ground, m (load transfer; 0 = none).
    #[serde(default)]
    pub com_height_m: f64,
    /// A shorthand wheel layout that expands to `wheels`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<Layout>,
    /// The general wheel description of MODEL.md section 1, in motor order M1..Mn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheels: Option<Vec<WheelDoc>>,
    /// Motor groups (MODEL.md 1): which wheels each motor drives, in motor order.
    /// Default: one motor per wheel, named M1..Mn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motors: Option<Vec<MotorGroupDoc>>,
    #[serde(default)]
    pub friction: FrictionParams,
    pub motor: MotorParams,
    /// Nominal supply voltage, V.
    #[serde(default = "default_supply_v")]
    pub supply_v: f64,
}

fn default_supply_v() -> f64 {
    12.0
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSize {
    pub length_m: f64,
    pub width_m: f64,
    #[serde(default)]
    pub height_m: f64,
}

/// One wheel in the body frame (x forward, y left).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WheelDoc {
    pub x_m: f64,
    pub y_m: f64,
    /// β: spinning the wheel forward moves its hub along (cos β, sin β). Degrees.
    #[serde(default)]
    pub drive_angle_deg: f64,
    /// γ: signed angle between roller axis and axle; 0 conventional, ±45 Mecanum, 90 omni.
    #[serde(default)]
    pub roller_angle_deg: f64,
    pub radius_m: f64,
    #[serde(default)]
    pub mass_kg: f64,
    /// A wheel nothing drives (MODEL.md 3, passive wheels): it carries its share of the
    /// weight and adds its rolling resistance, but has no row in the driven Jacobian.
    /// Listed after the driven wheels; its drive and roller angles are not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub passive: Option<PassiveKind>,
}

/// What kind of passive wheel (MODEL.md 3, passive wheels).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PassiveKind {
    /// A swivel caster: a small wheel on a vertical pivot that trails into the direction
    /// of its contact point's motion.
    Caster,
    /// A ball in a socket, rolling in any direction (TurtleBot3, many lab robots).
    BallCaster,
}

impl PassiveKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PassiveKind::Caster => "caster",
            PassiveKind::BallCaster => "ball_caster",
        }
    }
}

/// A validated passive wheel: its contact point in the body frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PassiveWheel {
    pub x_m: f64,
    pub y_m: f64,
    pub radius_m: f64,
    pub kind: PassiveKind,
}

/// One motor of a robot document: its name and the wheels (indices into the expanded
/// wheel list, from 0) it drives through a chain or gear train.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MotorGroupDoc {
    /// Default `M1`, `M2`, … by position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub wheels: Vec<usize>,
}

/// A validated motor group: its name and its wheels, in the order given.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MotorGroup {
    pub name: String,
    pub wheels: Vec<usize>,
}

/// Motors of a rectangular layout.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum RectMotors {
    /// One motor per wheel (M1..M4).
    #[default]
    PerWheel,
    /// One motor per side, `left` (wheels 0 and 2) and `right` (1 and 3), each driving its
    /// front and rear wheel: the common two-motor skid-steer platform.
    PerSide,
}

/// Shorthand layouts (MODEL.md sections 1-2), tagged by `type`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Layout {
    /// Four Mecanum wheels at (±lx, ±ly), β = 0, γ = (−45°, +45°, +45°, −45°) for M1..M4
    /// (rollers forming an X seen from above: MODEL.md 2's closed form).
    MecanumRect(RectLayout),
    /// Four conventional wheels at (±lx, ±ly) driven by side (skid-steer).
    SkidRect(RectLayout),
    /// Four omni wheels (γ = 90°) on a circle of radius L at 45°, −45°, 135°, −135°,
    /// driving tangentially.
    OmniX(OmniXLayout),
    /// n omni wheels evenly on a circle, driving tangentially; n = 3 is the "kiwi" robot.
    OmniRing(OmniRingLayout),
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RectLayout {
    /// Half wheelbase, m (the papers' Lx is 2 lx).
    pub lx_m: f64,
    /// Half track, m.
    pub ly_m: f64,
    pub wheel_radius_m: f64,
    #[serde(default)]
    pub wheel_mass_kg: f64,
    /// `per_wheel` (default) or `per_side` (two motors, MODEL.md 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motors: Option<RectMotors>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OmniXLayout {
    /// L: distance of the contact points from the centre, m.
    pub mount_radius_m: f64,
    pub wheel_radius_m: f64,
    #[serde(default)]
    pub wheel_mass_kg: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OmniRingLayout {
    pub count: usize,
    pub mount_radius_m: f64,
    pub wheel_radius_m: f64,
    /// The first wheel (M1) sits at this angle from the x axis (default 0°: straight
    /// ahead), the others follow counter-clockwise.
    #[serde(default)]
    pub first_angle_deg: f64,
    #[serde(default)]
    pub wheel_mass_kg: f64,
}

impl Layout {
    /// Reads a layout with the path of a bad field inside it (`layout.wheel_radius_m`),
    /// which serde's internally tagged enums lose.
    pub fn from_json(value: &serde_json::Value) -> Result<Layout, ModelError> {
        let prefix = |e: ModelError| e.prefixed("layout");
        let Some(object) = value.as_object() else {
            return Err(prefix(ModelError::Parse {
                path: String::new(),
                message: "a layout is an object with a `type`".into(),
            }));
        };
        let mut rest = object.clone();
        let kind = rest.remove("type");
        let rest = serde_json::Value::Object(rest);
        match kind.as_ref().and_then(|k| k.as_str()) {
            Some("mecanum_rect") => from_json_value(&rest)
                .map(Layout::MecanumRect)
                .map_err(prefix),
            Some("skid_rect") => from_json_value(&rest).map(Layout::SkidRect).map_err(prefix),
            Some("omni_x") => from_json_value(&rest).map(Layout::OmniX).map_err(prefix),
            Some("omni_ring") => from_json_value(&rest).map(Layout::OmniRing).map_err(prefix),
            other => Err(ModelError::Parse {
                path: "layout.type".into(),
                message: format!(
                    "unknown layout type {}; expected one of mecanum_rect, skid_rect, omni_x, omni_ring",
                    other
                        .map(|o| format!("`{o}`"))
                        .unwrap_or_else(|| "(missing)".into())
                ),
            }),
        }
    }
}

/// Friction coefficients (MODEL.md section 3).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrictionParams {
    /// μr, rolling resistance of the wheel (papers A, B: 0.05).
    #[serde(default = "default_mu_rolling")]
    pub mu_rolling: f64,
    /// μs, sideways sliding of conventional wheels (papers A, B: 0.3).
    #[serde(default = "default_mu_sliding")]
    pub mu_sliding: f64,
    /// μroller, rolling resistance of the free rollers (contact model only). Not in the
    /// papers; the default is an assumption of the same order as μr.
    #[serde(default = "default_mu_roller")]
    pub mu_roller: f64,
    /// b_w, viscous loss per wheel, N·m·s/rad (contact model only).
    #[serde(default)]
    pub viscous_nm_s_per_rad: f64,
    /// μc, rolling resistance of a passive wheel (caster or ball caster): the force
    /// μc N_c against its contact point's motion (both laws). Not in the papers; the
    /// default is of the order of a hard caster wheel on a hard floor.
    #[serde(default = "default_mu_caster")]
    pub mu_caster: f64,
}

fn default_mu_caster() -> f64 {
    0.02
}

fn default_mu_rolling() -> f64 {
    0.05
}
fn default_mu_sliding() -> f64 {
    0.3
}
fn default_mu_roller() -> f64 {
    0.03
}

impl Default for FrictionParams {
    fn default() -> Self {
        FrictionParams {
            mu_rolling: default_mu_rolling(),
            mu_sliding: default_mu_sliding(),
            mu_roller: default_mu_roller(),
            viscous_nm_s_per_rad: 0.0,
            mu_caster: default_mu_caster(),
        }
    }
}

/// Which side of the gearbox the motor's constants are given on.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ConstantsAt {
    /// Kt, Ke and the viscous loss are referred to the wheel (G·Kt_m, G·Ke_m, G²·b_m).
    #[default]
    Wheel,
    /// Kt, Ke and the viscous loss are the motor's own, at its shaft.
    Motor,
}

impl ConstantsAt {
    fn is_wheel(&self) -> bool {
        *self == ConstantsAt::Wheel
    }
}

/// The DC motor, its gearbox and its driver. The constants are at the wheel unless
/// `constants_at` is `motor`; a validated [`Robot`] holds them at the wheel.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Torque constant, N·m/A: at the wheel (G·Kt_m, the gear's loss not included: see
    /// `gear_efficiency`), or at the motor with `constants_at: "motor"`.
    pub kt_nm_per_a: f64,
    /// Back-EMF constant, V·s/rad, on the same side as Kt. Default: equal to Kt (SI motor).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ke_v_s_per_rad: Option<f64>,
    /// Winding resistance, Ω.
    #[serde(default = "default_resistance")]
    pub resistance_ohm: f64,
    /// Winding inductance, H.
    #[serde(default = "default_inductance")]
    pub inductance_h: f64,
    /// No-load current I0, A: the motor's own Coulomb loss is Kt·I0.
    #[serde(default)]
    pub no_load_current_a: f64,
    /// Viscous loss b of motor and gear, N·m·s/rad, on the same side as Kt.
    #[serde(default)]
    pub viscous_nm_s_per_rad: f64,
    /// The driver's current limit, A (none if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_limit_a: Option<f64>,
    /// Gear ratio G (motor turns per wheel turn): the reflected rotor inertia G²·Jm, the
    /// motor-side speed G·φ̇ (series `motor_speed_k`) and, with `constants_at: "motor"`,
    /// the conversion of Kt, Ke and b to the wheel.
    #[serde(default = "one")]
    pub gear_ratio: f64,
    /// Rotor inertia Jm at the motor shaft, kg·m² (always the motor side).
    #[serde(default)]
    pub rotor_inertia_kgm2: f64,
    /// Gear efficiency η in (0, 1], both models: the gear takes (1 − η)·|τ| from the
    /// torque it carries, against the motion, so a driving motor supplies τ/η
    /// (Kt_w = G η Kt_m of MODEL.md 1 in the driving quadrant).
    #[serde(default = "one")]
    pub gear_efficiency: f64,
    /// Which side Kt, Ke and b are given on: `wheel` (default) or `motor`.
    #[serde(default, skip_serializing_if = "ConstantsAt::is_wheel")]
    pub constants_at: ConstantsAt,
    /// Whether the driver feeds braking energy back to the supply (dynamic model).
    #[serde(default)]
    pub regeneration: bool,
}

fn one() -> f64 {
    1.0
}
fn default_resistance() -> f64 {
    1.0
}
fn default_inductance() -> f64 {
    0.001
}

impl MotorParams {
    pub fn ke(&self) -> f64 {
        self.ke_v_s_per_rad.unwrap_or(self.kt_nm_per_a)
    }

    /// The same motor with its constants referred to the wheel (MODEL.md 1): with
    /// `constants_at: "motor"`, `Kt_w = G Kt_m`, `Ke_w = G Ke_m`, `b_w = G² b_m` (the same
    /// loss power b_m ω_m² at ω_m = G φ̇); I0, R, L and the current limit are the same on
    /// both sides (so are currents), Jm stays at the shaft and is reflected as G² Jm. The
    /// gear's efficiency η is applied by the models, for both sides alike. This is the
    /// one place the conversion happens.
    pub fn at_wheel(&self) -> MotorParams {
        match self.constants_at {
            ConstantsAt::Wheel => *self,
            ConstantsAt::Motor => {
                let g = self.gear_ratio;
                MotorParams {
                    kt_nm_per_a: g * self.kt_nm_per_a,
                    ke_v_s_per_rad: Some(g * self.ke()),
                    viscous_nm_s_per_rad: g * g * self.viscous_nm_s_per_rad,
                    constants_at: ConstantsAt::Wheel,
                    ..*self
                }
            }
        }
    }

    /// The shaft torque that delivers `wheel_torque_nm` to the wheel through a gear of
    /// efficiency η, with `sign` the sign of the wheel rate: the dynamic model's gear law
    /// `τ = τ_s − (1 − η)|τ_s| sgn(φ̇)` solved for τ_s (τ_s has the sign of τ).
    pub fn shaft_torque_nm(&self, wheel_torque_nm: f64, sign: f64) -> f64 {
        let loss = (1.0 - self.gear_efficiency) * wheel_torque_nm.signum() * sign;
        wheel_torque_nm / (1.0 - loss)
    }
}

/// The architecture, from the roller angles (selects the `seed` friction row, MODEL.md 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Architecture {
    /// All wheels conventional (γ = 0): skid-steer / differential.
    Differential,
    /// All rollers at the same |γ| strictly between 0 and 90°.
    Mecanum,
    /// All rollers at 90°.
    Omni,
    /// Anything else.
    Mixed,
}

impl Architecture {
    pub fn as_str(self) -> &'static str {
        match self {
            Architecture::Differential => "differential",
            Architecture::Mecanum => "mecanum",
            Architecture::Omni => "omni",
            Architecture::Mixed => "mixed",
        }
    }
}

/// A validated robot in SI units, with its kinematics computed once.
#[derive(Debug, Clone)]
pub struct Robot {
    pub name: String,
    pub mass_kg: f64,
    pub yaw_inertia_kgm2: f64,
    pub com_offset_m: [f64; 2],
    pub com_height_m: f64,
    /// The driven wheels, in motor order: the rows of H (MODEL.md 2).
    pub wheels: Vec<Wheel>,
    /// Passive wheels (casters, ball casters): load and rolling resistance only.
    pub passive: Vec<PassiveWheel>,
    /// The motors in order, each with the wheels it drives (one per wheel by default).
    pub motors: Vec<MotorGroup>,
    pub friction: FrictionParams,
    /// The motor, its constants at the wheel (`MotorParams::at_wheel`).
    pub motor: MotorParams,
    pub supply_v: f64,
    pub architecture: Architecture,
    pub kinematics: Kinematics,
    /// Projection of body twists onto those the robot can drive: the row space of H,
    /// less the directions in which the wheels of one motor would turn at different
    /// speeds (MODEL.md 1-2). The identity for a holonomic robot.
    pub reach: Matrix3<f64>,
    /// Dimension of the drivable twists: 3 holonomic, 2 skid-steer.
    pub motion_rank: usize,
}

impl Robot {
    /// Parses and validates a robot from JSON; paths in errors are relative to the robot.
    pub fn from_json(value: &serde_json::Value) -> Result<Robot, ModelError> {
        // Sizes and ranges before serde builds anything (issue 16: a layout of 2e9 wheels
        // must not be allocated to be refused).
        let mut limits = Checker::default();
        if !super::limits::check_robot(value, &mut limits) {
            return Err(limits.into_error());
        }
        // The layout first, for the paths inside it.
        if let Some(layout) = value.get("layout") {
            Layout::from_json(layout)?;
        }
        // `motor.name` (the motor and gearbox by name, a data sheet's model) says which
        // cases share the motor's parameters in a calibration (MODEL.md 10); the model
        // itself does not use it, so the `Copy` parameters do not carry it.
        let named_motor = value
            .get("motor")
            .and_then(|m| m.get("name"))
            .map(|name| {
                if name.is_string() {
                    let mut v = value.clone();
                    if let Some(m) = v.get_mut("motor").and_then(|m| m.as_object_mut()) {
                        m.remove("name");
                    }
                    Ok(v)
                } else {
                    Err(ModelError::Parse {
                        path: "motor.name".into(),
                        message: "the motor's name is a string".into(),
                    })
                }
            })
            .transpose()?;
        let doc: RobotDoc = from_json_value(named_motor.as_ref().unwrap_or(value))?;
        Robot::from_doc(&doc)
    }

    /// Validates a document, listing every bad field with its JSON path.
    pub fn from_doc(doc: &RobotDoc) -> Result<Robot, ModelError> {
        let mut check = Checker::default();
        check.positive("mass_kg", doc.mass_kg);
        if let Some(iz) = doc.yaw_inertia_kgm2 {
            check.positive("yaw_inertia_kgm2", iz);
        }
        if let Some(size) = doc.size_m {
            check.positive("size_m.length_m", size.length_m);
            check.positive("size_m.width_m", size.width_m);
            check.non_negative("size_m.height_m", size.height_m);
        }
        check.finite("com_offset_x_m", doc.com_offset_x_m);
        check.finite("com_offset_y_m", doc.com_offset_y_m);
        check.non_negative("com_height_m", doc.com_height_m);
        let f = &doc.friction;
        check.non_negative("friction.mu_rolling", f.mu_rolling);
        check.non_negative("friction.mu_sliding", f.mu_sliding);
        check.non_negative("friction.mu_roller", f.mu_roller);
        check.non_negative("friction.viscous_nm_s_per_rad", f.viscous_nm_s_per_rad);
        check.non_negative("friction.mu_caster", f.mu_caster);
        let m = &doc.motor;
        check.positive("motor.kt_nm_per_a", m.kt_nm_per_a);
        if let Some(ke) = m.ke_v_s_per_rad {
            check.positive("motor.ke_v_s_per_rad", ke);
        }
        check.positive("motor.resistance_ohm", m.resistance_ohm);
        check.positive("motor.inductance_h", m.inductance_h);
        check.non_negative("motor.no_load_current_a", m.no_load_current_a);
        check.non_negative("motor.viscous_nm_s_per_rad", m.viscous_nm_s_per_rad);
        if let Some(limit) = m.current_limit_a {
            check.positive("motor.current_limit_a", limit);
        }
        check.positive("motor.gear_ratio", m.gear_ratio);
        check.non_negative("motor.rotor_inertia_kgm2", m.rotor_inertia_kgm2);
        check.positive("motor.gear_efficiency", m.gear_efficiency);
        if m.gear_efficiency > 1.0 {
            check.fail("motor.gear_efficiency", "must be at most 1");
        }
        check.positive("supply_v", doc.supply_v);

        let wheels = expand_wheels(doc, &mut check);
        // Stop before the kinematics if the wheels themselves are bad.
        if !check.is_empty() {
            return Err(check.into_error());
        }
        let (wheels, passive) = wheels.unwrap_or_default();
        let motors = expand_motors(doc, &wheels, &mut check);
        if !check.is_empty() {
            return Err(check.into_error());
        }
        let kinematics = Kinematics::new(&wheels);
        let (reach, motion_rank) = reach_projection(&kinematics, &motors);
        if kinematics.rank >= 2 && motion_rank < 2 {
            check.fail(
                if doc.motors.is_some() {
                    "motors"
                } else {
                    "layout.motors"
                },
                format!(
                    "with these motor groups the wheels can produce only {motion_rank} \
                     independent body motion(s): the wheels of one motor turn together, and \
                     at least forward and turning are needed"
                ),
            );
        }
        if kinematics.rank < 2 {
            check.fail(
                if doc.layout.is_some() {
                    "layout"
                } else {
                    "wheels"
                },
                format!(
                    "the wheel set can produce only {} independent body motion(s); at least 2 \
                     (forward and turning) are needed",
                    kinematics.rank
                ),
            );
        }
        check.finish()?;

        let yaw_inertia_kgm2 = doc.yaw_inertia_kgm2.unwrap_or_else(|| {
            let (length, width) = match doc.size_m {
                Some(s) => (s.length_m, s.width_m),
                None => footprint(&wheels),
            };
            // A uniform box: Iz = m (l² + w²) / 12.
            doc.mass_kg * (length * length + width * width) / 12.0
        });
        let architecture = classify(&wheels);
        Ok(Robot {
            name: doc.name.clone().unwrap_or_else(|| "robot".to_string()),
            mass_kg: doc.mass_kg,
            yaw_inertia_kgm2,
            com_offset_m: [doc.com_offset_x_m, doc.com_offset_y_m],
            com_height_m: doc.com_height_m,
            wheels,
            passive,
            motors,
            friction: doc.friction,
            motor: doc.motor.at_wheel(),
            supply_v: doc.supply_v,
            architecture,
            kinematics,
            reach,
            motion_rank,
        })
    }

    pub fn wheel_count(&self) -> usize {
        self.wheels.len()
    }

    pub fn motor_count(&self) -> usize {
        self.motors.len()
    }

    /// Whether every body twist can be driven (rank 3: H, and the motor groups).
    pub fn is_holonomic(&self) -> bool {
        self.motion_rank == 3
    }

    /// How far a twist lies outside what the robot can drive: |(I − reach) q̇|.
    pub fn unreachable_part(&self, twist: [f64; 3]) -> f64 {
        let q = Vector3::from(twist);
        (q - self.reach * q).norm()
    }

    /// Wheel inertia about its axle, ½ m_w r² (MODEL.md 4), plus the reflected rotor
    /// G² Jm on the first wheel of each motor: a motor has one rotor however many wheels
    /// it drives, and its wheels turn at one speed, so which of them carries it does not
    /// matter.
    pub fn wheel_inertia_kgm2(&self, wheel: usize) -> f64 {
        let w = &self.wheels[wheel];
        let rotor = if self.motors.iter().any(|m| m.wheels.first() == Some(&wheel)) {
            self.motor.gear_ratio * self.motor.gear_ratio * self.motor.rotor_inertia_kgm2
        } else {
            0.0
        };
        0.5 * w.mass_kg * w.radius_m * w.radius_m + rotor
    }

    /// Row of H of motor k (its first wheel's: its wheels share it on the drivable twists).
    pub fn motor_row(&self, k: usize) -> [f64; 3] {
        self.kinematics.h_rows[self.motors[k].wheels[0]]
    }

    /// b of the `seed` model: the mean distance from the centre to the contact points
    /// (`sqrt(lx² + ly²)` for a rectangle, MODEL.md 3).
    pub fn contact_distance_m(&self) -> f64 {
        self.wheels.iter().map(|w| w.x_m.hypot(w.y_m)).sum::<f64>() / self.wheels.len() as f64
    }

    /// The roller angle |γ| of a Mecanum robot (mean over the wheels).
    pub fn roller_angle_abs_rad(&self) -> f64 {
        self.wheels
            .iter()
            .map(|w| w.roller_angle_rad.abs())
            .sum::<f64>()
            / self.wheels.len() as f64
    }
}

fn footprint(wheels: &[Wheel]) -> (f64, f64) {
    let max_x = wheels.iter().map(|w| w.x_m.abs()).fold(0.0, f64::max);
    let max_y = wheels.iter().map(|w| w.y_m.abs()).fold(0.0, f64::max);
    (2.0 * max_x, 2.0 * max_y)
}

fn classify(wheels: &[Wheel]) -> Architecture {
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
    let first = wheels[0].roller_angle_rad.abs();
    if !wheels
        .iter()
        .all(|w| close(w.roller_angle_rad.abs(), first))
    {
        return Architecture::Mixed;
    }
    if first < ROLLER_EPS_RAD {
        Architecture::Differential
    } else if close(first, std::f64::consts::FRAC_PI_2) {
        Architecture::Omni
    } else {
        Architecture::Mecanum
    }
}

/// Expands `layout` or checks `wheels`; records errors with their paths.
fn expand_wheels(doc: &RobotDoc, check: &mut Checker) -> Option<(Vec<Wheel>, Vec<PassiveWheel>)> {
    match (&doc.layout, &doc.wheels) {
        (Some(_), Some(_)) => {
            check.fail("layout", "give either `layout` or `wheels`, not both");
            None
        }
        (None, None) => {
            check.fail("wheels", "missing: give `wheels` or a `layout`");
            None
        }
        (Some(layout), None) => expand_layout(layout, check).map(|w| (w, Vec::new())),
        (None, Some(list)) => {
            if list.len() > super::limits::MAX_WHEELS {
                check.fail(
                    "wheels",
                    format!(
                        "a robot may have at most {} wheels, got {}",
                        super::limits::MAX_WHEELS,
                        list.len()
                    ),
                );
                return None;
            }
            if list.len() < 3 {
                check.fail(
                    "wheels",
                    format!(
                        "a robot needs at least 3 wheels (driven and passive: casters count), got {}",
                        list.len()
                    ),
                );
                return None;
            }
            let mut wheels = Vec::with_capacity(list.len());
            let mut passive = Vec::new();
            for (i, w) in list.iter().enumerate() {
                let p = |field: &str| join_path(&format!("wheels[{i}]"), field);
                if let Some(kind) = w.passive {
                    check.finite(p("x_m"), w.x_m);
                    check.finite(p("y_m"), w.y_m);
                    check.positive(p("radius_m"), w.radius_m);
                    check.non_negative(p("mass_kg"), w.mass_kg);
                    passive.push(PassiveWheel {
                        x_m: w.x_m,
                        y_m: w.y_m,
                        radius_m: w.radius_m,
                        kind,
                    });
                    continue;
                }
                if !passive.is_empty() {
                    // Motors are numbered by the driven wheels (M1..Mn): a driven wheel
                    // after a passive one would shift them.
                    check.fail(
                        p("passive"),
                        "list the passive wheels after the driven ones (motor groups and M1..Mn count the driven wheels)",
                    );
                    return None;
                }
                check.finite(p("x_m"), w.x_m);
                check.finite(p("y_m"), w.y_m);
                check.finite(p("drive_angle_deg"), w.drive_angle_deg);
                check.finite(p("roller_angle_deg"), w.roller_angle_deg);
                if w.roller_angle_deg.abs() > 90.0 {
                    check.fail(
                        p("roller_angle_deg"),
                        format!("must lie in [-90, 90] degrees, got {}", w.roller_angle_deg),
                    );
                }
                check.positive(p("radius_m"), w.radius_m);
                check.non_negative(p("mass_kg"), w.mass_kg);
                wheels.push(Wheel {
                    x_m: w.x_m,
                    y_m: w.y_m,
                    drive_angle_rad: w.drive_angle_deg.to_radians(),
                    roller_angle_rad: w.roller_angle_deg.to_radians(),
                    radius_m: w.radius_m,
                    mass_kg: w.mass_kg,
                });
            }
            if wheels.len() < 2 {
                check.fail(
                    "wheels",
                    format!(
                        "a robot needs at least 2 driven wheels, got {} (and {} passive)",
                        wheels.len(),
                        passive.len()
                    ),
                );
                return None;
            }
            Some((wheels, passive))
        }
    }
}

fn expand_layout(layout: &Layout, check: &mut Checker) -> Option<Vec<Wheel>> {
    let wheel = |x: f64, y: f64, beta_deg: f64, gamma_deg: f64, r: f64, m: f64| Wheel {
        x_m: x,
        y_m: y,
        drive_angle_rad: beta_deg.to_radians(),
        roller_angle_rad: gamma_deg.to_radians(),
        radius_m: r,
        mass_kg: m,
    };
    match *layout {
        Layout::MecanumRect(RectLayout {
            lx_m,
            ly_m,
            wheel_radius_m,
            wheel_mass_kg,
            ..
        })
        | Layout::SkidRect(RectLayout {
            lx_m,
            ly_m,
            wheel_radius_m,
            wheel_mass_kg,
            ..
        }) => {
            check.positive("layout.lx_m", lx_m);
            check.positive("layout.ly_m", ly_m);
            check.positive("layout.wheel_radius_m", wheel_radius_m);
            check.non_negative("layout.wheel_mass_kg", wheel_mass_kg);
            let gammas = if matches!(layout, Layout::MecanumRect(_)) {
                [-45.0, 45.0, 45.0, -45.0]
            } else {
                [0.0; 4]
            };
            let signs = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
            Some(
                signs
                    .iter()
                    .zip(gammas)
                    .map(|(&(sx, sy), g)| {
                        wheel(sx * lx_m, sy * ly_m, 0.0, g, wheel_radius_m, wheel_mass_kg)
                    })
                    .collect(),
            )
        }
        Layout::OmniX(OmniXLayout {
            mount_radius_m,
            wheel_radius_m,
            wheel_mass_kg,
        }) => {
            check.positive("layout.mount_radius_m", mount_radius_m);
            check.positive("layout.wheel_radius_m", wheel_radius_m);
            check.non_negative("layout.wheel_mass_kg", wheel_mass_kg);
            Some(
                [45.0_f64, -45.0, 135.0, -135.0]
                    .iter()
                    .map(|&theta_deg| {
                        let t = theta_deg.to_radians();
                        wheel(
                            mount_radius_m * t.cos(),
                            mount_radius_m * t.sin(),
                            theta_deg + 90.0,
                            90.0,
                            wheel_radius_m,
                            wheel_mass_kg,
                        )
                    })
                    .collect(),
            )
        }
        Layout::OmniRing(OmniRingLayout {
            count,
            mount_radius_m,
            wheel_radius_m,
            first_angle_deg,
            wheel_mass_kg,
        }) => {
            if count < 3 {
                check.fail(
                    "layout.count",
                    format!("a robot needs at least 3 wheels, got {count}"),
                );
            }
            if count > super::limits::MAX_WHEELS {
                check.fail(
                    "layout.count",
                    format!(
                        "a robot may have at most {} wheels, got {count}",
                        super::limits::MAX_WHEELS
                    ),
                );
                return None;
            }
            check.positive("layout.mount_radius_m", mount_radius_m);
            check.positive("layout.wheel_radius_m", wheel_radius_m);
            check.finite("layout.first_angle_deg", first_angle_deg);
            check.non_negative("layout.wheel_mass_kg", wheel_mass_kg);
            Some(
                (0..count)
                    .map(|i| {
                        let theta_deg = first_angle_deg + 360.0 * i as f64 / count as f64;
                        let t = theta_deg.to_radians();
                        wheel(
                            mount_radius_m * t.cos(),
                            mount_radius_m * t.sin(),
                            theta_deg + 90.0,
                            90.0,
                            wheel_radius_m,
                            wheel_mass_kg,
                        )
                    })
                    .collect(),
            )
        }
    }
}

/// The motor groups of a document (MODEL.md 1): `motors`, the layout's `motors`
/// shorthand, or one motor per wheel. Records errors with their paths: every wheel is
/// driven by exactly one motor, and the wheels of one motor share drive direction and
/// radius (they turn at one speed).
fn expand_motors(doc: &RobotDoc, wheels: &[Wheel], check: &mut Checker) -> Vec<MotorGroup> {
    let shorthand = match doc.layout {
        Some(Layout::MecanumRect(r)) | Some(Layout::SkidRect(r)) => r.motors,
        _ => None,
    };
    let per_wheel = || {
        (0..wheels.len())
            .map(|i| MotorGroup {
                name: format!("M{}", i + 1),
                wheels: vec![i],
            })
            .collect::<Vec<_>>()
    };
    let list = match (&doc.motors, shorthand) {
        (Some(_), Some(_)) => {
            check.fail(
                "motors",
                "give either `motors` or the layout's `motors` shorthand, not both",
            );
            return per_wheel();
        }
        (None, None | Some(RectMotors::PerWheel)) => return per_wheel(),
        (None, Some(RectMotors::PerSide)) => {
            // Wheels 0, 2 are on the left (y > 0), 1, 3 on the right.
            return vec![
                MotorGroup {
                    name: "left".into(),
                    wheels: vec![0, 2],
                },
                MotorGroup {
                    name: "right".into(),
                    wheels: vec![1, 3],
                },
            ];
        }
        (Some(list), _) => list,
    };
    if list.is_empty() {
        check.fail("motors", "list at least one motor, or leave `motors` out");
        return per_wheel();
    }
    let mut owner: Vec<Option<usize>> = vec![None; wheels.len()];
    let mut groups = Vec::with_capacity(list.len());
    for (k, g) in list.iter().enumerate() {
        let path = |field: &str| join_path(&format!("motors[{k}]"), field);
        let name = g.name.clone().unwrap_or_else(|| format!("M{}", k + 1));
        if name.trim().is_empty() {
            check.fail(path("name"), "must not be empty");
        } else if list[..k]
            .iter()
            .enumerate()
            .any(|(j, o)| o.name.clone().unwrap_or_else(|| format!("M{}", j + 1)) == name)
        {
            check.fail(path("name"), format!("`{name}` names two motors"));
        }
        if g.wheels.is_empty() {
            check.fail(path("wheels"), "a motor drives at least one wheel");
        }
        for (j, &w) in g.wheels.iter().enumerate() {
            let wp = path(&format!("wheels[{j}]"));
            let Some(wheel) = wheels.get(w) else {
                check.fail(
                    wp,
                    format!(
                        "wheel {w} does not exist: the robot has wheels 0 to {}",
                        wheels.len().saturating_sub(1)
                    ),
                );
                continue;
            };
            if let Some(other) = owner[w] {
                check.fail(
                    wp,
                    format!("wheel {w} is already driven by motors[{other}]"),
                );
                continue;
            }
            owner[w] = Some(k);
            let first = &wheels[g.wheels[0]];
            let (d, e) = (wheel.drive_dir(), first.drive_dir());
            if (d[0] - e[0]).hypot(d[1] - e[1]) > 1e-9 {
                check.fail(
                    wp,
                    format!(
                        "wheel {w} drives at {:.3}° but wheel {}, the first of motor `{name}`, \
                         at {:.3}°: the wheels of one motor turn at one speed, so they need \
                         the same drive direction",
                        wheel.drive_angle_rad.to_degrees(),
                        g.wheels[0],
                        first.drive_angle_rad.to_degrees()
                    ),
                );
            } else if (wheel.radius_m - first.radius_m).abs() > 1e-9 * first.radius_m {
                check.fail(
                    wp,
                    format!(
                        "wheel {w} has radius {} m but wheel {}, the first of motor `{name}`, \
                         {} m: the wheels of one motor turn at one speed, so they need the \
                         same radius",
                        wheel.radius_m, g.wheels[0], first.radius_m
                    ),
                );
            }
        }
        groups.push(MotorGroup {
            name,
            wheels: g.wheels.clone(),
        });
    }
    if let Some(w) = owner.iter().position(Option::is_none) {
        check.fail(
            "motors",
            format!("wheel {w} is driven by no motor: list every wheel in one motor"),
        );
    }
    groups
}

/// The projection onto the drivable body twists and its dimension (MODEL.md 1-2): the
/// twists H can produce (its row space), less those in which two wheels of one motor
/// would need different speeds, `(h_i − h_j) · q̇ ≠ 0`.
fn reach_projection(kin: &Kinematics, motors: &[MotorGroup]) -> (Matrix3<f64>, usize) {
    let mut blocked: Vec<Vector3<f64>> = Vec::new();
    // H padded with zero rows to at least 3: the thin SVD of a 2 × 3 H (two driven wheels
    // on casters) has only two right singular vectors, and the third, its null direction
    // (vy), would be missed.
    let h = if kin.h.nrows() < 3 {
        let mut padded = nalgebra::DMatrix::zeros(3, 3);
        padded.rows_mut(0, kin.h.nrows()).copy_from(&kin.h);
        padded
    } else {
        kin.h.clone()
    };
    let svd = h.svd(false, true);
    if let Some(v_t) = svd.v_t.as_ref() {
        let largest = svd.singular_values.max();
        for (r, &sigma) in svd.singular_values.iter().enumerate() {
            if sigma <= 1e-9 * largest.max(f64::MIN_POSITIVE) {
                blocked.push(Vector3::new(v_t[(r, 0)], v_t[(r, 1)], v_t[(r, 2)]));
            }
        }
    }
    // Rows scale as 1/r; compare them relative to the largest.
    let scale = kin
        .h_rows
        .iter()
        .map(|h| Vector3::from(*h).norm())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    for m in motors {
        let Some(first) = m.wheels.first().and_then(|&w| kin.h_rows.get(w)) else {
            continue;
        };
        for &w in &m.wheels[1..] {
            if let Some(h) = kin.h_rows.get(w) {
                let diff = (Vector3::from(*h) - Vector3::from(*first)) / scale;
                if diff.norm() > 1e-9 {
                    blocked.push(diff);
                }
            }
        }
    }
    if blocked.is_empty() {
        return (Matrix3::identity(), 3);
    }
    let a = nalgebra::DMatrix::from_fn(blocked.len(), 3, |r, c| blocked[r][c]);
    let svd = a.svd(false, true);
    let v_t = svd.v_t.expect("requested V");
    let largest = svd.singular_values.max();
    let mut reach = Matrix3::identity();
    let mut rank = 0;
    for (r, &sigma) in svd.singular_values.iter().enumerate() {
        if sigma > 1e-9 * largest {
            let v = Vector3::new(v_t[(r, 0)], v_t[(r, 1)], v_t[(r, 2)]);
            reach -= v * v.transpose();
            rank += 1;
        }
    }
    (reach, 3 - rank)
}
