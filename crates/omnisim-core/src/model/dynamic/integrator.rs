//! The integrator: classic fixed-step RK4, with the step chosen from the fastest mode of
//! the linearised model unless the request fixes it.
//!
//! Why RK4 and not an exponential or semi-implicit scheme: the stiff parts of this model
//! are not only the electrical time constant L/R (0.5-2 ms for the papers' motors) but
//! also the regularised friction at rest (`tanh(v/v_ε)` has slope F/v_ε: for paper A's
//! 3 kg robot the yaw mode decays at ~6 000 s⁻¹) and the PI loop; an exponential step for
//! the current alone would leave those explicit. All of them are modest (≤ 10⁴ s⁻¹), so a
//! fourth-order explicit method at a step below its stability limit (|λ h| ≤ 2.78 on the
//! negative real axis) is both stable and accurate: we take `h ≤ 1/ρ`, ρ the spectral
//! radius of the Jacobian at rest with every sign at its steepest, which keeps every mode
//! in RK4's accurate region (|R(λh) − e^{λh}| < 0.01), and `h ≤ 1 ms` so that the
//! trajectory's kinks and the idle switches at each stop are resolved. Halving this step
//! changes mean currents by far less than 0.5 % (tests/dynamic.rs).

use nalgebra::DMatrix;

/// The longest default step, s.
pub const MAX_DEFAULT_STEP_S: f64 = 1e-3;

/// A first-order system x' = f(t, x).
pub trait System {
    fn rates(&mut self, t_s: f64, x: &[f64], dx: &mut [f64]);
}

/// RK4 with its stage buffers, allocated once.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    pub fn new(dim: usize) -> Rk4 {
        let v = || vec![0.0; dim];
        Rk4 {
            k1: v(),
            k2: v(),
            k3: v(),
            k4: v(),
            tmp: v(),
        }
    }

    /// Advances x from t to t + h.
    pub fn step<S: System>(&mut self, sys: &mut S, t_s: f64, h_s: f64, x: &mut [f64]) {
        let half = 0.5 * h_s;
        sys.rates(t_s, x, &mut self.k1);
        for ((o, x), k) in self.tmp.iter_mut().zip(x.iter()).zip(&self.k1) {
            *o = x + half * k;
        }
        sys.rates(t_s + half, &self.tmp, &mut self.k2);
        for ((o, x), k) in self.tmp.iter_mut().zip(x.iter()).zip(&self.k2) {
            *o = x + half * k;
        }
        sys.rates(t_s + half, &self.tmp, &mut self.k3);
        for ((o, x), k) in self.tmp.iter_mut().zip(x.iter()).zip(&self.k3) {
            *o = x + h_s * k;
        }
        sys.rates(t_s + h_s, &self.tmp, &mut self.k4);
        let sixth = h_s / 6.0;
        for (i, x) in x.iter_mut().enumerate() {
            *x += sixth * (self.k1[i] + 2.0 * (self.k2[i] + self.k3[i]) + self.k4[i]);
        }
    }
}

/// The spectral radius of a square Jacobian, s⁻¹: the largest |λ|, or the largest
/// absolute row sum (Gershgorin's bound, never smaller) if the eigenvalues fail.
pub fn spectral_radius(jacobian: &DMatrix<f64>) -> f64 {
    let bound = jacobian
        .row_iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    match jacobian.clone().try_schur(1e-12, 10_000) {
        Some(schur) => {
            let radius = schur
                .complex_eigenvalues()
                .iter()
                .map(|c| c.norm())
                .fold(0.0, f64::max);
            if radius.is_finite() { radius } else { bound }
        }
        None => bound,
    }
}

/// The step for a system whose fastest mode is `radius_per_s`, s.
pub fn default_step_s(radius_per_s: f64) -> f64 {
    if radius_per_s > 0.0 && radius_per_s.is_finite() {
        MAX_DEFAULT_STEP_S.min(1.0 / radius_per_s)
    } else {
        MAX_DEFAULT_STEP_S
    }
}
