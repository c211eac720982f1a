//! # handplan
//!
//! Grasp and in-hand operation planning for multi-fingered dexterous hands whose fingers have the
//! structure of the BH-4 hand of IMECE2007-41683: an abduction joint, then three flexion joints with
//! the last coupled to the one before (`theta4 = 2/3 theta3` on the BH-4).
//!
//! * [`finger`]: one finger's forward and inverse kinematics (paper eqs. 1-7) and its Jacobian.
//! * [`hand`]: fingers on the palm (eqs. 8-9), the hand file, the built-in BH-4.
//! * [`taxonomy`]: Cutkosky's grasp types and the experience method that picks one.
//! * [`grasp`]: planar fingertip targets for the pre-grasp and grasped states (paper Fig. 3).
//! * [`motion`]: the object's compound motion (eqs. 10-11).
//! * [`trajectory`]: time laws and sampling.
//! * [`planner`]: the four sub-processes, sampled and checked, re-planned until clean.
//! * [`plan`]: the result, a [`plan::Plan`], as data (and its file format).
//! * [`check`]: interference along a whole plan.
//! * [`task`]: the task file.
//!
//! Units are SI everywhere (m, rad, s). Frames: the palm frame `P` and each finger's base frame
//! `B_i`; transforms are named `a_from_b` (`palm_from_base * p_base = p_palm`).

#![warn(missing_docs)]

pub mod arm;
pub mod check;
pub mod error;
pub mod finger;
pub mod grasp;
pub mod hand;
mod message;
pub mod motion;
pub mod object;
pub mod plan;
pub mod planner;
pub mod rolling;
pub mod task;
pub mod taxonomy;
mod toml_path;
pub mod trajectory;
pub mod tree;
pub mod world;

pub use error::{Error, Result};
pub use finger::{Finger, FingerGeometry, FingerJoints, IkSolution, JointDrive, JointRange};
pub use glam;
pub use glamx;
pub use hand::{Hand, HandModel};
