//! Output plumbing: failures with exit codes and JSON error objects, atomic file writes, and
//! loading the hand.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use handplan::Hand;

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

    /// Prints the failure and gives the process's exit code (1).
    pub fn report(self) -> ExitCode {
        if self.json {
            println!("{}", error_json(&self.kind, &self.message));
        }
        eprintln!("error: {}", self.message);
        ExitCode::from(1)
    }
}

/// The JSON error object `{"error": {"kind", "message"}}`.
pub fn error_json(kind: &str, message: &str) -> serde_json::Value {
    serde_json::json!({ "error": { "kind": kind, "message": message } })
}

/// The result of a command.
pub type CommandResult = Result<(), Failure>;

/// Loads the hand file at `path`, or the built-in BH-4.
pub fn load_hand(path: Option<&Path>, json: bool) -> Result<Hand, Failure> {
    match path {
        None => Ok(Hand::bh4()),
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                Failure::new(
                    "io",
                    format!("cannot read hand file {}: {e}", path.display()),
                    json,
                )
            })?;
            Hand::from_toml_str(&text, &path.display().to_string())
                .map_err(|e| Failure::from_error(&e, json))
        }
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename, so
/// that a reader never sees half a file and a failure leaves any old file as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    // Temporary files are private (0600); the result is an ordinary file (0666 less the umask),
    // as `std::fs::write` would make it.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut temp = builder.tempfile_in(folder)?;
    temp.write_all(bytes)?;
    temp.as_file().sync_all()?;
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// [`write_atomic`] with a failure naming the file.
pub fn write_file(path: &Path, bytes: &[u8], json: bool) -> CommandResult {
    write_atomic(path, bytes)
        .map_err(|e| Failure::new("io", format!("cannot write {}: {e}", path.display()), json))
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
            format!("{flag} `{text}`: {reason}; give {N} comma-separated numbers"),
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
            .map_err(|_| usage(format!("`{part}` is not a number")))?;
        if !value.is_finite() {
            return Err(usage(format!("`{part}` is not finite")));
        }
        *slot = value;
    }
    Ok(values)
}
