//! The time series a simulation produces, column by column (API.md's series columns):
//! wheel speeds `w1..wN` per wheel; torques `tau1..taun`, currents `i1..in` and (with a
//! gearbox) motor-side speeds `motor_speed_1..n` per motor (group, MODEL.md 1).

use serde::Serialize;

use super::robot::MotorGroup;

/// One simulated run, columnar: every vector has one value per sample.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Series {
    pub t_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub theta_rad: Vec<f64>,
    /// Per wheel, the wheel rate φ̇, rad/s.
    pub wheel_rad_s: Vec<Vec<f64>>,
    /// Per motor, the torque τ_k it delivers to its wheels (the sum over its group), N·m.
    pub torque_nm: Vec<Vec<f64>>,
    /// Per motor, the motor current I (signed), A.
    pub current_a: Vec<Vec<f64>>,
    /// Total input power, W: U·Σ|I| for the quasi-static model (the papers' estimate).
    pub power_w: Vec<f64>,
    /// Reference pose, bus voltage and duties (dynamic runs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Reference>,
    /// Per motor, the motor-side speed G·φ̇_k, rad/s: filled only when the gear ratio
    /// G is not 1 (columns `motor_speed_1..n`; `w1..wN` stay the wheel side).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub motor_speed_rad_s: Vec<Vec<f64>>,
    /// The motors (groups) in column order, each with its name and wheels. Empty means
    /// one motor per wheel, named M1..Mn (series built outside a simulation).
    #[serde(skip)]
    pub motors: Vec<MotorGroup>,
}

/// Columns only the dynamic model fills.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Reference {
    pub x_ref_m: Vec<f64>,
    pub y_ref_m: Vec<f64>,
    pub theta_ref_rad: Vec<f64>,
    pub u_v: Vec<f64>,
    /// Per motor, the applied duty d in [−1, 1] (columns `d1..dn`).
    pub duty: Vec<Vec<f64>>,
}

impl Series {
    pub fn with_capacity(wheels: usize, motors: usize, samples: usize) -> Series {
        let col = || Vec::with_capacity(samples);
        Series {
            t_s: col(),
            x_m: col(),
            y_m: col(),
            theta_rad: col(),
            wheel_rad_s: (0..wheels).map(|_| col()).collect(),
            torque_nm: (0..motors).map(|_| col()).collect(),
            current_a: (0..motors).map(|_| col()).collect(),
            power_w: col(),
            reference: None,
            motor_speed_rad_s: Vec::new(),
            motors: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Number of wheels (columns `w1..wN`).
    pub fn wheel_count(&self) -> usize {
        self.wheel_rad_s.len()
    }

    /// Number of motors (columns `i1..in`, `tau1..taun`).
    pub fn motor_count(&self) -> usize {
        self.current_a.len()
    }

    /// Motor k's name: its group's, or `M{k+1}`.
    pub fn motor_name(&self, k: usize) -> String {
        self.motors
            .get(k)
            .map(|m| m.name.clone())
            .unwrap_or_else(|| format!("M{}", k + 1))
    }

    /// The wheel-side speed of motor k, rad/s: that of the first wheel it drives (its
    /// wheels turn together, MODEL.md 1).
    pub fn motor_wheel_rad_s(&self, k: usize) -> &[f64] {
        let wheel = self
            .motors
            .get(k)
            .and_then(|m| m.wheels.first().copied())
            .unwrap_or(k);
        self.wheel_rad_s
            .get(wheel)
            .map(Vec::as_slice)
            .unwrap_or(&[])
    }

    /// Column names in API.md's order.
    pub fn column_names(&self) -> Vec<String> {
        let n = self.motor_count();
        let mut names: Vec<String> = ["t_s", "x_m", "y_m", "theta_rad"]
            .map(String::from)
            .to_vec();
        names.extend((1..=self.wheel_count()).map(|i| format!("w{i}")));
        names.extend((1..=n).map(|i| format!("tau{i}")));
        names.extend((1..=n).map(|i| format!("i{i}")));
        names.push("p_w".into());
        if self.reference.is_some() {
            names.extend(["x_ref_m", "y_ref_m", "theta_ref_rad", "u_v"].map(String::from));
            names.extend((1..=n).map(|i| format!("d{i}")));
        }
        names.extend((1..=self.motor_speed_rad_s.len()).map(|i| format!("motor_speed_{i}")));
        names
    }

    /// The columns in `column_names()` order.
    /// The columns, owned, in [`columns`](Self::columns)' order.
    pub fn into_columns(self) -> Vec<Vec<f64>> {
        let mut cols = vec![self.t_s, self.x_m, self.y_m, self.theta_rad];
        cols.extend(self.wheel_rad_s);
        cols.extend(self.torque_nm);
        cols.extend(self.current_a);
        cols.push(self.power_w);
        if let Some(r) = self.reference {
            cols.extend([r.x_ref_m, r.y_ref_m, r.theta_ref_rad, r.u_v]);
            cols.extend(r.duty);
        }
        cols.extend(self.motor_speed_rad_s);
        cols
    }

    pub fn columns(&self) -> Vec<&[f64]> {
        let mut cols: Vec<&[f64]> = vec![&self.t_s, &self.x_m, &self.y_m, &self.theta_rad];
        cols.extend(self.wheel_rad_s.iter().map(Vec::as_slice));
        cols.extend(self.torque_nm.iter().map(Vec::as_slice));
        cols.extend(self.current_a.iter().map(Vec::as_slice));
        cols.push(&self.power_w);
        if let Some(r) = &self.reference {
            cols.extend([r.x_ref_m.as_slice(), &r.y_ref_m, &r.theta_ref_rad, &r.u_v]);
            cols.extend(r.duty.iter().map(Vec::as_slice));
        }
        cols.extend(self.motor_speed_rad_s.iter().map(Vec::as_slice));
        cols
    }

    /// The series as CSV with a header row; numbers in Rust's shortest round-trip form.
    pub fn write_csv(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        writeln!(out, "{}", self.column_names().join(","))?;
        let cols = self.columns();
        let mut line = String::new();
        for k in 0..self.len() {
            line.clear();
            for (c, col) in cols.iter().enumerate() {
                if c > 0 {
                    line.push(',');
                }
                line.push_str(&col[k].to_string());
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}
