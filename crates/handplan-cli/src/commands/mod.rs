//! The subcommands.

pub mod kinematics;
pub mod plan;
pub mod view;
