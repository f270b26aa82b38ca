//! The time series a simulation produces, column by column (API.md's series columns).

use serde::Serialize;

/// One simulated run, columnar: every vector has one value per sample.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Series {
    pub t_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub theta_rad: Vec<f64>,
    /// Per wheel, the wheel rate φ̇, rad/s.
    pub wheel_rad_s: Vec<Vec<f64>>,
    /// Per wheel, the wheel torque τ, N·m.
    pub torque_nm: Vec<Vec<f64>>,
    /// Per motor, the motor current I (signed), A.
    pub current_a: Vec<Vec<f64>>,
    /// Total input power, W: U·Σ|I| for the quasi-static model (the papers' estimate).
    pub power_w: Vec<f64>,
    /// Reference pose, bus voltage and duties (dynamic runs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Reference>,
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
    pub fn with_capacity(wheels: usize, samples: usize) -> Series {
        let col = || Vec::with_capacity(samples);
        Series {
            t_s: col(),
            x_m: col(),
            y_m: col(),
            theta_rad: col(),
            wheel_rad_s: (0..wheels).map(|_| col()).collect(),
            torque_nm: (0..wheels).map(|_| col()).collect(),
            current_a: (0..wheels).map(|_| col()).collect(),
            power_w: col(),
            reference: None,
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    pub fn wheel_count(&self) -> usize {
        self.current_a.len()
    }

    /// Column names in API.md's order.
    pub fn column_names(&self) -> Vec<String> {
        let n = self.wheel_count();
        let mut names: Vec<String> = ["t_s", "x_m", "y_m", "theta_rad"]
            .map(String::from)
            .to_vec();
        names.extend((1..=n).map(|i| format!("w{i}")));
        names.extend((1..=n).map(|i| format!("tau{i}")));
        names.extend((1..=n).map(|i| format!("i{i}")));
        names.push("p_w".into());
        if self.reference.is_some() {
            names.extend(["x_ref_m", "y_ref_m", "theta_ref_rad", "u_v"].map(String::from));
            names.extend((1..=n).map(|i| format!("d{i}")));
        }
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
