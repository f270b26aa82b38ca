//! Uncertainty at the optimum (MODEL.md 10): `Cov(p̂) ≈ σ̂² (JᵀJ)⁻¹` with
//! `σ̂² = ‖r‖² / (N − rank)`, standard errors, the correlation matrix, and honest answers
//! for what the data do not determine: the rank comes from an SVD of the column-scaled
//! Jacobian with a relative threshold ([`RANK_TOLERANCE`]); a parameter with a share in a
//! direction below it gets no standard error and is named, and the combinations the data
//! do determine are reported with their σ. Priors enter as rows of the Jacobian (a prior
//! of standard deviation sd is an observation of the parameter with σ̂/sd weight), so that
//! σ̂² (JᵀJ)⁻¹ is the posterior covariance.

use nalgebra::DMatrix;

use super::{CONDITION_LIMIT, CORRELATION_LIMIT, Combination, RANK_TOLERANCE};

pub struct Uncertainty {
    pub std_error: Vec<Option<f64>>,
    pub correlation: Vec<Vec<Option<f64>>>,
    pub condition_number: Option<f64>,
    pub combinations: Vec<Combination>,
    pub sigma: f64,
    /// Directions of the parameters the data (and priors) determine.
    pub rank: usize,
    pub warnings: Vec<String>,
}

/// A parameter whose share (squared) in the undetermined directions exceeds this is not
/// determined.
const UNDETERMINED_SHARE: f64 = 0.01;

/// `c₁·a + c₂·b = value`, the coefficients rounded for reading.
fn expression(parts: &[(f64, &str)]) -> String {
    let mut out = String::new();
    for (i, (c, name)) in parts.iter().enumerate() {
        let sign = if *c < 0.0 { "−" } else { "+" };
        if i == 0 {
            if *c < 0.0 {
                out.push('−');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        if (c.abs() - 1.0).abs() > 1e-12 {
            out.push_str(&format!("{:.4}·", c.abs()));
        }
        out.push_str(name);
    }
    out
}

/// `jac` is N × n (the data's residuals by parameters, in the parameters' own units), `r`
/// the data's residuals and `p` the values at the optimum, `labels` the parameters'
/// names, `prior_sd` each parameter's prior standard deviation. With `stated` (residuals
/// already divided by stated uncertainties) σ̂ is at least 1: a scatter below the stated
/// uncertainties does not make the values better known than those say.
pub fn uncertainty(
    jac: &DMatrix<f64>,
    r: &[f64],
    p: &[f64],
    labels: &[String],
    prior_sd: &[Option<f64>],
    stated: bool,
) -> Uncertainty {
    let (m, n) = jac.shape();
    let mut warnings = Vec::new();
    let ss: f64 = r.iter().map(|x| x * x).sum();
    let data_rank = rank_of(jac).0;
    let dof = m.saturating_sub(data_rank);
    let mut sigma2 = if dof > 0 {
        ss / dof as f64
    } else {
        warnings.push(format!(
            "{m} residuals for {data_rank} determined directions: no degree of freedom is left \
             to estimate σ from the residuals, so the standard errors take σ = 1 (the stated \
             uncertainties)"
        ));
        1.0
    };
    if stated {
        sigma2 = sigma2.max(1.0);
    }
    let sigma = sigma2.sqrt();
    // The Jacobian with the priors' rows.
    let n_prior = prior_sd.iter().flatten().count();
    let mut aug = DMatrix::zeros(m + n_prior, n);
    aug.rows_mut(0, m).copy_from(jac);
    let mut row = m;
    for (j, sd) in prior_sd.iter().enumerate() {
        if let Some(sd) = sd {
            aug[(row, j)] = sigma / sd;
            row += 1;
        }
    }
    let d: Vec<f64> = (0..n).map(|j| aug.column(j).norm()).collect();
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
    let mut std_error = vec![None; n];
    let mut cov_full = DMatrix::<f64>::from_element(n, n, f64::NAN);
    let mut condition_number = None;
    let mut combinations = Vec::new();
    let mut rank = 0;
    if k > 0 {
        let scaled = DMatrix::from_fn(aug.nrows(), k, |a, b| aug[(a, idx[b])] / d[idx[b]]);
        let (r_k, svd) = rank_of(&scaled);
        rank = r_k;
        let s = &svd.0;
        let v = &svd.1; // k × k, columns are the right singular vectors
        let smax = s.iter().cloned().fold(0.0, f64::max);
        let smin = s.iter().cloned().fold(f64::INFINITY, f64::min);
        let cond = if smin > 0.0 {
            (smax / smin).powi(2)
        } else {
            f64::INFINITY
        };
        condition_number = cond.is_finite().then_some(cond);
        let null: Vec<usize> = (0..k).filter(|&c| s[c] < RANK_TOLERANCE * smax).collect();
        let range: Vec<usize> = (0..k).filter(|&c| !null.contains(&c)).collect();
        let mut undetermined = Vec::new();
        for a in 0..k {
            let share: f64 = null.iter().map(|&c| v[(a, c)] * v[(a, c)]).sum();
            if share > UNDETERMINED_SHARE {
                undetermined.push(a);
            }
        }
        if cond > CONDITION_LIMIT {
            let names: Vec<&str> = undetermined
                .iter()
                .map(|&a| labels[idx[a]].as_str())
                .collect();
            warnings.push(format!(
                "JᵀJ is near singular (condition number {}, above {CONDITION_LIMIT:.0e}; the \
                 Jacobian has rank {rank} of {k}): the data do not determine {} separately, so \
                 they get no standard error; fix some of them, give them priors, or add data \
                 that tells them apart",
                if cond.is_finite() {
                    format!("{cond:.2e}")
                } else {
                    "infinite".into()
                },
                if names.is_empty() {
                    "every parameter".to_string()
                } else {
                    names.join(", ")
                }
            ));
        }
        // Covariance over the determined directions only: (JᵀJ)⁺ = D⁻¹ V S⁻² Vᵀ D⁻¹.
        for a in 0..k {
            for b in 0..k {
                let c: f64 = range
                    .iter()
                    .map(|&c| v[(a, c)] * v[(b, c)] / (s[c] * s[c]))
                    .sum();
                let (i, j) = (idx[a], idx[b]);
                cov_full[(i, j)] = sigma2 * c / (d[i] * d[j]);
            }
        }
        for (a, &i) in idx.iter().enumerate() {
            let var = cov_full[(i, i)];
            if !undetermined.contains(&a) && var.is_finite() && var > 0.0 {
                std_error[i] = Some(var.sqrt());
            }
        }
        // What the data do determine, where some parameters are not: each determined
        // direction that involves them, `Σ v_a d_a p_a` with σ = σ̂ / s.
        if !undetermined.is_empty() {
            for &c in &range {
                if !undetermined.iter().any(|&a| v[(a, c)].abs() > 0.1) {
                    continue;
                }
                let parts: Vec<(usize, f64)> = (0..k)
                    .filter(|&a| v[(a, c)].abs() > 0.05)
                    .map(|a| (idx[a], v[(a, c)] * d[idx[a]]))
                    .collect();
                let big = parts.iter().fold(0.0f64, |x, (_, w)| x.max(w.abs()));
                let lead = parts
                    .iter()
                    .find(|(_, w)| w.abs() == big)
                    .map_or(1.0, |(_, w)| w.signum());
                let coefficients: Vec<f64> = parts.iter().map(|(_, w)| w / (big * lead)).collect();
                let names: Vec<String> = parts.iter().map(|(i, _)| labels[*i].clone()).collect();
                let value: f64 = parts
                    .iter()
                    .zip(&coefficients)
                    .map(|((i, _), w)| w * p[*i])
                    .sum();
                let se = sigma / (s[c] * big);
                let text: Vec<(f64, &str)> = coefficients
                    .iter()
                    .zip(&names)
                    .map(|(w, n)| (*w, n.as_str()))
                    .collect();
                let expression = expression(&text);
                warnings.push(format!(
                    "the data determine {expression} = {value:.4e} ± {se:.2e} (1 σ), not each \
                     of its terms"
                ));
                combinations.push(Combination {
                    expression,
                    parameters: names,
                    coefficients,
                    value,
                    std_error: se,
                    correlation: None,
                });
            }
        }
    }
    let mut correlation = vec![vec![None; n]; n];
    for i in 0..n {
        for j in 0..n {
            if let (Some(si), Some(sj)) = (std_error[i], std_error[j]) {
                correlation[i][j] = Some((cov_full[(i, j)] / (si * sj)).clamp(-1.0, 1.0));
            }
        }
    }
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
            let expression = expression(&[(wi, &labels[i]), (wj, &labels[j])]);
            warnings.push(format!(
                "{} and {} are correlated (ρ = {rho:.3}, beyond ±{CORRELATION_LIMIT}): the data \
                 determine {expression} = {value:.4e} ± {std_error:.2e}, not each of them",
                labels[i], labels[j],
            ));
            combinations.push(Combination {
                expression,
                parameters: vec![labels[i].clone(), labels[j].clone()],
                coefficients: vec![wi, wj],
                value,
                std_error,
                correlation: Some(rho),
            });
        }
    }
    Uncertainty {
        std_error,
        correlation,
        condition_number,
        combinations,
        sigma,
        rank,
        warnings,
    }
}

/// The rank of a matrix (singular values above [`RANK_TOLERANCE`] of the largest), with
/// its singular values and right singular vectors (columns of the k × k matrix).
fn rank_of(a: &DMatrix<f64>) -> (usize, (Vec<f64>, DMatrix<f64>)) {
    let k = a.ncols();
    if k == 0 || a.nrows() == 0 {
        return (0, (Vec::new(), DMatrix::zeros(k, k)));
    }
    // Column-scaled, so the threshold does not depend on the parameters' units.
    let d: Vec<f64> = (0..k).map(|j| a.column(j).norm()).collect();
    let scaled = DMatrix::from_fn(a.nrows(), k, |i, j| {
        if d[j] > 0.0 { a[(i, j)] / d[j] } else { 0.0 }
    });
    let svd = nalgebra::linalg::SVD::new(scaled, false, true);
    let s: Vec<f64> = svd.singular_values.iter().cloned().collect();
    let vt = svd.v_t.unwrap_or_else(|| DMatrix::zeros(s.len(), k));
    // SVD of an N × k matrix with N < k gives min(N, k) values: pad with zeros.
    let mut values = vec![0.0; k];
    let mut v = DMatrix::zeros(k, k);
    for (c, sv) in s.iter().enumerate() {
        values[c] = *sv;
        for a in 0..k {
            v[(a, c)] = vt[(c, a)];
        }
    }
    // The padded directions: complete the basis (Gram-Schmidt on the unit vectors).
    let mut filled = s.len();
    for e in 0..k {
        if filled == k {
            break;
        }
        let mut x = nalgebra::DVector::zeros(k);
        x[e] = 1.0;
        for c in 0..filled {
            let col = v.column(c).clone_owned();
            let dot = col.dot(&x);
            x -= col * dot;
        }
        let norm = x.norm();
        if norm > 1e-8 {
            v.column_mut(filled).copy_from(&(x / norm));
            filled += 1;
        }
    }
    let smax = values.iter().cloned().fold(0.0, f64::max);
    let rank = values
        .iter()
        .filter(|&&x| x >= RANK_TOLERANCE * smax && x > 0.0)
        .count();
    (rank, (values, v))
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
        let u = uncertainty(&jac, &r, &[1.0, 2.0], &labels(2), &[None, None], false);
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
        let u = uncertainty(
            &jac,
            &[0.1; 6],
            &[1.0, 1.0, 1.0],
            &labels(3),
            &[None; 3],
            false,
        );
        assert!(u.std_error[2].is_none());
        assert!(
            u.warnings.iter().any(|w| w.contains("near singular")),
            "{:?}",
            u.warnings
        );
        assert!(u.warnings.iter().any(|w| w.contains("no effect")));
    }
}
