//! The diffusion planner (the source paper's DM-RM, Section III-B): a DDPM over joint trajectories of a fixed
//! horizon, trained on ISO 9283 cube trajectories, sampled with start inpainting and RM and goal guidance.
//!
//! One file per concept: [`dataset`] (training data), [`schedule`] (the cosine noise schedule), [`network`] (the
//! temporal U-Net noise predictor), [`model`] (network + normalisation + file format), [`training`], and
//! [`sampling`] (Algorithm 1, guided); [`device`] says where the tensors live.

pub mod dataset;
pub mod device;
pub mod model;
pub mod network;
pub mod sampling;
pub mod schedule;
pub mod training;
