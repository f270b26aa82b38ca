//! What a plan's figures are: the quasi-static model's own, run on the sampled commanded
//! trajectory (the optimiser's internal model only chooses), its bus energy and the
//! papers' estimate, the thinned profiles, and the commanded and baseline trajectories.

use super::*;

/// Bus energy and the papers' estimate of a quasi-static run.
#[derive(Debug, Clone, Copy)]
pub(super) struct Figures {
    pub(super) bus_j: f64,
    pub(super) papers_j: f64,
}

/// `∫ Σ_k P_k dt`, `P_k = Ke φ̇_k I_k + R I_k²` (clipped at 0 without regeneration), and
/// `U Σ ∫|I_k| dt`, both by the trapezoidal rule.
pub(super) fn figures(series: &Series, robot: &Robot, regen: bool) -> Figures {
    let (ke, r, u) = (robot.motor.ke(), robot.motor.resistance_ohm, robot.supply_v);
    let t = &series.t_s;
    let mut bus = 0.0;
    let mut papers = 0.0;
    for (k, current) in series.current_a.iter().enumerate() {
        let rate = series.motor_wheel_rad_s(k);
        let power = |i: usize| {
            let p = ke * rate[i] * current[i] + r * current[i] * current[i];
            if regen { p } else { p.max(0.0) }
        };
        for i in 1..t.len() {
            let dt = t[i] - t[i - 1];
            bus += 0.5 * (power(i - 1) + power(i)) * dt;
            papers += 0.5 * u * (current[i - 1].abs() + current[i].abs()) * dt;
        }
    }
    Figures {
        bus_j: bus,
        papers_j: papers,
    }
}

pub(super) fn evaluate(
    setup: &Setup,
    trajectory: &Trajectory,
    warnings: &mut Vec<String>,
) -> Result<Figures, ModelError> {
    evaluate_run(setup, trajectory, warnings).map(|(f, _)| f)
}

/// [`evaluate`] with the run's series.
pub(super) fn evaluate_run(
    setup: &Setup,
    trajectory: &Trajectory,
    warnings: &mut Vec<String>,
) -> Result<(Figures, Series), ModelError> {
    let options = QuasiStaticOptions {
        friction: setup.friction,
        sample_hz: setup.sample_hz,
        supply_v: setup.robot.supply_v,
    };
    let run = quasistatic::run(&setup.robot, trajectory, &options)?;
    for w in run.warnings {
        if !warnings.contains(&w) {
            warnings.push(w);
        }
    }
    let f = figures(&run.series, &setup.robot, setup.limits.regeneration);
    Ok((f, run.series))
}

/// A run's series thinned to at most [`PROFILE_POINTS`] samples (every k-th and the last),
/// with the commanded speed and each motor's bus power as [`figures`] integrates it.
pub(super) fn profile_series(
    series: &Series,
    trajectory: &Trajectory,
    robot: &Robot,
    regen: bool,
) -> ProfileSeries {
    let n = series.len();
    if n == 0 {
        return ProfileSeries::default();
    }
    let stride = n.div_ceil(PROFILE_POINTS - 1).max(1);
    let mut picks: Vec<usize> = (0..n).step_by(stride).collect();
    if picks.last() != Some(&(n - 1)) {
        picks.push(n - 1);
    }
    let (ke, r) = (robot.motor.ke(), robot.motor.resistance_ohm);
    let pick = |col: &[f64]| picks.iter().map(|&i| col[i]).collect::<Vec<f64>>();
    let t_s = pick(&series.t_s);
    let twists: Vec<[f64; 3]> = t_s.iter().map(|&t| trajectory.twist_at(t)).collect();
    ProfileSeries {
        speed_m_s: twists.iter().map(|w| w[0].hypot(w[1])).collect(),
        omega_rad_s: twists.iter().map(|w| w[2]).collect(),
        x_m: pick(&series.x_m),
        y_m: pick(&series.y_m),
        theta_rad: pick(&series.theta_rad),
        current_a: series.current_a.iter().map(|c| pick(c)).collect(),
        power_w: (0..series.current_a.len())
            .map(|k| {
                let (current, rate) = (&series.current_a[k], series.motor_wheel_rad_s(k));
                picks
                    .iter()
                    .map(|&i| {
                        let p = ke * rate[i] * current[i] + r * current[i] * current[i];
                        if regen { p } else { p.max(0.0) }
                    })
                    .collect()
            })
            .collect(),
        t_s,
    }
}

/// The profiles as a commanded trajectory document: samples at `sample_hz` and at every
/// block boundary (where the robot is at rest), the body twist along each piece.
pub(super) fn commanded(setup: &Setup, b: &[Vec<f64>]) -> TrajectoryDoc {
    struct Timed {
        t0: f64,
        duration: f64,
        /// Station times (pieces only).
        times: Vec<f64>,
        block: Block,
    }
    let mut timed = Vec::with_capacity(setup.blocks.len());
    let mut t = 0.0;
    for block in &setup.blocks {
        let (duration, times) = match *block {
            Block::Hold(d) => (d, Vec::new()),
            Block::Piece(p) => {
                let piece = &setup.pieces[p];
                let bp = &b[p];
                let mut times = Vec::with_capacity(bp.len());
                let mut acc = 0.0;
                times.push(0.0);
                for j in 0..bp.len() - 1 {
                    acc += 2.0 * (piece.s[j + 1] - piece.s[j])
                        / (bp[j].max(0.0).sqrt() + bp[j + 1].max(0.0).sqrt());
                    times.push(acc);
                }
                (acc, times)
            }
        };
        timed.push(Timed {
            t0: t,
            duration,
            times,
            block: *block,
        });
        t += duration;
    }
    let total = t;
    let hz = setup.sample_hz;
    // The grid k / hz, with the block boundaries (the robot at rest) as knots; a boundary
    // within rounding of a grid instant is that instant, so that the sample there sees the
    // next block's acceleration, as the section-6 trajectory's does.
    let steps = (total * hz - 1e-9).ceil().max(0.0) as usize;
    let mut instants: Vec<f64> = (0..steps).map(|k| k as f64 / hz).collect();
    for block in &timed[1..] {
        let tb = block.t0;
        let k = instants.partition_point(|&x| x < tb);
        let near = |i: usize| instants.get(i).is_some_and(|&x| (x - tb).abs() <= 1e-9);
        if !(near(k) || (k > 0 && near(k - 1))) {
            instants.insert(k, tb);
        }
    }
    // The end: at rest, with a last knot at rest just before it, so that the end sample
    // has no acceleration (MODEL.md 4: the deceleration ends at the segment's last instant).
    let eps = 1e-7;
    if instants.last().is_some_and(|&x| x < total - 2.0 * eps) {
        instants.push(total - eps);
    }
    instants.push(total);
    let mut cursor = 0;
    let samples = instants
        .iter()
        .map(|&tk| {
            while cursor + 1 < timed.len() && tk >= timed[cursor + 1].t0 {
                cursor += 1;
            }
            let block = &timed[cursor];
            let twist = match block.block {
                Block::Hold(..) => [0.0; 3],
                Block::Piece(p) => {
                    let piece = &setup.pieces[p];
                    let bp = &b[p];
                    let tau = (tk - block.t0).clamp(0.0, block.duration);
                    let j = block
                        .times
                        .partition_point(|&x| x <= tau)
                        .clamp(1, bp.len() - 1)
                        - 1;
                    let (v0, v1) = (bp[j].max(0.0).sqrt(), bp[j + 1].max(0.0).sqrt());
                    let ds = piece.s[j + 1] - piece.s[j];
                    let a = (bp[j + 1] - bp[j]) / (2.0 * ds);
                    let dt = tau - block.times[j];
                    let v = (v0 + a * dt).clamp(v0.min(v1), v0.max(v1));
                    let s = (piece.s[j] + v0 * dt + 0.5 * a * dt * dt)
                        .clamp(piece.s[j], piece.s[j + 1]);
                    piece.geometry.state(s, v, a).1
                }
            };
            let twist = if tk >= total - 1.5 * eps {
                [0.0; 3]
            } else {
                twist
            };
            CommandDoc {
                t_s: tk,
                vx_m_s: twist[0],
                vy_m_s: twist[1],
                omega_rad_s: twist[2],
            }
        })
        .collect();
    TrajectoryDoc {
        mode: setup.doc.mode,
        limits: setup.doc.limits,
        start: setup.doc.start,
        segments: Vec::new(),
        commanded: Some(samples),
        restore_heading: setup.doc.restore_heading,
        modes: None,
    }
}
