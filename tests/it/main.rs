//! The integration tests, one crate (README, "Tests"): each module tests one area through the
//! real binary, MuJoCo, Chromium and (when running) Slurm; `common` holds the helpers they share.
//! One crate links polars and the library once instead of once per file.

mod common;

mod cli;
mod converge;
mod deep_agents;
mod experiment;
mod figures;
mod gaits;
mod learning;
mod long_runs;
mod model;
mod mujoco_safety;
mod optimum;
mod physics;
mod python;
mod render;
mod report;
mod security;
