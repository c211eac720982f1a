//! Helpers shared by the CLI integration tests.
#![allow(dead_code)]

use assert_cmd::Command;
use serde_json::Value;

/// The `handplan` binary of this build.
pub fn handplan() -> Command {
    Command::cargo_bin("handplan").unwrap()
}

/// The text of `tasks/ball.toml`.
pub fn ball_task() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tasks/ball.toml"
    ))
    .unwrap()
}

/// Parses a command's stdout as JSON, showing it when it is not.
pub fn json_of(output: &[u8]) -> Value {
    serde_json::from_slice(output)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(output)))
}
