//! Kinematics (MODEL.md section 2): the wheel Jacobian H (φ̇ = H q̇), its Moore–Penrose
//! inverse J = H⁺ (q̇ = J φ̇), roller and slip speeds, and τ = Jᵀ F by virtual work.

use nalgebra::{DMatrix, Vector3};

use super::wheel::Wheel;

/// Singular values below this fraction of the largest count as zero (rank, pseudo-inverse).
const RANK_TOLERANCE: f64 = 1e-9;

/// H and J of a wheel set, with the rows and columns kept as plain arrays for the hot loop.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// H, n × 3: row i maps the body twist (vx, vy, ω) to wheel i's rate, rad/s.
    pub h: DMatrix<f64>,
    /// J = H⁺, 3 × n.
    pub j: DMatrix<f64>,
    /// Rank of H: 3 for holonomic wheel sets, 2 for skid-steer.
    pub rank: usize,
    /// Row i of H.
    pub h_rows: Vec<[f64; 3]>,
    /// Column i of J: τ_i = j_cols[i] · F.
    pub j_cols: Vec<[f64; 3]>,
}

/// Row of H for one wheel: φ̇ = (u·v)/(r sin γ) with rollers, (d·v)/r without,
/// where v = (vx − ω y, vy + ω x) is the hub velocity.
pub fn wheel_row(w: &Wheel) -> [f64; 3] {
    let dir = if w.is_conventional() {
        let d = w.drive_dir();
        [d[0] / w.radius_m, d[1] / w.radius_m]
    } else {
        let u = w.roller_axis();
        let k = 1.0 / (w.radius_m * w.roller_angle_rad.sin());
        [u[0] * k, u[1] * k]
    };
    // dir · (vx − ω y, vy + ω x) = dir0 vx + dir1 vy + (dir1 x − dir0 y) ω
    [dir[0], dir[1], dir[1] * w.x_m - dir[0] * w.y_m]
}

impl Kinematics {
    pub fn new(wheels: &[Wheel]) -> Kinematics {
        let n = wheels.len();
        let h_rows: Vec<[f64; 3]> = wheels.iter().map(wheel_row).collect();
        let h = DMatrix::from_fn(n, 3, |i, k| h_rows[i][k]);
        let svd = h.clone().svd(true, true);
        let largest = svd.singular_values.max();
        let rank = if largest.is_finite() && largest > 0.0 {
            svd.singular_values
                .iter()
                .filter(|&&s| s > RANK_TOLERANCE * largest)
                .count()
        } else {
            0
        };
        let j = svd
            .pseudo_inverse(RANK_TOLERANCE * largest.max(f64::MIN_POSITIVE))
            .unwrap_or_else(|_| DMatrix::zeros(3, n));
        let j_cols = (0..n).map(|i| [j[(0, i)], j[(1, i)], j[(2, i)]]).collect();
        Kinematics {
            h,
            j,
            rank,
            h_rows,
            j_cols,
        }
    }

    pub fn wheel_count(&self) -> usize {
        self.h_rows.len()
    }

    /// Inverse kinematics φ̇ = H q̇, rad/s, into `out` (no allocation).
    pub fn wheel_rates_into(&self, twist: [f64; 3], out: &mut [f64]) {
        for (o, row) in out.iter_mut().zip(&self.h_rows) {
            *o = dot3(*row, twist);
        }
    }

    /// Inverse kinematics φ̇ = H q̇, rad/s.
    pub fn wheel_rates(&self, twist: [f64; 3]) -> Vec<f64> {
        let mut out = vec![0.0; self.wheel_count()];
        self.wheel_rates_into(twist, &mut out);
        out
    }

    /// Forward kinematics q̇ = J φ̇ (least squares for an over-determined wheel set).
    pub fn body_twist(&self, wheel_rates: &[f64]) -> [f64; 3] {
        let mut q = [0.0; 3];
        for (col, &rate) in self.j_cols.iter().zip(wheel_rates) {
            for k in 0..3 {
                q[k] += col[k] * rate;
            }
        }
        q
    }

    /// Wheel torques τ = Jᵀ F that produce the body generalised force F = (Fx, Fy, Mz).
    pub fn wheel_torques(&self, force: [f64; 3]) -> Vec<f64> {
        self.j_cols.iter().map(|c| dot3(*c, force)).collect()
    }

    /// J H (the identity for holonomic wheel sets, a projection for skid-steer).
    pub fn jh(&self) -> nalgebra::Matrix3<f64> {
        let p = &self.j * &self.h;
        nalgebra::Matrix3::from_fn(|r, c| p[(r, c)])
    }

    /// How far a twist lies outside what the wheels can produce: |(I − J H) q̇|.
    pub fn unreachable_part(&self, twist: [f64; 3]) -> f64 {
        let q = Vector3::from(twist);
        (q - self.jh() * q).norm()
    }
}

/// Hub velocity of a wheel at (x, y) for the body twist (vx, vy, ω).
#[inline]
pub fn hub_velocity(w: &Wheel, twist: [f64; 3]) -> [f64; 2] {
    [twist[0] - twist[2] * w.y_m, twist[1] + twist[2] * w.x_m]
}

/// Roller spin speed s = f · (v − r φ̇ d), m/s (MODEL.md 2); zero for conventional wheels.
#[inline]
pub fn roller_speed(w: &Wheel, hub_velocity: [f64; 2], wheel_rate: f64) -> f64 {
    if w.is_conventional() {
        return 0.0;
    }
    let f = w.roller_roll_dir();
    let d = w.drive_dir();
    let rel = [
        hub_velocity[0] - w.radius_m * wheel_rate * d[0],
        hub_velocity[1] - w.radius_m * wheel_rate * d[1],
    ];
    f[0] * rel[0] + f[1] * rel[1]
}

/// Lateral sliding speed a · v of a conventional wheel, m/s; zero for roller wheels.
#[inline]
pub fn slip_speed(w: &Wheel, hub_velocity: [f64; 2]) -> f64 {
    if !w.is_conventional() {
        return 0.0;
    }
    let a = w.axle_dir();
    a[0] * hub_velocity[0] + a[1] * hub_velocity[1]
}

#[inline]
pub fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
