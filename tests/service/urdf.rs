//! URDF import (issue 26 item 3): robots written here in the shape of public
//! descriptions (TurtleBot3 Burger's numbers, a Husky-like skid-steer, a Mecanum and an
//! omni base) import to the values they state, parse as robots, drive the right way and
//! simulate; xacro, non-XML and robots without enough wheels are refused clearly.

use omnisim::model::robot::Robot;
use omnisim::scenarios;
use omnisim::simulation::{ModelKind, SimRequest, simulate};
use omnisim::urdf::{UrdfImport, robot_from_urdf};
use serde_json::json;

/// TurtleBot3 Burger's description (turtlebot3_description/urdf/turtlebot3_burger.urdf
/// as of ROS 2 dashing, its numbers transcribed; meshes and materials left out): the xacro
/// namespace is declared and a commented-out include names `$(find …)`, as there.
fn burger(caster_collision: &str) -> String {
    format!(
        r#"<?xml version="1.0" ?>
<robot name="turtlebot3_burger" xmlns:xacro="http://ros.org/wiki/xacro">
  <!-- <xacro:include filename="$(find turtlebot3_description)/urdf/common_properties.urdf"/> -->
  <link name="base_footprint"/>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0.0 0.0 0.010" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <collision>
      <origin xyz="-0.032 0 0.070" rpy="0 0 0"/>
      <geometry><box size="0.140 0.140 0.143"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="8.2573504e-01"/>
      <inertia ixx="2.2124416e-03" ixy="-1.2294101e-05" ixz="3.4938785e-05"
               iyy="2.1193702e-03" iyz="-5.0120904e-06" izz="2.0064271e-03"/>
    </inertial>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0.0 0.08 0.023" rpy="-1.57 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="wheel_left_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.57 0 0"/>
      <geometry><mesh filename="package://turtlebot3_description/meshes/wheels/left_tire.stl" scale="0.001 0.001 0.001"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.8498940e-02"/>
      <inertia ixx="1.1175580e-05" ixy="-4.2369783e-11" ixz="-5.9381719e-09"
               iyy="1.1192413e-05" iyz="-1.4400107e-11" izz="2.0712558e-05"/>
    </inertial>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0.0 -0.080 0.023" rpy="-1.57 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="wheel_right_link">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.8498940e-02"/>
      <inertia ixx="1.1175580e-05" ixy="-4.2369783e-11" ixz="-5.9381719e-09"
               iyy="1.1192413e-05" iyz="-1.4400107e-11" izz="2.0712558e-05"/>
    </inertial>
  </link>
  <joint name="caster_back_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_back_link"/>
    <origin xyz="-0.081 0 -0.004" rpy="-1.57 0 0"/>
  </joint>
  <link name="caster_back_link">
    <collision>
      <origin xyz="0 0.001 0" rpy="0 0 0"/>
      {caster_collision}
    </collision>
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.001" iyz="0.0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="imu_joint" type="fixed">
    <parent link="base_link"/>
    <child link="imu_link"/>
    <origin xyz="-0.032 0 0.068" rpy="0 0 0"/>
  </joint>
  <link name="imu_link"/>
  <joint name="scan_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base_scan"/>
    <origin xyz="-0.032 0 0.172" rpy="0 0 0"/>
  </joint>
  <link name="base_scan">
    <collision>
      <origin xyz="0.015 0 -0.0065" rpy="0 0 0"/>
      <geometry><cylinder length="0.0315" radius="0.055"/></geometry>
    </collision>
    <inertial>
      <mass value="0.114"/>
      <origin xyz="0 0 0"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.001" iyz="0.0" izz="0.001"/>
    </inertial>
  </link>
</robot>
"#
    )
}

const BOX_CASTER: &str = r#"<geometry><box size="0.030 0.009 0.020"/></geometry>"#;
const SPHERE_CASTER: &str = r#"<geometry><sphere radius="0.005"/></geometry>"#;

fn import(xml: &str) -> UrdfImport {
    robot_from_urdf(xml).unwrap_or_else(|e| panic!("{e}"))
}

fn robot(import: &UrdfImport) -> Robot {
    Robot::from_json(&import.robot).unwrap_or_else(|e| panic!("{e}\n{:#}", import.robot))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

fn said(import: &UrdfImport, word: &str) -> bool {
    import.guesses.iter().any(|g| g.contains(word))
}

/// Both models run a bundled path with the imported robot and its placeholder motor.
fn simulates(import: &UrdfImport) {
    let robot = robot(import);
    let path = if robot.is_holonomic() {
        "paperC-omni-square"
    } else {
        "paperB-differential-square"
    };
    let scenario = scenarios::find(path).unwrap();
    for model in [ModelKind::QuasiStatic, ModelKind::Dynamic] {
        let run = simulate(&SimRequest {
            robot: import.robot.clone(),
            trajectory: scenario.trajectory.clone(),
            model: Some(model),
            friction: Some(omnisim::model::friction::FrictionModel::Contact),
            supply_v: None,
            sample_hz: Some(100.0),
            mode: None,
            dynamic: None,
        })
        .unwrap_or_else(|e| panic!("{path} ({model:?}): {e}\n{:#}", import.robot));
        let e = run.summary.total.energy_j;
        assert!(e.is_finite() && e > 0.0, "{model:?}: {e} J");
        assert_eq!(run.summary.motors.len(), robot.motor_count());
    }
}

#[test]
fn a_turtlebot3_burger_imports_to_the_values_it_states() {
    let imported = import(&burger(BOX_CASTER));
    let doc = &imported.robot;
    assert_eq!(doc["name"], "turtlebot3_burger");
    let wheels = doc["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 3, "{doc:#}");
    // Two driven wheels under the joint origins, in the base_link frame (not the
    // footprint's, 0.010 m below), then the caster.
    for (w, y) in wheels[..2].iter().zip([0.08, -0.08]) {
        assert_eq!(w["x_m"], 0.0);
        assert_eq!(w["y_m"], y);
        assert_eq!(w["radius_m"], 0.033);
        assert_eq!(w["drive_angle_deg"], 0.0);
        assert_eq!(w["roller_angle_deg"], 0.0);
        assert_eq!(w["mass_kg"], 2.849894e-2);
        assert!(w.get("passive").is_none());
    }
    let caster = &wheels[2];
    assert_eq!(caster["passive"], "ball_caster");
    assert_eq!(caster["x_m"], -0.081);
    assert_eq!(caster["y_m"], 0.0);
    assert_eq!(caster["mass_kg"], 0.005);
    // A box: the radius is the caster origin's height above the ground under the wheels
    // (0.023 − 0.033 = −0.010 in base_link), 0.006 m, said as a guess.
    assert_eq!(caster["radius_m"], 0.006);
    assert!(
        said(&imported, "caster_back_link"),
        "{:?}",
        imported.guesses
    );
    assert!(imported.to_fill.contains(&"wheels[2].radius_m".to_string()));
    let total = 8.2573504e-01 + 2.0 * 2.8498940e-02 + 0.005 + 0.114;
    assert!(
        close(doc["mass_kg"].as_f64().unwrap(), total),
        "{}",
        doc["mass_kg"]
    );
    assert_eq!(
        doc["motors"],
        json!([{"name": "wheel_left", "wheels": [0]}, {"name": "wheel_right", "wheels": [1]}])
    );
    for path in [
        "motor.kt_nm_per_a",
        "motor.resistance_ohm",
        "supply_v",
        "friction.mu_rolling",
        "friction.mu_caster",
    ] {
        assert!(imported.to_fill.iter().any(|p| p == path), "{path}");
    }

    // Positive wheel rates drive it forward: both equal v / r.
    let robot = robot(&imported);
    assert_eq!(robot.wheels.len(), 2);
    assert_eq!(robot.passive.len(), 1);
    let rates = robot.kinematics.wheel_rates([0.2, 0.0, 0.0]);
    assert_eq!(rates.len(), 2);
    for r in &rates {
        assert!(close(*r, 0.2 / 0.033), "{rates:?}");
    }
    let twist = robot.kinematics.body_twist(&[1.0, 1.0]);
    assert!(twist[0] > 0.0 && twist[1].abs() < 1e-12 && twist[2].abs() < 1e-12);
    // The right wheel faster: it turns left (counter-clockwise).
    assert!(robot.kinematics.body_twist(&[1.0, 2.0])[2] > 0.0);
    simulates(&imported);
}

#[test]
fn a_sphere_caster_gives_its_radius_and_no_guess() {
    let imported = import(&burger(SPHERE_CASTER));
    let caster = &imported.robot["wheels"][2];
    assert_eq!(caster["passive"], "ball_caster");
    assert_eq!(caster["radius_m"], 0.005);
    assert_eq!(caster["x_m"], -0.081);
    assert!(!imported.to_fill.iter().any(|p| p.starts_with("wheels")));
    assert!(
        !said(&imported, "caster_back_link"),
        "{:?}",
        imported.guesses
    );
}

#[test]
fn a_wheel_that_collides_as_a_sphere_is_still_driven() {
    let xml = burger(SPHERE_CASTER).replace(
        r#"<cylinder length="0.018" radius="0.033"/>"#,
        r#"<sphere radius="0.033"/>"#,
    );
    let imported = import(&xml);
    let wheels = imported.robot["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 3);
    assert!(
        wheels[..2]
            .iter()
            .all(|w| w["radius_m"] == 0.033 && w.get("passive").is_none())
    );
    assert!(
        said(&imported, "collides as a sphere"),
        "{:?}",
        imported.guesses
    );
}

#[test]
fn a_wheel_whose_axis_points_right_drives_backwards_at_180_degrees() {
    // The right wheel without the rpy, its axis −y: positive rotation rolls it backwards.
    let xml = burger(SPHERE_CASTER).replace(
        r#"<origin xyz="0.0 -0.080 0.023" rpy="-1.57 0 0"/>
    <axis xyz="0 0 1"/>"#,
        r#"<origin xyz="0.0 -0.080 0.023" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>"#,
    );
    let imported = import(&xml);
    assert_eq!(imported.robot["wheels"][0]["drive_angle_deg"], 0.0);
    assert_eq!(imported.robot["wheels"][1]["drive_angle_deg"], 180.0);
    let rates = robot(&imported).kinematics.wheel_rates([0.2, 0.0, 0.0]);
    assert!(
        close(rates[0], 0.2 / 0.033) && close(rates[1], -0.2 / 0.033),
        "{rates:?}"
    );
}

/// A Husky-like skid-steer: four continuous wheels at (±0.256, ±0.2854), axis y, the
/// collision cylinder turned onto the axle.
fn husky(extra: &str) -> String {
    let wheel = |name: &str, x: f64, y: f64| {
        format!(
            r#"
  <joint name="{name}" type="continuous">
    <parent link="base_link"/>
    <child link="{name}_link"/>
    <origin xyz="{x} {y} 0.03282" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="{name}_link">
    <inertial>
      <mass value="2.637"/>
      <origin xyz="0 0 0"/>
      <inertia ixx="0.02467" ixy="0" ixz="0" iyy="0.04411" iyz="0" izz="0.02467"/>
    </inertial>
    <visual><geometry><mesh filename="package://husky_description/meshes/wheel.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.570795 0 0"/>
      <geometry><cylinder length="0.1143" radius="0.1651"/></geometry>
    </collision>
  </link>"#
        )
    };
    format!(
        r#"<?xml version="1.0"?>
<robot name="husky">
  <link name="base_link">
    <inertial>
      <mass value="46.034"/>
      <origin xyz="-0.00065 -0.085 0.062"/>
      <inertia ixx="0.6022" ixy="-0.02364" ixz="-0.1197" iyy="1.7386" iyz="-0.001544" izz="2.0296"/>
    </inertial>
    <collision><origin xyz="0 0 0.061875"/><geometry><box size="0.9874 0.5709 0.12375"/></geometry></collision>
  </link>
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <origin xyz="0 0 -0.13228" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="base_footprint"/>
  </joint>{}{}{}{}{extra}
</robot>"#,
        wheel("front_left_wheel", 0.256, 0.2854),
        wheel("front_right_wheel", 0.256, -0.2854),
        wheel("rear_left_wheel", -0.256, 0.2854),
        wheel("rear_right_wheel", -0.256, -0.2854),
    )
}

#[test]
fn a_husky_like_skid_steer_has_four_wheels_and_a_motor_each() {
    let imported = import(&husky(""));
    let doc = &imported.robot;
    let wheels = doc["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 4, "{doc:#}");
    for (w, (x, y)) in wheels.iter().zip([
        (0.256, 0.2854),
        (0.256, -0.2854),
        (-0.256, 0.2854),
        (-0.256, -0.2854),
    ]) {
        assert_eq!((w["x_m"].as_f64(), w["y_m"].as_f64()), (Some(x), Some(y)));
        assert_eq!(w["radius_m"], 0.1651);
        assert_eq!(w["drive_angle_deg"], 0.0);
        assert_eq!(w["roller_angle_deg"], 0.0);
        assert_eq!(w["mass_kg"], 2.637);
    }
    assert!(close(
        doc["mass_kg"].as_f64().unwrap(),
        46.034 + 4.0 * 2.637
    ));
    let motors = doc["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 4);
    assert_eq!(
        motors[0],
        json!({"name": "front_left_wheel", "wheels": [0]})
    );
    assert!(said(&imported, "chained"), "{:?}", imported.guesses);
    let robot = robot(&imported);
    assert_eq!(robot.motion_rank, 2);
    let rates = robot.kinematics.wheel_rates([1.0, 0.0, 0.0]);
    assert!(rates.iter().all(|r| close(*r, 1.0 / 0.1651)), "{rates:?}");
    // The base link's inertial origin sits off centre: the centre of mass follows it.
    let cy = doc["com_offset_y_m"].as_f64().unwrap();
    assert!(cy < -0.05, "{cy}");
    simulates(&imported);
}

#[test]
fn chained_or_mimicking_wheels_share_a_motor_per_side() {
    let by_name = import(&husky("<link name=\"chain_guard\"/>"));
    assert_eq!(
        by_name.robot["motors"],
        json!([{"name": "left", "wheels": [0, 2]}, {"name": "right", "wheels": [1, 3]}])
    );
    assert!(
        said(&by_name, "one motor per side"),
        "{:?}",
        by_name.guesses
    );
    assert_eq!(robot(&by_name).motor_count(), 2);

    // The rear wheels mimic the front ones: the same two motors, named by the joints.
    let mimic = husky("")
        .replace(
            r#"<child link="rear_left_wheel_link"/>"#,
            r#"<child link="rear_left_wheel_link"/><mimic joint="front_left_wheel"/>"#,
        )
        .replace(
            r#"<child link="rear_right_wheel_link"/>"#,
            r#"<child link="rear_right_wheel_link"/><mimic joint="front_right_wheel" multiplier="1"/>"#,
        );
    let mimic = import(&mimic);
    assert_eq!(
        mimic.robot["motors"],
        json!([
            {"name": "front_left_wheel", "wheels": [0, 2]},
            {"name": "front_right_wheel", "wheels": [1, 3]}
        ])
    );
    simulates(&mimic);
}

/// A square Mecanum base: links `{fl,fr,rl,rr}_mecanum_wheel` at (±0.15, ±0.2).
fn mecanum(word: &str) -> String {
    let wheel = |pos: &str, x: f64, y: f64| {
        format!(
            r#"
  <joint name="{pos}_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="{pos}_{word}_wheel"/>
    <origin xyz="{x} {y} 0.05" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="{pos}_{word}_wheel">
    <inertial><mass value="0.3"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="2e-4"/></inertial>
    <collision><geometry><cylinder length="0.04" radius="0.05"/></geometry></collision>
  </link>"#
        )
    };
    format!(
        r#"<robot name="base">
  <link name="base_link">
    <inertial><mass value="8.8"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"/></inertial>
  </link>{}{}{}{}
</robot>"#,
        wheel("front_left", 0.15, 0.2),
        wheel("front_right", 0.15, -0.2),
        wheel("rear_left", -0.15, 0.2),
        wheel("rear_right", -0.15, -0.2),
    )
}

#[test]
fn mecanum_wheels_are_guessed_from_their_names_in_the_x_pattern() {
    let imported = import(&mecanum("mecanum"));
    let gammas: Vec<f64> = imported.robot["wheels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["roller_angle_deg"].as_f64().unwrap())
        .collect();
    assert_eq!(gammas, [-45.0, 45.0, 45.0, -45.0]);
    assert!(said(&imported, "Mecanum"), "{:?}", imported.guesses);
    assert!(imported.to_fill.iter().any(|p| p == "friction.mu_roller"));
    assert!(close(
        imported.robot["mass_kg"].as_f64().unwrap(),
        8.8 + 4.0 * 0.3
    ));
    let robot = robot(&imported);
    assert!(robot.is_holonomic());
    assert_eq!(robot.architecture.as_str(), "mecanum");
    // The same wheel rates as the mecanum_rect layout of the same size, in every direction.
    let layout = Robot::from_json(&json!({
        "mass_kg": 10.0,
        "layout": {"type": "mecanum_rect", "lx_m": 0.15, "ly_m": 0.2, "wheel_radius_m": 0.05},
        "motor": {"kt_nm_per_a": 0.5}
    }))
    .unwrap();
    for twist in [
        [0.3, 0.0, 0.0],
        [0.0, 0.3, 0.0],
        [0.0, 0.0, 1.0],
        [0.1, -0.2, 0.5],
    ] {
        let (a, b) = (
            robot.kinematics.wheel_rates(twist),
            layout.kinematics.wheel_rates(twist),
        );
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9, "{twist:?}: {a:?} vs {b:?}");
        }
    }
    simulates(&imported);

    // Named omni: rollers at 90°.
    let omni = import(&mecanum("omni"));
    assert!(
        omni.robot["wheels"]
            .as_array()
            .unwrap()
            .iter()
            .all(|w| w["roller_angle_deg"] == 90.0)
    );
    assert!(said(&omni, "omni"), "{:?}", omni.guesses);
    // Plain wheels at the same places: no rollers guessed.
    let plain = import(&mecanum("plain"));
    assert!(!said(&plain, "Mecanum"));
    assert_eq!(plain.robot["wheels"][1]["roller_angle_deg"], 0.0);
}

#[test]
fn a_kiwi_of_omni_wheels_drives_tangentially() {
    // Three omni wheels at 90°, 210° and 330°, each axle radial (the joint yawed by the
    // wheel's angle, its axis −x), so positive rotation drives counter-clockwise.
    let mut wheels = String::new();
    for (i, deg) in [90.0_f64, 210.0, 330.0].iter().enumerate() {
        let t = deg.to_radians();
        let (x, y) = (0.2 * t.cos(), 0.2 * t.sin());
        wheels.push_str(&format!(
            r#"
  <joint name="omni_{i}" type="continuous">
    <parent link="base_link"/><child link="omni_wheel_{i}"/>
    <origin xyz="{x} {y} 0.03" rpy="0 0 {t}"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <link name="omni_wheel_{i}">
    <inertial><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin rpy="0 1.5707963267948966 0"/><geometry><cylinder length="0.03" radius="0.03"/></geometry></collision>
  </link>"#
        ));
    }
    let xml = format!(
        r#"<robot name="kiwi"><link name="base_link"><inertial><mass value="3"/></inertial></link>{wheels}</robot>"#
    );
    let imported = import(&xml);
    let w = imported.robot["wheels"].as_array().unwrap();
    let betas: Vec<f64> = w
        .iter()
        .map(|w| w["drive_angle_deg"].as_f64().unwrap())
        .collect();
    assert_eq!(betas, [180.0, -60.0, 60.0], "{imported:#?}");
    assert!(w.iter().all(|w| w["roller_angle_deg"] == 90.0));
    let robot = robot(&imported);
    assert!(robot.is_holonomic());
    // Turning on the spot: every wheel at ω L / r, positive.
    let rates = robot.kinematics.wheel_rates([0.0, 0.0, 1.0]);
    assert!(
        rates.iter().all(|r| (r - 0.2 / 0.03).abs() < 1e-9),
        "{rates:?}"
    );
}

#[test]
fn a_caster_on_a_swivel_is_passive_and_a_base_sphere_is_a_ball_caster() {
    // The caster wheel hangs on a continuous wheel joint below a vertical swivel.
    let swivel = burger(SPHERE_CASTER).replace(
        "</robot>",
        r#"<joint name="front_swivel" type="continuous">
    <parent link="base_link"/><child link="front_swivel_link"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="front_swivel_link"><inertial><mass value="0.01"/></inertial></link>
  <joint name="front_roller" type="continuous">
    <parent link="front_swivel_link"/><child link="front_roller_link"/>
    <origin xyz="-0.02 0 -0.013" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="front_roller_link">
    <inertial><mass value="0.02"/></inertial>
    <collision><geometry><cylinder length="0.01" radius="0.02"/></geometry></collision>
  </link>
</robot>"#,
    );
    let imported = import(&swivel);
    let wheels = imported.robot["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 4, "{:#}", imported.robot);
    assert_eq!(wheels[3]["passive"], "caster");
    assert_eq!(wheels[3]["x_m"], 0.08);
    assert_eq!(wheels[3]["radius_m"], 0.02);
    assert_eq!(robot(&imported).wheels.len(), 2);

    // No caster link, but a sphere of the base touching the ground (a common tutorial
    // shape): taken for a ball caster, said.
    let xml = burger(BOX_CASTER)
        .replace("caster_back_joint", "mount_joint")
        .replace("caster_back_link", "mount_link")
        .replace(
            r#"<geometry><box size="0.140 0.140 0.143"/></geometry>
    </collision>"#,
            r#"<geometry><box size="0.140 0.140 0.143"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.09 0 -0.002"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>"#,
        );
    let imported = import(&xml);
    let wheels = imported.robot["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 3, "{:#}", imported.robot);
    assert_eq!(wheels[2]["passive"], "ball_caster");
    assert_eq!(wheels[2]["x_m"], -0.09);
    assert_eq!(wheels[2]["radius_m"], 0.008);
    assert!(
        said(&imported, "sphere touching the ground"),
        "{:?}",
        imported.guesses
    );
}

fn error(xml: &str) -> omnisim::urdf::UrdfError {
    match robot_from_urdf(xml) {
        Ok(i) => panic!("imported: {:#}", i.robot),
        Err(e) => e,
    }
}

#[test]
fn xacro_is_refused_with_the_command_that_expands_it() {
    let message = "this is xacro, not URDF: expand it first with `xacro FILE > robot.urdf` \
                   (omnisim does not expand xacro)";
    // An element of the xacro namespace.
    let macro_file = r#"<?xml version="1.0"?>
<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="r" value="0.033"/>
  <link name="base_link"/>
</robot>"#;
    let e = error(macro_file);
    assert_eq!(e.message, message);
    assert_eq!(e.line, Some(3));
    // A substitution, as TurtleBot3's namespaced description has today.
    let e = error(&burger(SPHERE_CASTER).replace("wheel_left_link", "${namespace}wheel_left_link"));
    assert_eq!(e.message, message);
    let e = error(&burger(SPHERE_CASTER).replace("0.033", "$(arg radius)"));
    assert_eq!(e.message, message);
    // The xacro prefix used without its namespace: not even XML, but said as xacro.
    let e = error("<robot name=\"r\">\n<xacro:include filename=\"a.xacro\"/>\n</robot>");
    assert_eq!(e.message, message);
    assert_eq!(e.line, Some(2));
    assert!(e.to_string().starts_with("line 2: this is xacro"), "{e}");
}

#[test]
fn a_file_that_is_not_urdf_is_refused_with_its_line() {
    let e = error("hello, world\n");
    assert!(e.message.contains("not well-formed XML"), "{e}");
    assert_eq!(e.line, Some(1));
    let e = error(r#"{"mass_kg": 1.0}"#);
    assert!(e.message.contains("not well-formed XML"), "{e}");
    let e = error("<robot name=\"r\">\n  <link name=\"a\">\n</robot>");
    assert!(e.message.contains("not well-formed XML"), "{e}");
    assert_eq!(e.line, Some(3));
    let e = error("<?xml version=\"1.0\"?>\n<sdf version=\"1.7\"><model name=\"m\"/></sdf>");
    assert!(e.message.contains("not <robot>"), "{e}");
    assert_eq!(e.line, Some(2));
    // Broken trees.
    let joint = |name: &str, parent: &str, child: &str| {
        format!(
            r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>"#
        )
    };
    let e = error(&format!(
        r#"<robot name="r"><link name="world"/><link name="base_link"/><link name="a"/>{}{}</robot>"#,
        joint("j1", "base_link", "a"),
        joint("j2", "a", "base_link")
    ));
    assert!(e.message.contains("loop"), "{e}");
    let e = error(&format!(
        r#"<robot name="r"><link name="base_link"/>{}</robot>"#,
        joint("j1", "base_link", "nowhere")
    ));
    assert!(
        e.message.contains("`nowhere`, which no <link> defines"),
        "{e}"
    );
    let e = error(r#"<robot name="r"><link name="a"/><link name="a"/></robot>"#);
    assert!(e.message.contains("two links are named `a`"), "{e}");
    // A long file is not echoed back.
    let junk = format!("<robot><link name=\"a\"/></robot>{}", "x".repeat(10_000));
    assert!(error(&junk).to_string().len() < 200);
}

#[test]
fn one_wheel_is_refused_naming_the_joints_found() {
    let xml = burger(SPHERE_CASTER).replace(
        r#"type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>"#,
        r#"type="fixed">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>"#,
    );
    let e = error(&xml);
    assert!(
        e.message
            .contains("found 1 driven wheel(s) (wheel_left_joint)"),
        "{e}"
    );
    assert!(e.message.contains("wheel_right_joint (fixed)"), "{e}");
    assert!(e.message.contains("caster_back_joint (fixed)"), "{e}");

    // Two wheels and nothing else to stand on.
    let xml = burger(BOX_CASTER)
        .replace("caster_back_joint", "mount_joint")
        .replace("caster_back_link", "mount_link");
    let e = error(&xml);
    assert!(e.message.contains("no caster"), "{e}");
}

#[test]
fn a_wheel_without_geometry_is_refused_naming_its_link() {
    let xml = burger(SPHERE_CASTER).replacen(
        r#"<collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.8498940e-02"/>"#,
        r#"<inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.8498940e-02"/>"#,
        1,
    );
    let e = error(&xml);
    assert!(e.message.contains("wheel link `wheel_left_link`"), "{e}");
    assert!(e.message.contains("(only a mesh)"), "{e}");
    assert!(e.message.contains("radius"), "{e}");
    assert!(e.line.is_some());

    // A bad number is named with its link, not echoed at length.
    let e = error(&burger(SPHERE_CASTER).replace("radius=\"0.033\"", "radius=\"-1\""));
    assert!(e.message.contains("wheel_left_link"), "{e}");
}

#[test]
fn every_import_is_a_robot_document() {
    for xml in [burger(BOX_CASTER), husky(""), mecanum("mecanum")] {
        let imported = import(&xml);
        let doc: omnisim::model::robot::RobotDoc =
            serde_json::from_value::<omnisim::model::robot::RobotDoc>(imported.robot.clone())
                .unwrap();
        assert!(doc.wheels.is_some() && doc.layout.is_none());
        let distinct: std::collections::BTreeSet<&String> = imported.to_fill.iter().collect();
        assert_eq!(
            distinct.len(),
            imported.to_fill.len(),
            "{:?}",
            imported.to_fill
        );
    }
}

use crate::common;

/// Over HTTP and on the command line: `POST /api/robots/from-urdf` answers the import, and
/// a run of the imported robot is accepted as it is; xacro is a 422 at `file` saying so.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_urdf_posted_to_the_service_imports_and_runs() {
    let app = common::spawn_app();
    let answer = app
        .post_raw(
            "/api/robots/from-urdf",
            "application/xml",
            burger(SPHERE_CASTER).into_bytes(),
        )
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let v = answer.json();
    assert_eq!(v["robot"]["wheels"].as_array().unwrap().len(), 3);
    assert!(
        v["to_fill"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p == "motor.kt_nm_per_a"),
        "{v}"
    );
    let run = app
        .post_json(
            "/api/runs",
            &serde_json::json!({"scenario": "paperB-differential-square", "robot": v["robot"], "sample_hz": 100}),
        )
        .await;
    assert_eq!(run.status, 202, "{}", run.text);
    let xacro = r#"<?xml version="1.0"?><robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="r" value="0.033"/></robot>"#;
    let refused = app
        .post_raw(
            "/api/robots/from-urdf",
            "text/xml",
            xacro.as_bytes().to_vec(),
        )
        .await;
    assert_eq!(refused.status, 422, "{}", refused.text);
    assert_eq!(refused.error_path(), "file");
    assert!(refused.text.contains("xacro"), "{}", refused.text);
}
