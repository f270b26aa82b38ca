//! URDF import (issue 26 item 3): a robot document (`model::robot::RobotDoc`, as JSON)
//! from a robot description in URDF, with the paths of the values a URDF cannot say
//! (`to_fill`) and the guesses the import made (`guesses`). Pure: text in, JSON out, no
//! files, no web or database types; the routes and the CLI call [`robot_from_urdf`].
//!
//! What is read: the links (their `<inertial>` mass, origin and inertia, their
//! `<collision>` and `<visual>` cylinders, spheres and boxes), the joints (type, parent,
//! child, `<origin xyz rpy>`, `<axis>`, `<mimic>`, `<limit effort velocity>`) and the
//! `<transmission>`s (which joints share an actuator). Not read: meshes (no radius is
//! taken from a mesh), Gazebo and ros2_control tags, materials, joint dynamics, and
//! anything of xacro, which is refused whole (run `xacro` first).
//!
//! The body frame is the URDF's base link (`base_link`, else `base_footprint`, else the
//! root link): x forward, y left (REP 103). Every link's pose is composed from the joint
//! origins (`T = T_parent · Rz(yaw) Ry(pitch) Rx(roll)` with the translation first, all
//! joints at their zero position), then expressed relative to the base link.

use std::collections::{HashMap, HashSet};
use std::fmt;

use nalgebra::{Matrix3, Rotation3, Vector3};
use roxmltree::{Document, Node};

use crate::model::robot::{
    FrictionParams, GRAVITY_M_S2, MotorGroupDoc, MotorParams, PassiveKind, Robot, RobotDoc,
    WheelDoc,
};

/// The largest file the import reads, bytes.
pub const MAX_URDF_BYTES: usize = 8 << 20;

/// The most links (and the most joints) the import reads: a wheeled robot has tens.
pub const MAX_LINKS: usize = 5000;

/// Wheels and casters a robot may have (`model::limits::MAX_WHEELS`).
const MAX_CONTACTS: usize = crate::model::limits::MAX_WHEELS;

const XACRO_MESSAGE: &str = "this is xacro, not URDF: expand it first with \
    `xacro FILE > robot.urdf` (omnisim does not expand xacro)";

/// The supply voltage given to an imported robot (the URDF does not say it).
const DEFAULT_SUPPLY_V: f64 = 12.0;

/// A joint axis within this of horizontal (|a_z| ≤ sin 15°) is an axle.
const AXLE_MAX_Z: f64 = 0.26;
/// A joint axis within this of vertical (|a_z| ≥ cos 25°) is a swivel or a steering axis.
const SWIVEL_MIN_Z: f64 = 0.9;

/// A robot document made from a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfImport {
    /// The robot document (`Robot::from_json` accepts it).
    pub robot: serde_json::Value,
    /// Paths in `robot` of the values the URDF cannot say, given defaults here
    /// (`motor.kt_nm_per_a`, `friction.mu_rolling`, `supply_v`, …).
    pub to_fill: Vec<String>,
    /// What the import guessed, one sentence each (roller angles from names, the motor
    /// grouping, a caster's kind or radius, …).
    pub guesses: Vec<String>,
}

/// Why a file could not be imported: a short sentence, never a dump of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UrdfError {
    pub message: String,
    /// The line of the file it is about, from 1, where there is one.
    pub line: Option<u32>,
}

impl UrdfError {
    fn new(message: impl Into<String>, line: Option<u32>) -> UrdfError {
        UrdfError {
            message: message.into(),
            line,
        }
    }
}

impl fmt::Display for UrdfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for UrdfError {}

/// A rigid transform: a point p in the child frame is `r p + t` in the parent frame.
#[derive(Debug, Clone, Copy)]
struct Pose {
    r: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Pose {
    fn identity() -> Pose {
        Pose {
            r: Matrix3::identity(),
            t: Vector3::zeros(),
        }
    }

    /// URDF `<origin xyz rpy>`: fixed-axis roll, pitch, yaw, R = Rz(y) Ry(p) Rx(r).
    fn from_origin(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
        Pose {
            r: Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner(),
            t: Vector3::from(xyz),
        }
    }

    fn then(&self, child: &Pose) -> Pose {
        Pose {
            r: self.r * child.r,
            t: self.t + self.r * child.t,
        }
    }

    fn relative_to(&self, base: &Pose) -> Pose {
        let inv = base.r.transpose();
        Pose {
            r: inv * self.r,
            t: inv * (self.t - base.t),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Cylinder { radius: f64 },
    Sphere { radius: f64 },
    Box,
    Mesh,
    Other,
}

#[derive(Debug, Clone, Copy)]
struct Geometry {
    shape: Shape,
    origin: Pose,
}

#[derive(Debug, Clone)]
struct Link {
    name: String,
    line: u32,
    mass: f64,
    inertial_origin: Pose,
    inertia: Matrix3<f64>,
    collisions: Vec<Geometry>,
    visuals: Vec<Geometry>,
}

impl Link {
    /// The first cylinder or sphere of its collisions, else of its visuals.
    fn round_shape(&self) -> Option<Geometry> {
        let round =
            |g: &&Geometry| matches!(g.shape, Shape::Cylinder { .. } | Shape::Sphere { .. });
        self.collisions
            .iter()
            .find(round)
            .or_else(|| self.visuals.iter().find(round))
            .copied()
    }

    fn has_mesh(&self) -> bool {
        self.collisions
            .iter()
            .chain(&self.visuals)
            .any(|g| g.shape == Shape::Mesh)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum JointType {
    Fixed,
    Continuous,
    Revolute,
    Prismatic,
    Floating,
    Planar,
}

impl JointType {
    fn parse(s: &str) -> Option<JointType> {
        Some(match s {
            "fixed" => JointType::Fixed,
            "continuous" => JointType::Continuous,
            "revolute" => JointType::Revolute,
            "prismatic" => JointType::Prismatic,
            "floating" => JointType::Floating,
            "planar" => JointType::Planar,
            _ => return None,
        })
    }

    fn as_str(self) -> &'static str {
        match self {
            JointType::Fixed => "fixed",
            JointType::Continuous => "continuous",
            JointType::Revolute => "revolute",
            JointType::Prismatic => "prismatic",
            JointType::Floating => "floating",
            JointType::Planar => "planar",
        }
    }
}

#[derive(Debug, Clone)]
struct Joint {
    name: String,
    line: u32,
    kind: JointType,
    parent: String,
    child: String,
    origin: Pose,
    /// In the joint frame (= the child link's frame); URDF's default is x.
    axis: Vector3<f64>,
    mimic: Option<(String, f64)>,
    /// `<limit effort velocity>`, where both are given and positive.
    limit: Option<(f64, f64)>,
}

/// Reads a URDF and makes a robot document of it (see the module's documentation).
pub fn robot_from_urdf(xml: &str) -> Result<UrdfImport, UrdfError> {
    if xml.len() > MAX_URDF_BYTES {
        return Err(UrdfError::new(
            format!(
                "the file is {:.1} MiB; a URDF import reads at most {} MiB",
                xml.len() as f64 / (1 << 20) as f64,
                MAX_URDF_BYTES >> 20
            ),
            None,
        ));
    }
    let xml = xml.strip_prefix('\u{feff}').unwrap_or(xml);
    let doc = match Document::parse(xml) {
        Ok(doc) => doc,
        Err(e) => {
            let line = Some(e.pos().row);
            if xml.contains("<xacro:") {
                return Err(UrdfError::new(XACRO_MESSAGE, line));
            }
            return Err(UrdfError::new(
                format!(
                    "not a URDF: the file is not well-formed XML ({})",
                    short(&e.to_string())
                ),
                line,
            ));
        }
    };
    let line_of = |node: Node| doc.text_pos_at(node.range().start).row;
    refuse_xacro(&doc)?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(UrdfError::new(
            format!(
                "not a URDF: the root element is <{}>, not <robot>",
                short(root.tag_name().name())
            ),
            Some(line_of(root)),
        ));
    }
    let robot_name = root.attribute("name").unwrap_or("").trim().to_string();

    let mut links: Vec<Link> = Vec::new();
    let mut joints: Vec<Joint> = Vec::new();
    let mut transmissions: Vec<(Vec<String>, Vec<String>)> = Vec::new();
    for node in root.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => links.push(read_link(node, line_of(node))?),
            "joint" => joints.push(read_joint(node, line_of(node))?),
            "transmission" => transmissions.push(read_transmission(node)),
            _ => {}
        }
    }
    if links.is_empty() {
        return Err(UrdfError::new(
            "not a robot description: the <robot> has no <link>",
            Some(line_of(root)),
        ));
    }
    if links.len() > MAX_LINKS || joints.len() > MAX_LINKS {
        return Err(UrdfError::new(
            format!(
                "the description has {} links and {} joints; the import reads at most {MAX_LINKS} of each",
                links.len(),
                joints.len()
            ),
            None,
        ));
    }
    let tree = Tree::new(&links, &joints)?;
    Import {
        robot_name,
        links: &links,
        joints: &joints,
        transmissions: &transmissions,
        tree,
        guesses: Vec::new(),
    }
    .run()
}

/// Refuses xacro: an element or attribute in the xacro namespace, or a `${…}` / `$(…)`
/// substitution in an attribute or text (comments do not count).
fn refuse_xacro(doc: &Document) -> Result<(), UrdfError> {
    let is_xacro_ns = |ns: Option<&str>| ns.is_some_and(|ns| ns.contains("xacro"));
    let substitution = |s: &str| s.contains("${") || s.contains("$(");
    for node in doc.descendants() {
        let hit = if node.is_element() {
            is_xacro_ns(node.tag_name().namespace())
                || node
                    .attributes()
                    .any(|a| is_xacro_ns(a.namespace()) || substitution(a.value()))
        } else {
            node.is_text() && node.text().is_some_and(substitution)
        };
        if hit {
            let line = doc.text_pos_at(node.range().start).row;
            return Err(UrdfError::new(XACRO_MESSAGE, Some(line)));
        }
    }
    Ok(())
}

/// A name cut to a readable length for a message.
fn short(s: &str) -> String {
    const MAX: usize = 80;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(MAX).collect::<String>())
    }
}

fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

fn children<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == name)
}

/// `n` finite numbers separated by white space.
fn numbers<const N: usize>(text: &str) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    let mut parts = text.split_whitespace();
    for o in &mut out {
        *o = parts
            .next()?
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())?;
    }
    parts.next().is_none().then_some(out)
}

fn vector_attr<const N: usize>(
    node: Node,
    attr: &str,
    default: [f64; N],
    what: &str,
    line: u32,
) -> Result<[f64; N], UrdfError> {
    match node.attribute(attr) {
        None => Ok(default),
        Some(text) => numbers::<N>(text).ok_or_else(|| {
            UrdfError::new(
                format!(
                    "{what}: `{attr}=\"{}\"` is not {N} number(s)",
                    short(text.trim())
                ),
                Some(line),
            )
        }),
    }
}

fn number_attr(node: Node, attr: &str, what: &str, line: u32) -> Result<Option<f64>, UrdfError> {
    vector_attr::<1>(node, attr, [f64::NAN], what, line).map(|[v]| (!v.is_nan()).then_some(v))
}

fn read_origin(parent: Node, what: &str, line: u32) -> Result<Pose, UrdfError> {
    match child(parent, "origin") {
        None => Ok(Pose::identity()),
        Some(o) => Ok(Pose::from_origin(
            vector_attr(o, "xyz", [0.0; 3], what, line)?,
            vector_attr(o, "rpy", [0.0; 3], what, line)?,
        )),
    }
}

fn name_of(node: Node, kind: &str, line: u32) -> Result<String, UrdfError> {
    match node.attribute("name").map(str::trim) {
        Some(name) if !name.is_empty() => Ok(name.to_string()),
        _ => Err(UrdfError::new(
            format!("a <{kind}> without a name"),
            Some(line),
        )),
    }
}

fn read_link(node: Node, line: u32) -> Result<Link, UrdfError> {
    let name = name_of(node, "link", line)?;
    let what = format!("link `{}`", short(&name));
    let mut mass = 0.0;
    let mut inertial_origin = Pose::identity();
    let mut inertia = Matrix3::zeros();
    if let Some(inertial) = child(node, "inertial") {
        inertial_origin = read_origin(inertial, &what, line)?;
        if let Some(m) = child(inertial, "mass") {
            mass = number_attr(m, "value", &what, line)?.unwrap_or(0.0);
            if mass < 0.0 {
                return Err(UrdfError::new(
                    format!("{what} has a negative mass ({mass} kg)"),
                    Some(line),
                ));
            }
        }
        if let Some(i) = child(inertial, "inertia") {
            let get = |a: &str| number_attr(i, a, &what, line).map(|v| v.unwrap_or(0.0));
            let (xx, xy, xz) = (get("ixx")?, get("ixy")?, get("ixz")?);
            let (yy, yz, zz) = (get("iyy")?, get("iyz")?, get("izz")?);
            inertia = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        }
    }
    let geometries = |tag: &'static str| -> Result<Vec<Geometry>, UrdfError> {
        children(node, tag)
            .map(|g| read_geometry(g, &what, line))
            .filter_map(Result::transpose)
            .collect()
    };
    Ok(Link {
        collisions: geometries("collision")?,
        visuals: geometries("visual")?,
        name,
        line,
        mass,
        inertial_origin,
        inertia,
    })
}

/// A `<collision>` or `<visual>`'s geometry, if it has one.
fn read_geometry(node: Node, what: &str, line: u32) -> Result<Option<Geometry>, UrdfError> {
    let Some(geometry) = child(node, "geometry") else {
        return Ok(None);
    };
    let Some(shape) = geometry.children().find(|c| c.is_element()) else {
        return Ok(None);
    };
    let radius = || -> Result<f64, UrdfError> {
        match number_attr(shape, "radius", what, line)? {
            Some(r) if r > 0.0 => Ok(r),
            Some(r) => Err(UrdfError::new(
                format!("{what}: a <{}> of radius {r} m", shape.tag_name().name()),
                Some(line),
            )),
            None => Err(UrdfError::new(
                format!("{what}: a <{}> without a radius", shape.tag_name().name()),
                Some(line),
            )),
        }
    };
    let shape = match shape.tag_name().name() {
        "cylinder" => Shape::Cylinder { radius: radius()? },
        "sphere" => Shape::Sphere { radius: radius()? },
        "box" => Shape::Box,
        "mesh" => Shape::Mesh,
        _ => Shape::Other,
    };
    Ok(Some(Geometry {
        shape,
        origin: read_origin(node, what, line)?,
    }))
}

fn read_joint(node: Node, line: u32) -> Result<Joint, UrdfError> {
    let name = name_of(node, "joint", line)?;
    let what = format!("joint `{}`", short(&name));
    let kind_text = node.attribute("type").unwrap_or("");
    let kind = JointType::parse(kind_text).ok_or_else(|| {
        UrdfError::new(
            format!(
                "{what} has type `{}`; URDF's are fixed, continuous, revolute, prismatic, floating and planar",
                short(kind_text)
            ),
            Some(line),
        )
    })?;
    let link_of = |tag: &str| -> Result<String, UrdfError> {
        child(node, tag)
            .and_then(|n| n.attribute("link"))
            .map(|l| l.trim().to_string())
            .filter(|l| !l.is_empty())
            .ok_or_else(|| UrdfError::new(format!("{what} has no <{tag} link=…>"), Some(line)))
    };
    let axis = match child(node, "axis") {
        None => Vector3::x(),
        Some(a) => Vector3::from(vector_attr(a, "xyz", [1.0, 0.0, 0.0], &what, line)?),
    };
    if matches!(kind, JointType::Continuous | JointType::Revolute) && axis.norm() < 1e-9 {
        return Err(UrdfError::new(
            format!("{what} has a zero axis"),
            Some(line),
        ));
    }
    let mimic = match child(node, "mimic") {
        None => None,
        Some(m) => m.attribute("joint").map(|j| {
            let multiplier = number_attr(m, "multiplier", &what, line)
                .ok()
                .flatten()
                .unwrap_or(1.0);
            (j.trim().to_string(), multiplier)
        }),
    };
    let limit = child(node, "limit").and_then(|l| {
        let effort = number_attr(l, "effort", &what, line).ok().flatten()?;
        let velocity = number_attr(l, "velocity", &what, line).ok().flatten()?;
        (effort > 0.0 && velocity > 0.0).then_some((effort, velocity))
    });
    Ok(Joint {
        parent: link_of("parent")?,
        child: link_of("child")?,
        origin: read_origin(node, &what, line)?,
        name,
        line,
        kind,
        axis,
        mimic,
        limit,
    })
}

/// A `<transmission>`'s joints and actuators, by name.
fn read_transmission(node: Node) -> (Vec<String>, Vec<String>) {
    let names = |tag| -> Vec<String> {
        children(node, tag)
            .filter_map(|n| n.attribute("name"))
            .map(|n| n.trim().to_string())
            .collect()
    };
    (names("joint"), names("actuator"))
}

/// The kinematic tree: each link's parent joint and its pose in its root's frame.
struct Tree {
    link_index: HashMap<String, usize>,
    /// The joint whose child the link is.
    parent_joint: Vec<Option<usize>>,
    /// Pose in the frame of the link's root, and the root.
    pose: Vec<Option<(Pose, usize)>>,
    roots: Vec<usize>,
}

impl Tree {
    fn new(links: &[Link], joints: &[Joint]) -> Result<Tree, UrdfError> {
        let mut link_index = HashMap::new();
        for (i, l) in links.iter().enumerate() {
            if link_index.insert(l.name.clone(), i).is_some() {
                return Err(UrdfError::new(
                    format!("two links are named `{}`", short(&l.name)),
                    Some(l.line),
                ));
            }
        }
        let mut names = HashSet::new();
        let mut parent_joint = vec![None; links.len()];
        let mut by_parent: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for (k, j) in joints.iter().enumerate() {
            if !names.insert(j.name.as_str()) {
                return Err(UrdfError::new(
                    format!("two joints are named `{}`", short(&j.name)),
                    Some(j.line),
                ));
            }
            let find = |link: &str, role: &str| {
                link_index.get(link).copied().ok_or_else(|| {
                    UrdfError::new(
                        format!(
                            "joint `{}` names {role} link `{}`, which no <link> defines",
                            short(&j.name),
                            short(link)
                        ),
                        Some(j.line),
                    )
                })
            };
            let (p, c) = (find(&j.parent, "parent")?, find(&j.child, "child")?);
            if let Some(other) = parent_joint[c] {
                let other: &Joint = &joints[other];
                return Err(UrdfError::new(
                    format!(
                        "link `{}` is the child of two joints, `{}` and `{}`",
                        short(&j.child),
                        short(&other.name),
                        short(&j.name)
                    ),
                    Some(j.line),
                ));
            }
            parent_joint[c] = Some(k);
            by_parent[p].push(k);
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        if roots.is_empty() {
            return Err(UrdfError::new(
                "the joints form a loop: every link is the child of a joint, so there is no root link",
                None,
            ));
        }
        let mut pose = vec![None; links.len()];
        for &root in &roots {
            pose[root] = Some((Pose::identity(), root));
            let mut stack = vec![root];
            while let Some(l) = stack.pop() {
                let (here, _) = pose[l].expect("visited links have a pose");
                for &k in &by_parent[l] {
                    let c = link_index[&joints[k].child];
                    if pose[c].is_none() {
                        pose[c] = Some((here.then(&joints[k].origin), root));
                        stack.push(c);
                    }
                }
            }
        }
        Ok(Tree {
            link_index,
            parent_joint,
            pose,
            roots,
        })
    }
}

#[derive(Debug, Clone)]
enum Role {
    Driven,
    Passive(PassiveKind),
}

/// A wheel or caster found in the URDF.
#[derive(Debug, Clone)]
struct Contact {
    /// The joint it hangs on, if any (a sphere of the base has none).
    joint: Option<usize>,
    link: usize,
    role: Role,
    x: f64,
    y: f64,
    /// Height of the link origin (the hub) in the base frame.
    z: f64,
    beta_deg: f64,
    gamma_deg: f64,
    /// None: to guess from the height above the ground.
    radius: Option<f64>,
    mass: f64,
}

struct Import<'a> {
    robot_name: String,
    links: &'a [Link],
    joints: &'a [Joint],
    transmissions: &'a [(Vec<String>, Vec<String>)],
    tree: Tree,
    guesses: Vec<String>,
}

fn wheel_named(names: &str) -> bool {
    ["wheel", "tire", "tyre"].iter().any(|w| names.contains(w))
}

fn caster_named(names: &str) -> bool {
    ["caster", "castor", "ball"]
        .iter()
        .any(|w| names.contains(w))
}

/// The URDF's literal back from the noise of composing transforms: `v` on the nearest
/// multiple of 1e-9 where it lies within 1e-12 of it (0.08000000000000002 → 0.08), else
/// `v` as it is.
fn clean(v: f64) -> f64 {
    let r = snap(v, 1e-9);
    if (r - v).abs() <= 1e-12 * v.abs().max(1.0) {
        r
    } else {
        v
    }
}

/// Rounds to a multiple of `step`.
fn snap(v: f64, step: f64) -> f64 {
    // n / 10^k is the double nearest the decimal n·10^-k, as the literal's parse is.
    let r = (v / step).round() / (1.0 / step).round();
    if r == 0.0 { 0.0 } else { r }
}

/// Rounds to `digits` significant digits.
fn significant(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = digits - 1 - v.abs().log10().floor() as i32;
    if e >= 0 {
        let s = 10f64.powi(e);
        (v * s).round() / s
    } else {
        let s = 10f64.powi(-e);
        (v / s).round() * s
    }
}

impl Import<'_> {
    fn run(mut self) -> Result<UrdfImport, UrdfError> {
        let base = self.base();
        let Some((base_pose, base_root)) = self.tree.pose[base] else {
            let link = &self.links[base];
            return Err(UrdfError::new(
                format!(
                    "link `{}` hangs in a loop of joints: no root link is above it",
                    short(&link.name)
                ),
                Some(link.line),
            ));
        };
        let links = self.links;
        let joints = self.joints;
        // Every link's pose relative to the base, for the links of the base's tree.
        let rel: Vec<Option<Pose>> = self
            .tree
            .pose
            .iter()
            .map(|p| {
                p.filter(|(_, root)| *root == base_root)
                    .map(|(pose, _)| pose.relative_to(&base_pose))
            })
            .collect();
        let detached: Vec<&str> = rel
            .iter()
            .zip(links)
            .filter(|(p, _)| p.is_none())
            .map(|(_, l)| l.name.as_str())
            .collect();
        if !detached.is_empty() {
            self.guesses.push(format!(
                "{} link(s) not connected to `{}` were left out of the wheels: {}",
                detached.len(),
                links[base].name,
                list(&detached)
            ));
        }
        // Each joint's axis in the base frame (the joint frame is the child's frame).
        let axis: Vec<Option<Vector3<f64>>> = joints
            .iter()
            .map(|j| {
                let c = self.tree.link_index[&j.child];
                rel[c].map(|p| (p.r * j.axis).normalize())
            })
            .collect();
        let ancestors_of_base: HashSet<usize> = self.ancestors(base).into_iter().collect();

        let mut driven: Vec<Contact> = Vec::new();
        let mut passive: Vec<Contact> = Vec::new();
        for (k, j) in joints.iter().enumerate() {
            let c = self.tree.link_index[&j.child];
            let (Some(pose), Some(a)) = (rel[c], axis[k]) else {
                continue;
            };
            if c == base || ancestors_of_base.contains(&c) {
                continue;
            }
            let link = &links[c];
            let names = format!("{} {}", j.name, link.name).to_lowercase();
            let contact = |role: Role, radius: Option<f64>, beta_deg: f64| Contact {
                joint: Some(k),
                link: c,
                role,
                x: clean(pose.t.x),
                y: clean(pose.t.y),
                z: pose.t.z,
                beta_deg,
                gamma_deg: 0.0,
                radius,
                mass: link.mass,
            };
            match j.kind {
                JointType::Continuous | JointType::Revolute
                    if j.kind == JointType::Continuous
                        || wheel_named(&names)
                        || caster_named(&names) =>
                {
                    if a.z.abs() >= SWIVEL_MIN_Z {
                        continue; // a swivel, a steering axis or a spinning sensor
                    }
                    if a.z.abs() > AXLE_MAX_Z {
                        self.guesses.push(format!(
                            "joint `{}`: its axis is {:.0}° from horizontal, so it was not taken for a wheel",
                            j.name,
                            a.z.abs().asin().to_degrees()
                        ));
                        continue;
                    }
                    let beta_deg = drive_angle_deg(a);
                    let swivel = self.swivel_above(c, base, &axis);
                    let is_caster = caster_named(&names) || swivel.is_some();
                    match link.round_shape().map(|g| (g.shape, g)) {
                        Some((Shape::Cylinder { radius }, g)) => {
                            if is_caster {
                                passive.push(contact(
                                    Role::Passive(PassiveKind::Caster),
                                    Some(radius),
                                    beta_deg,
                                ));
                            } else {
                                self.check_cylinder_axis(j, link, &g);
                                driven.push(contact(Role::Driven, Some(radius), beta_deg));
                            }
                        }
                        Some((Shape::Sphere { radius }, _))
                            if wheel_named(&names) && !is_caster =>
                        {
                            // Simulators' trick: a wheel that collides as a sphere.
                            self.guesses.push(format!(
                                "wheel `{}` collides as a sphere: taken for a driven wheel of the sphere's radius",
                                link.name
                            ));
                            driven.push(contact(Role::Driven, Some(radius), beta_deg));
                        }
                        Some((Shape::Sphere { radius }, _)) => {
                            if !is_caster {
                                self.guesses.push(format!(
                                    "`{}` is a sphere on a turning joint: taken for a ball caster, not a driven wheel",
                                    link.name
                                ));
                            }
                            passive.push(contact(
                                Role::Passive(PassiveKind::BallCaster),
                                Some(radius),
                                beta_deg,
                            ));
                        }
                        _ if is_caster => {
                            passive.push(contact(
                                Role::Passive(PassiveKind::Caster),
                                None,
                                beta_deg,
                            ));
                        }
                        _ if wheel_named(&names) => {
                            return Err(UrdfError::new(
                                format!(
                                    "wheel link `{}` (joint `{}`) has no <cylinder> in its <collision> or <visual>{}, so its radius is unknown: give it a <collision><geometry><cylinder radius=… length=…/>",
                                    short(&link.name),
                                    short(&j.name),
                                    if link.has_mesh() {
                                        " (only a mesh)"
                                    } else {
                                        ""
                                    }
                                ),
                                Some(link.line),
                            ));
                        }
                        _ => {
                            self.guesses.push(format!(
                                "joint `{}` ({}) was not taken for a wheel: its link `{}` has no cylinder and no wheel-like name",
                                j.name,
                                j.kind.as_str(),
                                link.name
                            ));
                        }
                    }
                }
                JointType::Fixed if caster_named(&names) => {
                    let role = |kind| Role::Passive(kind);
                    match link.round_shape().map(|g| g.shape) {
                        Some(Shape::Sphere { radius }) => {
                            passive.push(contact(role(PassiveKind::BallCaster), Some(radius), 0.0))
                        }
                        Some(Shape::Cylinder { radius }) => {
                            passive.push(contact(role(PassiveKind::Caster), Some(radius), 0.0))
                        }
                        _ => passive.push(contact(role(PassiveKind::BallCaster), None, 0.0)),
                    }
                }
                _ => {}
            }
        }
        if driven.len() + passive.len() > 4 * MAX_CONTACTS {
            return Err(UrdfError::new(
                format!(
                    "found {} wheels and casters; a robot has at most {MAX_CONTACTS}",
                    driven.len() + passive.len()
                ),
                None,
            ));
        }
        // A caster's mount holding the caster's wheel or ball is not a second contact.
        let holders: HashSet<usize> = driven
            .iter()
            .chain(&passive)
            .flat_map(|c| self.ancestors(c.link))
            .collect();
        passive.retain(|p| !holders.contains(&p.link));

        if driven.len() < 2 {
            return Err(self.too_few_wheels(&driven));
        }
        // The ground plane: under the driven wheels.
        let ground_z = driven
            .iter()
            .map(|w| w.z - w.radius.unwrap_or(0.0))
            .sum::<f64>()
            / driven.len() as f64;

        if driven.len() + passive.len() < 3 {
            self.spheres_of_the_base(base, &rel, ground_z, &mut passive);
        }
        if driven.len() + passive.len() < 3 {
            return Err(UrdfError::new(
                format!(
                    "found {} driven wheels ({}) but no caster: omnisim needs a third contact. A caster is a link named *caster* or *ball* (on a fixed or a turning joint), or a <sphere> collision of the base touching the ground",
                    driven.len(),
                    list(
                        &driven
                            .iter()
                            .map(|c| self.contact_name(c))
                            .collect::<Vec<_>>()
                    )
                ),
                None,
            ));
        }
        self.roller_angles(&mut driven);

        let mut to_fill: Vec<String> = Vec::new();
        let mut wheels: Vec<WheelDoc> = Vec::new();
        for w in &driven {
            wheels.push(WheelDoc {
                x_m: w.x,
                y_m: w.y,
                drive_angle_deg: w.beta_deg,
                roller_angle_deg: w.gamma_deg,
                radius_m: w.radius.expect("driven wheels have a radius"),
                mass_kg: clean(w.mass),
                passive: None,
            });
        }
        for p in &passive {
            let Role::Passive(kind) = p.role else {
                continue;
            };
            let radius = match p.radius {
                Some(r) => r,
                None => {
                    let height = clean(p.z - ground_z);
                    let plausible = (1e-3..=0.5).contains(&height);
                    let r = if plausible { height } else { 0.01 };
                    let link = &self.links[p.link].name;
                    self.guesses.push(if plausible {
                        format!(
                            "`{link}` has no sphere or cylinder: its radius is taken as its origin's height above the ground, {r} m (only its rolling resistance μc matters)"
                        )
                    } else {
                        format!("`{link}` has no sphere or cylinder: its radius is a placeholder 0.01 m (only its rolling resistance μc matters)")
                    });
                    to_fill.push(format!("wheels[{}].radius_m", wheels.len()));
                    r
                }
            };
            if p.radius.is_none() || p.joint.is_none() {
                let link = &self.links[p.link].name;
                self.guesses.push(format!(
                    "`{link}` taken for a {} ({})",
                    kind.as_str().replace('_', " "),
                    if p.joint.is_none() {
                        "from its sphere touching the ground"
                    } else {
                        "the URDF does not say what kind of caster it is"
                    }
                ));
            }
            wheels.push(WheelDoc {
                x_m: p.x,
                y_m: p.y,
                drive_angle_deg: 0.0,
                roller_angle_deg: 0.0,
                radius_m: radius,
                mass_kg: clean(p.mass),
                passive: Some(kind),
            });
        }
        let motors = self.motor_groups(&driven);

        // Mass, centre of mass and yaw inertia from the links' <inertial>s.
        let total: f64 = links.iter().map(|l| l.mass).sum();
        let mass_kg = if total > 0.0 {
            clean(total)
        } else {
            self.guesses
                .push("no link has an <inertial> mass: mass_kg is a placeholder 1 kg".to_string());
            to_fill.push("mass_kg".into());
            1.0
        };
        let mut com = Vector3::zeros();
        let mut placed = 0.0;
        for (l, p) in links.iter().zip(&rel) {
            if let Some(p) = p {
                com += l.mass * p.then(&l.inertial_origin).t;
                placed += l.mass;
            }
        }
        let (com_x, com_y, com_h, yaw) = if placed > 0.0 {
            com /= placed;
            let mut iz = 0.0;
            for (l, p) in links.iter().zip(&rel) {
                if let Some(p) = p {
                    let frame = p.then(&l.inertial_origin);
                    let i = frame.r * l.inertia * frame.r.transpose();
                    let (dx, dy) = (frame.t.x - com.x, frame.t.y - com.y);
                    iz += i[(2, 2)] + l.mass * (dx * dx + dy * dy);
                }
            }
            (
                snap(com.x, 1e-6),
                snap(com.y, 1e-6),
                snap((com.z - ground_z).max(0.0), 1e-6),
                (iz > 0.0).then(|| significant(iz, 6)),
            )
        } else {
            (0.0, 0.0, 0.0, None)
        };
        if placed > 0.0 {
            self.guesses.push(format!(
                "centre of mass at ({com_x}, {com_y}) m, {com_h} m above the ground, from the links' <inertial> origins{}: descriptions often place these roughly or leave out a payload or a battery, check them",
                if yaw.is_some() { ", and yaw_inertia_kgm2 from their inertias" } else { "" }
            ));
        }

        let supply_v = DEFAULT_SUPPLY_V;
        let motor = self.default_motor(&driven, &joints_of(&driven, joints), mass_kg, supply_v);
        to_fill.extend(
            [
                "motor.kt_nm_per_a",
                "motor.ke_v_s_per_rad",
                "motor.resistance_ohm",
                "motor.inductance_h",
                "motor.no_load_current_a",
                "motor.gear_ratio",
                "motor.gear_efficiency",
                "supply_v",
                "friction.mu_rolling",
                "friction.mu_sliding",
            ]
            .map(String::from),
        );
        if driven.iter().any(|w| w.gamma_deg != 0.0) {
            to_fill.push("friction.mu_roller".into());
        }
        if !passive.is_empty() {
            to_fill.push("friction.mu_caster".into());
        }

        let doc = RobotDoc {
            name: (!self.robot_name.is_empty()).then(|| self.robot_name.clone()),
            floor: None,
            wheel_type: None,
            mass_kg,
            yaw_inertia_kgm2: yaw,
            size_m: None,
            com_offset_x_m: com_x,
            com_offset_y_m: com_y,
            com_height_m: com_h,
            layout: None,
            wheels: Some(wheels),
            motors: Some(motors),
            friction: FrictionParams::default(),
            motor,
            supply_v,
        };
        let robot = serde_json::to_value(&doc).map_err(|e| {
            UrdfError::new(
                format!("the robot document could not be written: {e}"),
                None,
            )
        })?;
        if let Err(e) = Robot::from_json(&robot) {
            return Err(UrdfError::new(
                format!("the robot made of this URDF is not valid: {e}"),
                None,
            ));
        }
        Ok(UrdfImport {
            robot,
            to_fill,
            guesses: self.guesses,
        })
    }

    /// `base_link`, else `base_footprint`, else the root (the largest tree's).
    fn base(&mut self) -> usize {
        for name in ["base_link", "base_footprint"] {
            if let Some(&i) = self.tree.link_index.get(name) {
                return i;
            }
        }
        let roots = &self.tree.roots;
        if roots.len() == 1 {
            return roots[0];
        }
        let size = |r: usize| {
            self.tree
                .pose
                .iter()
                .flatten()
                .filter(|(_, root)| *root == r)
                .count()
        };
        let best = *roots
            .iter()
            .max_by_key(|&&r| (size(r), std::cmp::Reverse(r)))
            .expect("there is a root");
        self.guesses.push(format!(
            "no base_link or base_footprint, and {} root links: the body frame is `{}`, the root of the largest tree",
            roots.len(),
            self.links[best].name
        ));
        best
    }

    /// The links above `link`, nearest first, up to its root (or once round a loop).
    fn ancestors(&self, link: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut here = link;
        while let Some(k) = self.tree.parent_joint[here] {
            here = self.tree.link_index[&self.joints[k].parent];
            if out.len() >= self.links.len() {
                break;
            }
            out.push(here);
        }
        out
    }

    /// A free swivel between the base and `link` (exclusive): a continuous joint with a
    /// vertical axis, or a revolute one named like a caster. A revolute vertical joint
    /// otherwise is steering: the wheel stays driven, at the steering angle 0 (said).
    fn swivel_above(
        &mut self,
        link: usize,
        base: usize,
        axis: &[Option<Vector3<f64>>],
    ) -> Option<usize> {
        let mut here = self.tree.link_index[&self.joints[self.tree.parent_joint[link]?].parent];
        let mut steps = 0;
        while here != base && steps < self.links.len() {
            let k = self.tree.parent_joint[here]?;
            let j = &self.joints[k];
            let vertical = axis[k].is_some_and(|a| a.z.abs() >= SWIVEL_MIN_Z);
            if vertical && matches!(j.kind, JointType::Continuous | JointType::Revolute) {
                let names = format!("{} {}", j.name, self.links[here].name).to_lowercase();
                if j.kind == JointType::Continuous || caster_named(&names) {
                    return Some(k);
                }
                let note = format!(
                    "joint `{}` steers the wheel `{}`: omnisim has no steering, the wheel is taken at the steering angle 0",
                    j.name, self.links[link].name
                );
                if !self.guesses.contains(&note) {
                    self.guesses.push(note);
                }
            }
            here = self.tree.link_index[&j.parent];
            steps += 1;
        }
        None
    }

    fn check_cylinder_axis(&mut self, j: &Joint, link: &Link, g: &Geometry) {
        let cylinder_axis = g.origin.r * Vector3::z();
        if cylinder_axis.dot(&j.axis.normalize()).abs() < 0.9 {
            self.guesses.push(format!(
                "the cylinder of `{}` does not lie along its joint's axis: its radius was taken as the wheel's all the same",
                link.name
            ));
        }
    }

    /// Spheres of the base (and of links fixed to it) whose bottom touches the ground:
    /// ball casters many descriptions draw as a collision of the base.
    fn spheres_of_the_base(
        &self,
        base: usize,
        rel: &[Option<Pose>],
        ground_z: f64,
        passive: &mut Vec<Contact>,
    ) {
        for (i, link) in self.links.iter().enumerate() {
            let rigid = i == base || self.fixed_path_to(i, base) == Some(true);
            let Some(pose) = rel[i].filter(|_| rigid) else {
                continue;
            };
            for g in &link.collisions {
                let Shape::Sphere { radius } = g.shape else {
                    continue;
                };
                let centre = pose.then(&g.origin).t;
                let gap = centre.z - radius - ground_z;
                if gap.abs() <= (0.25 * radius).max(0.005) {
                    passive.push(Contact {
                        joint: None,
                        link: i,
                        role: Role::Passive(PassiveKind::BallCaster),
                        x: clean(centre.x),
                        y: clean(centre.y),
                        z: centre.z,
                        beta_deg: 0.0,
                        gamma_deg: 0.0,
                        radius: Some(radius),
                        mass: 0.0,
                    });
                }
            }
        }
    }

    /// Whether the joints from `link` up to `base` are all fixed (None: `base` is not
    /// above `link`).
    fn fixed_path_to(&self, link: usize, base: usize) -> Option<bool> {
        let mut here = link;
        let mut fixed = true;
        for _ in 0..self.links.len() {
            if here == base {
                return Some(fixed);
            }
            let k = self.tree.parent_joint[here]?;
            fixed &= self.joints[k].kind == JointType::Fixed;
            here = self.tree.link_index[&self.joints[k].parent];
        }
        None
    }

    fn contact_name(&self, c: &Contact) -> String {
        match c.joint {
            Some(k) => self.joints[k].name.clone(),
            None => self.links[c.link].name.clone(),
        }
    }

    fn too_few_wheels(&self, driven: &[Contact]) -> UrdfError {
        let found: Vec<String> = self
            .joints
            .iter()
            .map(|j| format!("{} ({})", j.name, j.kind.as_str()))
            .collect();
        let wheels: Vec<String> = driven.iter().map(|c| self.contact_name(c)).collect();
        UrdfError::new(
            format!(
                "found {} driven wheel(s){}; omnisim needs at least 2. A driven wheel is a continuous joint (or a revolute one named *wheel*) with a horizontal axis whose link has a <cylinder>. The joints are: {}",
                driven.len(),
                if wheels.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", list(&wheels))
                },
                if found.is_empty() {
                    "none".to_string()
                } else {
                    list(&found)
                }
            ),
            None,
        )
    }

    /// γ from names (a URDF cannot say a wheel has rollers): `mecanum` → ±45° in the X
    /// pattern of the `mecanum_rect` layout (γ = −45° front-left and rear-right, +45°
    /// front-right and rear-left, so γ = −45° sgn x sgn y), `omni` → 90°.
    fn roller_angles(&mut self, driven: &mut [Contact]) {
        let robot = self.robot_name.to_lowercase();
        let named = |c: &Contact, word: &str| {
            let link = &self.links[c.link].name;
            let joint = c.joint.map(|k| self.joints[k].name.as_str()).unwrap_or("");
            format!("{joint} {link}").to_lowercase().contains(word)
        };
        let mut mecanum = Vec::new();
        let mut omni = Vec::new();
        for c in driven.iter() {
            if named(c, "mecanum") {
                mecanum.push(true);
                omni.push(false);
            } else {
                mecanum.push(false);
                omni.push(named(c, "omni"));
            }
        }
        let from_robot = !mecanum.iter().chain(&omni).any(|&b| b);
        if from_robot && robot.contains("mecanum") {
            mecanum.fill(true);
        } else if from_robot && robot.contains("omni") {
            omni.fill(true);
        }
        let mut on_axis = Vec::new();
        for (i, c) in driven.iter_mut().enumerate() {
            if mecanum[i] {
                let s = c.x.signum() * c.y.signum();
                if c.x == 0.0 || c.y == 0.0 {
                    on_axis.push(self.links[c.link].name.clone());
                }
                c.gamma_deg = if s > 0.0 { -45.0 } else { 45.0 };
            } else if omni[i] {
                c.gamma_deg = 90.0;
            }
        }
        let source = if from_robot {
            "the robot's name"
        } else {
            "their names"
        };
        let count_m = mecanum.iter().filter(|&&b| b).count();
        let count_o = omni.iter().filter(|&&b| b).count();
        if count_m > 0 {
            self.guesses.push(format!(
                "{count_m} wheel(s) taken for Mecanum wheels from {source}: rollers at 45° in the usual X pattern (−45° front-left and rear-right, +45° front-right and rear-left, as the mecanum_rect layout); a URDF cannot say the rollers, so if the robot strafes the wrong way, flip the signs of roller_angle_deg"
            ));
        }
        if !on_axis.is_empty() {
            self.guesses.push(format!(
                "Mecanum wheel(s) {} sit on a body axis, so their X-pattern sign is a guess (+45°)",
                list(&on_axis)
            ));
        }
        if count_o > 0 {
            self.guesses.push(format!(
                "{count_o} wheel(s) taken for omni wheels (rollers at 90°) from {source}: a URDF cannot say the rollers"
            ));
        }
    }

    /// One motor per driven wheel, but wheels that share an actuator (`<transmission>`),
    /// mimic one another, or (four conventional wheels on two sides) whose names say
    /// they are chained, share a motor.
    fn motor_groups(&mut self, driven: &[Contact]) -> Vec<MotorGroupDoc> {
        let names: Vec<String> = driven
            .iter()
            .map(|c| {
                c.joint
                    .map(|k| self.joints[k].name.clone())
                    .unwrap_or_default()
            })
            .collect();
        let mut groups = Groups::new(driven, &names);
        for (joints, actuators) in self.transmissions {
            let wheels: Vec<usize> = joints
                .iter()
                .filter_map(|j| names.iter().position(|n| n == j))
                .collect();
            for &w in wheels.iter().skip(1) {
                groups.join(wheels[0], w, actuators.first().cloned());
            }
        }
        // The same actuator in several transmissions.
        let mut shared: Vec<(&str, Vec<usize>)> = Vec::new();
        for (joints, actuators) in self.transmissions {
            for a in actuators {
                for j in joints {
                    if let Some(w) = names.iter().position(|n| n == j) {
                        match shared.iter_mut().find(|(name, _)| name == a) {
                            Some((_, list)) => list.push(w),
                            None => shared.push((a.as_str(), vec![w])),
                        }
                    }
                }
            }
        }
        for (a, wheels) in &shared {
            for &w in wheels.iter().skip(1) {
                if groups.group[w] != groups.group[wheels[0]] {
                    groups.join(wheels[0], w, Some(a.to_string()));
                }
            }
        }
        for (i, c) in driven.iter().enumerate() {
            let Some((other, multiplier)) = c.joint.and_then(|k| self.joints[k].mimic.clone())
            else {
                continue;
            };
            if let Some(j) = names.iter().position(|n| *n == other) {
                if multiplier > 0.0 {
                    groups.join(j, i, None);
                } else {
                    groups.refused.push(format!(
                        "{} and {} (mimic multiplier {multiplier})",
                        names[j], names[i]
                    ));
                }
            }
        }
        let four_sided = driven.len() == 4
            && driven.iter().all(|c| c.gamma_deg == 0.0)
            && driven.iter().filter(|c| c.y > 0.0).count() == 2
            && driven.iter().filter(|c| c.y < 0.0).count() == 2;
        if four_sided && !groups.merged {
            let says = |s: &str| {
                let s = s.to_lowercase();
                s.contains("chain") || s.contains("belt")
            };
            let chained = says(&self.robot_name)
                || self.joints.iter().any(|j| says(&j.name))
                || self.links.iter().any(|l| says(&l.name))
                || self
                    .transmissions
                    .iter()
                    .any(|(js, acts)| js.iter().chain(acts).any(|n| says(n)));
            let left: Vec<usize> = (0..4).filter(|&i| driven[i].y > 0.0).collect();
            let right: Vec<usize> = (0..4).filter(|&i| driven[i].y < 0.0).collect();
            let sides = format!(
                "motors [{{\"name\": \"left\", \"wheels\": [{}, {}]}}, {{\"name\": \"right\", \"wheels\": [{}, {}]}}]",
                left[0], left[1], right[0], right[1]
            );
            if !chained {
                self.guesses.push(format!(
                    "four conventional wheels (skid-steer): one motor per wheel, as nothing in the URDF says each side's wheels are chained; if they are (a Husky's are), give {sides}"
                ));
            } else if groups.join(left[0], left[1], Some("left".into()))
                && groups.join(right[0], right[1], Some("right".into()))
            {
                self.guesses.push(format!(
                    "four wheels on two sides and a name saying chain or belt: one motor per side, {sides}"
                ));
            } else {
                // Undo a half-made pair (the refusal is said below).
                let refused = std::mem::take(&mut groups.refused);
                groups = Groups::new(driven, &names);
                groups.refused = refused;
            }
        }
        if !groups.refused.is_empty() {
            self.guesses.push(format!(
                "wheels linked in the URDF but turning in opposite senses or of different radii keep a motor each: {}",
                groups.refused.join("; ")
            ));
        }
        groups.into_docs()
    }

    /// A placeholder motor at the wheel (gear ratio 1): from the driven joints'
    /// `<limit effort velocity>` where they all have one (stall torque = effort, no-load
    /// speed = velocity at the supply voltage), else sized for 1 m/s at the supply with
    /// a stall torque of half the wheel's share of the weight times its radius.
    fn default_motor(
        &mut self,
        driven: &[Contact],
        limits: &[Option<(f64, f64)>],
        mass_kg: f64,
        supply_v: f64,
    ) -> MotorParams {
        let radius =
            driven.iter().map(|c| c.radius.unwrap_or(0.05)).sum::<f64>() / driven.len() as f64;
        let all: Option<Vec<(f64, f64)>> = limits.iter().copied().collect();
        let (stall_nm, no_load_rad_s) = match all.filter(|l| !l.is_empty()) {
            Some(l) => {
                let effort = l.iter().map(|x| x.0).fold(f64::INFINITY, f64::min);
                let velocity = l.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
                self.guesses.push(format!(
                    "motor: a placeholder from the wheel joints' <limit>: stall torque {effort} N·m and no-load speed {velocity} rad/s at the wheel at {supply_v} V"
                ));
                (effort, velocity)
            }
            None => {
                let stall = 0.5 * mass_kg * GRAVITY_M_S2 * radius / driven.len() as f64;
                let speed = 1.0 / radius;
                self.guesses.push(format!(
                    "motor: a placeholder sized for 1 m/s at {supply_v} V and a stall torque of half a wheel's share of the weight times its radius ({} N·m at the wheel); not from the URDF",
                    significant(stall, 4)
                ));
                (stall, speed)
            }
        };
        let ke = significant(supply_v / no_load_rad_s, 4);
        let resistance = significant(supply_v * ke / stall_nm, 4);
        let stall_a = supply_v / resistance;
        MotorParams {
            kt_nm_per_a: ke,
            ke_v_s_per_rad: Some(ke),
            resistance_ohm: resistance,
            inductance_h: 0.001,
            no_load_current_a: significant(0.05 * stall_a, 3),
            viscous_nm_s_per_rad: 0.0,
            current_limit_a: None,
            gear_ratio: 1.0,
            rotor_inertia_kgm2: 0.0,
            gear_efficiency: 1.0,
            constants_at: Default::default(),
            regeneration: false,
        }
    }
}

/// Motor groups being formed: `group[i]` is the group of driven wheel i (the index of a
/// wheel of it), `label[g]` the group's name where something named it.
struct Groups<'a> {
    driven: &'a [Contact],
    names: &'a [String],
    group: Vec<usize>,
    label: Vec<Option<String>>,
    merged: bool,
    refused: Vec<String>,
}

impl<'a> Groups<'a> {
    fn new(driven: &'a [Contact], names: &'a [String]) -> Groups<'a> {
        Groups {
            driven,
            names,
            group: (0..driven.len()).collect(),
            label: vec![None; driven.len()],
            merged: false,
            refused: Vec::new(),
        }
    }

    /// Puts wheels i and j on one motor if they turn at one speed (same drive direction
    /// and radius, as `Robot` requires of a motor's wheels).
    fn join(&mut self, i: usize, j: usize, name: Option<String>) -> bool {
        let (a, b) = (&self.driven[i], &self.driven[j]);
        if (a.beta_deg - b.beta_deg).abs() > 1e-6
            || (a.radius.unwrap_or(0.0) - b.radius.unwrap_or(0.0)).abs() > 1e-12
        {
            self.refused
                .push(format!("{} and {}", self.names[i], self.names[j]));
            return false;
        }
        let (gi, gj) = (self.group[i], self.group[j]);
        for g in self.group.iter_mut() {
            if *g == gj {
                *g = gi;
            }
        }
        if gi != gj {
            let other = self.label[gj].take();
            self.label[gi] = self.label[gi].take().or(other);
        }
        if self.label[gi].is_none() {
            self.label[gi] = name;
        }
        self.merged = true;
        true
    }

    /// The groups in the order of their first wheel, named by their label or their
    /// first wheel's joint (less a `_joint` suffix), each name once.
    fn into_docs(self) -> Vec<MotorGroupDoc> {
        let mut order: Vec<usize> = Vec::new();
        for &g in &self.group {
            if !order.contains(&g) {
                order.push(g);
            }
        }
        let mut used: HashSet<String> = HashSet::new();
        order
            .iter()
            .map(|&g| {
                let wheels: Vec<usize> = (0..self.group.len())
                    .filter(|&i| self.group[i] == g)
                    .collect();
                let base = self.label[g].clone().unwrap_or_else(|| {
                    let n = &self.names[wheels[0]];
                    n.strip_suffix("_joint")
                        .filter(|s| !s.is_empty())
                        .unwrap_or(n)
                        .to_string()
                });
                let base = if base.trim().is_empty() {
                    "M".to_string()
                } else {
                    base
                };
                let mut name = base.clone();
                let mut k = 2;
                while !used.insert(name.clone()) {
                    name = format!("{base}_{k}");
                    k += 1;
                }
                MotorGroupDoc {
                    name: Some(name),
                    wheels,
                }
            })
            .collect()
    }
}

fn joints_of(driven: &[Contact], joints: &[Joint]) -> Vec<Option<(f64, f64)>> {
    driven
        .iter()
        .map(|c| c.joint.and_then(|k| joints[k].limit))
        .collect()
}

/// β of a wheel whose axle (the joint axis, in the base frame, positive rotation by the
/// right-hand rule) is `a`. The hub of a wheel of radius R spinning at φ̇ about a, with
/// its contact point −R ẑ below the hub at rest on the floor, moves at
/// v = −φ̇ a × (−R ẑ) = R φ̇ (a × ẑ): so positive rotation drives the hub along
/// d = a × ẑ = (a_y, −a_x, 0), and β = atan2(−a_x, a_y). A left wheel with axis +y
/// (TurtleBot3: axis z after rpy (−π/2, 0, 0)) has β = 0, forward; a wheel with axis −y
/// has β = 180°: positive rotation drives it backwards.
fn drive_angle_deg(a: Vector3<f64>) -> f64 {
    let beta = (-a.x).atan2(a.y).to_degrees();
    let beta = snap(beta, 1e-6);
    // (−180, 180]: atan2 gives −180 for a tiny negative a_x.
    if beta <= -180.0 {
        beta + 360.0
    } else {
        beta + 0.0
    }
}

fn list<S: AsRef<str>>(items: &[S]) -> String {
    const MAX: usize = 12;
    let mut out: Vec<String> = items.iter().take(MAX).map(|s| short(s.as_ref())).collect();
    if items.len() > MAX {
        out.push(format!("and {} more", items.len() - MAX));
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_direction_is_axle_cross_up() {
        assert_eq!(drive_angle_deg(Vector3::y()), 0.0);
        assert_eq!(drive_angle_deg(-Vector3::y()), 180.0);
        assert_eq!(drive_angle_deg(Vector3::x()), -90.0);
        assert_eq!(drive_angle_deg(-Vector3::x()), 90.0);
        // TurtleBot3: axis z after rpy (−1.57, 0, 0).
        let r = Pose::from_origin([0.0; 3], [-1.57, 0.0, 0.0]).r;
        assert_eq!(drive_angle_deg(r * Vector3::z()), 0.0);
    }

    #[test]
    fn rpy_is_fixed_axis_roll_pitch_yaw() {
        let p = Pose::from_origin([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let x = p.r * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12, "{x}");
        // Roll first: roll −90° sends z to +y, then yaw 90° sends +y to −x.
        let p = Pose::from_origin(
            [0.0; 3],
            [
                -std::f64::consts::FRAC_PI_2,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ],
        );
        let z = p.r * Vector3::z();
        assert!((z + Vector3::x()).norm() < 1e-12, "{z}");
    }

    #[test]
    fn snapping_keeps_decimal_literals() {
        assert_eq!(snap(0.08 + 1e-17, 1e-9), 0.08);
        assert_eq!(snap(-0.081, 1e-9), -0.081);
        assert_eq!(snap(-1e-13, 1e-9), 0.0);
        assert_eq!(clean(0.023 + 0.010 - 0.010), 0.023);
        assert_eq!(clean(-0.004 - (0.023 - 0.033)), 0.006);
        // A value with more digits than noise keeps them.
        assert_eq!(clean(-0.17320508075688773), -0.17320508075688773);
        assert_eq!(significant(58.6363, 4), 58.64);
        assert_eq!(significant(0.0081234, 3), 0.00812);
    }

    #[test]
    fn numbers_are_exactly_n_finite() {
        assert_eq!(numbers::<3>(" 0 0.08\t0.023 "), Some([0.0, 0.08, 0.023]));
        assert_eq!(numbers::<3>("0 0"), None);
        assert_eq!(numbers::<3>("0 0 0 0"), None);
        assert_eq!(numbers::<1>("nan"), None);
        assert_eq!(numbers::<1>("1e400"), None);
    }
}
