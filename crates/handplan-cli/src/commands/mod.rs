//! The subcommands.

pub mod kinematics;
