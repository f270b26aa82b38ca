//! Energy-optimal motion (MODEL.md 11, issue 27): the optimiser against the closed-form
//! straight-line reference, never beaten by the section-6 trapezoid on any bundled
//! scenario, checked by the dynamic model, and refusing an infeasible time by naming the
//! limit that binds.

use omnisim::model::trajectory::DrivingMode;
use omnisim::model::trajectory::Trajectory;
use omnisim::optimal::{EnergyLimits, EnergyPlan, HeadingChoice, PlanRequest, optimise};
use omnisim::scenarios::{self, Scenario};
use omnisim::simulation::{ModelKind, SimRequest, simulate};
use serde_json::json;

fn request(scenario: &Scenario, time_s: Option<f64>) -> PlanRequest {
    PlanRequest {
        robot: scenario.robot.clone(),
        path: scenario.trajectory.clone(),
        limits: None,
        time_s,
        front_points: Some(5),
        friction: scenario.friction,
        sample_hz: Some(1000.0),
        dynamic_check: Some(false),
        heading: None,
    }
}

/// The section-6 trapezoid's own duration of a scenario's trajectory.
fn trapezoid_s(scenario: &Scenario) -> f64 {
    Trajectory::from_json(&scenario.trajectory)
        .unwrap()
        .duration_s()
}

fn commanded_vx(plan: &EnergyPlan) -> Vec<(f64, f64)> {
    plan.trajectory["commanded"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["t_s"].as_f64().unwrap(), c["vx_m_s"].as_f64().unwrap()))
        .collect()
}

// The reference of MODEL.md 11. A Mecanum robot (rectangular layout, β = 0,
// γ = ∓45°) drives 1 m straight forward with the seed friction law: the body force is
// Fx = F + m a with F = μr m g cos 45° (MODEL.md 3, the Mecanum row; vy = ω = 0, so Fy =
// Mz = 0). MODEL.md 2: J's first row is (r/4)(1, 1, 1, 1), so each wheel's torque is
// τ = (r/4)(F + m a) + I_w φ̈ with φ̈ = a / r and I_w = ½ m_w r² (MODEL.md 4 step 4; no
// rotor inertia, gear ratio 1): τ = (r/4)(F + (m + 2 m_w) a). With I0 = 0 and b = 0 the
// current is I = τ / Kt = c (F + m_e a) per motor, c = r / (4 Kt), m_e = m + 2 m_w.
// Bus power with regeneration: Σ (Ke φ̇ I + R I²) = (Ke / Kt)(F + m_e a) v
// + 4 R c² (F + m_e a)², so E = (Ke / Kt) F D + 4 R c² (F² T + m_e² ∫a² dt): the back-EMF
// part is the friction work (the kinetic part telescopes rest to rest) and the rest is the
// four motors' copper loss R c² (F² T + m_e² ∫a²) each.
const MASS: f64 = 10.0;
const WHEEL_MASS: f64 = 0.5;
const RADIUS: f64 = 0.05;
const KT: f64 = 0.5;
const KE: f64 = 0.05;
const R: f64 = 2.0;
const MU_R: f64 = 0.05;
const D: f64 = 1.0;

fn reference_request(time_s: Option<f64>) -> PlanRequest {
    PlanRequest {
        robot: json!({
            "mass_kg": MASS,
            "layout": {"type": "mecanum_rect", "lx_m": 0.1, "ly_m": 0.1,
                       "wheel_radius_m": RADIUS, "wheel_mass_kg": WHEEL_MASS},
            "friction": {"mu_rolling": MU_R, "mu_sliding": 0.3},
            "motor": {"kt_nm_per_a": KT, "ke_v_s_per_rad": KE, "resistance_ohm": R,
                      "no_load_current_a": 0.0, "viscous_nm_s_per_rad": 0.0},
            "supply_v": 12.0
        }),
        // v_max 0.5 m/s and a_max 0.5 m/s² on 1 m: the trapezoid accelerates for 1 s,
        // cruises 1 s and brakes 1 s, a third of T each, and keeps those thirds when
        // time-scaled to any T.
        path: json!({"mode": "omni", "segments": [{"type": "line", "length_m": D}]}),
        limits: Some(EnergyLimits {
            v_max_m_s: 0.5,
            a_max_m_s2: 0.5,
            omega_max_rad_s: 1.0,
            alpha_max_rad_s2: 2.0,
            peak_current_a: None,
            regeneration: true,
        }),
        time_s,
        front_points: Some(3),
        friction: Some(omnisim::model::friction::FrictionModel::Seed),
        sample_hz: Some(1000.0),
        dynamic_check: Some(false),
        heading: None,
    }
}

struct Reference {
    f: f64,
    m_e: f64,
    copper: f64,
}

impl Reference {
    fn new() -> Reference {
        let f = MU_R * MASS * 9.81 * std::f64::consts::FRAC_1_SQRT_2;
        let c = RADIUS / (4.0 * KT);
        Reference {
            f,
            m_e: MASS + 2.0 * WHEEL_MASS,
            copper: 4.0 * R * c * c,
        }
    }
    /// The copper loss of a bus energy: E − (Ke/Kt) F D.
    fn copper_of(&self, bus_j: f64) -> f64 {
        bus_j - KE / KT * self.f * D
    }
    fn copper_at(&self, time_s: f64, int_a2: f64) -> f64 {
        self.copper * (self.f * self.f * time_s + self.m_e * self.m_e * int_a2)
    }
}

#[test]
fn the_straight_line_reference_is_reproduced() {
    let r = Reference::new();
    let t = 4.0;
    let plan = optimise(&reference_request(Some(t)), &|_| {}).unwrap();
    assert!((plan.time_s - t).abs() < 1e-6, "{}", plan.time_s);
    assert!(
        (plan.fastest_s - 3.0).abs() < 1e-9,
        "the trapezoid under the limits"
    );

    // The optimum: copper loss R c² (F² T + m_e² · 12 D²/T³) per motor, within 0.5 %.
    let optimum = r.copper_at(t, 12.0 * D * D / t.powi(3));
    let got = r.copper_of(plan.energy_j);
    println!(
        "reference: optimum copper {got:.6} J vs {optimum:.6} J ({:+.4} %)",
        100.0 * (got / optimum - 1.0)
    );
    assert!(
        (got / optimum - 1.0).abs() < 0.005,
        "optimal copper loss {got} J vs {optimum} J"
    );
    // The trapezoid with a third of T accelerating: 13.5 D²/T³.
    let trapezoid = r.copper_at(t, 13.5 * D * D / t.powi(3));
    let base = r.copper_of(plan.baseline.energy_j);
    println!(
        "reference: trapezoid copper {base:.6} J vs {trapezoid:.6} J ({:+.4} %)",
        100.0 * (base / trapezoid - 1.0)
    );
    assert!(
        (base / trapezoid - 1.0).abs() < 0.005,
        "trapezoid copper loss {base} J vs {trapezoid} J"
    );
    assert!(plan.energy_j < plan.baseline.energy_j);

    // The profile is the parabola v(t) = 6 D t (T − t) / T³, within 1 % of its peak.
    let peak = 1.5 * D / t;
    let worst = commanded_vx(&plan)
        .iter()
        .map(|&(tk, v)| (v - 6.0 * D * tk * (t - tk) / t.powi(3)).abs())
        .fold(0.0, f64::max);
    println!("reference: off the parabola by at most {worst:.2e} m/s (peak {peak} m/s)");
    assert!(worst < 0.01 * peak, "off the parabola by {worst} m/s");

    // T* = (36 m_e² D² / F²)^(1/4), within 1 %.
    let t_star = (36.0 * r.m_e * r.m_e * D * D / (r.f * r.f)).powf(0.25);
    println!(
        "reference: T* {:.5} s vs {t_star:.5} s ({:+.4} %)",
        plan.t_star_s,
        100.0 * (plan.t_star_s / t_star - 1.0)
    );
    assert!(
        (plan.t_star_s / t_star - 1.0).abs() < 0.01,
        "T* {} s vs {t_star} s",
        plan.t_star_s
    );
}

#[test]
fn without_a_budget_the_plan_takes_t_star_and_the_front_falls_to_it() {
    let plan = optimise(&reference_request(None), &|_| {}).unwrap();
    assert!((plan.time_s - plan.t_star_s).abs() < 1e-6);
    assert_eq!(plan.front.len(), 3);
    assert!((plan.front[0].time_s - plan.fastest_s).abs() < 1e-6);
    assert!((plan.front[2].time_s - plan.t_star_s).abs() < 1e-6);
    for w in plan.front.windows(2) {
        assert!(
            w[1].time_s > w[0].time_s && w[1].energy_j <= w[0].energy_j,
            "{:?}",
            plan.front
        );
    }
    // A budget beyond T* is not used: resting costs nothing, creeping costs copper.
    let long = optimise(&reference_request(Some(2.0 * plan.t_star_s)), &|_| {}).unwrap();
    assert!((long.time_s - plan.t_star_s).abs() < 1e-6);
    assert!(
        long.warnings
            .iter()
            .any(|w| w.contains("longer than the energy-optimal"))
    );
}

#[test]
fn no_bundled_scenario_is_driven_cheaper_by_the_trapezoid() {
    let all = scenarios::all();
    assert!(all.len() >= 10);
    for scenario in &all {
        let own = trapezoid_s(scenario);
        // At the trapezoid's own time (the fastest under v and a limits, so its profile is
        // the only one possible there), and with a quarter more time.
        for t in [own, 1.25 * own] {
            let plan = optimise(&request(scenario, Some(t)), &|_| {})
                .unwrap_or_else(|e| panic!("{}: {e}", scenario.name));
            assert!((plan.time_s - t).abs() < 1e-6 * t || plan.time_s < t);
            assert!((plan.baseline.time_s - plan.time_s).abs() < 1e-6 * t);
            // Tolerance: the rounding of the two samplings, 1e-6 of the energy.
            assert!(
                plan.energy_j <= plan.baseline.energy_j * (1.0 + 1e-6),
                "{} at {t} s: optimum {} J, trapezoid {} J",
                scenario.name,
                plan.energy_j,
                plan.baseline.energy_j
            );
            println!(
                "{:36} T {:6.2} s: optimum {:8.3} J, trapezoid {:8.3} J, saving {:5.2} %, T* {:6.2} s",
                scenario.name,
                t,
                plan.energy_j,
                plan.baseline.energy_j,
                plan.saving_pct,
                plan.t_star_s
            );
        }
    }
}

/// Tolerance of the dynamic check: 5 %. The dynamic model adds what the quasi-static one
/// leaves out (the PI's tracking error, the inductance, the regularised friction sign); on
/// these smooth profiles they move the bus energy by well under that.
#[test]
fn the_dynamic_model_agrees_with_the_quasi_static_estimate() {
    for name in [
        "paperC-omni-square",
        "paperC-mecanum-square",
        "paperA-mecanum-forward",
    ] {
        let scenario = scenarios::find(name).unwrap();
        let mut req = request(&scenario, Some(1.2 * trapezoid_s(&scenario)));
        req.dynamic_check = Some(true);
        let plan = optimise(&req, &|_| {}).unwrap();
        let check = plan.dynamic_check.expect("a dynamic check");
        println!(
            "{name}: dynamic {:.3} J vs quasi-static {:.3} J ({:+.2} %)",
            check.energy_j, plan.energy_j, check.deviation_pct
        );
        assert!(
            check.deviation_pct.abs() < 5.0,
            "{name}: dynamic {} J vs quasi-static {} J ({:+.2} %)",
            check.energy_j,
            plan.energy_j,
            check.deviation_pct
        );
        // The plan is a trajectory a run accepts as it is, and it closes the path.
        let run = simulate(&SimRequest {
            robot: scenario.robot.clone(),
            trajectory: plan.trajectory.clone(),
            model: Some(ModelKind::QuasiStatic),
            friction: scenario.friction,
            supply_v: None,
            sample_hz: Some(1000.0),
            mode: None,
            dynamic: None,
        })
        .unwrap();
        let reference = simulate(&scenario.request()).unwrap();
        let (n, m) = (run.series.len() - 1, reference.series.len() - 1);
        let miss = (run.series.x_m[n] - reference.series.x_m[m])
            .hypot(run.series.y_m[n] - reference.series.y_m[m]);
        assert!(
            miss < 1e-3,
            "{name}: the plan ends {miss} m from the path's end"
        );
    }
}

#[test]
fn an_infeasible_time_names_the_binding_limit() {
    let scenario = scenarios::find("paperC-omni-square").unwrap();
    let err = optimise(&request(&scenario, Some(9.0)), &|_| {}).unwrap_err();
    let text = err.to_string();
    assert_eq!(err.path(), "time_s", "{text}");
    assert!(
        text.contains("below the fastest feasible 10.00 s")
            && text.contains("speed limit")
            && text.contains("segment"),
        "{text}"
    );

    // A peak current below what a_max needs: the current binds, and the fastest time grows.
    let mut req = request(&scenario, Some(10.0));
    req.limits = Some(EnergyLimits {
        v_max_m_s: 0.5,
        a_max_m_s2: 1.0,
        omega_max_rad_s: 1.0,
        alpha_max_rad_s2: 2.0,
        peak_current_a: Some(0.8),
        regeneration: false,
    });
    let text = optimise(&req, &|_| {}).unwrap_err().to_string();
    println!("{text}");
    assert!(text.contains("peak current limit (0.8 A"), "{text}");

    // Time spent on the speed limit is the acceleration's on a short path.
    let mut req = reference_request(Some(1.0));
    req.path =
        json!({"segments": [{"type": "line", "length_m": 0.1}, {"type": "line", "length_m": 0.4}]});
    let text = optimise(&req, &|_| {}).unwrap_err().to_string();
    assert!(
        text.contains("acceleration limit (a_max 0.5 m/s²) binds on segment 1"),
        "{text}"
    );
}

#[test]
fn a_commanded_path_is_refused() {
    let mut req = reference_request(None);
    req.path = json!({"commanded": [{"t_s": 0.0, "vx_m_s": 0.0}, {"t_s": 1.0, "vx_m_s": 0.1}]});
    let err = optimise(&req, &|_| {}).unwrap_err();
    assert_eq!(err.path(), "path.commanded");
}

/// Paper C's square on both robots: the least energy at the seeds' time (their own
/// trapezoid, 0.5 m/s and 1 m/s², 10 s), the saving against the seeds' profile, T*, and
/// the omni/Mecanum ratio, each at its own best.
#[test]
fn paper_c_square_figures() {
    let mut best = Vec::new();
    for name in ["paperC-omni-square", "paperC-mecanum-square"] {
        let scenario = scenarios::find(name).unwrap();
        let seeds = trapezoid_s(&scenario);
        let at_seeds = optimise(&request(&scenario, Some(seeds)), &|_| {}).unwrap();
        let mut free = request(&scenario, None);
        free.front_points = Some(5);
        let at_best = optimise(&free, &|_| {}).unwrap();
        println!(
            "{name}: at the seeds' {seeds:.2} s: {:.3} J bus (papers' U·Σ|I| {:.3} J), seeds' profile \
             {:.3} J, saving {:.3} %; T* {:.2} s: {:.3} J, trapezoid at T* {:.3} J, saving {:.2} %; \
             front {:?}",
            at_seeds.energy_j,
            at_seeds.papers_estimate_j,
            at_seeds.baseline.energy_j,
            at_seeds.saving_pct,
            at_best.t_star_s,
            at_best.energy_j,
            at_best.baseline.energy_j,
            at_best.saving_pct,
            at_best
                .front
                .iter()
                .map(|p| (format!("{:.2}", p.time_s), format!("{:.2}", p.energy_j)))
                .collect::<Vec<_>>()
        );
        assert!(at_seeds.saving_pct > -1e-4);
        assert!(at_best.t_star_s > seeds && at_best.energy_j < at_seeds.energy_j);
        best.push(at_best.energy_j);
    }
    println!(
        "omni / Mecanum at each one's best: {:.3}",
        best[0] / best[1]
    );
    assert!(
        best[0] > best[1],
        "the Mecanum robot is the cheaper on paper C's square"
    );
}

#[test]
fn regeneration_returns_braking_energy_and_progress_rises_to_one() {
    let scenario = scenarios::find("paperC-mecanum-square").unwrap();
    let mut req = request(&scenario, Some(12.0));
    let seen = std::cell::RefCell::new(Vec::new());
    let off = optimise(&req, &|f| seen.borrow_mut().push(f)).unwrap();
    let seen = seen.into_inner();
    assert!(seen.windows(2).all(|w| w[1] >= w[0]), "{seen:?}");
    assert_eq!(seen.last(), Some(&1.0));
    req.limits = Some(EnergyLimits {
        v_max_m_s: 0.5,
        a_max_m_s2: 1.0,
        omega_max_rad_s: 1.0,
        alpha_max_rad_s2: 2.0,
        peak_current_a: None,
        regeneration: true,
    });
    let on = optimise(&req, &|_| {}).unwrap();
    assert!(
        on.energy_j < off.energy_j,
        "{} vs {}",
        on.energy_j,
        off.energy_j
    );
    assert!(on.baseline.energy_j < off.baseline.energy_j);
    assert!(on.energy_j <= on.baseline.energy_j);
}

/// Every kind of segment (a line, an arc whose heading follows the tangent, a rotation in
/// place, a hold, a line to a point with its inserted turn) on a skid-steer robot with a
/// gearbox: the budget is met, the holds keep their time, the trapezoid does not win, and
/// the plan ends where the path does.
#[test]
fn every_segment_kind_is_retimed_and_the_path_is_kept() {
    let scenario = scenarios::find("example-skid2-field-square").unwrap();
    let path = json!({
        "mode": "differential",
        "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0, "omega_max_rad_s": 1.0, "alpha_max_rad_s2": 2.0},
        "segments": [
            {"type": "line", "length_m": 1.0},
            {"type": "arc", "radius_m": 0.8, "angle_deg": 90.0},
            {"type": "hold", "duration_s": 1.5},
            {"type": "rotate", "angle_deg": -45.0},
            {"type": "line", "dx_m": -0.5, "dy_m": 0.5}
        ]
    });
    let own = Trajectory::from_json(&path).unwrap().duration_s();
    let mut req = request(&scenario, None);
    req.path = path.clone();
    let t_star = optimise(&req, &|_| {}).unwrap().t_star_s;
    assert!(t_star > own);
    let budget = 0.5 * (own + t_star);
    req.time_s = Some(budget);
    let plan = optimise(&req, &|_| {}).unwrap();
    assert!(
        (plan.time_s - budget).abs() < 1e-6,
        "{} vs {budget}",
        plan.time_s
    );
    assert!(
        plan.energy_j < plan.baseline.energy_j,
        "{} vs {}",
        plan.energy_j,
        plan.baseline.energy_j
    );
    // The hold: 1.5 s at rest somewhere in the plan.
    let commanded = plan.trajectory["commanded"].as_array().unwrap();
    let at_rest: f64 = commanded
        .windows(2)
        .filter(|w| {
            w.iter()
                .all(|c| c["vx_m_s"] == 0.0 && c["omega_rad_s"] == 0.0)
        })
        .map(|w| w[1]["t_s"].as_f64().unwrap() - w[0]["t_s"].as_f64().unwrap())
        .sum();
    assert!((at_rest - 1.5).abs() < 2e-3, "{at_rest} s at rest");
    let run = |trajectory: serde_json::Value| {
        simulate(&SimRequest {
            robot: scenario.robot.clone(),
            trajectory,
            model: Some(ModelKind::QuasiStatic),
            friction: scenario.friction,
            supply_v: None,
            sample_hz: Some(1000.0),
            mode: None,
            dynamic: None,
        })
        .unwrap()
    };
    let (a, b) = (run(plan.trajectory.clone()), run(path));
    let (n, m) = (a.series.len() - 1, b.series.len() - 1);
    let miss = (a.series.x_m[n] - b.series.x_m[m]).hypot(a.series.y_m[n] - b.series.y_m[m]);
    let turn = (a.series.theta_rad[n] - b.series.theta_rad[m]).abs();
    assert!(
        miss < 2e-3 && turn < 2e-3,
        "ends {miss} m and {turn} rad off"
    );
}

use crate::common;

/// Issue 27 over HTTP: `POST /api/plans/energy` answers the plan (stored, and read back by
/// `GET /api/plans/energy/{id}`), its profile runs as it is, and a budget below the
/// fastest feasible time is a 422 naming the binding limit.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_energy_plan_is_computed_stored_and_its_profile_runs() {
    let app = common::spawn_app();
    let body = serde_json::json!({"scenario": "paperC-mecanum-square", "time_s": 12.0,
        "front": {"points": 5}, "sample_hz": 200, "dynamic_check": false});
    let answer = app.post_json("/api/plans/energy", &body).await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let plan = answer.json();
    let (e, base) = (
        plan["energy_j"].as_f64().unwrap(),
        plan["baseline"]["energy_j"].as_f64().unwrap(),
    );
    assert!(
        e <= base * (1.0 + 1e-6),
        "optimum {e} J vs trapezoid {base} J"
    );
    assert!(plan["saving_pct"].as_f64().unwrap() >= -1e-4);
    assert_eq!(plan["front"].as_array().unwrap().len(), 5);
    let id = plan["id"].as_str().unwrap();
    let stored = app.get(&format!("/api/plans/energy/{id}")).await;
    assert_eq!(stored.status, 200);
    assert_eq!(stored.json()["energy_j"], plan["energy_j"]);
    let run = app
        .post_json(
            "/api/runs",
            &serde_json::json!({"scenario": "paperC-mecanum-square", "trajectory": plan["trajectory"], "sample_hz": 200}),
        )
        .await;
    assert_eq!(run.status, 202, "{}", run.text);
    let too_fast = app
        .post_json(
            "/api/plans/energy",
            &serde_json::json!({"scenario": "paperC-mecanum-square", "time_s": 5.0, "dynamic_check": false}),
        )
        .await;
    assert_eq!(too_fast.status, 422, "{}", too_fast.text);
    assert!(
        too_fast.text.contains("fastest feasible"),
        "{}",
        too_fast.text
    );
    assert_eq!(too_fast.error_path(), "time_s");
    let bad = app
        .post_json(
            "/api/plans/energy",
            &serde_json::json!({"scenario": "paperC-mecanum-square", "front": {"points": 1}}),
        )
        .await;
    assert_eq!(bad.status, 422);
    assert_eq!(bad.error_path(), "front.points");
}

/// Issue 27 item 1: a holonomic robot's heading per segment (held, or facing the direction
/// of motion with the turns that needs). On paper C's square, for both robots, at 1.25×
/// and 1.5× the seeds' time and without a budget, the chosen heading is never worse than
/// either fixed choice (the path's heading held on every side; facing every side) at the
/// same time, it is the least of the assignments it reports, and the baseline stays the
/// path's own trapezoid.
#[test]
fn the_chosen_heading_is_never_worse_than_a_fixed_one() {
    for name in ["paperC-omni-square", "paperC-mecanum-square"] {
        let scenario = scenarios::find(name).unwrap();
        let seeds = trapezoid_s(&scenario);
        for budget in [Some(1.25 * seeds), Some(1.5 * seeds), None] {
            let mut req = request(&scenario, budget);
            req.front_points = Some(2);
            let best = optimise(&req, &|_| {}).unwrap();
            let report = best.heading.as_ref().expect("a heading report");
            assert_eq!(report.path_modes.len(), 4);
            let least = report
                .candidates
                .iter()
                .map(|c| c.energy_j)
                .fold(f64::INFINITY, f64::min);
            assert_eq!(report.candidates[0].energy_j, least);
            assert_eq!(report.candidates[0].modes, report.modes);
            let mut fixed = Vec::new();
            for mode in ["omni", "differential"] {
                let mut r = req.clone();
                r.heading = Some(HeadingChoice::Path);
                r.path["mode"] = json!(mode);
                match optimise(&r, &|_| {}) {
                    Ok(plan) => fixed.push((mode, plan)),
                    Err(e) if e.path() == "time_s" => println!("{name}: {mode} infeasible: {e}"),
                    Err(e) => panic!("{name} {mode}: {e}"),
                }
            }
            assert!(!fixed.is_empty());
            for (mode, plan) in &fixed {
                println!(
                    "{name} budget {budget:?}: best {:.3} J at {:.2} s ({:?}); {mode} {:.3} J at {:.2} s",
                    best.energy_j, best.time_s, report.modes, plan.energy_j, plan.time_s
                );
                if budget.is_some_and(|t| plan.time_s < t - 1e-6 || best.time_s < t - 1e-6) {
                    // One of them arrives at its T* before the budget: each at its least.
                    assert!(best.energy_j <= plan.energy_j * (1.0 + 1e-9));
                    continue;
                }
                assert!(
                    best.energy_j <= plan.energy_j * (1.0 + 1e-9),
                    "{name} {budget:?}: best {} J, fixed {mode} {} J",
                    best.energy_j,
                    plan.energy_j
                );
            }
            // The baseline is the path's (heading held) trapezoid at the plan's time.
            let held = fixed.iter().find(|(m, _)| *m == "omni").map(|(_, p)| p);
            if let Some(held) = held
                && (held.time_s - best.time_s).abs() < 1e-6
            {
                assert!((held.baseline.energy_j - best.baseline.energy_j).abs() < 1e-9);
            }
        }
    }
}

/// Where the heading pays: a Mecanum robot pays more sideways than forward (MODEL.md 3: its
/// rollers; paper C's robots run the contact model), so on a long sideways line it turns to
/// face it (a quarter turn there and one back, as the path restores its heading), while on
/// a short one the two turns cost more than the sideways surcharge saves. An omni robot
/// with its wheels at 45° pays about the same either way, so turning is pure cost.
#[test]
fn a_mecanum_robot_turns_to_face_a_long_sideways_line_an_omni_robot_does_not() {
    let path = |dy: f64| {
        json!({"mode": "omni",
            "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0, "omega_max_rad_s": 1.0, "alpha_max_rad_s2": 2.0},
            "segments": [{"type": "line", "dx_m": 0.0, "dy_m": dy}]})
    };
    for (name, dy, want) in [
        ("paperC-mecanum-square", 30.0, DrivingMode::Differential),
        ("paperC-mecanum-square", 1.0, DrivingMode::Omni),
        ("paperC-omni-square", 30.0, DrivingMode::Omni),
        ("paperC-omni-square", 1.0, DrivingMode::Omni),
    ] {
        let scenario = scenarios::find(name).unwrap();
        let mut req = request(&scenario, None);
        req.front_points = Some(2);
        req.path = path(dy);
        let plan = optimise(&req, &|_| {}).unwrap();
        let report = plan.heading.expect("a heading report");
        println!("{name} {dy} m: {:?}", report.candidates);
        assert_eq!(
            report.modes,
            vec![want],
            "{name} {dy} m: {:?}",
            report.candidates
        );
        assert_eq!(report.candidates.len(), 2);
        // Facing the line: the plan turns (ω ≠ 0 somewhere), holding: it never does.
        let turns = plan.trajectory["commanded"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["omega_rad_s"].as_f64().unwrap().abs() > 1e-9);
        assert_eq!(turns, want == DrivingMode::Differential, "{name} {dy} m");
    }
}
