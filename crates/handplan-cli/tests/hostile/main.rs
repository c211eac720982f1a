//! The hostile battery: hundreds of bad, broken or malicious inputs across every command (hand,
//! task, plan and points files, flag values, output paths), each run as a user would run it, and
//! each held to the same promises:
//!
//! - it ends within its time bound (no hang) and never panics (exit 101) or dies by a signal;
//! - its exit code is the README's (1 bad input or infeasible, 2 usage, 3 a check that failed);
//! - with `--json`, a failure prints an `{"error": {"kind", "message"}}` object on stdout;
//! - the message is on stderr, names what it must (the field or flag), holds no raw control
//!   characters and is not a flood (a 100 kB argument is not echoed back);
//! - nothing is lost: protected files are byte-for-byte and mode-for-mode as they were, outputs
//!   of a failed command do not appear, and no temporary file is left behind.
//!
//! Cases are made by the modules below; a bug found is a case added.

mod cases_cli;
mod cases_files;
mod cases_outputs;
mod cases_plan;
mod runner;

use runner::{run_all, Case};

#[test]
fn every_hostile_case_keeps_every_promise() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases: Vec<Case> = Vec::new();
    cases.extend(cases_files::hand_cases(dir.path()));
    cases.extend(cases_files::task_cases(dir.path()));
    cases.extend(cases_files::points_cases(dir.path()));
    cases.extend(cases_plan::plan_cases(dir.path()));
    cases.extend(cases_plan::chain_plan_cases(dir.path()));
    cases.extend(cases_cli::flag_cases(dir.path()));
    cases.extend(cases_outputs::output_cases(dir.path()));
    assert!(
        cases.len() >= 300,
        "the battery has {} cases; the bar is 300",
        cases.len()
    );
    let failures = run_all(&cases);
    assert!(
        failures.is_empty(),
        "{} of {} hostile cases broke a promise:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    eprintln!("{} hostile cases, all kept", cases.len());
}
