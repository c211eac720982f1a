//! `handplan arm fk` and `handplan arm ik`: the arm's kinematics (the PUMA560 built in, or a DH
//! table from an arm file).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use handplan::glam::{DMat3, DQuat, DVec3, EulerRot};
use handplan::glamx::DPose3;
use serde::Serialize;

use crate::output::{parse_numbers, CommandResult, Failure};

/// Arguments of `handplan arm`.
#[derive(Debug, Args)]
pub struct ArmArgs {
    /// What to compute.
    #[command(subcommand)]
    action: ArmAction,
}

#[derive(Debug, Subcommand)]
enum ArmAction {
    /// Forward kinematics: six joint angles to the tool's pose in the world (the flange's when
    /// the arm file mounts no tool).
    Fk {
        /// The joint angles q1..q6.
        #[arg(long, value_name = "Q1,..,Q6", allow_hyphen_values = true)]
        joints: String,
        /// Angles (joints in, roll/pitch/yaw out) in degrees instead of radians.
        #[arg(long)]
        deg: bool,
        /// An arm file (TOML, `format = "handplan.arm/1"`); the built-in PUMA560 when omitted.
        #[arg(long, value_name = "FILE")]
        arm: Option<PathBuf>,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics: every configuration (shoulder left/right, elbow up/down, wrist
    /// flipped or not) that puts the tool at a pose, with joint-range and singularity margins.
    Ik {
        /// The tool's pose in the world: position (m), then roll, pitch, yaw
        /// (R = Rz(yaw) Ry(pitch) Rx(roll)).
        #[arg(long, value_name = "X,Y,Z,ROLL,PITCH,YAW", allow_hyphen_values = true)]
        pose: String,
        /// Angles (roll/pitch/yaw in, joints out) in degrees instead of radians.
        #[arg(long)]
        deg: bool,
        /// An arm file (TOML, `format = "handplan.arm/1"`); the built-in PUMA560 when omitted.
        #[arg(long, value_name = "FILE")]
        arm: Option<PathBuf>,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
}

/// Writes `text` to stdout in one go; a reader that went away (`| head`) is not an error.
fn print_all(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    let _ = stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush());
}

#[derive(Serialize)]
struct FkOutput<'a> {
    arm: &'a str,
    joints_rad: [f64; 6],
    within_ranges: bool,
    position_m: [f64; 3],
    rpy_rad: [f64; 3],
    /// Row-major.
    rotation: [[f64; 3]; 3],
}

fn rows(rotation: DQuat) -> [[f64; 3]; 3] {
    let m = DMat3::from_quat(rotation).transpose();
    [
        m.x_axis.to_array(),
        m.y_axis.to_array(),
        m.z_axis.to_array(),
    ]
}

/// `handplan arm ...`.
pub fn run(args: &ArmArgs) -> CommandResult {
    match &args.action {
        ArmAction::Fk {
            joints,
            deg,
            arm,
            json,
        } => fk(joints, *deg, arm.as_deref(), *json),
        ArmAction::Ik {
            pose,
            deg,
            arm,
            json,
        } => ik(pose, *deg, arm.as_deref(), *json),
    }
}

fn fk(joints: &str, deg: bool, arm: Option<&Path>, json: bool) -> CommandResult {
    let arm = crate::input::load_arm(arm, json)?;
    let mut q = parse_numbers::<6>("--joints", joints, json)?;
    if deg {
        q = q.map(f64::to_radians);
    }
    let within_ranges = arm.within_ranges(&q);
    if !within_ranges {
        eprintln!("warning: a joint is outside its range (the arm file's `range_deg`)");
    }
    let tool = arm.forward(&q);
    let angles = handplan::tree::write::rpy(tool.rotation);
    if json {
        let out = FkOutput {
            arm: arm.name(),
            joints_rad: q,
            within_ranges,
            position_m: tool.translation.to_array(),
            rpy_rad: angles,
            rotation: rows(tool.rotation),
        };
        println!("{}", serde_json::to_string(&out).unwrap_or_default());
    } else {
        let (unit, shown) = if deg {
            ("deg", angles.map(f64::to_degrees))
        } else {
            ("rad", angles)
        };
        let t = tool.translation;
        println!(
            "arm `{}`: tool at [{:.9}, {:.9}, {:.9}] m, roll/pitch/yaw [{:.9}, {:.9}, {:.9}] {unit} (world frame)",
            arm.name(),
            t.x,
            t.y,
            t.z,
            shown[0],
            shown[1],
            shown[2]
        );
    }
    Ok(())
}

#[derive(Serialize)]
struct IkOutput<'a> {
    arm: &'a str,
    solutions: Vec<SolutionOutput>,
}

#[derive(Serialize)]
struct SolutionOutput {
    config: String,
    shoulder: handplan::arm::Shoulder,
    elbow: handplan::arm::Elbow,
    wrist: handplan::arm::Wrist,
    joints_rad: [f64; 6],
    within_ranges: bool,
    margins: handplan::arm::SingularityMargins,
}

fn ik(pose: &str, deg: bool, arm: Option<&Path>, json: bool) -> CommandResult {
    let arm = crate::input::load_arm(arm, json)?;
    let p = parse_numbers::<6>("--pose", pose, json)?;
    let [roll, pitch, yaw] = if deg {
        [p[3], p[4], p[5]].map(f64::to_radians)
    } else {
        [p[3], p[4], p[5]]
    };
    let target = DPose3::from_parts(
        DVec3::new(p[0], p[1], p[2]),
        DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll),
    );
    let solutions = arm
        .inverse(&target)
        .map_err(|e| Failure::from_error(&e, json))?;
    if json {
        let out = IkOutput {
            arm: arm.name(),
            solutions: solutions
                .iter()
                .map(|s| SolutionOutput {
                    config: s.config.code(),
                    shoulder: s.config.shoulder,
                    elbow: s.config.elbow,
                    wrist: s.config.wrist,
                    joints_rad: s.joints,
                    within_ranges: s.within_ranges,
                    margins: s.margins,
                })
                .collect(),
        };
        println!("{}", serde_json::to_string(&out).unwrap_or_default());
        return Ok(());
    }
    let mut out = String::new();
    let unit = if deg { "deg" } else { "rad" };
    let _ = writeln!(
        out,
        "arm `{}`: {} configuration(s) reach the pose; joints in {unit}",
        arm.name(),
        solutions.len()
    );
    let _ = writeln!(
        out,
        "{:<52} {:>65}  {:<9} {:>6} {:>6} {:>8}",
        "configuration", "q1..q6", "ranges", "wrist", "elbow", "shoulder"
    );
    for s in &solutions {
        let q = if deg {
            s.joints.map(f64::to_degrees)
        } else {
            s.joints
        };
        let joints: Vec<String> = q.iter().map(|v| format!("{v:>10.5}")).collect();
        let _ = writeln!(
            out,
            "{:<52} {}  {:<9} {:>6.3} {:>6.3} {:>7.3}m",
            s.config.to_string(),
            joints.join(" "),
            if s.within_ranges { "within" } else { "OUTSIDE" },
            s.margins.wrist,
            s.margins.elbow,
            s.margins.shoulder_m
        );
    }
    print_all(&out);
    Ok(())
}
