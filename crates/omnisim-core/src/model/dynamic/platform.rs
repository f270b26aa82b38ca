//! The platform (MODEL.md 5 with 2-3): a 3-DOF rigid body in the body frame with the
//! wheels tied to it by `φ̇ = H q̇`. By virtual power (δφ̇ = H δq̇), the wheels' spin
//! inertia adds `Hᵀ I_w H` to the body's `M = diag(m, m, I_z)` and their torques act as
//! `Hᵀ τ`:
//!
//! `(M + Hᵀ I_w H) q̈ = Hᵀ (τ_wheel − τ_f) − F_f − m (−ω v_y, ω v_x, 0)`
//!
//! where `F_f` and `τ_f` are what the robot must supply against friction (section 3) and
//! the last term is the body's rate of turning its momentum (it does no work).
//!
//! A skid-steer robot (rank H = 2) cannot produce every twist: the unreachable direction
//! n₀ (vy for four conventional wheels) is held at zero by the ground, a constraint force
//! along n₀ that does no work. Motor groups whose wheels would need different speeds
//! block more directions the same way (MODEL.md 1: the rigid coupling φ̇_i = φ̇_k), held by
//! the chain. The body then moves on the subspace S of drivable twists (`Robot::reach`,
//! the projection Π onto it) and `q̈ = P (Pᵀ M_eff P)⁻¹ Pᵀ Q` with P a basis of S, computed
//! once as `Π (Π M_eff Π + (I − Π))⁻¹ Π`. For holonomic robots this is M_eff⁻¹.
//!
//! A motor k drives its wheels at one speed φ̇_k = h_k · q̇ (its first wheel's row; all its
//! wheels' rows agree on S), so its torque enters as `h_k τ_k`: the `Hᵀ τ` above, by group.

use nalgebra::{Matrix3, Vector3};

use crate::model::friction::{
    ContactModel, FrictionModel, NormalForces, PassiveFriction, SeedFriction,
};
use crate::model::robot::{GRAVITY_M_S2, Robot};

/// The friction law with its regularised sign (MODEL.md 3: `tanh(v / v_ε)`).
#[derive(Debug, Clone)]
pub enum Friction {
    Seed {
        magnitudes: [f64; 3],
        /// 1/v_ε for vx, vy and b/v_ε for ω: ω's sign switches at the contact speed v_ε.
        inv_eps: [f64; 3],
    },
    Contact {
        /// The contact model without the wheel's own rolling resistance, which is added
        /// here with a sign regularised at the wheel's contact speed r φ̇ instead of φ̇.
        model: Box<ContactModel>,
        normals: Box<NormalForces>,
        mu_rolling: f64,
        viscous_nm_s_per_rad: f64,
        inv_eps_m_s: f64,
    },
}

/// The rigid body, its wheels and friction.
#[derive(Debug, Clone)]
pub struct Platform {
    pub mass_kg: f64,
    /// M + Hᵀ I_w H.
    pub inertia: Matrix3<f64>,
    /// q̈ = accel_map · Q (the constrained inverse of the inertia).
    pub accel_map: Matrix3<f64>,
    pub h_rows: Vec<[f64; 3]>,
    /// Row of H of each motor (MODEL.md 1).
    pub motor_rows: Vec<[f64; 3]>,
    pub radii_m: Vec<f64>,
    pub friction: Friction,
    /// Passive wheels' resistance (MODEL.md 3), both laws.
    pub passive: PassiveFriction,
    /// Their static normal forces, for the seed law (the contact law transfers load).
    pub passive_static_n: Vec<f64>,
    /// Contact points: driven wheels, then passive ones (the length of `normal_n`).
    pub contact_points: usize,
}

impl Platform {
    pub fn new(robot: &Robot, friction: FrictionModel, sign_speed_m_s: f64) -> Platform {
        let kin = &robot.kinematics;
        let mut inertia = Matrix3::from_diagonal(&Vector3::new(
            robot.mass_kg,
            robot.mass_kg,
            robot.yaw_inertia_kgm2,
        ));
        for (i, row) in kin.h_rows.iter().enumerate() {
            let h = Vector3::from(*row);
            inertia += robot.wheel_inertia_kgm2(i) * h * h.transpose();
        }
        let accel_map = if robot.motion_rank >= 3 {
            inertia.try_inverse().expect("M_eff is positive definite")
        } else {
            let pi = robot.reach;
            let b = pi * inertia * pi + (Matrix3::identity() - pi);
            pi * b.try_inverse().expect("reduced inertia is invertible") * pi
        };
        let friction = match friction {
            FrictionModel::Seed => {
                let b = robot.contact_distance_m();
                Friction::Seed {
                    magnitudes: SeedFriction::new(robot).magnitudes(),
                    inv_eps: [
                        1.0 / sign_speed_m_s,
                        1.0 / sign_speed_m_s,
                        b / sign_speed_m_s,
                    ],
                }
            }
            FrictionModel::Contact => {
                let mut bare = robot.clone();
                bare.friction.mu_rolling = 0.0;
                bare.friction.viscous_nm_s_per_rad = 0.0;
                Friction::Contact {
                    model: Box::new(ContactModel::new(&bare)),
                    normals: Box::new(NormalForces::new(robot)),
                    mu_rolling: robot.friction.mu_rolling,
                    viscous_nm_s_per_rad: robot.friction.viscous_nm_s_per_rad,
                    inv_eps_m_s: 1.0 / sign_speed_m_s,
                }
            }
        };
        Platform {
            mass_kg: robot.mass_kg,
            inertia,
            accel_map,
            h_rows: kin.h_rows.clone(),
            motor_rows: (0..robot.motor_count())
                .map(|k| robot.motor_row(k))
                .collect(),
            radii_m: robot.wheels.iter().map(|w| w.radius_m).collect(),
            friction,
            passive: PassiveFriction::new(robot),
            passive_static_n: {
                let normals = NormalForces::new(robot);
                (robot.wheels.len()..normals.point_count())
                    .map(|i| normals.static_share(i).max(0.0))
                    .collect()
            },
            contact_points: robot.wheels.len() + robot.passive.len(),
        }
    }

    /// The body force the robot supplies against friction at this twist, with the
    /// direct wheel torques in `wheel_torque_nm` (contact model; zero for seed).
    /// `accel_body` sets the load transfer; `normal_n` is scratch of one entry per contact
    /// point (`contact_points`: driven wheels, then passive ones).
    #[inline]
    pub fn friction(
        &self,
        twist: [f64; 3],
        rates: &[f64],
        accel_body: [f64; 2],
        normal_n: &mut [f64],
        wheel_torque_nm: &mut [f64],
    ) -> [f64; 3] {
        match &self.friction {
            Friction::Seed {
                magnitudes,
                inv_eps,
            } => {
                wheel_torque_nm.iter_mut().for_each(|t| *t = 0.0);
                let mut body = [
                    magnitudes[0] * (twist[0] * inv_eps[0]).tanh(),
                    magnitudes[1] * (twist[1] * inv_eps[1]).tanh(),
                    magnitudes[2] * (twist[2] * inv_eps[2]).tanh(),
                ];
                if !self.passive.is_empty() {
                    let eps = inv_eps[0];
                    let p = self
                        .passive
                        .force(twist, &self.passive_static_n, |v| (v * eps).tanh());
                    (0..3).for_each(|c| body[c] += p[c]);
                }
                body
            }
            Friction::Contact {
                model,
                normals,
                mu_rolling,
                viscous_nm_s_per_rad,
                inv_eps_m_s,
            } => {
                normals.at_into(accel_body, normal_n);
                let eps = *inv_eps_m_s;
                let mut body = model.terms(
                    twist,
                    rates,
                    normal_n,
                    |v| (v * eps).tanh(),
                    wheel_torque_nm,
                );
                for (i, t) in wheel_torque_nm.iter_mut().enumerate() {
                    let r = self.radii_m[i];
                    *t += mu_rolling * normal_n[i] * r * (rates[i] * r * eps).tanh()
                        + viscous_nm_s_per_rad * rates[i];
                }
                if !self.passive.is_empty() {
                    let n = self.radii_m.len();
                    let p = self
                        .passive
                        .force(twist, &normal_n[n..], |v| (v * eps).tanh());
                    (0..3).for_each(|c| body[c] += p[c]);
                }
                body
            }
        }
    }

    /// ½ q̇ᵀ M_eff q̇: the kinetic energy of body and wheels.
    pub fn kinetic_energy_j(&self, twist: [f64; 3]) -> f64 {
        let q = Vector3::from(twist);
        0.5 * q.dot(&(self.inertia * q))
    }

    /// The total weight, N (for step-size estimates).
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * GRAVITY_M_S2
    }
}
