//! The URDF parser (as Pinocchio's `parsers/urdf`): a [`RobotModel`] from a URDF via `urdf-rs` — chain selection,
//! fixed-joint merging and locking of side branches, and the load-time check that the chain moves mass.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::robot::{Joint, JointKind, LinkFrame, RobotModel};
use crate::spatial::{rotation_from_rpy, BodyInertia};

/// Position limits beyond this (rad or m) are not a real joint's: they would make the planner's space useless.
const MAX_LIMIT: f64 = 1e4;

/// Which part of the URDF tree is the chain.
#[derive(Clone, Debug, Default)]
pub struct ChainSpec {
    /// Base link; default: the URDF root.
    pub base: Option<String>,
    /// Tip link; default: `tool0` when present below the base, else the single deepest link.
    pub tip: Option<String>,
}

impl ChainSpec {
    pub fn new(base: Option<&str>, tip: Option<&str>) -> Self {
        ChainSpec { base: base.map(str::to_string), tip: tip.map(str::to_string) }
    }
}

/// A rigid transform as rotation + translation (`x ↦ R x + t`).
#[derive(Clone, Copy, Debug)]
struct Placement {
    r: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Placement {
    const IDENTITY: Placement =
        Placement { r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), t: Vector3::new(0.0, 0.0, 0.0) };

    fn from_pose(pose: &urdf_rs::Pose) -> Placement {
        Placement { r: rotation_from_rpy(pose.rpy.0), t: Vector3::from(pose.xyz.0) }
    }

    fn then(&self, child: &Placement) -> Placement {
        Placement { r: self.r * child.r, t: self.r * child.t + self.t }
    }
}

impl RobotModel {
    /// Load the chain described by `spec` from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>, spec: &ChainSpec) -> Result<RobotModel> {
        build(&parse_urdf_file(path.as_ref())?, spec)
    }

    /// The chain described by `spec` in a parsed URDF (see [`parse_urdf_file`]).
    pub fn from_urdf(robot: &urdf_rs::Robot, spec: &ChainSpec) -> Result<RobotModel> {
        build(robot, spec)
    }

    /// Load the chain described by `spec` from URDF text.
    pub fn from_urdf_str(text: &str, spec: &ChainSpec) -> Result<RobotModel> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| Error::UrdfMalformed(one_line(&e.to_string())))?;
        build(&robot, spec)
    }
}

/// The URDF file at `path`, parsed: a plan request reads it once, for the chain and its collision elements.
pub fn parse_urdf_file(path: &Path) -> Result<urdf_rs::Robot> {
    crate::reads::count(&crate::reads::URDF_PARSES);
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::UrdfRead { path: path.to_path_buf(), reason: e.to_string() })?;
    urdf_rs::read_from_string(&text).map_err(|e| Error::UrdfMalformed(one_line(&e.to_string())))
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Inertia of a URDF link in its own frame.
fn link_inertia(link: &urdf_rs::Link) -> Result<BodyInertia> {
    let inertial = &link.inertial;
    let mass = inertial.mass.value;
    let i = &inertial.inertia;
    let bad = |reason: &str| Error::BadInertia { link: link.name.clone(), reason: reason.to_string() };
    let values = [mass, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    if !values.iter().all(|v| v.is_finite()) || !finite3(&inertial.origin.xyz.0) || !finite3(&inertial.origin.rpy.0) {
        return Err(bad("values must be finite numbers"));
    }
    if mass < 0.0 {
        return Err(bad("mass is negative"));
    }
    let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let eigen = tensor.symmetric_eigenvalues();
    let scale = tensor.norm().max(1e-300);
    if eigen.iter().any(|&e| e < -1e-9 * scale) {
        return Err(bad("inertia tensor is not positive semi-definite"));
    }
    let frame = Placement::from_pose(&inertial.origin);
    Ok(BodyInertia { mass, com: frame.t, inertia_com: frame.r * tensor * frame.r.transpose() })
}

fn build(robot: &urdf_rs::Robot, spec: &ChainSpec) -> Result<RobotModel> {
    let link_index: HashMap<&str, usize> = robot.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
    if link_index.len() != robot.links.len() {
        return Err(Error::UrdfMalformed("two links share a name".into()));
    }
    if robot.links.is_empty() {
        return Err(Error::UrdfMalformed("no links".into()));
    }
    // parent_joint[link] = index of the joint whose child is that link.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, joint) in robot.joints.iter().enumerate() {
        let lookup = |name: &str| {
            link_index.get(name).copied().ok_or_else(|| {
                Error::UrdfMalformed(format!("joint '{}' names a link '{}' that does not exist", joint.name, name))
            })
        };
        let parent = lookup(&joint.parent.link)?;
        let child = lookup(&joint.child.link)?;
        if parent_joint[child].replace(ji).is_some() {
            return Err(Error::UrdfMalformed(format!("link '{}' has two parent joints", joint.child.link)));
        }
        children[parent].push(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
    if roots.len() != 1 {
        return Err(Error::UrdfMalformed(format!("expected one root link, found {}", roots.len())));
    }
    let parent_link = |l: usize| parent_joint[l].map(|j| link_index[robot.joints[j].parent.link.as_str()]);

    let unknown = |name: &str| Error::UnknownLink {
        name: name.to_string(),
        known: robot.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", "),
    };
    let base = match &spec.base {
        Some(name) => *link_index.get(name.as_str()).ok_or_else(|| unknown(name))?,
        None => roots[0],
    };

    // Depth (in joints) below the base of every link under it; None for links not under the base.
    let mut depth: Vec<Option<usize>> = vec![None; robot.links.len()];
    depth[base] = Some(0);
    let mut stack = vec![base];
    while let Some(l) = stack.pop() {
        for &j in &children[l] {
            let c = link_index[robot.joints[j].child.link.as_str()];
            if depth[c].is_some() {
                return Err(Error::UrdfMalformed("the link tree has a cycle".into()));
            }
            depth[c] = Some(depth[l].unwrap() + 1);
            stack.push(c);
        }
    }

    let tip = match &spec.tip {
        Some(name) => *link_index.get(name.as_str()).ok_or_else(|| unknown(name))?,
        None => match link_index.get("tool0").filter(|&&l| depth[l].is_some()) {
            Some(&l) => l,
            None => {
                let deepest = depth.iter().flatten().max().copied().unwrap_or(0);
                let choices: Vec<usize> = (0..robot.links.len()).filter(|&l| depth[l] == Some(deepest)).collect();
                if choices.len() != 1 {
                    let names: Vec<&str> = choices.iter().map(|&l| robot.links[l].name.as_str()).collect();
                    return Err(Error::AmbiguousTip { choices: names.join(", ") });
                }
                choices[0]
            }
        },
    };
    if depth[tip].is_none() {
        return Err(Error::NotAChain { base: robot.links[base].name.clone(), tip: robot.links[tip].name.clone() });
    }

    // Path of joints from base to tip.
    let mut path_joints = Vec::new();
    let mut l = tip;
    while l != base {
        let j = parent_joint[l].expect("links under the base have a parent joint");
        path_joints.push(j);
        l = parent_link(l).unwrap();
    }
    path_joints.reverse();

    // Walk down the path: movable joints start new bodies, fixed ones extend the current one.
    let mut joints = Vec::new();
    // owner[link] = (body, placement of the link frame in the body frame), for links on the path.
    let mut owner: Vec<Option<(Option<usize>, Placement)>> = vec![None; robot.links.len()];
    owner[base] = Some((None, Placement::IDENTITY));
    let mut body: Option<usize> = None;
    let mut in_body = Placement::IDENTITY;
    for &ji in &path_joints {
        let joint = &robot.joints[ji];
        if !finite3(&joint.origin.xyz.0) || !finite3(&joint.origin.rpy.0) || !finite3(&joint.axis.xyz.0) {
            return Err(Error::UrdfMalformed(format!("joint '{}' has non-finite numbers", joint.name)));
        }
        let origin = in_body.then(&Placement::from_pose(&joint.origin));
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
            urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            ref other => {
                return Err(Error::UnsupportedJoint {
                    joint: joint.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        match kind {
            None => in_body = origin,
            Some(kind) => {
                let axis = Vector3::from(joint.axis.xyz.0);
                if axis.norm() < 1e-12 {
                    return Err(Error::UrdfMalformed(format!("joint '{}' has a zero axis", joint.name)));
                }
                let (lower, upper) = match kind {
                    JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                    _ => (joint.limit.lower, joint.limit.upper),
                };
                if lower.is_nan() || upper.is_nan() || lower > upper {
                    return Err(Error::UrdfMalformed(format!("joint '{}' has limits lower > upper", joint.name)));
                }
                if kind != JointKind::Continuous && (lower.abs() > MAX_LIMIT || upper.abs() > MAX_LIMIT) {
                    return Err(Error::UrdfMalformed(format!(
                        "joint '{}' has position limits [{lower}, {upper}] beyond ±{MAX_LIMIT} (rad or m); an \
                         unbounded revolute joint is type \"continuous\"",
                        joint.name
                    )));
                }
                let velocity = joint.limit.velocity;
                if velocity.is_nan() || velocity < 0.0 {
                    return Err(Error::UrdfMalformed(format!(
                        "joint '{}' has velocity limit {velocity}: it must be a number >= 0",
                        joint.name
                    )));
                }
                joints.push(
                    Joint {
                        name: joint.name.clone(),
                        kind,
                        axis: axis.normalize(),
                        origin_rotation: origin.r,
                        origin_translation: origin.t,
                        lower,
                        upper,
                        max_velocity: if velocity.is_finite() { velocity } else { 0.0 },
                        max_effort: if joint.limit.effort.is_finite() { joint.limit.effort } else { 0.0 },
                        rodrigues: [Matrix3::zeros(); 2],
                        axis_is_z: false,
                    }
                    .with_cache(),
                );
                body = Some(joints.len() - 1);
                in_body = Placement::IDENTITY;
            }
        }
        let child = link_index[joint.child.link.as_str()];
        owner[child] = Some((body, in_body));
    }
    if joints.is_empty() {
        return Err(Error::NoMovableJoint { base: robot.links[base].name.clone(), tip: robot.links[tip].name.clone() });
    }

    // Every link under the base rides on the body of its nearest path ancestor; side branches are locked at
    // their zero position. Links on the fixed base carry no moving mass.
    let mut frames: Vec<Option<(Option<usize>, Placement)>> = vec![None; robot.links.len()];
    for l in 0..robot.links.len() {
        if depth[l].is_none() {
            continue;
        }
        // Placement of link l relative to its nearest path ancestor, composed from locked joint origins.
        let mut rel = Placement::IDENTITY;
        let mut a = l;
        while owner[a].is_none() {
            let j = &robot.joints[parent_joint[a].unwrap()];
            rel = Placement::from_pose(&j.origin).then(&rel);
            a = parent_link(a).unwrap();
        }
        let (body, in_body) = owner[a].unwrap();
        frames[l] = Some((body, in_body.then(&rel)));
    }
    let mut bodies = vec![BodyInertia::ZERO; joints.len()];
    for (l, frame) in frames.iter().enumerate() {
        let Some((Some(b), placement)) = frame else { continue };
        let inertia = link_inertia(&robot.links[l])?;
        if inertia.mass == 0.0 && inertia.inertia_com.norm() == 0.0 {
            continue;
        }
        bodies[*b] = bodies[*b].combined(&inertia.transformed(&placement.r, &placement.t));
    }

    let links = frames
        .iter()
        .enumerate()
        .filter_map(|(l, frame)| {
            frame.map(|(body, p)| LinkFrame {
                name: robot.links[l].name.clone(),
                body,
                rotation: p.r,
                translation: p.t,
            })
        })
        .collect();
    let (_, tip_in_body) = owner[tip].unwrap();
    let model = RobotModel {
        name: robot.name.clone(),
        base_link: robot.links[base].name.clone(),
        tip_link: robot.links[tip].name.clone(),
        joints,
        bodies,
        links,
        tip_rotation: tip_in_body.r,
        tip_translation: tip_in_body.t,
        base_rotation: Matrix3::identity(),
        base_translation: Vector3::zeros(),
    };
    check_mass(&model)?;
    Ok(model)
}

/// A chain whose joints move no mass has a singular mass matrix and no reflected mass: reject it at load time.
fn check_mass(model: &RobotModel) -> Result<()> {
    if model.moving_mass() <= 0.0 {
        return Err(Error::NoMass(format!(
            "every link from '{}' to '{}' is massless",
            model.base_link, model.tip_link
        )));
    }
    let mut ws = crate::Workspace::new(model);
    let q = model.neutral_configuration();
    crate::kinematics::forward_kinematics(model, &mut ws, &q);
    crate::crba::mass_matrix(model, &mut ws);
    for k in 0..model.dof() {
        if ws.mass_matrix[(k, k)] <= 1e-12 * (1.0 + ws.mass_matrix.diagonal().amax()) {
            return Err(Error::NoMass(format!("joint '{}' moves no mass or inertia", model.joints[k].name)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="two">
      <link name="base"/>
      <link name="a"><inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="1"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <link name="b"><inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="1"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <link name="tip"/>
      <link name="side"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="1" velocity="2"/></joint>
      <joint name="j2" type="continuous"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="2"/></joint>
      <joint name="jt" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="1 0 0"/></joint>
      <joint name="js" type="prismatic"><parent link="b"/><child link="side"/><origin xyz="0 1 0"/>
        <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    </robot>"#;

    #[test]
    fn side_branch_is_locked_and_carried() {
        // Default tip is ambiguous: "tip" and "side" are both two joints deep.
        let err = RobotModel::from_urdf_str(TWO_LINK, &ChainSpec::default()).unwrap_err();
        assert!(matches!(err, Error::AmbiguousTip { .. }), "{err}");
        assert!(err.to_string().contains("tip") && err.to_string().contains("side"));

        let m = RobotModel::from_urdf_str(TWO_LINK, &ChainSpec::new(None, Some("tip"))).unwrap();
        assert_eq!(m.joint_names(), ["j1", "j2"]);
        assert_eq!(m.joints()[1].kind, JointKind::Continuous);
        assert!(m.joints()[1].upper.is_infinite());
        // body 1 carries link b (1 kg at x=0.5) and the locked side link (2 kg at y=1).
        let b = m.bodies()[1];
        assert!((b.mass - 3.0).abs() < 1e-15);
        assert!((b.com - Vector3::new(0.5 / 3.0, 2.0 / 3.0, 0.0)).norm() < 1e-15);
        assert!((m.tip_point().local - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(m.moving_mass(), 4.0);
    }

    #[test]
    fn chain_errors_are_specific() {
        let spec = |b: Option<&str>, t: Option<&str>| ChainSpec::new(b, t);
        let e = RobotModel::from_urdf_str(TWO_LINK, &spec(None, Some("nope"))).unwrap_err();
        assert!(matches!(e, Error::UnknownLink { .. }));
        let e = RobotModel::from_urdf_str(TWO_LINK, &spec(Some("b"), Some("a"))).unwrap_err();
        assert!(matches!(e, Error::NotAChain { .. }), "{e}");
        let e = RobotModel::from_urdf_str(TWO_LINK, &spec(Some("b"), Some("tip"))).unwrap_err();
        assert!(matches!(e, Error::NoMovableJoint { .. }), "{e}");
        let e = RobotModel::from_urdf_str("<robot name='x'><link name='a'/>", &spec(None, None)).unwrap_err();
        assert!(matches!(e, Error::UrdfMalformed(_)), "{e}");
        let massless = TWO_LINK.replace("value=\"1\"", "value=\"0\"").replace("value=\"2\"", "value=\"0\"");
        let e = RobotModel::from_urdf_str(&massless, &spec(None, Some("tip"))).unwrap_err();
        assert!(matches!(e, Error::NoMass(_)), "{e}");
    }

    #[test]
    fn link_points_resolve_to_bodies() {
        let m = RobotModel::from_urdf_str(TWO_LINK, &ChainSpec::new(None, Some("tip"))).unwrap();
        let p = m.link_point("tip", Vector3::new(0.1, 0.0, 0.0)).unwrap();
        assert_eq!(p.body, 1);
        assert!((p.local - Vector3::new(1.1, 0.0, 0.0)).norm() < 1e-15);
        assert!(m.link_point("base", Vector3::zeros()).is_err());
        // A side branch is locked at zero and rides on the body it hangs from (b, at y = 1).
        let side = m.link_point("side", Vector3::new(0.0, 0.0, 0.1)).unwrap();
        assert_eq!(side.body, 1);
        assert!((side.local - Vector3::new(0.0, 1.0, 0.1)).norm() < 1e-15);
    }
}

#[cfg(test)]
mod robustness {
    use super::*;

    /// Truncated and corrupted URDFs give errors (or, where still well-formed, models), never panics.
    #[test]
    fn damaged_urdfs_never_panic() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf")).unwrap();
        let step = (text.len() / 150).max(1);
        for cut in (0..text.len()).step_by(step) {
            let _ = RobotModel::from_urdf_str(&text[..cut], &ChainSpec::default());
        }
        for (from, to) in [
            ("value=\"8.393\"", "value=\"-1\""),
            ("value=\"8.393\"", "value=\"nan\""),
            ("ixx=\"0.1338857818623325\"", "ixx=\"-5\""),
            ("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>"),
            ("lower=\"-3.141592653589793\"", "lower=\"4\""),
            ("<parent link=\"upper_arm_link\"/>", "<parent link=\"nowhere\"/>"),
            ("<child link=\"forearm_link\"/>", "<child link=\"shoulder_link\"/>"),
            ("type=\"revolute\"", "type=\"planar\""),
            ("xyz=\"-0.425 0 0\"", "xyz=\"inf 0 0\""),
        ] {
            let damaged = text.replacen(from, to, 1);
            assert_ne!(damaged, text, "pattern {from} not found");
            let result = RobotModel::from_urdf_str(&damaged, &ChainSpec::default());
            let message = result.err().map(|e| e.to_string()).unwrap_or_default();
            assert!(!message.is_empty() && !message.contains('\n'), "{from} -> {to}: '{message}'");
        }
    }

    #[test]
    fn unusable_limits_name_the_joint() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf")).unwrap();
        let limit = "lower=\"-3.141592653589793\" upper=\"3.141592653589793\" velocity=\"3.141592653589793\"";
        assert!(text.contains(limit));
        for (damaged, needle) in [
            ("lower=\"-1e300\" upper=\"1e300\" velocity=\"3\"", "position limits"),
            ("lower=\"-3\" upper=\"3\" velocity=\"-1\"", "velocity limit -1"),
            ("lower=\"-3\" upper=\"3\" velocity=\"nan\"", "velocity limit NaN"),
        ] {
            let message = RobotModel::from_urdf_str(&text.replacen(limit, damaged, 1), &ChainSpec::default())
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(message.contains("joint 'elbow_joint'") && message.contains(needle), "{damaged}: '{message}'");
        }
    }
}
