//! One wheel in SI units (MODEL.md section 1): where it touches the floor, which way it
//! drives and rolls. The robot (`robot.rs`) is built of wheels and the kinematics
//! (`kinematics.rs`) from them; this module depends on neither.

/// A wheel in SI units with its derived directions (MODEL.md section 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wheel {
    pub x_m: f64,
    pub y_m: f64,
    pub drive_angle_rad: f64,
    pub roller_angle_rad: f64,
    pub radius_m: f64,
    pub mass_kg: f64,
}

impl Wheel {
    /// d_i: hub motion when the wheel spins forward.
    pub fn drive_dir(&self) -> [f64; 2] {
        [self.drive_angle_rad.cos(), self.drive_angle_rad.sin()]
    }
    /// a_i: the axle direction.
    pub fn axle_dir(&self) -> [f64; 2] {
        [-self.drive_angle_rad.sin(), self.drive_angle_rad.cos()]
    }
    /// u_i = cos γ a_i + sin γ d_i: roller axis at the contact.
    pub fn roller_axis(&self) -> [f64; 2] {
        let (d, a) = (self.drive_dir(), self.axle_dir());
        let (s, c) = self.roller_angle_rad.sin_cos();
        [c * a[0] + s * d[0], c * a[1] + s * d[1]]
    }
    /// f_i = −sin γ a_i + cos γ d_i: the direction the roller rolls along.
    pub fn roller_roll_dir(&self) -> [f64; 2] {
        let (d, a) = (self.drive_dir(), self.axle_dir());
        let (s, c) = self.roller_angle_rad.sin_cos();
        [-s * a[0] + c * d[0], -s * a[1] + c * d[1]]
    }
    /// Whether the wheel is conventional (γ = 0, no rollers).
    pub fn is_conventional(&self) -> bool {
        self.roller_angle_rad.abs() < ROLLER_EPS_RAD
    }
}

/// Roller angles below this are treated as conventional wheels.
pub const ROLLER_EPS_RAD: f64 = 1e-9;
