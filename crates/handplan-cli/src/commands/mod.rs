//! The subcommands.

pub mod arm;
pub mod checks;
pub mod grasp;
pub mod grasp_picture;
pub mod kinematics;
pub mod plan;
pub mod plot;
pub mod reach;
pub mod report;
pub mod view;
pub mod view_chain;
