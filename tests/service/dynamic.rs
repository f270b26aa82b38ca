//! MODEL.md section 5, checked against what must hold: the energy balance, convergence in
//! the step, agreement with the quasi-static model at steady cruise, the DC motor's
//! start, the supply, tracking, and the errors of bad options.

use crate::support;

use omnisim::model::dynamic::control::ControlKind;
use omnisim::model::dynamic::supply::SupplyOptions;
use omnisim::model::dynamic::{
    DynamicOptions, DynamicRun, DynamicRunOptions, ReferenceKind, run, voltage_sweep,
};
use omnisim::model::friction::FrictionModel;
use omnisim::model::quasistatic::{self, QuasiStaticOptions};
use omnisim::model::robot::{GRAVITY_M_S2, Robot};
use omnisim::model::series::Series;
use omnisim::model::trajectory::Trajectory;
use omnisim::scenarios;
use omnisim::simulation::{ModelKind, SimRequest, prepare, simulate};
use serde_json::{Value, json};
use support::{assert_close, traj};

/// The 3 kg robots of papers A and B are stiff at rest (their yaw mode decays at
/// ~15 000 s⁻¹ with v_ε = 1 mm/s, so the automatic step is ~70 µs). The tests that only
/// check orderings on them use v_ε = 5 mm/s, five times the step, to stay fast in debug
/// builds; what they check does not depend on the smoothing.
const LIGHT_ROBOT_SIGN_SPEED_M_S: f64 = 5e-3;

fn options(friction: FrictionModel, dynamic: DynamicOptions) -> DynamicRunOptions {
    DynamicRunOptions {
        friction,
        sample_hz: 1000.0,
        supply_v: 12.0,
        dynamic,
    }
}

/// A robot and trajectory from a bundled scenario.
fn scenario(name: &str) -> (Robot, Trajectory) {
    let s = scenarios::find(name).unwrap();
    let p = prepare(&s.request()).unwrap();
    (p.robot, p.trajectory)
}

/// Paper C's Mecanum robot with the motor changed by `edit`.
fn paper_c_mecanum(edit: impl Fn(&mut Value)) -> Robot {
    let mut doc = scenarios::find("paperC-mecanum-square").unwrap().robot;
    // The energy books below compute the seed friction from these numbers: pin them here
    // rather than follow the bundled scenario's fitted values (issue 14).
    doc["friction"] = json!({"mu_rolling": 0.03, "mu_sliding": 0.04, "mu_roller": 0.042});
    doc["motor"]["kt_nm_per_a"] = json!(0.573);
    doc["motor"]["ke_v_s_per_rad"] = json!(0.573);
    doc["motor"]["no_load_current_a"] = json!(0.03);
    edit(&mut doc["motor"]);
    Robot::from_json(&doc).unwrap()
}

fn square() -> Trajectory {
    traj(json!({"mode": "omni", "segments": [
        {"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
        {"type": "line", "dx_m": -1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": -1.0}]}))
}

fn dynamic(robot: &Robot, t: &Trajectory, o: DynamicRunOptions) -> DynamicRun {
    run(robot, t, &o).unwrap()
}

/// Time average of |x| (trapezoidal).
fn mean_abs(t: &[f64], x: &[f64]) -> f64 {
    let total: f64 = (1..t.len())
        .map(|k| 0.5 * (x[k].abs() + x[k - 1].abs()) * (t[k] - t[k - 1]))
        .sum();
    total / (t[t.len() - 1] - t[0])
}

/// ∫ f(k) dt over the series, trapezoidal.
fn integrate(s: &Series, f: impl Fn(usize) -> f64) -> f64 {
    (1..s.len())
        .map(|k| 0.5 * (f(k) + f(k - 1)) * (s.t_s[k] - s.t_s[k - 1]))
        .sum()
}

fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| f64::max(m, v.abs()))
}

#[test]
fn electrical_energy_in_equals_losses_friction_work_and_stored_energy() {
    // Regeneration allowed so that the bus power is the terminal power; Kt = Ke.
    let robot = paper_c_mecanum(|m| {
        m["regeneration"] = json!(true);
        m["no_load_current_a"] = json!(0.1);
        m["viscous_nm_s_per_rad"] = json!(0.002);
    });
    let mut o = options(FrictionModel::Seed, DynamicOptions::default());
    o.sample_hz = 10_000.0;
    let out = dynamic(&robot, &square(), o);
    let s = &out.series;
    let (r, l, kt, i0, b) = (0.94, 0.002, 0.573, 0.1, 0.002);
    let n = s.wheel_count();
    // Everything from the series and the robot's constants, not from the model's books.
    let energy_in = integrate(s, |k| s.power_w[k]);
    let copper = integrate(s, |k| (0..n).map(|i| r * s.current_a[i][k].powi(2)).sum());
    let motor = integrate(s, |k| {
        (0..n)
            .map(|i| {
                let w = s.wheel_rad_s[i][k];
                kt * i0 * w.abs() + b * w * w
            })
            .sum()
    });
    // Seed friction: F · q̇ with q̇ = J φ̇ (MODEL.md 3).
    let weight = 23.0 * GRAVITY_M_S2;
    let sin45 = std::f64::consts::FRAC_1_SQRT_2;
    let (fx, fy) = (0.03 * weight * sin45, 0.04 * weight * sin45);
    let mz = (0.03 + 0.04) * sin45 * weight * 0.195_f64.hypot(0.2);
    let friction = integrate(s, |k| {
        let rates: Vec<f64> = (0..n).map(|i| s.wheel_rad_s[i][k]).collect();
        let q = robot.kinematics.body_twist(&rates);
        fx * q[0].abs() + fy * q[1].abs() + mz * q[2].abs()
    });
    let last = s.len() - 1;
    let rates: Vec<f64> = (0..n).map(|i| s.wheel_rad_s[i][last]).collect();
    let q = robot.kinematics.body_twist(&rates);
    let iz = robot.yaw_inertia_kgm2;
    let kinetic = 0.5 * 23.0 * (q[0] * q[0] + q[1] * q[1])
        + 0.5 * iz * q[2] * q[2]
        + (0..n)
            .map(|i| 0.5 * robot.wheel_inertia_kgm2(i) * rates[i] * rates[i])
            .sum::<f64>();
    let magnetic: f64 = (0..n).map(|i| 0.5 * l * s.current_a[i][last].powi(2)).sum();
    let out_sum = copper + motor + friction + kinetic + magnetic;
    assert!(energy_in > 10.0, "the run does work: {energy_in} J");
    assert_close(energy_in, out_sum, 0.005, "series: in vs out");
    // The model's own books agree to the integrator's accuracy.
    let e = out.energy;
    assert!(
        e.residual_j().abs() < 0.005 * e.terminal_j,
        "books: {e:?} residual {}",
        e.residual_j()
    );
    assert_close(
        e.bus_j,
        e.terminal_j,
        1e-9,
        "regeneration allowed: bus = terminal",
    );
}

#[test]
fn the_energy_books_close_with_gear_losses_contact_friction_and_blocked_regeneration() {
    let robot = paper_c_mecanum(|m| {
        m["gear_efficiency"] = json!(0.85);
        m["no_load_current_a"] = json!(0.1);
    });
    let out = dynamic(
        &robot,
        &square(),
        options(FrictionModel::Contact, DynamicOptions::default()),
    );
    let e = out.energy;
    assert!(e.residual_j().abs() < 0.005 * e.terminal_j, "{e:?}");
    // The drivers cannot regenerate: what the motors return is burnt, not fed back.
    assert!(e.braking_dissipated_j > 0.0 && e.regenerated_j == 0.0);
    assert_close(
        e.bus_j,
        e.terminal_j + e.braking_dissipated_j,
        1e-9,
        "bus = terminal + dissipated braking",
    );
}

#[test]
fn halving_the_step_changes_mean_currents_by_less_than_half_a_percent() {
    let (robot, t) = scenario("paperC-mecanum-square");
    for (friction, reference) in [
        (FrictionModel::Seed, ReferenceKind::Profiled),
        (FrictionModel::Contact, ReferenceKind::Step),
    ] {
        let at = |step_s: Option<f64>| {
            let d = DynamicOptions {
                step_s,
                reference,
                ..DynamicOptions::default()
            };
            dynamic(&robot, &t, options(friction, d))
        };
        let coarse = at(None);
        let h = coarse.supply.step_s;
        let fine = at(Some(0.5 * h));
        for i in 0..4 {
            let a = mean_abs(&coarse.series.t_s, &coarse.series.current_a[i]);
            let b = mean_abs(&fine.series.t_s, &fine.series.current_a[i]);
            assert!(
                (a - b).abs() < 0.005 * b,
                "{friction:?} {reference:?} M{}: {a} vs {b} at h = {h} s",
                i + 1
            );
        }
    }
}

#[test]
fn steady_cruise_draws_the_quasi_static_current() {
    for (name, friction) in [
        ("paperC-mecanum-square", FrictionModel::Seed),
        ("paperC-omni-square", FrictionModel::Contact),
        ("paperA-mecanum-lateral", FrictionModel::Seed),
    ] {
        let (robot, _) = scenario(name);
        // A long side so that the PI has settled: 3 m at 0.5 m/s.
        let t =
            traj(json!({"mode": "omni", "segments": [{"type": "line", "dx_m": 0.0, "dy_m": 3.0}]}));
        let dyn_run = dynamic(&robot, &t, options(friction, DynamicOptions::default()));
        let qs = quasistatic::run(
            &robot,
            &t,
            &QuasiStaticOptions {
                friction,
                sample_hz: 1000.0,
                supply_v: 12.0,
            },
        )
        .unwrap();
        let k = dyn_run.series.len() * 3 / 4;
        assert_eq!(dyn_run.series.t_s[k], qs.series.t_s[k]);
        for i in 0..4 {
            let (d, q) = (dyn_run.series.current_a[i][k], qs.series.current_a[i][k]);
            assert!(q.abs() > 0.01, "{name}: the cruise draws current");
            assert_close(d, q, 0.02, &format!("{name} M{} at cruise", i + 1));
        }
    }
}

#[test]
fn a_start_from_rest_draws_u_over_r_then_decays_as_the_motor_speeds_up() {
    // A heavy robot: the mechanical time constant (~0.5 s) is 500 times L/R (1 ms), so the
    // current reaches the locked-rotor value U/R before the wheels move.
    let robot = Robot::from_json(&json!({
        "mass_kg": 200.0,
        "layout": {"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.2, "wheel_radius_m": 0.05},
        "friction": {"mu_rolling": 0.0, "mu_sliding": 0.0},
        "motor": {"kt_nm_per_a": 0.5, "resistance_ohm": 1.0, "inductance_h": 0.001}
    }))
    .unwrap();
    let t = traj(json!({"segments": [{"type": "line", "length_m": 1.0}]}));
    let d = DynamicOptions {
        control: ControlKind::OpenLoop,
        ..DynamicOptions::default()
    };
    let out = dynamic(&robot, &t, options(FrictionModel::Seed, d));
    let s = &out.series;
    let stall = 12.0 / 1.0;
    for i in 0..4 {
        let c = &s.current_a[i];
        let top = peak(c);
        assert_close(top, stall, 0.02, "peak = U/R");
        // Where the peak is, and that the current falls monotonically after it.
        let at = c.iter().position(|v| v.abs() == top).unwrap();
        assert!(
            s.t_s[at] < 0.02,
            "the peak comes within a few L/R: {} s",
            s.t_s[at]
        );
        assert!(c[at..].windows(2).all(|w| w[1] <= w[0] + 1e-9));
        // After 3 mechanical time constants the back-EMF has taken most of the voltage.
        let late = s.t_s.iter().position(|&x| x >= 1.5).unwrap();
        assert!(c[late] < 0.2 * stall, "{} A at 1.5 s", c[late]);
    }
}

#[test]
fn a_step_reference_peaks_near_u_over_r_and_a_profiled_one_near_the_quasi_static_peak() {
    // Without the scenario's 5 A limit (its sensors' range), which would cap the peak.
    let robot = paper_c_mecanum(|m| m["current_limit_a"] = Value::Null);
    let t = square();
    let u_over_r = 12.0 / robot.motor.resistance_ohm;
    let step = dynamic(
        &robot,
        &t,
        options(
            FrictionModel::Seed,
            DynamicOptions {
                reference: ReferenceKind::Step,
                ..DynamicOptions::default()
            },
        ),
    );
    let profiled = dynamic(
        &robot,
        &t,
        options(FrictionModel::Seed, DynamicOptions::default()),
    );
    let qs = quasistatic::run(
        &robot,
        &t,
        &QuasiStaticOptions {
            friction: FrictionModel::Seed,
            sample_hz: 1000.0,
            supply_v: 12.0,
        },
    )
    .unwrap();
    for i in 0..4 {
        let p = peak(&step.series.current_a[i]);
        // The duty saturates at 1 at the step; back-EMF builds up over the mechanical
        // time constant (~40 ms), much slower than L/R (~2 ms), so the peak is most of U/R.
        assert!(
            (0.7 * u_over_r..=u_over_r * 1.0001).contains(&p),
            "step M{}: {p} A vs U/R {u_over_r} A",
            i + 1
        );
        let (pd, pq) = (
            peak(&profiled.series.current_a[i]),
            peak(&qs.series.current_a[i]),
        );
        assert_close(pd, pq, 0.15, &format!("profiled M{} peak", i + 1));
    }
}

#[test]
fn open_loop_current_rises_with_voltage_and_orders_lateral_above_rotation_above_forward() {
    let d = DynamicOptions {
        control: ControlKind::OpenLoop,
        sign_speed_m_s: LIGHT_ROBOT_SIGN_SPEED_M_S,
        ..DynamicOptions::default()
    };
    let voltages = [6.5, 10.0, 11.0, 12.0];
    let mut at_12 = Vec::new();
    for motion in ["forward", "rotation", "lateral"] {
        let (robot, t) = scenario(&format!("paperA-mecanum-{motion}"));
        let sweep = voltage_sweep(&robot, &t, &options(FrictionModel::Seed, d), &voltages).unwrap();
        assert_eq!(sweep.len(), 4);
        for w in sweep.windows(2) {
            assert!(
                w[1].steady_bus_current_a > w[0].steady_bus_current_a,
                "{motion}: {} A at {} V, {} A at {} V",
                w[0].steady_bus_current_a,
                w[0].supply_v,
                w[1].steady_bus_current_a,
                w[1].supply_v
            );
        }
        at_12.push(sweep[3].steady_bus_current_a);
    }
    let (forward, rotation, lateral) = (at_12[0], at_12[1], at_12[2]);
    assert!(
        lateral > rotation && rotation > forward,
        "12 V: lateral {lateral}, rotation {rotation}, forward {forward}"
    );
}

#[test]
fn a_battery_sags_under_load() {
    let (robot, t) = scenario("paperB-mecanum-square-omni");
    let step = DynamicOptions {
        reference: ReferenceKind::Step,
        sign_speed_m_s: LIGHT_ROBOT_SIGN_SPEED_M_S,
        ..DynamicOptions::default()
    };
    // The Li-Po alone on the bus: its terminal voltage is the bus voltage.
    let bare = dynamic(
        &robot,
        &t,
        options(
            FrictionModel::Seed,
            DynamicOptions {
                supply: SupplyOptions::Battery {
                    open_circuit_v: 14.8,
                    internal_resistance_ohm: 0.1,
                    regulated: false,
                    regulator_efficiency: 1.0,
                    dropout_v: 0.0,
                },
                ..step
            },
        ),
    );
    let u = &bare.series.reference.as_ref().unwrap().u_v;
    let i_bus = &bare.bus_current_a;
    assert_close(u[0], 14.8, 1e-12, "no load at rest");
    let k = i_bus
        .iter()
        .position(|&c| c == i_bus.iter().copied().fold(f64::MIN, f64::max))
        .unwrap();
    // Under the start's inrush the bus is V_oc − R_b I_batt, lower than at rest.
    assert!(i_bus[k] > 1.0);
    assert_close(
        u[k],
        14.8 - 0.1 * i_bus[k],
        1e-3,
        "terminal voltage at the peak",
    );
    assert!(bare.supply.min_bus_v < 14.8 - 0.1);
    // Behind the 12 V regulator the bus holds until the battery falls below 12 V + dropout.
    let weak = dynamic(
        &robot,
        &t,
        options(
            FrictionModel::Seed,
            DynamicOptions {
                supply: SupplyOptions::Battery {
                    open_circuit_v: 13.0,
                    internal_resistance_ohm: 0.5,
                    regulated: true,
                    regulator_efficiency: 0.9,
                    dropout_v: 0.5,
                },
                ..step
            },
        ),
    );
    let u = &weak.series.reference.as_ref().unwrap().u_v;
    assert_eq!(u[0], 12.0);
    assert!(weak.supply.min_bus_v < 12.0, "{}", weak.supply.min_bus_v);
    assert!(weak.supply.min_battery_v.unwrap() < 12.5);
    // The battery supplies the bus energy plus the regulator's and its own losses.
    assert!(weak.energy.battery_j > weak.energy.bus_j / 0.9);
}

#[test]
fn mecanum_and_omni_squares_close_with_their_tracking_error_reported() {
    for name in ["paperC-mecanum-square", "paperC-omni-square"] {
        let s = scenarios::find(name).unwrap();
        let mut request = s.request();
        request.model = Some(ModelKind::Dynamic);
        let r = simulate(&request).unwrap();
        let tracking = r.summary.tracking.expect("a dynamic run reports tracking");
        assert!(tracking.final_error_m < 0.005, "{name}: {tracking:?}");
        assert!(tracking.max_error_m < 0.02, "{name}: {tracking:?}");
        assert!(tracking.rms_error_m <= tracking.max_error_m);
        assert!(
            tracking.max_heading_error_rad < 0.01,
            "{name}: {tracking:?}"
        );
        let last = r.series.len() - 1;
        assert!(r.series.x_m[last].hypot(r.series.y_m[last]) < 0.005);
        assert_close(r.summary.distance_m, 4.0, 0.01, "4 m path");
        let supply = r.summary.supply.expect("the supply block");
        // Duty < 1 everywhere on the square: the real input power is below the estimate.
        assert!(supply.mean_input_power_w < supply.nominal_mean_power_w);
        assert_close(
            supply.nominal_mean_power_w,
            r.summary.total.mean_power_w,
            1e-9,
            "the papers' estimate is the total mean power",
        );
    }
}

#[test]
fn a_skid_steer_robot_holds_its_lateral_speed_at_zero_and_closes_the_square() {
    let s = scenarios::find("paperB-differential-square").unwrap();
    let mut request = s.request();
    request.model = Some(ModelKind::Dynamic);
    request.dynamic = Some(DynamicOptions {
        sign_speed_m_s: LIGHT_ROBOT_SIGN_SPEED_M_S,
        ..DynamicOptions::default()
    });
    let r = simulate(&request).unwrap();
    let series = &r.series;
    for k in 1..series.len() {
        let dt = series.t_s[k] - series.t_s[k - 1];
        let (dx, dy) = (
            series.x_m[k] - series.x_m[k - 1],
            series.y_m[k] - series.y_m[k - 1],
        );
        let th = series.theta_rad[k];
        let lateral = (-th.sin() * dx + th.cos() * dy) / dt;
        assert!(
            lateral.abs() < 1e-3,
            "vy {lateral} m/s at {} s",
            series.t_s[k]
        );
    }
    // Speed control does not win back the heading lost while the PI builds up the turn's
    // torque against Coulomb friction after each stop, so the square closes only roughly.
    let t = r.summary.tracking.unwrap();
    assert!(
        t.final_error_m < 0.1 && t.max_heading_error_rad < 0.1,
        "{t:?}"
    );
}

#[test]
fn quasi_static_summaries_have_no_supply_block() {
    let r = simulate(&scenarios::find("paperC-mecanum-square").unwrap().request()).unwrap();
    let v = serde_json::to_value(&r.summary).unwrap();
    assert!(v.get("supply").is_none());
    assert!(v["tracking"].is_null());
    assert!(r.series.reference.is_none());
}

#[test]
fn invalid_dynamic_options_are_refused_with_their_json_path() {
    let base = scenarios::find("paperC-mecanum-square").unwrap().request();
    let with = |dynamic: Value| -> String {
        let mut v = serde_json::to_value(&base).unwrap();
        v["model"] = json!("dynamic");
        v["dynamic"] = dynamic;
        match omnisim::simulation::request_from_value(&v) {
            Err(e) => e.path().to_string(),
            Ok(request) => simulate(&request).unwrap_err().path().to_string(),
        }
    };
    assert_eq!(with(json!({"step_s": -1e-3})), "dynamic.step_s");
    assert_eq!(with(json!({"step_s": 1.0})), "dynamic.step_s");
    assert_eq!(with(json!({"step_s": "fast"})), "dynamic.step_s");
    assert_eq!(
        with(json!({"open_loop_duty": 1.5})),
        "dynamic.open_loop_duty"
    );
    assert_eq!(
        with(json!({"kp_v_s_per_rad": -2.0})),
        "dynamic.kp_v_s_per_rad"
    );
    assert_eq!(with(json!({"control": "bang_bang"})), "dynamic.control");
    assert_eq!(
        with(json!({"supply": {"kind": "battery", "internal_resistance_ohm": 0.0}})),
        "dynamic.supply.internal_resistance_ohm"
    );
    assert_eq!(
        with(json!({"supply": {"kind": "battery", "regulator_efficiency": 1.2}})),
        "dynamic.supply.regulator_efficiency"
    );
    assert!(with(json!({"kp": 1.0})).starts_with("dynamic"));
    let request: SimRequest = base.clone();
    let e = omnisim::simulation::voltage_sweep(&request, &[12.0, -1.0]).unwrap_err();
    assert_eq!(e.path(), "voltages_v[1]");
}

#[test]
fn the_cli_simulates_a_scenario_with_the_dynamic_model() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .args(["simulate", "paperC-mecanum-square", "--model", "dynamic"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["model"], "dynamic");
    assert!(v["summary"]["tracking"]["max_error_m"].as_f64().unwrap() < 0.02);
    assert!(v["summary"]["supply"]["bus_energy_j"].as_f64().unwrap() > 0.0);
}

/// A watched run reports its end, equals the unwatched run, and a cancelled watch stops it
/// (the service's cancel of a running run).
#[test]
fn a_watched_run_reports_its_end_and_a_cancelled_one_stops() {
    use omnisim::model::watch::Watch;
    let (robot, t) = scenario("paperC-mecanum-square");
    let opts = options(FrictionModel::Seed, DynamicOptions::default());
    let watch = Watch::default();
    let watched = omnisim::model::dynamic::run_watched(&robot, &t, &opts, &watch)
        .unwrap()
        .expect("not cancelled");
    assert_eq!(watch.progress(), 1.0);
    assert_eq!(watched.series, dynamic(&robot, &t, opts).series);
    let cancelled = Watch::default();
    cancelled.cancel();
    let stopped = omnisim::model::dynamic::run_watched(&robot, &t, &opts, &cancelled).unwrap();
    assert!(stopped.is_none());
    assert_eq!(cancelled.progress(), 0.0);
}
