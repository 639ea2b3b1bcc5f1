//! Planning on top of the RM core: the RM objective, the CLIK sampler, scenes and tasks, and the
//! post-processing of planned paths. OMPL itself is reached through [`crate::ffi`].

pub mod clik;
pub mod clik_rm;
pub mod metrics;
pub mod objective;
pub mod plan;
pub mod plot;
pub mod plot_runs;
pub mod postprocess;
pub mod refine;
pub mod scene;
pub mod speed_limit;
pub mod task;
pub mod validity;
