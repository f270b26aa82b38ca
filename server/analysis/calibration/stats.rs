//! Uncertainty at the optimum (MODEL.md 10): `Cov(p̂) ≈ σ̂² (JᵀJ)⁻¹` with
//! `σ̂² = ‖r‖² / (N − n_p)`, standard errors, the correlation matrix, and the warnings for
//! parameters the data do not determine (a near-singular JᵀJ, |ρ| > 0.95 pairs), with the
//! combination of a correlated pair that the data do determine.

use nalgebra::{DMatrix, SymmetricEigen};

use super::{CONDITION_LIMIT, CORRELATION_LIMIT, Combination};

pub struct Uncertainty {
    pub std_error: Vec<Option<f64>>,
    pub correlation: Vec<Vec<Option<f64>>>,
    pub condition_number: Option<f64>,
    pub combinations: Vec<Combination>,
    pub sigma: f64,
    pub warnings: Vec<String>,
}

/// `jac` is N × n (residuals by parameters, in the parameters' own units), `r` the
/// residuals and `p` the values at the optimum, `labels` the parameters' names.
pub fn uncertainty(jac: &DMatrix<f64>, r: &[f64], p: &[f64], labels: &[String]) -> Uncertainty {
    let (m, n) = jac.shape();
    let mut warnings = Vec::new();
    let ss: f64 = r.iter().map(|x| x * x).sum();
    let dof = m.saturating_sub(n);
    let sigma2 = if dof > 0 {
        ss / dof as f64
    } else {
        warnings.push(format!(
            "{m} residuals for {n} parameters: no degree of freedom is left to estimate σ from \
             the residuals, so the standard errors take σ = 1 (the stated uncertainties)"
        ));
        1.0
    };
    let jtj = jac.transpose() * jac;
    // Scale to a unit diagonal: the condition number and the singularity test then do not
    // depend on the parameters' units.
    let d: Vec<f64> = (0..n).map(|i| jtj[(i, i)].sqrt()).collect();
    let mut determined = vec![true; n];
    for i in 0..n {
        if !(d[i] > 0.0 && d[i].is_finite()) {
            determined[i] = false;
            warnings.push(format!(
                "{} has no effect on the residuals: the data do not determine it",
                labels[i]
            ));
        }
    }
    let idx: Vec<usize> = (0..n).filter(|&i| determined[i]).collect();
    let k = idx.len();
    let scaled = DMatrix::from_fn(k, k, |a, b| jtj[(idx[a], idx[b])] / (d[idx[a]] * d[idx[b]]));
    let mut std_error = vec![None; n];
    let mut cov_full = DMatrix::<f64>::from_element(n, n, f64::NAN);
    let mut condition_number = None;
    if k > 0 {
        let eig = SymmetricEigen::new(scaled.clone());
        let (mut lmin, mut lmax, mut imin) = (f64::INFINITY, 0.0_f64, 0);
        for (i, &l) in eig.eigenvalues.iter().enumerate() {
            if l < lmin {
                lmin = l;
                imin = i;
            }
            lmax = lmax.max(l);
        }
        let cond = if lmin > 0.0 {
            lmax / lmin
        } else {
            f64::INFINITY
        };
        condition_number = cond.is_finite().then_some(cond);
        if cond > CONDITION_LIMIT {
            let v = eig.eigenvectors.column(imin);
            let mut parts: Vec<(f64, &str)> = (0..k)
                .map(|a| (v[a], labels[idx[a]].as_str()))
                .filter(|(w, _)| w.abs() > 0.1)
                .collect();
            parts.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
            let names: Vec<&str> = parts.iter().map(|(_, n)| *n).collect();
            warnings.push(format!(
                "JᵀJ is near singular (condition number {}, above {CONDITION_LIMIT:.0e}): the \
                 data do not determine {} separately; fix some of them or add data that tells \
                 them apart",
                if cond.is_finite() {
                    format!("{cond:.2e}")
                } else {
                    "infinite".into()
                },
                names.join(", ")
            ));
        }
        // (JᵀJ)⁻¹ = D⁻¹ (scaled)⁻¹ D⁻¹; a pseudo-inverse keeps a singular matrix finite, its
        // meaningless directions flagged above.
        let inv = scaled
            .clone()
            .try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .unwrap_or_else(|| {
                scaled
                    .clone()
                    .pseudo_inverse(1e-14)
                    .unwrap_or_else(|_| DMatrix::zeros(k, k))
            });
        for a in 0..k {
            for b in 0..k {
                let (i, j) = (idx[a], idx[b]);
                cov_full[(i, j)] = sigma2 * inv[(a, b)] / (d[i] * d[j]);
            }
        }
        for &i in &idx {
            let v = cov_full[(i, i)];
            // A zero variance comes from a direction the pseudo-inverse dropped: that
            // parameter is not determined, not known exactly.
            if v.is_finite() && v > 0.0 {
                std_error[i] = Some(v.sqrt());
            }
        }
    }
    let mut correlation = vec![vec![None; n]; n];
    for i in 0..n {
        for j in 0..n {
            if let (Some(si), Some(sj)) = (std_error[i], std_error[j])
                && si > 0.0
                && sj > 0.0
            {
                correlation[i][j] = Some((cov_full[(i, j)] / (si * sj)).clamp(-1.0, 1.0));
            }
        }
    }
    let mut combinations = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let Some(rho) = correlation[i][j] else {
                continue;
            };
            if rho.abs() <= CORRELATION_LIMIT {
                continue;
            }
            // The best-determined combination of the pair: the eigenvector of the smallest
            // variance of their 2×2 covariance block, scaled to a unit coefficient on i.
            let block = nalgebra::Matrix2::new(
                cov_full[(i, i)],
                cov_full[(i, j)],
                cov_full[(j, i)],
                cov_full[(j, j)],
            );
            let eig = nalgebra::SymmetricEigen::new(block);
            let small = if eig.eigenvalues[0] <= eig.eigenvalues[1] {
                0
            } else {
                1
            };
            let w = eig.eigenvectors.column(small);
            let (wi, wj) = if w[0].abs() > 1e-300 {
                (1.0, w[1] / w[0])
            } else {
                (0.0, 1.0)
            };
            let scale = if w[0].abs() > 1e-300 { w[0].abs() } else { 1.0 };
            let var = eig.eigenvalues[small].max(0.0) / (scale * scale);
            let value = wi * p[i] + wj * p[j];
            let std_error = var.sqrt();
            warnings.push(format!(
                "{} and {} are correlated (ρ = {rho:.3}, beyond ±{CORRELATION_LIMIT}): the data \
                 determine {} {} {:.4e}·{} = {:.4e} ± {:.2e}, not each of them",
                labels[i],
                labels[j],
                labels[i],
                if wj < 0.0 { "−" } else { "+" },
                wj.abs(),
                labels[j],
                value,
                std_error
            ));
            combinations.push(Combination {
                parameters: [labels[i].clone(), labels[j].clone()],
                coefficients: [wi, wj],
                value,
                std_error,
                correlation: rho,
            });
        }
    }
    Uncertainty {
        std_error,
        correlation,
        condition_number,
        combinations,
        sigma: sigma2.sqrt(),
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("p{i}")).collect()
    }

    #[test]
    fn a_straight_line_fit_gives_the_textbook_standard_errors() {
        // y = a + b x at x = 0..4, unit residual variance: Cov = σ² (XᵀX)⁻¹.
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let jac = DMatrix::from_fn(5, 2, |i, j| if j == 0 { 1.0 } else { xs[i] });
        let r = [0.5, -0.5, 0.5, -0.5, 0.0];
        let u = uncertainty(&jac, &r, &[1.0, 2.0], &labels(2));
        let s2 = 1.0 / 3.0; // Σr² = 1, N − n = 3
        // (XᵀX)⁻¹ = [[30, -10], [-10, 5]] / 50
        assert!((u.std_error[0].unwrap() - (s2 * 30.0 / 50.0_f64).sqrt()).abs() < 1e-12);
        assert!((u.std_error[1].unwrap() - (s2 * 5.0 / 50.0_f64).sqrt()).abs() < 1e-12);
        let rho = -10.0 / (30.0_f64 * 5.0).sqrt();
        assert!((u.correlation[0][1].unwrap() - rho).abs() < 1e-12);
        assert!(u.warnings.is_empty(), "{:?}", u.warnings);
    }

    #[test]
    fn two_identical_columns_are_flagged_and_a_dead_one_is_undetermined() {
        let jac = DMatrix::from_fn(6, 3, |i, j| match j {
            0 | 1 => 1.0 + i as f64 * 1e-9,
            _ => 0.0,
        });
        let u = uncertainty(&jac, &[0.1; 6], &[1.0, 1.0, 1.0], &labels(3));
        assert!(u.std_error[2].is_none());
        assert!(
            u.warnings.iter().any(|w| w.contains("near singular")),
            "{:?}",
            u.warnings
        );
        assert!(u.warnings.iter().any(|w| w.contains("no effect")));
    }
}
