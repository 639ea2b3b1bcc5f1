//! Planning on top of the RM core, one pipeline for every planner ([`pipeline`], shaped like MoveIt 2's): the
//! [`context`] loaded once (robot, scene, one collision world), the [`task`], the [`options`] checked into typed
//! stage configurations, one [`start`] choice, a [`planner`] that returns candidate routes, the [`post`]-processing
//! chain, [`evaluate`] and [`select`]. OMPL itself is reached through [`crate::ffi`].

pub mod cells;
pub mod context;
pub mod evaluate;
pub mod options;
pub mod pipeline;
pub mod planner;
pub mod post;
pub mod select;
pub mod start;
pub mod task;

pub use context::{timing_limits, Context, ContextSpec};
pub use evaluate::Plan;
pub use options::{ObjectiveKind, PlanConfig, PlanOptions, Planner, Sampler};
pub use pipeline::{plan, plan_in, refine_plan, speed_limited, PlanSpec};
pub use task::{GoalKind, Start, Task};
