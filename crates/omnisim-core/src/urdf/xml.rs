//! Reading a URDF's XML: links (inertial, collision and visual shapes), joints, transmissions,
//! and the kinematic tree that poses every link in its root's frame (see the module above
//! for what is read and what is not).

use std::collections::{HashMap, HashSet};

use nalgebra::{Matrix3, Rotation3, Vector3};
use roxmltree::{Document, Node};

use super::{UrdfError, XACRO_MESSAGE};

/// A rigid transform: a point p in the child frame is `r p + t` in the parent frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pose {
    pub(super) r: Matrix3<f64>,
    pub(super) t: Vector3<f64>,
}

impl Pose {
    pub(super) fn identity() -> Pose {
        Pose {
            r: Matrix3::identity(),
            t: Vector3::zeros(),
        }
    }

    /// URDF `<origin xyz rpy>`: fixed-axis roll, pitch, yaw, R = Rz(y) Ry(p) Rx(r).
    pub(super) fn from_origin(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
        Pose {
            r: Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner(),
            t: Vector3::from(xyz),
        }
    }

    pub(super) fn then(&self, child: &Pose) -> Pose {
        Pose {
            r: self.r * child.r,
            t: self.t + self.r * child.t,
        }
    }

    pub(super) fn relative_to(&self, base: &Pose) -> Pose {
        let inv = base.r.transpose();
        Pose {
            r: inv * self.r,
            t: inv * (self.t - base.t),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Shape {
    Cylinder { radius: f64 },
    Sphere { radius: f64 },
    Box,
    Mesh,
    Other,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Geometry {
    pub(super) shape: Shape,
    pub(super) origin: Pose,
}

#[derive(Debug, Clone)]
pub(super) struct Link {
    pub(super) name: String,
    pub(super) line: u32,
    pub(super) mass: f64,
    pub(super) inertial_origin: Pose,
    pub(super) inertia: Matrix3<f64>,
    pub(super) collisions: Vec<Geometry>,
    pub(super) visuals: Vec<Geometry>,
}

impl Link {
    /// The first cylinder or sphere of its collisions, else of its visuals.
    pub(super) fn round_shape(&self) -> Option<Geometry> {
        let round =
            |g: &&Geometry| matches!(g.shape, Shape::Cylinder { .. } | Shape::Sphere { .. });
        self.collisions
            .iter()
            .find(round)
            .or_else(|| self.visuals.iter().find(round))
            .copied()
    }

    pub(super) fn has_mesh(&self) -> bool {
        self.collisions
            .iter()
            .chain(&self.visuals)
            .any(|g| g.shape == Shape::Mesh)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum JointType {
    Fixed,
    Continuous,
    Revolute,
    Prismatic,
    Floating,
    Planar,
}

impl JointType {
    pub(super) fn parse(s: &str) -> Option<JointType> {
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

    pub(super) fn as_str(self) -> &'static str {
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
pub(super) struct Joint {
    pub(super) name: String,
    pub(super) line: u32,
    pub(super) kind: JointType,
    pub(super) parent: String,
    pub(super) child: String,
    pub(super) origin: Pose,
    /// In the joint frame (= the child link's frame); URDF's default is x.
    pub(super) axis: Vector3<f64>,
    pub(super) mimic: Option<(String, f64)>,
    /// `<limit effort velocity>`, where both are given and positive.
    pub(super) limit: Option<(f64, f64)>,
}

/// Refuses xacro: an element or attribute in the xacro namespace, or a `${…}` / `$(…)`
/// substitution in an attribute or text (comments do not count).
pub(super) fn refuse_xacro(doc: &Document) -> Result<(), UrdfError> {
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
pub(super) fn short(s: &str) -> String {
    const MAX: usize = 80;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(MAX).collect::<String>())
    }
}

pub(super) fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

pub(super) fn children<'a, 'i>(
    node: Node<'a, 'i>,
    name: &'a str,
) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == name)
}

/// `n` finite numbers separated by white space.
pub(super) fn numbers<const N: usize>(text: &str) -> Option<[f64; N]> {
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

pub(super) fn vector_attr<const N: usize>(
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

pub(super) fn number_attr(
    node: Node,
    attr: &str,
    what: &str,
    line: u32,
) -> Result<Option<f64>, UrdfError> {
    vector_attr::<1>(node, attr, [f64::NAN], what, line).map(|[v]| (!v.is_nan()).then_some(v))
}

pub(super) fn read_origin(parent: Node, what: &str, line: u32) -> Result<Pose, UrdfError> {
    match child(parent, "origin") {
        None => Ok(Pose::identity()),
        Some(o) => Ok(Pose::from_origin(
            vector_attr(o, "xyz", [0.0; 3], what, line)?,
            vector_attr(o, "rpy", [0.0; 3], what, line)?,
        )),
    }
}

pub(super) fn name_of(node: Node, kind: &str, line: u32) -> Result<String, UrdfError> {
    match node.attribute("name").map(str::trim) {
        Some(name) if !name.is_empty() => Ok(name.to_string()),
        _ => Err(UrdfError::new(
            format!("a <{kind}> without a name"),
            Some(line),
        )),
    }
}

pub(super) fn read_link(node: Node, line: u32) -> Result<Link, UrdfError> {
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
pub(super) fn read_geometry(
    node: Node,
    what: &str,
    line: u32,
) -> Result<Option<Geometry>, UrdfError> {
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

pub(super) fn read_joint(node: Node, line: u32) -> Result<Joint, UrdfError> {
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
pub(super) fn read_transmission(node: Node) -> (Vec<String>, Vec<String>) {
    let names = |tag| -> Vec<String> {
        children(node, tag)
            .filter_map(|n| n.attribute("name"))
            .map(|n| n.trim().to_string())
            .collect()
    };
    (names("joint"), names("actuator"))
}

/// The kinematic tree: each link's parent joint and its pose in its root's frame.
pub(super) struct Tree {
    pub(super) link_index: HashMap<String, usize>,
    /// The joint whose child the link is.
    pub(super) parent_joint: Vec<Option<usize>>,
    /// Pose in the frame of the link's root, and the root.
    pub(super) pose: Vec<Option<(Pose, usize)>>,
    pub(super) roots: Vec<usize>,
}

impl Tree {
    pub(super) fn new(links: &[Link], joints: &[Joint]) -> Result<Tree, UrdfError> {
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
