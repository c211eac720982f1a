//! Output plumbing: failures with exit codes and JSON error objects, outputs written all or
//! nothing ([`files`]), flag values parsed.

use std::process::ExitCode;

use handplan::error::shown;

pub mod files;

pub use files::Outputs;

/// The exit code of bad usage: a flag's value, a missing or conflicting argument.
pub const USAGE: u8 = 2;

/// The exit code of a check that ran and found the plan failing (interference, ball dropped).
pub const FAILED_CHECK: u8 = 3;

/// A failed command: the message for stderr and, with `--json`, an error object for stdout.
#[derive(Debug)]
pub struct Failure {
    /// Machine-readable kind (`point_out_of_reach`, `io`, `usage`, ...).
    pub kind: String,
    /// The full message: what, which, how to fix.
    pub message: String,
    /// Print `{"error": {...}}` on stdout too.
    pub json: bool,
}

impl Failure {
    /// A failure of the given kind.
    pub fn new(kind: &str, message: impl Into<String>, json: bool) -> Failure {
        Failure {
            kind: kind.to_string(),
            message: message.into(),
            json,
        }
    }

    /// A failure from a library error.
    pub fn from_error(error: &handplan::Error, json: bool) -> Failure {
        Failure::new(error.kind(), error.to_string(), json)
    }

    /// The process's exit code: [`USAGE`] (2) for bad usage, 1 for everything else.
    pub fn exit_code(&self) -> u8 {
        // A flag naming a finger the hand lacks is a usage error too.
        if self.kind == "usage" || self.kind == "unknown_finger" {
            USAGE
        } else {
            1
        }
    }

    /// Prints the failure and gives the process's exit code ([`Failure::exit_code`]).
    pub fn report(self) -> ExitCode {
        let code = self.exit_code();
        if self.json {
            println!("{}", error_json(&self.kind, &self.message));
        }
        eprintln!("error: {}", terminal_safe(&self.message));
        ExitCode::from(code)
    }
}

/// `text` with control characters other than newlines and tabs escaped, so that bytes from a
/// file (an ESC) never reach the terminal as commands.
pub fn terminal_safe(text: &str) -> String {
    text.chars()
        .flat_map(|c| {
            if c.is_control() && c != '\n' && c != '\t' {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}

/// The JSON error object `{"error": {"kind", "message"}}`.
pub fn error_json(kind: &str, message: &str) -> serde_json::Value {
    serde_json::json!({ "error": { "kind": kind, "message": message } })
}

/// The result of a command.
pub type CommandResult = Result<(), Failure>;

/// Parses `N,N,N` into exactly `count` finite numbers, naming the flag on error.
pub fn parse_numbers<const N: usize>(
    flag: &str,
    text: &str,
    json: bool,
) -> Result<[f64; N], Failure> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let usage = |reason: String| {
        Failure::new(
            "usage",
            format!(
                "{flag} `{}`: {reason}; give {N} comma-separated numbers",
                shown(text)
            ),
            json,
        )
    };
    if parts.len() != N {
        return Err(usage(format!("has {} values", parts.len())));
    }
    let mut values = [0.0; N];
    for (slot, part) in values.iter_mut().zip(&parts) {
        let value: f64 = part
            .parse()
            .map_err(|_| usage(format!("`{}` is not a number", shown(part))))?;
        if !value.is_finite() {
            return Err(usage(format!("`{}` is not finite", shown(part))));
        }
        *slot = value;
    }
    Ok(values)
}
