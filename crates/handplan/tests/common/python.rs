//! Running one of the project's Python cross-check tools (`tools/*.py`) from a test: the
//! interpreter is `$HANDPLAN_PYTHON` (default `python3`), the tool prints JSON on stdout.
//! Shared by the tests of `handplan` and `handplan-sim` (the latter include it by path).

use std::ffi::OsStr;
use std::process::Command;

use serde_json::Value;

/// `tools/<tool>` run with `args`: its JSON answer. Panics with the tool's stderr when it fails.
pub fn run_tool<I, S>(tool: &str, args: I) -> Value
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let script = format!("{}/../../tools/{tool}", env!("CARGO_MANIFEST_DIR"));
    let python = std::env::var("HANDPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(python)
        .arg(&script)
        .args(args)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "{tool}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{tool}'s answer: {e}"))
}
