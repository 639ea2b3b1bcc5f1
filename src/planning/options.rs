//! The one options type of a plan request: the command line flattens it into `rmplan plan` (clap, with the `cli`
//! feature), Python maps its keyword arguments onto it (serde), and bench fills it in. Every setting is an
//! `Option` (or a flag that is off by default), so "was it given?" is known, and a setting that the chosen planner
//! does not take is refused by name instead of ignored. [`PlanOptions::resolve`] checks the ranges and turns the
//! options into the typed configuration of each stage ([`PlanConfig`]).

use std::path::PathBuf;

use nalgebra::Vector3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{Error, Result};
use crate::objective::{ObjectiveSettings, RmNormalization, RmSense};
use crate::planning::post::refine::RefineSettings;
use crate::planning::post::speed_limit::{body_region, ContactDirection, SpeedLimit};
use crate::planning::post::timing::TimingLimits;
use crate::robot::{Payload, RobotModel};

/// Which planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Planner {
    /// The paper's baseline: RRT* with β = 1 and plain CLIK.
    RrtStar,
    /// The paper's RRT*-RM: the RM cost and CLIK with nullspace RM descent (and, minimising, the line seed).
    RrtStarRm,
    /// The diffusion model with start and goal guidance only (the paper's unguided DM).
    Dm,
    /// The diffusion model with RM guidance (the paper's DM-RM).
    DmRm,
    /// The straight tip line to the goal by CLIK with the nullspace RM term (a control-method baseline).
    ClikRm,
    /// DM-RM samples seed RRT*-RM, whose result is refined.
    Hybrid,
}

impl Planner {
    pub const ALL: [Planner; 6] =
        [Planner::RrtStar, Planner::RrtStarRm, Planner::Dm, Planner::DmRm, Planner::ClikRm, Planner::Hybrid];

    pub fn name(self) -> &'static str {
        match self {
            Planner::RrtStar => "rrtstar",
            Planner::RrtStarRm => "rrtstar-rm",
            Planner::Dm => "dm",
            Planner::DmRm => "dm-rm",
            Planner::ClikRm => "clik-rm",
            Planner::Hybrid => "hybrid",
        }
    }

    pub fn parse(text: &str) -> Result<Planner> {
        Planner::ALL.into_iter().find(|p| p.name() == text).ok_or_else(|| {
            Error::Invalid(format!(
                "unknown planner '{text}' (choose rrtstar, rrtstar-rm, dm, dm-rm, clik-rm or hybrid)"
            ))
        })
    }

    /// The planners that run RRT* (and so take its settings).
    pub fn runs_rrt(self) -> bool {
        matches!(self, Planner::RrtStar | Planner::RrtStarRm | Planner::Hybrid)
    }

    /// Whether its plans depend on the seed (clik-rm's do not, and it refuses one).
    pub fn has_randomness(self) -> bool {
        self != Planner::ClikRm
    }

    /// The planners that sample the diffusion model.
    pub fn samples_diffusion(self) -> bool {
        matches!(self, Planner::Dm | Planner::DmRm | Planner::Hybrid)
    }

    /// The planning budget it gets when none is given: hybrid's RRT* refines seeds (after a diffusion batch of
    /// ~0.8 s; on the paper task 0.2, 0.4 and 0.6 s of RRT* gave the same cumulative RM), the others search. The
    /// last RRT* iteration may overrun it by ~15 ms, so plans are ready within 1 s.
    pub fn default_time(self) -> f64 {
        match self {
            Planner::Hybrid => 0.3,
            _ => 0.9,
        }
    }
}

impl Serialize for Planner {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Planner {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        Planner::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// How RRT* draws its samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampler {
    /// Tip positions in the workspace box, solved by CLIK (with the nullspace RM term for rrtstar-rm).
    Clik,
    /// Joint values uniformly within the limits (OMPL's default sampler).
    Uniform,
}

impl Sampler {
    pub fn parse(text: &str) -> Result<Sampler> {
        match text {
            "clik" => Ok(Sampler::Clik),
            "uniform" => Ok(Sampler::Uniform),
            other => Err(Error::Invalid(format!("unknown sampler '{other}' (choose clik or uniform)"))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Sampler::Clik => "clik",
            Sampler::Uniform => "uniform",
        }
    }
}

impl Serialize for Sampler {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Sampler {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        Sampler::parse(&String::deserialize(deserializer)?).map_err(serde::de::Error::custom)
    }
}

/// `--rm-normalization`: `auto` (from the robot), `paper` (RM / 1 kg) or an explicit offset and scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalizationChoice {
    Auto,
    Fixed(RmNormalization),
}

impl NormalizationChoice {
    fn refused(text: &str) -> Error {
        Error::Invalid(format!("--rm-normalization takes auto, paper or OFFSET,SCALE, got '{text}'"))
    }

    pub fn parse(text: &str) -> Result<NormalizationChoice> {
        match text {
            "auto" => Ok(NormalizationChoice::Auto),
            "paper" => Ok(NormalizationChoice::Fixed(RmNormalization::PAPER)),
            _ => match parse_numbers(text).as_deref() {
                Ok([offset, scale]) => {
                    Ok(NormalizationChoice::Fixed(RmNormalization { offset: *offset, scale: *scale }))
                }
                _ => Err(Self::refused(text)),
            },
        }
    }

    /// `None` for auto.
    pub fn fixed(self) -> Option<RmNormalization> {
        match self {
            NormalizationChoice::Auto => None,
            NormalizationChoice::Fixed(n) => Some(n),
        }
    }
}

impl Serialize for NormalizationChoice {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            NormalizationChoice::Auto => serializer.serialize_str("auto"),
            NormalizationChoice::Fixed(n) => [n.offset, n.scale].serialize(serializer),
        }
    }
}

impl<'de> Deserialize<'de> for NormalizationChoice {
    /// A name or `"OFFSET,SCALE"`, or a pair of numbers (Python's `(offset, scale)`).
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Given {
            Text(String),
            Pair(Vec<f64>),
        }
        match Given::deserialize(deserializer) {
            Ok(Given::Text(text)) => NormalizationChoice::parse(&text).map_err(serde::de::Error::custom),
            Ok(Given::Pair(pair)) => match pair.as_slice() {
                [offset, scale] => Ok(NormalizationChoice::Fixed(RmNormalization { offset: *offset, scale: *scale })),
                _ => Err(serde::de::Error::custom(Self::refused(&format!("{pair:?}")))),
            },
            Err(_) => Err(serde::de::Error::custom(Self::refused("a value of another type"))),
        }
    }
}

/// A comma-separated list of numbers, e.g. `-0.5,1.2,3`.
pub fn parse_numbers(text: &str) -> std::result::Result<Vec<f64>, String> {
    text.split(',')
        .map(|part| {
            let part = part.trim();
            part.parse::<f64>().map_err(|_| format!("'{part}' is not a number (expected a comma-separated list)"))
        })
        .collect()
}

/// A comma-separated 3-vector.
pub fn parse_vector3(text: &str) -> std::result::Result<[f64; 3], String> {
    let v = parse_numbers(text)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| format!("expected 3 comma-separated numbers, got {}", v.len()))
}

#[cfg(feature = "cli")]
fn parse_six(text: &str) -> std::result::Result<[f64; 6], String> {
    let v = parse_numbers(text)?;
    <[f64; 6]>::try_from(v.as_slice())
        .map_err(|_| format!("--payload-inertia takes 6 numbers (IXX,IYY,IZZ,IXY,IXZ,IYZ), got {}", v.len()))
}

#[cfg(feature = "cli")]
fn parse_planner(text: &str) -> std::result::Result<Planner, String> {
    Planner::parse(text).map_err(|e| e.to_string())
}

#[cfg(feature = "cli")]
fn parse_sampler(text: &str) -> std::result::Result<Sampler, String> {
    Sampler::parse(text).map_err(|e| e.to_string())
}

#[cfg(feature = "cli")]
fn parse_normalization(text: &str) -> std::result::Result<NormalizationChoice, String> {
    NormalizationChoice::parse(text).map_err(|e| e.to_string())
}

fn yes() -> bool {
    true
}

/// `--payload KG [--payload-com X,Y,Z] [--payload-inertia IXX,IYY,IZZ,IXY,IXZ,IYZ]`: a rigid body on the tip link.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct PayloadOptions {
    /// Payload mass (kg) on the tip link (a gripper, tool or workpiece): it changes M and so RM.
    #[cfg_attr(feature = "cli", arg(long, value_name = "KG", allow_hyphen_values = true))]
    #[serde(default)]
    pub payload: Option<f64>,
    /// The payload's centre of mass in the tip link's frame (m; default: the tip link's origin).
    #[cfg_attr(feature = "cli", arg(long, value_name = "X,Y,Z", allow_hyphen_values = true,
        value_parser = parse_vector3, requires = "payload"))]
    #[serde(default)]
    pub payload_com: Option<[f64; 3]>,
    /// The payload's rotational inertia about its centre of mass, in the tip link's frame (kg m²; default: a
    /// point mass).
    #[cfg_attr(feature = "cli", arg(long, value_name = "IXX,IYY,IZZ,IXY,IXZ,IYZ", allow_hyphen_values = true,
        value_parser = parse_six, requires = "payload"))]
    #[serde(default)]
    pub payload_inertia: Option<[f64; 6]>,
}

impl PayloadOptions {
    pub fn payload(&self) -> Result<Option<Payload>> {
        let Some(mass) = self.payload else {
            if self.payload_com.is_some() || self.payload_inertia.is_some() {
                return Err(Error::Invalid(
                    "--payload-com and --payload-inertia need --payload (the mass in kg)".into(),
                ));
            }
            return Ok(None);
        };
        let com = Vector3::from(self.payload_com.unwrap_or([0.0; 3]));
        Payload::new(mass, com, self.payload_inertia.unwrap_or([0.0; 6])).map(Some)
    }
}

/// How the trajectory is timed along its path.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TimingMethod {
    /// The fastest rest-to-rest timing within the joint speed and acceleration limits (TOPP-RA's reachability
    /// analysis), checked every millisecond.
    #[default]
    TimeOptimal,
    /// One cruise speed and one acceleration for the whole path, set by its worst piece (rmplan before 0.2): for
    /// comparison.
    Trapezoid,
}

impl TimingMethod {
    pub fn name(self) -> &'static str {
        match self {
            TimingMethod::TimeOptimal => "time-optimal",
            TimingMethod::Trapezoid => "trapezoid",
        }
    }

    pub fn parse(text: &str) -> Result<TimingMethod> {
        match text {
            "time-optimal" => Ok(TimingMethod::TimeOptimal),
            "trapezoid" => Ok(TimingMethod::Trapezoid),
            other => Err(Error::Invalid(format!("unknown timing '{other}' (choose time-optimal or trapezoid)"))),
        }
    }
}

impl Serialize for TimingMethod {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for TimingMethod {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        TimingMethod::parse(&String::deserialize(deserializer)?).map_err(serde::de::Error::custom)
    }
}

#[cfg(feature = "cli")]
fn parse_timing(text: &str) -> std::result::Result<TimingMethod, String> {
    TimingMethod::parse(text).map_err(|e| e.to_string())
}

/// One value for every joint, or one per joint: `A` or `A1,...,An` on the command line, a number or a list from
/// Python.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct JointValues(pub Vec<f64>);

impl<'de> Deserialize<'de> for JointValues {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Given {
            One(f64),
            PerJoint(Vec<f64>),
        }
        match Given::deserialize(deserializer) {
            Ok(Given::One(v)) => Ok(JointValues(vec![v])),
            Ok(Given::PerJoint(v)) => Ok(JointValues(v)),
            Err(_) => Err(serde::de::Error::custom("expected a number or a list of numbers, one per joint")),
        }
    }
}

#[cfg(feature = "cli")]
fn parse_joint_values(text: &str) -> std::result::Result<JointValues, String> {
    parse_numbers(text).map(JointValues)
}

/// The timing and the joint limits it keeps, as a robot programmer sets them (MoveIt's scaling factors).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TimingOptions {
    /// time-optimal (the fastest rest-to-rest timing within the joint speed and acceleration limits) or
    /// trapezoid (one cruise speed and acceleration for the whole path, for comparison) [default: time-optimal].
    #[cfg_attr(feature = "cli", arg(long, value_name = "TIMING", value_parser = parse_timing))]
    #[serde(default)]
    pub timing: Option<TimingMethod>,
    /// Joint acceleration limits (rad/s², m/s²): one value for every joint or one per joint (URDF joints carry
    /// no acceleration limit) [default: twice each joint's speed limit, per second].
    #[cfg_attr(feature = "cli", arg(long, value_name = "A|A1,...,An", value_parser = parse_joint_values,
        allow_hyphen_values = true))]
    #[serde(default)]
    pub max_acceleration: Option<JointValues>,
    /// Joint jerk limits (rad/s³, m/s³), one value for every joint or one per joint: the time-optimal timing is
    /// then smoothed and slowed down until the jerk keeps them too [default: no jerk limit].
    #[cfg_attr(feature = "cli", arg(long, value_name = "J|J1,...,Jn", value_parser = parse_joint_values,
        allow_hyphen_values = true))]
    #[serde(default)]
    pub max_jerk: Option<JointValues>,
    /// Scale the URDF's joint speed limits by F in (0, 1] (MoveIt's velocity scaling factor) [default: 1].
    #[cfg_attr(feature = "cli", arg(long, value_name = "F", allow_hyphen_values = true))]
    #[serde(default)]
    pub velocity_scaling: Option<f64>,
    /// Scale the joint acceleration limits by F in (0, 1] (MoveIt's acceleration scaling factor) [default: 1].
    #[cfg_attr(feature = "cli", arg(long, value_name = "F", allow_hyphen_values = true))]
    #[serde(default)]
    pub acceleration_scaling: Option<f64>,
}

impl TimingOptions {
    pub fn method(&self) -> TimingMethod {
        self.timing.unwrap_or_default()
    }

    /// `--max-jerk` for `model`'s joints, where given.
    pub fn jerk_limits(&self, model: &RobotModel) -> Result<Option<Vec<f64>>> {
        self.max_jerk.as_ref().map(|given| per_joint(&given.0, model.dof(), "--max-jerk")).transpose()
    }

    /// The joint limits for `model`: the URDF's speed limits (1 rad/s where it gives none), the accelerations
    /// given (or twice the speed limit per second), each scaled.
    pub fn limits(&self, model: &RobotModel) -> Result<TimingLimits> {
        let scale = |factor: Option<f64>, flag: &str| -> Result<f64> {
            match factor {
                None => Ok(1.0),
                Some(f) if f > 0.0 && f <= 1.0 => Ok(f),
                Some(f) => Err(Error::Invalid(format!("{flag} must be in (0, 1], got {f}"))),
            }
        };
        let velocity_scaling = scale(self.velocity_scaling, "--velocity-scaling")?;
        let acceleration_scaling = scale(self.acceleration_scaling, "--acceleration-scaling")?;
        let defaults = default_timing_limits(model);
        let n = model.dof();
        let acceleration = match self.max_acceleration.as_ref() {
            None => defaults.max_acceleration,
            Some(given) => per_joint(&given.0, n, "--max-acceleration")?,
        };
        Ok(TimingLimits {
            max_velocity: defaults.max_velocity.iter().map(|v| v * velocity_scaling).collect(),
            max_acceleration: acceleration.iter().map(|a| a * acceleration_scaling).collect(),
        })
    }
}

/// One value for every joint, or one per joint; each positive and finite.
fn per_joint(given: &[f64], n: usize, flag: &str) -> Result<Vec<f64>> {
    let values = match given {
        [one] => vec![*one; n],
        many if many.len() == n => many.to_vec(),
        many => {
            return Err(Error::Invalid(format!("{flag} takes one value or one per joint ({n}), got {}", many.len())))
        }
    };
    if let Some(bad) = values.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
        return Err(Error::Invalid(format!("{flag} must be positive and finite, got {bad}")));
    }
    Ok(values)
}

/// Joint speed limits from the URDF (1 rad/s where it gives none) and accelerations of twice that per second.
pub fn default_timing_limits(model: &RobotModel) -> TimingLimits {
    let max_velocity: Vec<f64> =
        model.joints().iter().map(|j| if j.max_velocity > 0.0 { j.max_velocity } else { 1.0 }).collect();
    let max_acceleration = max_velocity.iter().map(|v| 2.0 * v).collect();
    TimingLimits { max_velocity, max_acceleration }
}

/// Every setting of `rmplan plan` that is not the task itself (robot, start, goal, direction) or an output file.
// Unknown keys are refused by `from_keywords` (serde's deny_unknown_fields does not work with the flattened payload).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct PlanOptions {
    /// rrtstar (paper baseline: beta = 1, plain CLIK), rrtstar-rm (beta = 0.2, nullspace RM descent), dm (the
    /// diffusion model, start and goal guidance), dm-rm (plus RM guidance), clik-rm (the straight tip line by
    /// CLIK with nullspace RM descent) or hybrid (the best dm-rm samples seed rrtstar-rm; then --refine)
    /// [default: rrtstar-rm].
    #[cfg_attr(feature = "cli", arg(long, value_name = "PLANNER", value_parser = parse_planner))]
    #[serde(default)]
    pub planner: Option<Planner>,
    /// Goal region radius (m) [default: 0.005].
    #[cfg_attr(feature = "cli", arg(long, value_name = "M", allow_hyphen_values = true))]
    #[serde(default)]
    pub goal_tolerance: Option<f64>,
    /// Maximise RM instead of minimising it.
    #[cfg_attr(feature = "cli", arg(long))]
    #[serde(default)]
    pub maximize: bool,
    /// Weight of the travelled distance against RM (default: 0.2 for rrtstar-rm, 1 for rrtstar; the paper: 0.5).
    #[cfg_attr(feature = "cli", arg(long, value_name = "B", allow_hyphen_values = true))]
    #[serde(default)]
    pub beta: Option<f64>,
    /// How RM enters the cost: auto (from the robot's RM range along the direction), paper (RM / 1 kg), or
    /// OFFSET,SCALE (r = max(0, RM - OFFSET) / SCALE; maximising: of the mobility 1/RM) [default: auto].
    #[cfg_attr(feature = "cli", arg(long, value_name = "auto|paper|OFFSET,SCALE", value_parser = parse_normalization))]
    #[serde(default)]
    pub rm_normalization: Option<NormalizationChoice>,
    /// Joint travel (rad) between RM evaluations along each RRT* motion: longer motions are integrated piece by
    /// piece, so a long edge that sweeps through high RM is not cheap; inf: the two ends only [default: 0.2].
    #[cfg_attr(feature = "cli", arg(long, value_name = "RAD"))]
    #[serde(default)]
    pub rm_resolution: Option<f64>,
    /// clik (tip positions solved by CLIK; with the nullspace RM term for rrtstar-rm) or uniform (joint values
    /// uniformly within the limits, OMPL's default sampler) [default: clik].
    #[cfg_attr(feature = "cli", arg(long, value_name = "SAMPLER", value_parser = parse_sampler))]
    #[serde(default)]
    pub sampler: Option<Sampler>,
    /// RRT*'s planning time (s) (default 0.9; hybrid: 0.3, after its diffusion batch).
    #[cfg_attr(feature = "cli", arg(long, value_name = "S", allow_hyphen_values = true))]
    #[serde(default)]
    pub time: Option<f64>,
    /// Independent RRT* runs that share the budget (--time and --iterations); the cheapest path is kept
    /// [default: 2].
    #[cfg_attr(feature = "cli", arg(long, value_name = "N"))]
    #[serde(default)]
    pub runs: Option<u32>,
    /// Stop after N RRT* iterations (still capped by --time): with --seed, the same plan on every machine.
    #[cfg_attr(feature = "cli", arg(long, value_name = "N"))]
    #[serde(default)]
    pub iterations: Option<u64>,
    /// Waypoints of the output trajectory [default: 48].
    #[cfg_attr(feature = "cli", arg(long, value_name = "N"))]
    #[serde(default)]
    pub waypoints: Option<usize>,
    /// Scene JSON (obstacles).
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE"))]
    #[serde(default)]
    pub scene: Option<PathBuf>,
    /// Robot collision capsules JSON (default: NAME.collision.json beside the URDF if present, else the URDF's
    /// primitive collision shapes).
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE"))]
    #[serde(default)]
    pub collision: Option<PathBuf>,
    /// Also check the robot against itself (body pairs two or more joints apart that are apart in the zero pose).
    #[cfg_attr(feature = "cli", arg(long))]
    #[serde(default)]
    pub self_collision: bool,
    /// Random seed (default 1): the same seed gives the same plan. clik-rm has no randomness and refuses it.
    #[cfg_attr(feature = "cli", arg(long, value_name = "N"))]
    #[serde(default)]
    pub seed: Option<u64>,
    /// RRT* steering range (rad, joint space) [default: 0.5].
    #[cfg_attr(feature = "cli", arg(long, value_name = "RAD", allow_hyphen_values = true))]
    #[serde(default)]
    pub range: Option<f64>,
    /// Diffusion model for dm and dm-rm (default: NAME_diffusion.dm beside the URDF, shipped for the UR5).
    #[cfg_attr(feature = "cli", arg(long, value_name = "MODEL"))]
    #[serde(default)]
    pub model: Option<PathBuf>,
    /// Trajectories in the guided diffusion batch (dm, dm-rm, hybrid; at most 1024, about 40 s on two cores)
    /// [default: 64].
    #[cfg_attr(feature = "cli", arg(long, value_name = "B"))]
    #[serde(default)]
    pub batch: Option<usize>,
    /// dm-rm's RM guidance weight λ₁ (model units per kg/rad of the RM gradient).
    #[cfg_attr(feature = "cli", arg(long, value_name = "L1"))]
    #[serde(default)]
    pub rm_guidance: Option<f64>,
    /// The goal guidance weight λ₂ of dm and dm-rm (model units per metre/rad of the goal distance gradient).
    #[cfg_attr(feature = "cli", arg(long, value_name = "L2"))]
    #[serde(default)]
    pub goal_guidance: Option<f64>,
    /// The obstacle guidance weight λ₃ of dm, dm-rm and hybrid's batch (joint-space shift per unit of the
    /// clearance hinge's gradient); 0 turns it off [default: 4 whenever the scene has obstacles].
    #[cfg_attr(feature = "cli", arg(long, value_name = "L3"))]
    #[serde(default)]
    pub collision_guidance: Option<f64>,
    /// hybrid: how many of the best valid DM-RM samples seed RRT*-RM [default: 3].
    #[cfg_attr(feature = "cli", arg(long, value_name = "K"))]
    #[serde(default)]
    pub hybrid_seeds: Option<usize>,
    /// rrtstar-rm, minimising: the source paper's RRT*-RM. By default the tree is seeded with the clik-rm path
    /// (the straight tip line with the nullspace RM descent) where that path is valid, and the plan is the line
    /// where its cumulative RM is lower than RRT*'s path's; the output's line_seed says what happened.
    #[cfg_attr(feature = "cli", arg(long = "no-line-seed", action = clap::ArgAction::SetFalse))]
    #[serde(default = "yes")]
    pub line_seed: bool,
    /// Refine the timed trajectory: lower (or with --maximize raise) its cumulative RM and its jerk by a
    /// gradient descent that keeps the start, the goal, the limits and the collision checks; with
    /// --objective cycle-time, lower its duration within the region's permissible speed instead.
    #[cfg_attr(feature = "cli", arg(long))]
    #[serde(default)]
    pub refine: bool,
    /// How much longer (a fraction of the unrefined duration) the refinement may make the plan at time-optimal
    /// timing to lower its RM; 0: never slower [default: 0.25].
    #[cfg_attr(feature = "cli", arg(long, value_name = "F"))]
    #[serde(default)]
    pub refine_slowdown: Option<f64>,
    /// Time the trajectory so that the tip never exceeds the ISO/TS 15066 permissible transient-contact speed of
    /// this body region (a name of `rmplan iso15066`, or a unique start of one: hands, chest, ...).
    #[cfg_attr(feature = "cli", arg(long, value_name = "REGION"))]
    #[serde(default)]
    pub region: Option<String>,
    /// With --region: the contact direction, motion (the tip's direction of motion at each instant) or X,Y,Z.
    #[cfg_attr(
        feature = "cli",
        arg(long, value_name = "motion|X,Y,Z", requires = "region", allow_hyphen_values = true)
    )]
    #[serde(default)]
    pub contact_direction: Option<String>,
    #[cfg_attr(feature = "cli", command(flatten))]
    #[serde(flatten)]
    pub payload: PayloadOptions,
    #[cfg_attr(feature = "cli", command(flatten))]
    #[serde(flatten)]
    pub limits: TimingOptions,
    /// What the RRT* planners optimise: rm (RM along the motion with distance, weighted by --beta), cycle-time
    /// (the traversal time at the largest speed the joint limits and the --region's transient-contact limit
    /// allow; needs --region), path-length (OMPL's, in joint space). clik-rm takes cycle-time: its line then
    /// descends RM along its own direction.
    #[cfg_attr(
        feature = "cli",
        arg(long, value_name = "rm|cycle-time|path-length", value_parser = parse_objective, default_value = "rm")
    )]
    #[serde(default)]
    pub objective: ObjectiveKind,
}

impl PlanOptions {
    /// The options with every setting at its default (the line seed on).
    pub fn new() -> PlanOptions {
        PlanOptions { line_seed: true, ..PlanOptions::default() }
    }

    /// The options for `planner`.
    pub fn for_planner(planner: Planner) -> PlanOptions {
        PlanOptions { planner: Some(planner), ..PlanOptions::new() }
    }

    /// The names the options have as keys (Python keyword arguments, serde fields).
    pub fn keys() -> Vec<String> {
        match serde_json::to_value(PlanOptions::new()) {
            Ok(serde_json::Value::Object(map)) => map.keys().cloned().collect(),
            _ => Vec::new(),
        }
    }

    /// The options from a map of keyword arguments (Python's), their keys as in [`Self::keys`]; an unknown key is
    /// an [`Error::UnknownOption`].
    pub fn from_keywords(map: serde_json::Map<String, serde_json::Value>) -> Result<PlanOptions> {
        let keys = Self::keys();
        if let Some(unknown) = map.keys().find(|k| !keys.contains(k)) {
            return Err(Error::UnknownOption(unknown.clone()));
        }
        serde_json::from_value(serde_json::Value::Object(map)).map_err(|e| Error::Invalid(e.to_string()))
    }

    pub fn planner(&self) -> Planner {
        self.planner.unwrap_or(Planner::RrtStarRm)
    }

    pub fn sense(&self) -> RmSense {
        if self.maximize {
            RmSense::Maximize
        } else {
            RmSense::Minimize
        }
    }
}

/// What RRT* optimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObjectiveKind {
    /// rmplan's ReflectedMassObjective (distance and RM, weighted by beta).
    #[default]
    ReflectedMass,
    /// OMPL's PathLengthOptimizationObjective in joint space: the reference for objective-cost benchmarks.
    JointPathLength,
    /// rmplan's SafeTimeObjective: the time at the joint speed limits and the ISO/TS 15066 permissible speed
    /// of the request's body region (`crate::safe_time`).
    CycleTime,
}

impl PlanConfig {
    /// What the planner's RRT* optimises (the RM objective for the planners without one).
    pub fn objective(&self) -> ObjectiveKind {
        match &self.stage {
            PlannerConfig::Rrt { rrt, .. } | PlannerConfig::Hybrid { rrt, .. } => rrt.objective,
            _ => ObjectiveKind::ReflectedMass,
        }
    }
}

impl Serialize for ObjectiveKind {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ObjectiveKind {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        ObjectiveKind::parse(&text).map_err(serde::de::Error::custom)
    }
}

impl ObjectiveKind {
    pub fn name(self) -> &'static str {
        match self {
            ObjectiveKind::ReflectedMass => "rm",
            ObjectiveKind::CycleTime => "cycle-time",
            ObjectiveKind::JointPathLength => "path-length",
        }
    }

    pub fn parse(text: &str) -> Result<ObjectiveKind> {
        match text {
            "rm" => Ok(ObjectiveKind::ReflectedMass),
            "cycle-time" => Ok(ObjectiveKind::CycleTime),
            "path-length" => Ok(ObjectiveKind::JointPathLength),
            other => Err(Error::Invalid(format!("unknown objective '{other}' (choose rm, cycle-time, path-length)"))),
        }
    }
}

#[cfg(feature = "cli")]
fn parse_objective(text: &str) -> std::result::Result<ObjectiveKind, String> {
    ObjectiveKind::parse(text).map_err(|e| e.to_string())
}

/// RRT*'s settings (rrtstar, rrtstar-rm, and hybrid's RRT*).
#[derive(Clone, Debug, PartialEq)]
pub struct RrtConfig {
    /// Distance weight of the RM objective.
    pub beta: f64,
    /// How RM enters the cost; `None`: estimated from the robot.
    pub rm_normalization: Option<RmNormalization>,
    /// Joint travel (rad) between RM evaluations along a motion of the objective.
    pub rm_resolution: f64,
    /// Planning time (s); infinite: none.
    pub time_limit: f64,
    pub max_iterations: Option<u64>,
    pub runs: u32,
    pub range: f64,
    pub goal_bias: f64,
    pub sampler: Sampler,
    pub objective: ObjectiveKind,
    /// With the cycle-time objective: the body region and contact direction whose permissible speed it keeps.
    pub cycle_time_limit: Option<SpeedLimit>,
    /// The RM objective and the CLIK sampler's nullspace term (off: the paper's baseline, plain path length).
    pub rm_aware: bool,
    pub seed: u64,
}

/// The diffusion planners' settings (dm, dm-rm, and hybrid's batch).
#[derive(Clone, Debug, PartialEq)]
pub struct DiffusionConfig {
    /// `None`: `NAME_diffusion.dm` beside the URDF.
    pub model: Option<PathBuf>,
    pub batch: usize,
    /// RM guidance (dm-rm, hybrid).
    pub rm_guided: bool,
    pub rm_guidance: Option<f64>,
    pub goal_guidance: Option<f64>,
    /// `None`: the default weight (where the scene has obstacles); `Some(0)`: off.
    pub collision_guidance: Option<f64>,
    pub seed: u64,
}

/// The planner stage with its typed settings.
#[derive(Clone, Debug, PartialEq)]
pub enum PlannerConfig {
    /// rrtstar and rrtstar-rm; `line_seed`: seed the tree with the clik-rm path (rrtstar-rm, minimising).
    Rrt {
        rrt: RrtConfig,
        line_seed: bool,
    },
    Diffusion(DiffusionConfig),
    /// clik-rm; `along_travel` (the cycle-time objective): the nullspace descends RM along the line's own
    /// direction, the direction of motion whose RM sets the permissible speed, instead of the task's direction.
    ClikLine {
        along_travel: bool,
    },
    Hybrid {
        diffusion: DiffusionConfig,
        rrt: RrtConfig,
        seeds: usize,
    },
}

/// The post-processing stages' settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PostConfig {
    pub waypoints: usize,
    pub timing: TimingMethod,
    pub refine: bool,
    /// The refinement's allowance of extra time at time-optimal timing (a fraction of the input's duration).
    pub refine_slowdown: f64,
    pub speed_limit: Option<SpeedLimit>,
    /// `--max-jerk`: the timing keeps the context's jerk limits too.
    pub jerk_limit: bool,
    /// With the cycle-time objective: shorten the planner's path while its duration within this limit drops.
    pub shortcut: Option<SpeedLimit>,
    /// With the cycle-time objective and `--refine`: move the timed path's waypoints while its duration within
    /// this limit drops (instead of the RM refinement).
    pub refine_time: Option<SpeedLimit>,
}

/// A request's options, checked and typed.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanConfig {
    pub planner: Planner,
    pub stage: PlannerConfig,
    pub post: PostConfig,
    pub goal_tolerance: f64,
    pub sense: RmSense,
    pub seed: u64,
}

impl PlanConfig {
    pub const DEFAULT_GOAL_TOLERANCE: f64 = 0.005;
    pub const DEFAULT_WAYPOINTS: usize = 48;
    pub const DEFAULT_RANGE: f64 = 0.5;
    pub const DEFAULT_GOAL_BIAS: f64 = 0.05;
    /// Two runs of half the budget each: on the paper task a half budget gives nearly the same RM, and a second
    /// tree avoids the poor routes that one run sometimes commits to early (BENCHMARKS.md, issue 6).
    pub const DEFAULT_RUNS: u32 = 2;
    pub const MAX_RUNS: u32 = 64;
    pub const DEFAULT_HYBRID_SEEDS: usize = 3;
    pub const MAX_HYBRID_SEEDS: usize = 64;
    /// The most output waypoints a plan may ask for (each is evaluated and written out).
    pub const MAX_WAYPOINTS: usize = 100_000;
    /// Time limits from this many seconds on mean "no time limit" (a deadline that far ahead would overflow
    /// OMPL's clock).
    pub const UNLIMITED_TIME: f64 = 1e6;
}

/// A planning time must be a positive number (`inf` and values from [`PlanConfig::UNLIMITED_TIME`] on: none).
pub fn check_time_limit(time: f64) -> Result<()> {
    if time > 0.0 {
        Ok(())
    } else {
        Err(Error::Invalid(format!("planning time must be a positive number of seconds, got {time}")))
    }
}

fn check_positive(value: f64, what: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Invalid(format!("{what} must be a positive number, got {value}")))
    }
}

fn check_count<T: PartialOrd + std::fmt::Display + Copy>(value: T, range: (T, T), what: &str) -> Result<T> {
    if value >= range.0 && value <= range.1 {
        Ok(value)
    } else {
        Err(Error::Invalid(format!("{what} must be between {} and {}, got {value}", range.0, range.1)))
    }
}

fn check_weight(weight: Option<f64>, flag: &str) -> Result<()> {
    match weight {
        Some(w) if !(w.is_finite() && w >= 0.0) => Err(Error::Invalid(format!("{flag} must be a number >= 0"))),
        _ => Ok(()),
    }
}

impl PlanOptions {
    /// The first given option that `planner` does not take, with the planners it belongs to.
    fn foreign_option(&self, planner: Planner) -> Option<(&'static str, &'static str)> {
        let rrt = planner.runs_rrt();
        let diffusion = planner.samples_diffusion();
        let rrt_only = [
            (self.beta.is_some(), "--beta"),
            (self.rm_normalization.is_some(), "--rm-normalization"),
            (self.rm_resolution.is_some(), "--rm-resolution"),
            (self.iterations.is_some(), "--iterations"),
            (self.runs.is_some(), "--runs"),
            (self.sampler.is_some(), "--sampler"),
            (self.time.is_some(), "--time"),
            (self.range.is_some(), "--range"),
        ];
        let diffusion_only = [
            (self.model.is_some(), "--model"),
            (self.batch.is_some(), "--batch"),
            (self.rm_guidance.is_some(), "--rm-guidance"),
            (self.goal_guidance.is_some(), "--goal-guidance"),
            (self.collision_guidance.is_some(), "--collision-guidance"),
        ];
        let found = |flags: &[(bool, &'static str)]| flags.iter().find(|(given, _)| *given).map(|(_, f)| *f);
        if !rrt {
            if let Some(flag) = found(&rrt_only) {
                return Some((flag, "the RRT* planners (rrtstar, rrtstar-rm, hybrid)"));
            }
        }
        if !diffusion {
            if let Some(flag) = found(&diffusion_only) {
                return Some((flag, "the diffusion planners (dm, dm-rm, hybrid)"));
            }
        }
        if planner != Planner::Hybrid && self.hybrid_seeds.is_some() {
            return Some(("--hybrid-seeds", "hybrid"));
        }
        if planner != Planner::RrtStarRm && !self.line_seed {
            return Some(("--no-line-seed", "rrtstar-rm (its seeding with the clik-rm path)"));
        }
        if !planner.has_randomness() && self.seed.is_some() {
            return Some(("--seed", "the planners with randomness (clik-rm has none)"));
        }
        None
    }

    /// Check every option against its range and the planner, and type them. `clik_tolerance` is the IK position
    /// tolerance of the robot (goal regions must be larger).
    pub fn resolve(&self, clik_tolerance: f64) -> Result<PlanConfig> {
        let planner = self.planner();
        let name = planner.name();
        if let Some((flag, owners)) = self.foreign_option(planner) {
            return Err(Error::Invalid(format!("{flag} is a setting of {owners}, not of {name}")));
        }
        let sense = self.sense();
        let goal_tolerance = self.goal_tolerance.unwrap_or(PlanConfig::DEFAULT_GOAL_TOLERANCE);
        check_positive(goal_tolerance, "goal tolerance")?;
        if goal_tolerance <= clik_tolerance {
            return Err(Error::Invalid(format!(
                "goal tolerance {goal_tolerance} m is not above the IK tolerance {clik_tolerance} m: goal states \
                 cannot be placed that precisely"
            )));
        }
        let waypoints = check_count(
            self.waypoints.unwrap_or(PlanConfig::DEFAULT_WAYPOINTS),
            (2, PlanConfig::MAX_WAYPOINTS),
            "the number of waypoints",
        )?;
        self.check_combinations(planner)?;
        let seed = self.seed.unwrap_or(1);
        let stage = match planner {
            Planner::RrtStar | Planner::RrtStarRm => PlannerConfig::Rrt {
                rrt: self.rrt_config(planner)?,
                // The clik-rm line is the low-RM route: only the RM objective plans with it.
                line_seed: self.line_seed
                    && planner == Planner::RrtStarRm
                    && sense == RmSense::Minimize
                    && self.objective == ObjectiveKind::ReflectedMass,
            },
            Planner::Dm | Planner::DmRm => PlannerConfig::Diffusion(self.diffusion_config(planner == Planner::DmRm)?),
            Planner::ClikRm => PlannerConfig::ClikLine { along_travel: self.objective == ObjectiveKind::CycleTime },
            Planner::Hybrid => PlannerConfig::Hybrid {
                diffusion: self.diffusion_config(true)?,
                rrt: self.rrt_config(planner)?,
                seeds: check_count(
                    self.hybrid_seeds.unwrap_or(PlanConfig::DEFAULT_HYBRID_SEEDS),
                    (1, PlanConfig::MAX_HYBRID_SEEDS),
                    "the hybrid planner's seeds",
                )?,
            },
        };
        let mut stage = stage;
        let speed_limit = match &self.region {
            None if self.contact_direction.is_some() => {
                return Err(Error::Invalid("--contact-direction needs --region (an ISO/TS 15066 body region)".into()))
            }
            None => None,
            Some(region) => {
                let contact =
                    self.contact_direction.as_deref().map_or(Ok(ContactDirection::Motion), ContactDirection::parse)?;
                Some(SpeedLimit { region: body_region(region)?, contact })
            }
        };
        if let PlannerConfig::Rrt { rrt, .. } | PlannerConfig::Hybrid { rrt, .. } = &mut stage {
            if rrt.objective == ObjectiveKind::CycleTime {
                rrt.cycle_time_limit = speed_limit;
            }
        }
        Ok(PlanConfig {
            planner,
            stage,
            // hybrid refines always: its RRT* polishes seeds, the refinement does the rest.
            post: PostConfig {
                waypoints,
                timing: self.limits.method(),
                // A cycle-time plan's refinement lowers its duration, not RM.
                refine: self.objective != ObjectiveKind::CycleTime && (self.refine || planner == Planner::Hybrid),
                refine_slowdown: self.refine_slowdown.unwrap_or(RefineSettings::DEFAULT_MAX_SLOWDOWN),
                speed_limit,
                jerk_limit: self.limits.max_jerk.is_some(),
                shortcut: speed_limit.filter(|_| self.objective == ObjectiveKind::CycleTime),
                // hybrid's cycle-time plans are refined for their duration always, as its RM plans for RM.
                refine_time: speed_limit.filter(|_| {
                    self.objective == ObjectiveKind::CycleTime && (self.refine || planner == Planner::Hybrid)
                }),
            },
            goal_tolerance,
            sense,
            seed,
        })
    }

    /// Combinations that cannot act: refused with what to do instead.
    fn check_combinations(&self, planner: Planner) -> Result<()> {
        let clik_cycle_time = planner == Planner::ClikRm && self.objective == ObjectiveKind::CycleTime;
        if self.objective != ObjectiveKind::ReflectedMass && !planner.runs_rrt() && !clik_cycle_time {
            return Err(Error::Invalid(format!(
                "--objective {} is what the RRT* planners optimise (rrtstar, rrtstar-rm, hybrid; clik-rm takes \
                 cycle-time), not {}",
                self.objective.name(),
                planner.name()
            )));
        }
        if self.objective != ObjectiveKind::ReflectedMass {
            for (given, flag) in
                [(self.beta.is_some(), "--beta"), (self.rm_normalization.is_some(), "--rm-normalization")]
            {
                if given {
                    return Err(Error::Invalid(format!(
                        "{flag} weighs the RM objective: it has no effect with --objective {}",
                        self.objective.name()
                    )));
                }
            }
        }
        if self.objective == ObjectiveKind::CycleTime {
            if self.region.is_none() {
                return Err(Error::Invalid(
                    "--objective cycle-time needs --region: the body region whose permissible speed sets the time"
                        .into(),
                ));
            }
            if self.maximize {
                return Err(Error::Invalid("--maximize has no effect with --objective cycle-time".into()));
            }
            if self.refine_slowdown.is_some() {
                return Err(Error::Invalid(
                    "--refine-slowdown is the RM refinement's time allowance: with --objective cycle-time the \
                     refinement only shortens the plan"
                        .into(),
                ));
            }
        }
        if self.limits.max_jerk.is_some() {
            if self.limits.method() == TimingMethod::Trapezoid {
                return Err(Error::Invalid(
                    "--max-jerk smooths the time-optimal timing: leave out --timing trapezoid".into(),
                ));
            }
            if self.region.is_some() {
                return Err(Error::Invalid(
                    "--max-jerk and --region cannot be combined yet: the jerk-limited timing does not keep the \
                     permissible speed"
                        .into(),
                ));
            }
        }
        if self.refine_slowdown.is_some() && !(self.refine || planner == Planner::Hybrid) {
            return Err(Error::Invalid("--refine-slowdown is a setting of --refine (and of hybrid)".into()));
        }
        if let Some(f) = self.refine_slowdown {
            if !(f.is_finite() && (0.0..=10.0).contains(&f)) {
                return Err(Error::Invalid(format!("--refine-slowdown must be a fraction between 0 and 10, got {f}")));
            }
        }
        if self.refine && planner == Planner::Hybrid {
            return Err(Error::Invalid("hybrid always refines its trajectory: --refine has no effect on it".into()));
        }
        if !self.line_seed && self.maximize {
            return Err(Error::Invalid(
                "--no-line-seed has no effect when maximising: rrtstar-rm seeds its tree with the clik-rm path only \
                 when minimising"
                    .into(),
            ));
        }
        if self.maximize && planner == Planner::Dm {
            return Err(Error::Invalid(
                "maximising has no effect with the dm planner (no RM guidance): use --planner dm-rm".into(),
            ));
        }
        if planner == Planner::Dm && self.rm_guidance.is_some() {
            return Err(Error::Invalid("--rm-guidance needs RM guidance: use --planner dm-rm".into()));
        }
        if self.maximize && planner == Planner::RrtStar && self.beta.unwrap_or(1.0) == 1.0 {
            return Err(Error::Invalid(
                "maximising has no effect with the rrtstar planner at beta = 1 (its cost is path length alone): \
                 use --planner rrtstar-rm, or a beta below 1"
                    .into(),
            ));
        }
        Ok(())
    }

    fn rrt_config(&self, planner: Planner) -> Result<RrtConfig> {
        let time_limit = self.time.unwrap_or(planner.default_time());
        check_time_limit(time_limit)?;
        let range = self.range.unwrap_or(PlanConfig::DEFAULT_RANGE);
        check_positive(range, "range")?;
        let runs = check_count(
            self.runs.unwrap_or(PlanConfig::DEFAULT_RUNS),
            (1, PlanConfig::MAX_RUNS),
            "the number of runs",
        )?;
        if self.iterations == Some(0) {
            return Err(Error::Invalid("--iterations must be at least 1".into()));
        }
        let rm_aware = planner != Planner::RrtStar;
        let beta = self.beta.unwrap_or(if rm_aware { ObjectiveSettings::DEFAULT_BETA } else { 1.0 });
        if !(0.0..=1.0).contains(&beta) {
            return Err(Error::Invalid(format!("beta must be in [0, 1], got {beta}")));
        }
        let rm_resolution = self.rm_resolution.unwrap_or(ObjectiveSettings::DEFAULT_MOTION_RESOLUTION);
        if !(rm_resolution > 0.0) {
            return Err(Error::Invalid(format!(
                "--rm-resolution must be > 0 rad (inf: the ends only), got {rm_resolution}"
            )));
        }
        Ok(RrtConfig {
            beta,
            rm_normalization: self.rm_normalization.and_then(NormalizationChoice::fixed),
            rm_resolution,
            time_limit: if time_limit >= PlanConfig::UNLIMITED_TIME { f64::INFINITY } else { time_limit },
            max_iterations: self.iterations,
            runs,
            range,
            goal_bias: PlanConfig::DEFAULT_GOAL_BIAS,
            sampler: self.sampler.unwrap_or(Sampler::Clik),
            objective: self.objective,
            cycle_time_limit: None,
            rm_aware,
            seed: self.seed.unwrap_or(1),
        })
    }

    fn diffusion_config(&self, rm_guided: bool) -> Result<DiffusionConfig> {
        check_weight(self.rm_guidance, "--rm-guidance")?;
        check_weight(self.goal_guidance, "--goal-guidance")?;
        check_weight(self.collision_guidance, "--collision-guidance")?;
        let batch = check_count(
            self.batch.unwrap_or(crate::planning::planner::diffusion::DEFAULT_BATCH),
            (1, crate::diffusion::sampling::MAX_BATCH),
            "the diffusion batch",
        )?;
        Ok(DiffusionConfig {
            model: self.model.clone(),
            batch,
            rm_guided,
            rm_guidance: self.rm_guidance,
            goal_guidance: self.goal_guidance,
            collision_guidance: self.collision_guidance,
            seed: self.seed.unwrap_or(1),
        })
    }
}

/// A core message with the command line's flags in keyword spelling: `--goal-tolerance` → `goal_tolerance`,
/// `--no-line-seed` → `line_seed=False` (the core's messages name options as the command line does; Python says them as its keyword arguments).
pub fn keyword_spelling(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(at) = rest.find("--") {
        let (before, flag) = rest.split_at(at);
        out.push_str(before);
        let name_len = flag[2..]
            .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'))
            .unwrap_or(flag.len() - 2);
        let name = &flag[2..2 + name_len];
        match name {
            "" => out.push_str("--"),
            "no-line-seed" => out.push_str("line_seed=False"),
            _ => out.push_str(&name.replace('-', "_")),
        }
        rest = &flag[2 + name_len..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_are_spelled_as_keywords() {
        assert_eq!(keyword_spelling("--time is a setting of x"), "time is a setting of x");
        assert_eq!(keyword_spelling("use --no-line-seed or --rm-guidance."), "use line_seed=False or rm_guidance.");
        assert_eq!(keyword_spelling("a -- b"), "a -- b");
    }

    const IK_TOLERANCE: f64 = 1e-4;

    fn refused(options: PlanOptions, needle: &str) {
        match options.resolve(IK_TOLERANCE) {
            Err(e) => assert!(e.to_string().contains(needle), "'{e}' does not contain '{needle}'"),
            Ok(config) => panic!("accepted: {config:?}"),
        }
    }

    #[test]
    fn the_python_stub_names_every_keyword_of_plan() {
        let stub = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/python/rmplan/_rmplan.pyi")).unwrap();
        let from = stub.find("def plan(").expect("plan in the stub");
        let signature = &stub[from..from + stub[from..].find(") -> dict").expect("plan's return type")];
        let names: Vec<&str> =
            signature.lines().skip(1).filter_map(|line| line.trim().split(':').next()).map(str::trim).collect();
        let keys = PlanOptions::keys();
        for key in &keys {
            assert!(names.contains(&key.as_str()), "`{key}` is a keyword of rmplan.plan but not in _rmplan.pyi");
        }
        for name in names.iter().filter(|n| !n.is_empty() && !n.starts_with('*')) {
            // The Python function's own parameters (python/src/plan.rs), besides the options.
            let own = ["robot", "start", "goal_position", "direction", "seed_paths", "goal_q", "goal_orientation"];
            let own = own.contains(name) || *name == "orientation_tolerance";
            assert!(own || keys.iter().any(|k| k == name), "_rmplan.pyi names `{name}`, which plan refuses");
        }
    }

    #[test]
    fn joint_limits_are_scaled_given_and_checked() {
        let model = RobotModel::from_urdf_file(
            concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"),
            &crate::urdf::ChainSpec::default(),
        )
        .unwrap();
        let defaults = default_timing_limits(&model);
        assert_eq!(TimingOptions::default().limits(&model).unwrap(), defaults);
        assert_eq!(TimingOptions::default().method(), TimingMethod::TimeOptimal);
        let scaled =
            TimingOptions { velocity_scaling: Some(0.5), acceleration_scaling: Some(0.25), ..Default::default() };
        let limits = scaled.limits(&model).unwrap();
        for j in 0..6 {
            assert_eq!(limits.max_velocity[j], 0.5 * defaults.max_velocity[j]);
            assert_eq!(limits.max_acceleration[j], 0.25 * defaults.max_acceleration[j]);
        }
        let one = TimingOptions { max_acceleration: Some(JointValues(vec![3.0])), ..Default::default() };
        assert_eq!(one.limits(&model).unwrap().max_acceleration, vec![3.0; 6]);
        let each = TimingOptions {
            max_acceleration: Some(JointValues(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0])),
            ..Default::default()
        };
        assert_eq!(each.limits(&model).unwrap().max_acceleration, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let refused = |options: TimingOptions, needle: &str| {
            let e = options.limits(&model).unwrap_err().to_string();
            assert!(e.contains(needle) && !e.contains('\n'), "'{e}' does not contain '{needle}'");
        };
        refused(
            TimingOptions { max_acceleration: Some(JointValues(vec![1.0, 2.0])), ..Default::default() },
            "one per joint (6)",
        );
        refused(
            TimingOptions { max_acceleration: Some(JointValues(vec![-1.0])), ..Default::default() },
            "positive and finite",
        );
        refused(
            TimingOptions { max_acceleration: Some(JointValues(vec![f64::NAN])), ..Default::default() },
            "positive",
        );
        refused(TimingOptions { velocity_scaling: Some(0.0), ..Default::default() }, "--velocity-scaling must be in");
        // Jerk limits: none by default, one value or one per joint, each positive.
        assert_eq!(TimingOptions::default().jerk_limits(&model).unwrap(), None);
        let jerk = |values: Vec<f64>| TimingOptions { max_jerk: Some(JointValues(values)), ..Default::default() };
        assert_eq!(jerk(vec![400.0]).jerk_limits(&model).unwrap(), Some(vec![400.0; 6]));
        assert_eq!(jerk(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).jerk_limits(&model).unwrap().unwrap()[5], 6.0);
        for (bad, needle) in
            [(vec![1.0, 2.0], "one per joint (6)"), (vec![0.0], "positive"), (vec![f64::INFINITY], "finite")]
        {
            let e = jerk(bad).jerk_limits(&model).unwrap_err().to_string();
            assert!(e.contains("--max-jerk") && e.contains(needle), "{e}");
        }
        refused(TimingOptions { acceleration_scaling: Some(1.5), ..Default::default() }, "(0, 1]");
        refused(TimingOptions { velocity_scaling: Some(f64::NAN), ..Default::default() }, "(0, 1]");
        // Python's keywords: a number or a list for the accelerations, a name for the method.
        let map = |text: &str| serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(text).unwrap();
        let given = PlanOptions::from_keywords(map(r#"{"max_acceleration": 2.5, "timing": "trapezoid"}"#)).unwrap();
        assert_eq!(given.limits.max_acceleration, Some(JointValues(vec![2.5])));
        assert_eq!(given.limits.method(), TimingMethod::Trapezoid);
        let listed = PlanOptions::from_keywords(map(r#"{"max_acceleration": [1, 2, 3, 4, 5, 6]}"#)).unwrap();
        assert_eq!(listed.limits.max_acceleration.unwrap().0.len(), 6);
        let bad = PlanOptions::from_keywords(map(r#"{"timing": "fast"}"#)).unwrap_err().to_string();
        assert!(bad.contains("unknown timing 'fast'"), "{bad}");
        let config = PlanOptions { limits: given.limits, ..PlanOptions::new() }.resolve(IK_TOLERANCE).unwrap();
        assert_eq!(config.post.timing, TimingMethod::Trapezoid);
    }

    #[test]
    fn defaults_resolve_to_rrtstar_rm_with_the_line_seed() {
        let config = PlanOptions::new().resolve(IK_TOLERANCE).unwrap();
        assert_eq!(config.planner, Planner::RrtStarRm);
        assert_eq!(
            config.post,
            PostConfig {
                waypoints: 48,
                timing: TimingMethod::TimeOptimal,
                refine: false,
                refine_slowdown: RefineSettings::DEFAULT_MAX_SLOWDOWN,
                speed_limit: None,
                jerk_limit: false,
                shortcut: None,
                refine_time: None
            }
        );
        let PlannerConfig::Rrt { rrt, line_seed } = config.stage else { panic!("not RRT*: {:?}", config.stage) };
        assert!(line_seed);
        assert_eq!((rrt.beta, rrt.time_limit, rrt.runs, rrt.range), (0.2, 0.9, 2, 0.5));
        // Maximising turns the line seed off; hybrid refines always and gets 0.3 s of RRT*.
        let config = PlanOptions { maximize: true, ..PlanOptions::new() }.resolve(IK_TOLERANCE).unwrap();
        assert!(matches!(config.stage, PlannerConfig::Rrt { line_seed: false, .. }));
        let config = PlanOptions::for_planner(Planner::Hybrid).resolve(IK_TOLERANCE).unwrap();
        assert!(config.post.refine);
        let PlannerConfig::Hybrid { rrt, seeds, .. } = config.stage else { panic!() };
        assert_eq!((rrt.time_limit, seeds), (0.3, 3));
    }

    #[test]
    fn given_options_of_another_planner_are_refused_by_name() {
        // Each of these equals the default value: refused because it was given, not because of its value.
        let dm = || PlanOptions::for_planner(Planner::Dm);
        refused(PlanOptions { time: Some(0.9), ..dm() }, "--time is a setting of the RRT* planners");
        refused(PlanOptions { runs: Some(2), ..PlanOptions::for_planner(Planner::ClikRm) }, "not of clik-rm");
        refused(PlanOptions { range: Some(0.5), ..PlanOptions::for_planner(Planner::ClikRm) }, "--range");
        refused(PlanOptions { batch: Some(64), ..PlanOptions::new() }, "--batch is a setting of the diffusion");
        refused(PlanOptions { hybrid_seeds: Some(3), ..PlanOptions::new() }, "--hybrid-seeds is a setting of hybrid");
        refused(PlanOptions { line_seed: false, ..dm() }, "--no-line-seed");
        refused(PlanOptions { seed: Some(1), ..PlanOptions::for_planner(Planner::ClikRm) }, "--seed");
        refused(PlanOptions { refine: true, ..PlanOptions::for_planner(Planner::Hybrid) }, "always refines");
        refused(PlanOptions { refine_slowdown: Some(0.1), ..PlanOptions::new() }, "a setting of --refine");
        for bad in [-0.1, f64::NAN, 11.0] {
            let options = PlanOptions { refine: true, refine_slowdown: Some(bad), ..PlanOptions::new() };
            refused(options, "--refine-slowdown must be");
        }
        let hybrid = PlanOptions { refine_slowdown: Some(0.0), ..PlanOptions::for_planner(Planner::Hybrid) };
        assert_eq!(hybrid.resolve(IK_TOLERANCE).unwrap().post.refine_slowdown, 0.0);
        // ... and accepted where they belong.
        let hybrid = PlanOptions {
            time: Some(0.5),
            batch: Some(8),
            hybrid_seeds: Some(2),
            ..PlanOptions::for_planner(Planner::Hybrid)
        };
        assert!(hybrid.resolve(IK_TOLERANCE).is_ok());
    }

    #[test]
    fn ranges_are_checked() {
        refused(PlanOptions { runs: Some(0), ..PlanOptions::new() }, "number of runs");
        refused(PlanOptions { waypoints: Some(1), ..PlanOptions::new() }, "between 2");
        refused(PlanOptions { beta: Some(1.5), ..PlanOptions::new() }, "beta must be in [0, 1], got 1.5");
        refused(PlanOptions { time: Some(-1.0), ..PlanOptions::new() }, "planning time must be a positive");
        refused(PlanOptions { goal_tolerance: Some(1e-5), ..PlanOptions::new() }, "IK tolerance");
        refused(PlanOptions { iterations: Some(0), ..PlanOptions::new() }, "at least 1");
        refused(PlanOptions { contact_direction: Some("motion".into()), ..PlanOptions::new() }, "needs --region");
        for bad in [0.0, -0.1, f64::NAN] {
            refused(PlanOptions { rm_resolution: Some(bad), ..PlanOptions::new() }, "--rm-resolution must be > 0");
        }
        refused(
            PlanOptions { rm_resolution: Some(0.1), ..PlanOptions::for_planner(Planner::ClikRm) },
            "--rm-resolution",
        );
        let ends = PlanOptions { rm_resolution: Some(f64::INFINITY), ..PlanOptions::new() }.resolve(IK_TOLERANCE);
        assert!(matches!(
            ends.unwrap().stage,
            PlannerConfig::Rrt { rrt: RrtConfig { rm_resolution, .. }, .. } if rm_resolution.is_infinite()
        ));
        let infinite = PlanOptions { time: Some(f64::INFINITY), ..PlanOptions::new() }.resolve(IK_TOLERANCE).unwrap();
        assert!(
            matches!(infinite.stage, PlannerConfig::Rrt { rrt: RrtConfig { time_limit, .. }, .. } if time_limit.is_infinite())
        );
    }

    #[test]
    fn options_read_from_keyword_maps() {
        let options: PlanOptions = serde_json::from_value(serde_json::json!({
            "planner": "hybrid", "rm_normalization": [0.5, 2.0], "payload": 1.0, "payload_com": [0.0, 0.0, 0.1],
            "line_seed": true, "time": 0.4
        }))
        .unwrap();
        assert_eq!(options.planner, Some(Planner::Hybrid));
        assert_eq!(
            options.rm_normalization,
            Some(NormalizationChoice::Fixed(RmNormalization { offset: 0.5, scale: 2.0 }))
        );
        assert_eq!(options.payload.payload, Some(1.0));
        let map = |value: serde_json::Value| value.as_object().cloned().unwrap();
        let unknown = PlanOptions::from_keywords(map(serde_json::json!({ "no_such_option": 1 })));
        assert!(matches!(unknown, Err(Error::UnknownOption(key)) if key == "no_such_option"));
        let planner = PlanOptions::from_keywords(map(serde_json::json!({ "planner": "prm" })));
        assert!(planner.unwrap_err().to_string().contains("unknown planner 'prm'"));
        let keys = PlanOptions::keys();
        for key in ["planner", "time", "line_seed", "payload", "payload_com", "payload_inertia", "region"] {
            assert!(keys.iter().any(|k| k == key), "{key} missing from {keys:?}");
        }
        let cycle = PlanOptions::from_keywords(map(serde_json::json!({ "objective": "cycle-time", "region": "face" })));
        assert_eq!(cycle.unwrap().objective, ObjectiveKind::CycleTime);
        let bad = PlanOptions::from_keywords(map(serde_json::json!({ "objective": "speed" })));
        assert!(bad.unwrap_err().to_string().contains("unknown objective 'speed'"));
    }
}
