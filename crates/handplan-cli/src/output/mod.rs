//! Output plumbing: failures with exit codes and JSON error objects, outputs written all or
//! nothing ([`files`]), and loading the hand.

use std::path::Path;
use std::process::ExitCode;

use handplan::error::shown;
use handplan::Hand;

pub mod files;

pub use files::Outputs;

/// The exit code of bad usage: a flag's value, a missing or conflicting argument.
pub const USAGE: u8 = 2;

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

/// The largest hand or task file read (bytes): such files are a few kB; a larger one is a
/// mistake (or an attack on memory), refused before it is read whole.
pub const MAX_MODEL_FILE_BYTES: u64 = 16 << 20;

/// The largest plan file read (bytes): about 3 million samples.
pub const MAX_PLAN_FILE_BYTES: u64 = 4 << 30;

/// Reads a text file (`what` names it in messages: `hand file`, `task file`, `plan file`),
/// refusing one larger than its kind's limit and naming the line of a byte that is not UTF-8.
pub fn read_text(path: &Path, what: &str, json: bool) -> Result<String, Failure> {
    use std::io::Read;
    let limit = if what == "plan file" {
        MAX_PLAN_FILE_BYTES
    } else {
        MAX_MODEL_FILE_BYTES
    };
    let fail = |reason: String| {
        Failure::new(
            "io",
            format!("cannot read {what} {}: {reason}", path.display()),
            json,
        )
    };
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    if file.metadata().map(|m| m.is_dir()).unwrap_or(false) {
        return Err(fail("it is a folder; give a file".into()));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(fail(format!(
            "it is larger than {} MB, the most a {what} may be",
            limit >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Failure::new(
            "invalid_input",
            format!(
                "{}:{line}: byte {at} is not UTF-8 text; a {what} is UTF-8 text",
                path.display()
            ),
            json,
        )
    })
}

/// Loads the hand file at `path`, or the built-in BH-4.
pub fn load_hand(path: Option<&Path>, json: bool) -> Result<Hand, Failure> {
    match path {
        None => Ok(Hand::bh4()),
        Some(path) => {
            let text = read_text(path, "hand file", json)?;
            Hand::from_toml_str(&text, &path.display().to_string())
                .map_err(|e| Failure::from_error(&e, json))
        }
    }
}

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
