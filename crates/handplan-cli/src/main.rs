//! `handplan`: the command line of the handplan library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

mod commands;
mod input;
mod output;

const FRAMES_AND_UNITS: &str = "\
Units: SI everywhere (m, rad, s); `--deg` switches joint angles given on the command line to degrees.
Frames: `palm` is the palm frame P (origin at the palm centre, z along the palm normal on the side the
fingers extend to); `base` is the finger's base frame B_i, the paper's O_i0 (z0 the abduction axis,
the finger fully extended and vertical at theta2 = 90 deg, theta3 = theta4 = 0). A finger is named by
its name in the hand file or by its 0-based index. Joint angles follow the paper (IMECE2007-41683):
[theta1, theta2, theta3, theta4] with theta4 = coupling * theta3 (2/3 on the BH-4).";

/// Grasp and operation planning for coupled multi-fingered dexterous hands (the BH-4 and its kind).
#[derive(Debug, Parser)]
#[command(name = "handplan", version, about, after_help = FRAMES_AND_UNITS)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Which frame points are given or printed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Frame {
    /// The finger's base frame (the paper's O_i0).
    Base,
    /// The palm frame.
    Palm,
}

impl Frame {
    fn name(self) -> &'static str {
        match self {
            Frame::Base => "base",
            Frame::Palm => "palm",
        }
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the hand as loaded: fingers in order with their dimensions, ranges and placement.
    #[command(after_help = FRAMES_AND_UNITS)]
    Model {
        /// A hand file (TOML); the built-in BH-4 when omitted.
        #[arg(long, value_name = "FILE")]
        hand: Option<PathBuf>,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Forward kinematics (paper eqs. 1-3): joint angles to the semi-ball centre.
    #[command(after_help = FRAMES_AND_UNITS)]
    Fk {
        /// Finger name or 0-based index.
        #[arg(long, allow_hyphen_values = true)]
        finger: String,
        /// The actuated joints theta1,theta2,theta3 (theta4 follows by coupling).
        #[arg(long, value_name = "T1,T2,T3", allow_hyphen_values = true)]
        joints: String,
        /// Joint angles in degrees instead of radians.
        #[arg(long)]
        deg: bool,
        /// Frame of the printed tip.
        #[arg(long, value_enum, default_value = "palm")]
        frame: Frame,
        /// A hand file (TOML); the built-in BH-4 when omitted.
        #[arg(long, value_name = "FILE")]
        hand: Option<PathBuf>,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics (paper eqs. 4-7): every in-range posture reaching a semi-ball centre.
    #[command(after_help = FRAMES_AND_UNITS)]
    Ik(commands::kinematics::IkArgs),
    /// Plan a task file: grasp choice, the four sub-processes, every sample checked.
    #[command(after_help = FRAMES_AND_UNITS)]
    Plan {
        /// The task file (TOML, `format = "handplan.task/1"`; see the README).
        task: PathBuf,
        /// The plan file to write (JSON, `handplan.plan/2`).
        #[arg(short = 'o', long, value_name = "plan.json")]
        output: PathBuf,
        /// Also write the joint angles, one row per sample, as CSV.
        #[arg(long, value_name = "joints.csv")]
        csv: Option<PathBuf>,
        /// Skip the interference check (and so the re-planning it drives).
        #[arg(long)]
        no_check: bool,
        /// Machine-readable summary on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The main job: plan the paper's ball task on the built-in BH-4, check it in physics, and
    /// write the plan, the joint CSV, the viewer page and the plots into a folder (exit 3 when
    /// the ball is not held).
    Demo {
        /// The folder to write into.
        #[arg(long, value_name = "DIR", default_value = "handplan-demo")]
        out: PathBuf,
        /// The paper's last experiment instead: the BH-4 on the PUMA560 picks the ball up from a
        /// table, turns it in the hand, carries it across and puts it down
        /// (`tasks/pick-place.toml`).
        #[arg(long)]
        arm: bool,
        /// Machine-readable summary on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Check a plan file for interference among fingers, palm and object along its whole motion;
    /// exit code 3 when it interferes.
    Check {
        /// The plan file.
        plan: PathBuf,
        /// Machine-readable report.
        #[arg(long)]
        json: bool,
    },
    /// How far the task's grasp can turn and move the held ball with its fingers rolling: the
    /// largest rotation about each of a set of axes over the sphere, the largest translation
    /// along each direction, and what stops each (a joint limit, full extension, a semi-ball's
    /// rim, interference).
    Reach(commands::reach::ReachArgs),
    /// Grasp a ball with a hand of any fingers (an MJCF hand file over an MJCF or URDF model:
    /// the Allegro's thumb, any chain of hinges): contacts found over the ball's surface, the
    /// approach, grasp, hold and return planned and checked on the model's collision shapes
    /// (`--simulate`: and held in rapier). Exit code 3 when the motion interferes or the ball is
    /// dropped.
    Grasp(commands::grasp::GraspArgs),
    /// Simulate a plan with a physics engine (rapier): is the ball really held? Exit code 3 when
    /// it is dropped or fingers interfere.
    Simulate(commands::checks::SimulateArgs),
    /// The arm's kinematics (the PUMA560 built in, or `--arm FILE`): `arm fk` and `arm ik`
    /// (every configuration that reaches a pose).
    Arm(commands::arm::ArmArgs),
    /// Export the hand (and a task's ball) for another simulator, or convert any MJCF or URDF
    /// model's kinematics (`--model`) to the other format.
    Export {
        /// The format.
        #[arg(long, value_enum)]
        format: commands::checks::ExportFormat,
        /// A hand file; the built-in BH-4 when omitted.
        #[arg(long, value_name = "FILE", conflicts_with_all = ["task", "model"])]
        hand: Option<PathBuf>,
        /// A task file: its hand and its ball.
        #[arg(long, value_name = "TASK.toml", conflicts_with = "model")]
        task: Option<PathBuf>,
        /// An MJCF or URDF model (any hand, every finger and joint of it): its bodies, hinge
        /// joints, couplings, sites and collision geometry written in `--format` (no meshes or
        /// inertia).
        #[arg(long, value_name = "MODEL.xml|MODEL.urdf")]
        model: Option<PathBuf>,
        /// The file to write.
        #[arg(short = 'o', long, value_name = "model.xml")]
        output: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Plot a plan: joint angles against time, fingertip paths, contact forces (when present).
    Plot {
        /// The plan file.
        plan: PathBuf,
        /// The joint-angle figure (`.svg` or `.png`); `<stem>-tips` and `<stem>-forces` beside it.
        #[arg(short = 'o', long, value_name = "joints.svg")]
        output: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Write a self-contained HTML page that plays a plan in any browser (no network needed).
    View {
        /// The plan file.
        plan: PathBuf,
        /// The page to write.
        #[arg(short = 'o', long, value_name = "plan.html")]
        output: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
}

/// Whether the command line asks for JSON (looked up before parsing, so that a usage error or a
/// panic can still answer with an error object).
fn wants_json() -> bool {
    std::env::args_os().skip(1).any(|a| a == "--json")
}

fn main() -> ExitCode {
    let json = wants_json();
    // A panic is a bug; with --json the caller still gets an error object on stdout.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        // Standard output closed by its reader (`handplan ... | head`): not a bug, and nothing
        // more can be said there; end as a process killed by SIGPIPE would, without a word.
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            output::files::remove_temporaries();
            std::process::exit(128 + 13);
        }
        if json {
            let message = format!("internal error (a bug in handplan, please report it): {info}");
            println!("{}", output::error_json("internal", &message));
        }
        default_hook(info);
    }));
    output::files::remove_temporaries_on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                e.exit();
            }
            let missing_command = e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand;
            if missing_command {
                eprintln!("error: give a command; they are listed below\n");
            }
            if json {
                let message = e.render().to_string();
                let first = if missing_command {
                    "give a command: model, fk, ik, plan, demo, check, reach, simulate, arm, export, plot or view"
                } else {
                    message
                        .lines()
                        .find(|l| !l.trim().is_empty())
                        .unwrap_or("usage error")
                        .trim_start_matches("error: ")
                };
                println!("{}", output::error_json("usage", first));
            }
            // clap echoes the value it refused: a 100 kB argument must not come back whole.
            let rendered: Vec<String> = e
                .render()
                .to_string()
                .lines()
                .map(|line| {
                    let count = line.chars().count();
                    if count > 200 {
                        // The head and the tail: the flag's name is at the end of the line.
                        let head: String = line.chars().take(80).collect();
                        let tail: String = line.chars().skip(count - 80).collect();
                        format!("{head} ... ({} bytes cut) ... {tail}", line.len() - 160)
                    } else {
                        line.to_string()
                    }
                })
                .collect();
            eprintln!("{}", output::terminal_safe(&rendered.join("\n")));
            return ExitCode::from(output::USAGE);
        }
    };
    let done = |r: output::CommandResult| r.map(|()| ExitCode::SUCCESS);
    let result = match cli.command {
        Command::Model { hand, json } => done(commands::kinematics::model(hand.as_deref(), json)),
        Command::Fk {
            finger,
            joints,
            deg,
            frame,
            hand,
            json,
        } => done(commands::kinematics::fk(
            &finger,
            &joints,
            deg,
            frame,
            hand.as_deref(),
            json,
        )),
        Command::Ik(args) => done(commands::kinematics::ik(&args)),
        Command::Plan {
            task,
            output,
            csv,
            no_check,
            json,
        } => done(commands::plan::run(
            &task,
            &output,
            csv.as_deref(),
            !no_check,
            json,
        )),
        Command::Demo { out, json, arm } => commands::plan::demo(&out, arm, json),
        Command::View { plan, output, json } => done(commands::view::run(&plan, &output, json)),
        Command::Plot { plan, output, json } => done(commands::plot::run(&plan, &output, json)),
        Command::Check { plan, json } => commands::checks::check(&plan, json),
        Command::Simulate(args) => commands::checks::run_simulate(&args),
        Command::Reach(args) => done(commands::reach::run(&args)),
        Command::Grasp(args) => commands::grasp::run(&args),
        Command::Arm(args) => done(commands::arm::run(&args)),
        Command::Export {
            format,
            hand,
            task,
            model,
            output,
            json,
        } => match model {
            Some(model) => commands::checks::export_model(format, &model, &output, json),
            None => {
                commands::checks::export(format, hand.as_deref(), task.as_deref(), &output, json)
            }
        },
    };
    match result {
        Ok(code) => code,
        Err(failure) => failure.report(),
    }
}
