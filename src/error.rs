//! The one error type of the crate. Every message is a single line meant for a person.

use std::path::PathBuf;

/// Everything that can go wrong in rmplan, each with a one-line message.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("cannot read URDF {path}: {reason}")]
    UrdfRead { path: PathBuf, reason: String },
    #[error("malformed URDF: {0}")]
    UrdfMalformed(String),
    #[error("unknown link '{name}' (links: {known})")]
    UnknownLink { name: String, known: String },
    #[error("no default tip link: several links are deepest ({choices}); name the tip link")]
    AmbiguousTip { choices: String },
    #[error("link '{tip}' is not below base link '{base}'")]
    NotAChain { base: String, tip: String },
    #[error(
        "joint '{joint}' of type {kind} is not supported in the chain (only revolute, continuous, prismatic, fixed)"
    )]
    UnsupportedJoint { joint: String, kind: String },
    #[error("the chain from '{base}' to '{tip}' has no movable joint")]
    NoMovableJoint { base: String, tip: String },
    #[error("the chain moves no mass: {0}")]
    NoMass(String),
    #[error("bad inertial data on link '{link}': {reason}")]
    BadInertia { link: String, reason: String },
    #[error("expected {expected} joint values, got {got}")]
    WrongDof { expected: usize, got: usize },
    #[error("joint value {index} is not a finite number")]
    NonFiniteJoint { index: usize },
    #[error("direction must be a finite, non-zero 3-vector")]
    BadDirection,
    #[error("mass matrix is not positive definite at this configuration")]
    SingularMassMatrix,
    #[error("{0}")]
    Invalid(String),
    /// A keyword argument that names no option (Python raises `TypeError`, as for any unknown keyword).
    #[error("unknown option '{0}'")]
    UnknownOption(String),
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    /// The diffusion batch had no valid sample (a planner that does not need one plans on without it).
    #[error("{0}")]
    NoValidSample(String),
    /// A check found a limit exceeded (not a usage error: the command line exits with 1).
    #[error("{0}")]
    LimitExceeded(String),
}

pub type Result<T> = std::result::Result<T, Error>;
