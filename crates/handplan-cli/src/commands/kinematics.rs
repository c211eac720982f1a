//! `model`, `fk` and `ik`.

use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};

use clap::Args;
use handplan::finger::{Branch, IkSolution};
use handplan::glam::DVec3;
use handplan::Hand;
use rayon::prelude::*;
use serde::Serialize;

use crate::input::load_hand;
use crate::output::{parse_numbers, CommandResult, Failure, Outputs};
use crate::Frame;
use handplan::error::{num, shown};

/// Arguments of `handplan ik`.
#[derive(Debug, Args)]
pub struct IkArgs {
    /// Finger name or 0-based index.
    #[arg(long, allow_hyphen_values = true)]
    finger: String,
    /// The semi-ball centre to reach, X,Y,Z in metres.
    #[arg(
        long,
        value_name = "X,Y,Z",
        allow_hyphen_values = true,
        conflicts_with = "points_file",
        required_unless_present = "points_file"
    )]
    point: Option<String>,
    /// Batch mode: a CSV file of `x,y,z` lines (m; one header line allowed). Writes one JSON
    /// object per input line (JSON Lines) in input order; a bad line gives an error object for
    /// that line and the batch goes on.
    #[arg(long, value_name = "FILE.csv")]
    points_file: Option<PathBuf>,
    /// Write the output to this file (all or nothing) instead of stdout: the JSON object of one
    /// point, or the JSON Lines of a batch.
    #[arg(short = 'o', long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Order solutions by closeness to this posture T1,T2,T3 (rad, or deg with --deg).
    #[arg(long, value_name = "T1,T2,T3", allow_hyphen_values = true)]
    near: Option<String>,
    /// `--near` in degrees.
    #[arg(long)]
    deg: bool,
    /// Frame of the given point(s).
    #[arg(long, value_enum, default_value = "palm")]
    frame: Frame,
    /// A hand file (TOML); the built-in BH-4 when omitted.
    #[arg(long, value_name = "FILE")]
    hand: Option<PathBuf>,
    /// Machine-readable output (batch output is always JSON Lines).
    #[arg(long)]
    json: bool,
}

/// `handplan model`.
pub fn model(hand_path: Option<&Path>, json: bool) -> CommandResult {
    let hand = load_hand(hand_path, json)?;
    let model = hand.to_model();
    if json {
        println!("{}", to_json(&model));
        return Ok(());
    }
    println!("hand `{}`: {}", hand.name, hand.description);
    match &model.palm {
        handplan::hand::Palm::Box {
            half_extents_m,
            center_m,
        } => println!("palm: box, half extents {half_extents_m:?} m, centre {center_m:?} m"),
    }
    for (i, f) in model.fingers.iter().enumerate() {
        let base = [
            f.palm_from_base[0][3],
            f.palm_from_base[1][3],
            f.palm_from_base[2][3],
        ];
        println!(
            "finger {i} `{}`: links a2,a3,a4 = {:?} m, tip radius {} m, coupling {}, base at {:?} m",
            f.name, f.link_lengths_m, f.tip_radius_m, f.coupling, base
        );
        for (name, [lo, hi]) in handplan::finger::JOINT_NAMES.iter().zip(f.joint_ranges_rad) {
            println!("    {name}: [{lo:.4}, {hi:.4}] rad");
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct FkOutput<'a> {
    finger: &'a str,
    frame: &'static str,
    joints_rad: [f64; 4],
    tip_m: [f64; 3],
}

/// `handplan fk`.
pub fn fk(
    finger: &str,
    joints: &str,
    deg: bool,
    frame: Frame,
    hand_path: Option<&Path>,
    json: bool,
) -> CommandResult {
    let hand = load_hand(hand_path, json)?;
    let index = hand
        .finger_index(finger)
        .map_err(|e| Failure::from_error(&e, json))?;
    let mut actuated = parse_numbers::<3>("--joints", joints, json)?;
    if deg {
        actuated = actuated.map(f64::to_radians);
    }
    let mounted = &hand.fingers[index];
    let joints = mounted.finger.coupled(actuated);
    let tip = match frame {
        Frame::Base => mounted.finger.forward(&joints),
        Frame::Palm => hand.tip_in_palm(index, &joints),
    };
    let outside: Vec<_> = handplan::finger::JOINT_NAMES
        .iter()
        .zip(&joints)
        .zip(&mounted.finger.geometry().joint_ranges_rad)
        .filter(|((_, &angle), range)| !range.contains(angle))
        .map(|((name, angle), range)| {
            format!(
                "{name} = {} rad is outside [{}, {}]",
                num(*angle),
                num(range.min),
                num(range.max)
            )
        })
        .collect();
    if !outside.is_empty() {
        eprintln!("warning: {}", outside.join("; "));
    }
    let name = mounted.finger.name();
    if json {
        println!(
            "{}",
            to_json(&FkOutput {
                finger: name,
                frame: frame.name(),
                joints_rad: joints,
                tip_m: tip.to_array(),
            })
        );
    } else {
        println!(
            "finger `{name}` joints {:?} rad -> tip [{:.9}, {:.9}, {:.9}] m ({} frame)",
            joints,
            tip.x,
            tip.y,
            tip.z,
            frame.name()
        );
    }
    Ok(())
}

#[derive(Serialize)]
struct SolutionOutput {
    joints_rad: [f64; 4],
    branch: Branch,
    error_m: f64,
}

impl From<&IkSolution> for SolutionOutput {
    fn from(s: &IkSolution) -> Self {
        SolutionOutput {
            joints_rad: s.joints,
            branch: s.branch,
            error_m: s.error_m,
        }
    }
}

#[derive(Serialize)]
struct IkOutput<'a> {
    finger: &'a str,
    frame: &'static str,
    point_m: [f64; 3],
    solutions: Vec<SolutionOutput>,
}

/// `handplan ik`.
pub fn ik(args: &IkArgs) -> CommandResult {
    let json = args.json;
    let hand = load_hand(args.hand.as_deref(), json)?;
    let index = hand
        .finger_index(&args.finger)
        .map_err(|e| Failure::from_error(&e, json))?;
    let reference = match &args.near {
        None => None,
        Some(text) => {
            let mut near = parse_numbers::<3>("--near", text, json)?;
            if args.deg {
                near = near.map(f64::to_radians);
            }
            Some(hand.fingers[index].finger.coupled(near))
        }
    };
    let solver = Solver {
        hand: &hand,
        index,
        frame: args.frame,
        reference,
    };
    if let Some(path) = &args.points_file {
        return batch(&solver, path, args.output.as_deref(), json);
    }
    let point = parse_numbers::<3>("--point", args.point.as_deref().unwrap_or_default(), json)?;
    let mut buffer = Vec::new();
    let solutions = solver
        .solve(DVec3::from_array(point), &mut buffer)
        .map_err(|e| Failure::from_error(&e, json))?;
    let name = hand.fingers[index].finger.name();
    let object = to_json(&IkOutput {
        finger: name,
        frame: args.frame.name(),
        point_m: point,
        solutions: solutions.iter().map(Into::into).collect(),
    });
    if let Some(path) = &args.output {
        let mut outputs = Outputs::new(json);
        if let Some(hand) = &args.hand {
            outputs.input(hand);
        }
        outputs.stage_bytes(path, format!("{object}\n").as_bytes())?;
        outputs.commit()?;
        if json {
            println!("{}", serde_json::json!({ "output": path }));
        } else {
            println!("wrote {}", path.display());
        }
    } else if json {
        println!("{object}");
    } else {
        println!(
            "finger `{name}`, point {point:?} m ({} frame): {} solution(s)",
            args.frame.name(),
            solutions.len()
        );
        for s in solutions {
            println!(
                "  joints [{:.9}, {:.9}, {:.9}, {:.9}] rad  branch M={:+} theta3 piece {}  error {:.1e} m",
                s.joints[0], s.joints[1], s.joints[2], s.joints[3], s.branch.m, s.branch.theta3_piece, s.error_m
            );
        }
    }
    Ok(())
}

struct Solver<'a> {
    hand: &'a Hand,
    index: usize,
    frame: Frame,
    reference: Option<[f64; 4]>,
}

impl Solver<'_> {
    fn solve<'b>(
        &self,
        point: DVec3,
        buffer: &'b mut Vec<IkSolution>,
    ) -> handplan::Result<&'b [IkSolution]> {
        let in_base = match self.frame {
            Frame::Base => point,
            Frame::Palm => self.hand.palm_to_base(self.index, point),
        };
        self.hand.fingers[self.index].finger.inverse_into(
            in_base,
            self.reference.as_ref(),
            buffer,
        )?;
        Ok(buffer)
    }
}

#[derive(Serialize)]
struct BatchLine<'a> {
    line: usize,
    point_m: [f64; 3],
    solutions: &'a [SolutionOutput],
}

#[derive(Serialize)]
struct BatchError<'a> {
    line: usize,
    error: ErrorBody<'a>,
}

#[derive(Serialize)]
struct ErrorBody<'a> {
    kind: &'a str,
    message: &'a str,
}

/// Parses one CSV line `x,y,z`.
fn parse_csv_point(line: &str) -> Result<[f64; 3], String> {
    let mut values = [0.0; 3];
    let mut fields = line.split(',');
    for (axis, slot) in ["x", "y", "z"].iter().zip(values.iter_mut()) {
        let field = fields
            .next()
            .ok_or_else(|| format!("has no {axis} value; give `x,y,z` in metres"))?
            .trim();
        let value: f64 = field
            .parse()
            .map_err(|_| format!("{axis} value `{}` is not a number", shown(field)))?;
        if !value.is_finite() {
            return Err(format!("{axis} value `{}` is not finite", shown(field)));
        }
        *slot = value;
    }
    if fields.next().is_some() {
        return Err("has more than 3 values; give `x,y,z` in metres".to_string());
    }
    Ok(values)
}

/// A header is a first line whose first field is not a number at all and starts like a name
/// (`x,y,z`); `nan,0,0` is a number (not finite), so an error line, not a header.
fn is_header(line: &str) -> bool {
    let first = line.split(',').next().unwrap_or("").trim();
    first.starts_with(|c: char| c.is_ascii_alphabetic() || c == '"')
        && first.parse::<f64>().is_err()
}

/// How many lines a batch reads, solves (in parallel) and writes at a time: the memory of a
/// batch is that of one block, whatever the file's length.
const BATCH_BLOCK_LINES: usize = 1 << 16;

/// The lines of one block: the bytes, and each line's number and range in them.
#[derive(Default)]
struct Block {
    bytes: Vec<u8>,
    lines: Vec<(usize, std::ops::Range<usize>)>,
}

fn batch(solver: &Solver<'_>, path: &Path, output: Option<&Path>, json: bool) -> CommandResult {
    let file = std::fs::File::open(path).map_err(|e| {
        Failure::new(
            "io",
            format!("cannot read points file {}: {e}", path.display()),
            json,
        )
    })?;
    let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
    let mut counts = (0usize, 0usize);
    let mut run = |out: &mut dyn Write| -> Result<(), Failure> {
        let read_error = |e: std::io::Error| {
            Failure::new(
                "io",
                format!("cannot read points file {}: {e}", path.display()),
                json,
            )
        };
        let write_error =
            |e: std::io::Error| Failure::new("io", format!("cannot write the output: {e}"), json);
        let mut block = Block::default();
        let mut line = 0usize;
        loop {
            block.bytes.clear();
            block.lines.clear();
            while block.lines.len() < BATCH_BLOCK_LINES {
                let start = block.bytes.len();
                let read = reader
                    .read_until(b'\n', &mut block.bytes)
                    .map_err(read_error)?;
                if read == 0 {
                    break;
                }
                line += 1;
                let mut end = block.bytes.len();
                while end > start && matches!(block.bytes[end - 1], b'\n' | b'\r') {
                    end -= 1;
                }
                block.lines.push((line, start..end));
            }
            if block.lines.is_empty() {
                return Ok(());
            }
            let parts: Vec<(Vec<u8>, usize, usize)> = block
                .lines
                .par_chunks(BATCH_BLOCK_LINES / 8)
                .map(|chunk| batch_chunk(solver, path, &block.bytes, chunk))
                .collect::<Result<_, _>>()?;
            for (bytes, ok, bad) in parts {
                out.write_all(&bytes).map_err(write_error)?;
                counts.0 += ok;
                counts.1 += bad;
            }
        }
    };
    match output {
        Some(target) => {
            let mut outputs = Outputs::new(json);
            outputs.input(path);
            outputs.stage(target, &mut run)?;
            outputs.commit()?;
        }
        None => {
            let stdout = std::io::stdout();
            let mut writer = BufWriter::with_capacity(1 << 16, stdout.lock());
            run(&mut writer)?;
            writer
                .flush()
                .map_err(|e| Failure::new("io", format!("cannot write to stdout: {e}"), json))?;
        }
    }
    let (solved, failed) = counts;
    eprintln!(
        "{} points: {solved} solved, {failed} with an error object",
        solved + failed
    );
    Ok(())
}

/// One chunk of a batch: its JSON Lines and the counts of solved and failed lines.
fn batch_chunk(
    solver: &Solver<'_>,
    path: &Path,
    bytes: &[u8],
    lines: &[(usize, std::ops::Range<usize>)],
) -> Result<(Vec<u8>, usize, usize), Failure> {
    let mut buffer = Vec::with_capacity(4);
    let mut solutions_out: Vec<SolutionOutput> = Vec::with_capacity(4);
    let mut out: Vec<u8> = Vec::with_capacity(lines.len() * 200);
    let (mut solved, mut failed) = (0usize, 0usize);
    for (line, range) in lines {
        let line = *line;
        let record = match std::str::from_utf8(&bytes[range.clone()]) {
            Err(e) => Err((
                "parse",
                format!(
                    "{}:{line}: byte {} of the line is not UTF-8 text; give `x,y,z` in metres",
                    path.display(),
                    e.valid_up_to() + 1
                ),
            )),
            Ok(raw) => {
                let trimmed = raw.trim();
                if trimmed.is_empty() || (line == 1 && is_header(trimmed)) {
                    continue;
                }
                match parse_csv_point(trimmed) {
                    Err(reason) => Err(("parse", format!("{}:{line}: {reason}", path.display()))),
                    Ok(point) => match solver.solve(DVec3::from_array(point), &mut buffer) {
                        Err(e) => Err((e.kind(), e.to_string())),
                        Ok(solutions) => {
                            solutions_out.clear();
                            solutions_out.extend(solutions.iter().map(SolutionOutput::from));
                            Ok(point)
                        }
                    },
                }
            }
        };
        let written = match record {
            Ok(point_m) => {
                solved += 1;
                serde_json::to_writer(
                    &mut out,
                    &BatchLine {
                        line,
                        point_m,
                        solutions: &solutions_out,
                    },
                )
            }
            Err((kind, message)) => {
                failed += 1;
                serde_json::to_writer(
                    &mut out,
                    &BatchError {
                        line,
                        error: ErrorBody {
                            kind,
                            message: &message,
                        },
                    },
                )
            }
        };
        written.map_err(|e| Failure::new("io", format!("cannot format output: {e}"), false))?;
        out.push(b'\n');
    }
    Ok((out, solved, failed))
}

fn to_json<T: Serialize>(value: &T) -> String {
    // Serialising plain data with finite numbers cannot fail.
    serde_json::to_string(value).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}
