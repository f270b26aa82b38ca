//! Friction (MODEL.md section 3): the normal-force split and the two friction models,
//! `seed` (the papers' body-level law) and `contact` (per wheel, from the contact speeds).
//! Every force and torque here is what the robot must *supply* against friction.

use serde::{Deserialize, Serialize};

use super::robot::{Architecture, GRAVITY_M_S2, Robot};

/// Which friction law a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum FrictionModel {
    /// The papers' component-wise law (paper B eq. 13-25, paper A eq. 15-27).
    #[default]
    Seed,
    /// Per-wheel rolling, roller and sliding resistance from the contact velocities.
    Contact,
}

impl FrictionModel {
    pub fn as_str(self) -> &'static str {
        match self {
            FrictionModel::Seed => "seed",
            FrictionModel::Contact => "contact",
        }
    }
}

/// sgn with sgn(0) = 0, as the quasi-static model wants (MODEL.md 3).
#[inline]
pub fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Speeds below this are treated as exactly zero by `sgn` in the quasi-static model, so
/// that round-off (1e-17 m/s of a "held" heading) does not switch friction on. 1 µm/s.
pub const SPEED_DEADBAND: f64 = 1e-6;

#[inline]
fn sgn_q(v: f64) -> f64 {
    if v.abs() < SPEED_DEADBAND {
        0.0
    } else {
        sgn(v)
    }
}

/// The static normal-force split and the load transfer of one robot (MODEL.md 3).
#[derive(Debug, Clone)]
pub struct NormalForces {
    /// Static share per wheel, N.
    static_n: Vec<f64>,
    /// Per wheel, the change of N per unit of m·a_x·h and m·a_y·h, 1/m.
    transfer_per_moment: Vec<[f64; 2]>,
    mass_kg: f64,
    com_height_m: f64,
}

impl NormalForces {
    /// The split over every contact point: the driven wheels in order, then the passive
    /// wheels (MODEL.md 3: casters carry their share of the weight).
    pub fn new(robot: &Robot) -> NormalForces {
        let points: Vec<[f64; 2]> = robot
            .wheels
            .iter()
            .map(|w| [w.x_m, w.y_m])
            .chain(robot.passive.iter().map(|p| [p.x_m, p.y_m]))
            .collect();
        let n = points.len();
        let weight = robot.mass_kg * GRAVITY_M_S2;
        let [cx, cy] = robot.com_offset_m;
        if let Some((lx, ly)) = rectangle(robot).filter(|_| robot.passive.is_empty()) {
            // Bilinear split: N_i = m g (½ + sx cx / 2lx)(½ + sy cy / 2ly); the transfer
            // m a h / (4 lx) and m a h / (4 ly) per wheel, toward the rear / the right
            // under forward / leftward acceleration.
            let static_n = robot
                .wheels
                .iter()
                .map(|w| {
                    let (sx, sy) = (w.x_m.signum(), w.y_m.signum());
                    weight * (0.5 + sx * cx / (2.0 * lx)) * (0.5 + sy * cy / (2.0 * ly))
                })
                .collect();
            let transfer_per_moment = robot
                .wheels
                .iter()
                .map(|w| [-w.x_m.signum() / (4.0 * lx), -w.y_m.signum() / (4.0 * ly)])
                .collect();
            return NormalForces {
                static_n,
                transfer_per_moment,
                mass_kg: robot.mass_kg,
                com_height_m: robot.com_height_m,
            };
        }
        // Any other wheel set: the least-norm N with Σ N = m g, Σ N x = m g cx − m a_x h,
        // Σ N y = m g cy − m a_y h (equal shares for a symmetric set without offset).
        let a = nalgebra::DMatrix::from_fn(3, n, |r, c| match r {
            0 => 1.0,
            1 => points[c][0],
            _ => points[c][1],
        });
        let pinv = a
            .clone()
            .pseudo_inverse(1e-12)
            .unwrap_or_else(|_| nalgebra::DMatrix::zeros(n, 3));
        let static_n = (0..n)
            .map(|i| {
                pinv[(i, 0)] * weight + pinv[(i, 1)] * weight * cx + pinv[(i, 2)] * weight * cy
            })
            .collect();
        let transfer_per_moment = (0..n).map(|i| [-pinv[(i, 1)], -pinv[(i, 2)]]).collect();
        NormalForces {
            static_n,
            transfer_per_moment,
            mass_kg: robot.mass_kg,
            com_height_m: robot.com_height_m,
        }
    }

    /// How many contact points: driven wheels, then passive ones.
    pub fn point_count(&self) -> usize {
        self.static_n.len()
    }

    /// The static share of contact point `i` (driven wheels first, then passive), N.
    pub fn static_share(&self, i: usize) -> f64 {
        self.static_n[i]
    }

    /// Normal force per contact point under the body acceleration (a_x, a_y), N, for as
    /// many points as `out` holds (the driven wheels first); a wheel that would be pulled
    /// (N < 0) has lifted and carries 0.
    pub fn at_into(&self, accel_body: [f64; 2], out: &mut [f64]) {
        let mx = self.mass_kg * accel_body[0] * self.com_height_m;
        let my = self.mass_kg * accel_body[1] * self.com_height_m;
        for ((o, &s), t) in out
            .iter_mut()
            .zip(&self.static_n)
            .zip(&self.transfer_per_moment)
        {
            *o = (s + t[0] * mx + t[1] * my).max(0.0);
        }
    }

    pub fn at(&self, accel_body: [f64; 2]) -> Vec<f64> {
        let mut out = vec![0.0; self.static_n.len()];
        self.at_into(accel_body, &mut out);
        out
    }

    /// Whether load transfer changes anything (com_height > 0).
    pub fn has_transfer(&self) -> bool {
        self.com_height_m > 0.0
    }
}

/// (lx, ly) when the wheels sit at (±lx, ±ly), one per quadrant.
pub fn rectangle(robot: &Robot) -> Option<(f64, f64)> {
    if robot.wheels.len() != 4 {
        return None;
    }
    let lx = robot.wheels[0].x_m.abs();
    let ly = robot.wheels[0].y_m.abs();
    if lx <= 0.0 || ly <= 0.0 {
        return None;
    }
    let tol = 1e-9 * (lx + ly);
    let mut quadrants = [false; 4];
    for w in &robot.wheels {
        if (w.x_m.abs() - lx).abs() > tol || (w.y_m.abs() - ly).abs() > tol {
            return None;
        }
        let q = usize::from(w.x_m < 0.0) * 2 + usize::from(w.y_m < 0.0);
        quadrants[q] = true;
    }
    quadrants.iter().all(|&q| q).then_some((lx, ly))
}

/// Which law a run really uses: `seed` has no row for omni or mixed wheel sets, so those
/// fall back to `contact` with a warning (MODEL.md 3).
pub fn effective_model(robot: &Robot, requested: FrictionModel) -> (FrictionModel, Option<String>) {
    match (requested, robot.architecture) {
        (FrictionModel::Seed, Architecture::Omni | Architecture::Mixed) => (
            FrictionModel::Contact,
            Some(format!(
                "the seed friction law has no row for a {} wheel set; this run uses the contact \
                 model",
                robot.architecture.as_str()
            )),
        ),
        (m, _) => (m, None),
    }
}

/// The `seed` law's constants for one robot (MODEL.md 3 table).
#[derive(Debug, Clone, Copy)]
pub struct SeedFriction {
    /// Fx magnitude, N.
    fx_n: f64,
    /// Fy magnitude, N.
    fy_n: f64,
    /// Mz magnitude, N·m.
    mz_nm: f64,
}

impl SeedFriction {
    pub fn new(robot: &Robot) -> SeedFriction {
        // N of the table: what the driven wheels carry (m g without passive wheels; the
        // casters' share has its own resistance, `PassiveFriction`).
        let weight = if robot.passive.is_empty() {
            robot.mass_kg * GRAVITY_M_S2
        } else {
            let normals = NormalForces::new(robot);
            (0..robot.wheels.len())
                .map(|i| normals.static_share(i).max(0.0))
                .sum()
        };
        let b = robot.contact_distance_m();
        let (mu_r, mu_s) = (robot.friction.mu_rolling, robot.friction.mu_sliding);
        let (cos_a, sin_a) = match robot.architecture {
            Architecture::Differential => (1.0, 1.0),
            _ => {
                let alpha = robot.roller_angle_abs_rad();
                (alpha.cos(), alpha.sin())
            }
        };
        SeedFriction {
            fx_n: mu_r * weight * cos_a,
            fy_n: mu_s * weight * sin_a,
            mz_nm: (mu_r * cos_a + mu_s * sin_a) * weight * b,
        }
    }

    /// |Fx|, |Fy| (N) and |Mz| (N·m) while moving along each.
    pub fn magnitudes(&self) -> [f64; 3] {
        [self.fx_n, self.fy_n, self.mz_nm]
    }

    /// The body force (Fx, Fy, Mz) the robot supplies against friction at this twist.
    #[inline]
    pub fn force(&self, twist: [f64; 3]) -> [f64; 3] {
        [
            self.fx_n * sgn_q(twist[0]),
            self.fy_n * sgn_q(twist[1]),
            self.mz_nm * sgn_q(twist[2]),
        ]
    }
}

/// The rolling resistance of the passive wheels (MODEL.md 3, passive wheels; both friction
/// laws): a caster trails into, and a ball rolls along, its contact point's velocity
/// `v_c = (vx − ω y_c, vy + ω x_c)`, so the ground resists with `μc N_c` against `v_c`.
/// What the robot must supply is `F_c = μc N_c v_c / |v_c|` at `p_c`, summed into the body
/// generalised force (Fx, Fy, Mz = x Fy − y Fx); its power `F·q̇ = μc N_c |v_c|`. Not
/// modelled: a swivel caster's turning torque about its pivot while it realigns.
#[derive(Debug, Clone)]
pub struct PassiveFriction {
    points: Vec<[f64; 2]>,
    mu_caster: f64,
}

impl PassiveFriction {
    pub fn new(robot: &Robot) -> PassiveFriction {
        PassiveFriction {
            points: robot.passive.iter().map(|p| [p.x_m, p.y_m]).collect(),
            mu_caster: robot.friction.mu_caster,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty() || self.mu_caster == 0.0
    }

    /// The body force at `twist` with the passive wheels' normal forces `normal_n` (one
    /// per passive wheel); `sign` of a speed ≥ 0: exact (quasi-static) or smooth
    /// (dynamic), applied to |v_c| along the unit direction of v_c.
    #[inline]
    pub fn force(&self, twist: [f64; 3], normal_n: &[f64], sign: impl Fn(f64) -> f64) -> [f64; 3] {
        let mut body = [0.0; 3];
        for (p, n) in self.points.iter().zip(normal_n) {
            let v = [twist[0] - twist[2] * p[1], twist[1] + twist[2] * p[0]];
            let speed = v[0].hypot(v[1]);
            if speed == 0.0 {
                continue;
            }
            let k = self.mu_caster * n * sign(speed) / speed;
            let f = [k * v[0], k * v[1]];
            body[0] += f[0];
            body[1] += f[1];
            body[2] += p[0] * f[1] - p[1] * f[0];
        }
        body
    }
}

/// One wheel's directions, computed once per robot so the per-sample loop does no
/// trigonometry (MODEL.md 1: d, a, f and the lever r cos γ).
#[derive(Debug, Clone, Copy)]
struct ContactWheel {
    x_m: f64,
    y_m: f64,
    radius_m: f64,
    conventional: bool,
    drive: [f64; 2],
    axle: [f64; 2],
    roll: [f64; 2],
    /// r cos γ: the lever of the roller force's drive-direction component about the axle.
    lever_m: f64,
}

/// The `contact` law (MODEL.md 3) for one robot.
#[derive(Debug, Clone)]
pub struct ContactModel {
    wheels: Vec<ContactWheel>,
    mu_rolling: f64,
    mu_sliding: f64,
    mu_roller: f64,
    viscous_nm_s_per_rad: f64,
}

impl ContactModel {
    pub fn new(robot: &Robot) -> ContactModel {
        let wheels = robot
            .wheels
            .iter()
            .map(|w| ContactWheel {
                x_m: w.x_m,
                y_m: w.y_m,
                radius_m: w.radius_m,
                conventional: w.is_conventional(),
                drive: w.drive_dir(),
                axle: w.axle_dir(),
                roll: w.roller_roll_dir(),
                lever_m: w.radius_m * w.roller_angle_rad.cos(),
            })
            .collect();
        let f = &robot.friction;
        ContactModel {
            wheels,
            mu_rolling: f.mu_rolling,
            mu_sliding: f.mu_sliding,
            mu_roller: f.mu_roller,
            viscous_nm_s_per_rad: f.viscous_nm_s_per_rad,
        }
    }

    /// Fills `wheel_torque_nm` with the torques that add directly at the wheels and returns
    /// the contact forces summed into a body generalised force (Fx, Fy, Mz), to be mapped
    /// by Jᵀ. `sign` is exact in the quasi-static model and smooth in the dynamic one.
    #[inline]
    pub fn terms(
        &self,
        twist: [f64; 3],
        wheel_rates: &[f64],
        normal_n: &[f64],
        sign: impl Fn(f64) -> f64,
        wheel_torque_nm: &mut [f64],
    ) -> [f64; 3] {
        let mut body = [0.0; 3];
        for (i, w) in self.wheels.iter().enumerate() {
            let n = normal_n[i];
            let rate = wheel_rates[i];
            // Hub velocity v = (vx − ω y, vy + ω x).
            let v = [twist[0] - twist[2] * w.y_m, twist[1] + twist[2] * w.x_m];
            // Rolling resistance of the wheel itself and the optional viscous term.
            let mut torque =
                self.mu_rolling * n * w.radius_m * sign(rate) + self.viscous_nm_s_per_rad * rate;
            let force = if w.conventional {
                // Lateral sliding at a · v.
                let slip = w.axle[0] * v[0] + w.axle[1] * v[1];
                let k = self.mu_sliding * n * sign(slip);
                [k * w.axle[0], k * w.axle[1]]
            } else {
                // Roller spin s = f · (v − r φ̇ d).
                let rel = [
                    v[0] - w.radius_m * rate * w.drive[0],
                    v[1] - w.radius_m * rate * w.drive[1],
                ];
                let s = w.roll[0] * rel[0] + w.roll[1] * rel[1];
                let k = self.mu_roller * n * sign(s);
                // The force's component along d acts at the lever r about the axle.
                torque -= w.lever_m * k;
                [k * w.roll[0], k * w.roll[1]]
            };
            body[0] += force[0];
            body[1] += force[1];
            body[2] += w.x_m * force[1] - w.y_m * force[0];
            wheel_torque_nm[i] = torque;
        }
        body
    }
}

/// The normal forces of a chunk of samples for [`ContactModel::add_quasi_static_columns`]:
/// the static ones (no load transfer), or one column per contact point.
#[derive(Debug, Clone, Copy)]
pub enum WheelLoads<'a> {
    Static(&'a [f64]),
    PerSample(&'a [Vec<f64>]),
}

impl ContactModel {
    /// [`ContactModel::terms`] with the quasi-static sign over a chunk of samples, wheel
    /// after wheel instead of sample after sample: for wheel i, `torque[i]` gets the
    /// direct torques and `body` (one column per component, the chunk's length, summed
    /// from 0.0) gets its contact forces added. The same arithmetic in the same order as
    /// `terms` (each sample's body force sums the wheels in order), so the same bits; the
    /// loops run over samples, which the compiler can keep in registers and vectorise.
    pub fn add_quasi_static_columns(
        &self,
        twist: [&[f64]; 3],
        wheel_rates: &[Vec<f64>],
        loads: WheelLoads<'_>,
        torque: &mut [Vec<f64>],
        body: &mut [Vec<f64>; 3],
    ) {
        let len = twist[0].len();
        for (i, w) in self.wheels.iter().enumerate() {
            let rates = &wheel_rates[i][..len];
            let out = &mut torque[i];
            out.clear();
            out.resize(len, 0.0);
            match loads {
                WheelLoads::Static(n) => {
                    let n = n[i];
                    self.wheel_columns(w, |_| n, twist, rates, out, body);
                }
                WheelLoads::PerSample(columns) => {
                    let n = &columns[i][..len];
                    self.wheel_columns(w, |k| n[k], twist, rates, out, body);
                }
            }
        }
    }

    /// One wheel's share of [`ContactModel::add_quasi_static_columns`], with its normal
    /// force at sample k `load(k)`.
    #[inline(always)]
    fn wheel_columns(
        &self,
        w: &ContactWheel,
        load: impl Fn(usize) -> f64,
        twist: [&[f64]; 3],
        rates: &[f64],
        torque: &mut [f64],
        body: &mut [Vec<f64>; 3],
    ) {
        let len = rates.len();
        let (vx, vy, omega) = (&twist[0][..len], &twist[1][..len], &twist[2][..len]);
        let torque = &mut torque[..len];
        let [bx, by, bm] = body;
        let (bx, by, bm) = (&mut bx[..len], &mut by[..len], &mut bm[..len]);
        let sign = quasi_static_sign;
        // The expressions of `terms`, term for term, written out again with the wheel's
        // kind outside the loop: one per-wheel function shared with `terms`, its branch on
        // the kind inside the loop, gave the same bits but a sweep 10-20 % slower (it no
        // longer vectorised). The proptest in tests/physics/friction.rs holds them equal.
        if w.conventional {
            for k in 0..len {
                let (n, rate) = (load(k), rates[k]);
                let v = [vx[k] - omega[k] * w.y_m, vy[k] + omega[k] * w.x_m];
                torque[k] = self.mu_rolling * n * w.radius_m * sign(rate)
                    + self.viscous_nm_s_per_rad * rate;
                let slip = w.axle[0] * v[0] + w.axle[1] * v[1];
                let c = self.mu_sliding * n * sign(slip);
                let force = [c * w.axle[0], c * w.axle[1]];
                bx[k] += force[0];
                by[k] += force[1];
                bm[k] += w.x_m * force[1] - w.y_m * force[0];
            }
        } else {
            for k in 0..len {
                let (n, rate) = (load(k), rates[k]);
                let v = [vx[k] - omega[k] * w.y_m, vy[k] + omega[k] * w.x_m];
                let mut t = self.mu_rolling * n * w.radius_m * sign(rate)
                    + self.viscous_nm_s_per_rad * rate;
                let rel = [
                    v[0] - w.radius_m * rate * w.drive[0],
                    v[1] - w.radius_m * rate * w.drive[1],
                ];
                let s = w.roll[0] * rel[0] + w.roll[1] * rel[1];
                let c = self.mu_roller * n * sign(s);
                t -= w.lever_m * c;
                torque[k] = t;
                let force = [c * w.roll[0], c * w.roll[1]];
                bx[k] += force[0];
                by[k] += force[1];
                bm[k] += w.x_m * force[1] - w.y_m * force[0];
            }
        }
    }
}

impl NormalForces {
    /// [`NormalForces::at_into`] for a chunk of body accelerations: `out[i]` becomes
    /// contact point i's normal-force column (the same arithmetic, sample for sample).
    pub fn columns_into(&self, ax: &[f64], ay: &[f64], out: &mut Vec<Vec<f64>>) {
        let len = ax.len();
        let ay = &ay[..len];
        out.resize_with(self.static_n.len(), Vec::new);
        for ((o, &s), t) in out
            .iter_mut()
            .zip(&self.static_n)
            .zip(&self.transfer_per_moment)
        {
            o.clear();
            o.extend((0..len).map(|k| {
                let mx = self.mass_kg * ax[k] * self.com_height_m;
                let my = self.mass_kg * ay[k] * self.com_height_m;
                (s + t[0] * mx + t[1] * my).max(0.0)
            }));
        }
    }
}

/// The exact sign used by the quasi-static model, with the round-off deadband.
pub fn quasi_static_sign(v: f64) -> f64 {
    sgn_q(v)
}
