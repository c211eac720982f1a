//! What users expect of output paths beyond the hostile battery: modes kept, links followed,
//! FIFOs written to, temporaries removed on a signal, written files deterministic.

mod common;

use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::time::Duration;

use common::{ball_task, handplan};

fn small_task(dir: &std::path::Path) -> std::path::PathBuf {
    let task = dir.join("t.toml");
    std::fs::write(&task, ball_task().replace("rate_hz = 100", "rate_hz = 20")).unwrap();
    task
}

#[test]
fn an_existing_file_keeps_its_mode_and_a_link_is_followed() {
    let dir = tempfile::tempdir().unwrap();
    let task = small_task(dir.path());
    let private = dir.path().join("private.json");
    std::fs::write(&private, "old").unwrap();
    std::fs::set_permissions(&private, std::fs::Permissions::from_mode(0o600)).unwrap();
    handplan()
        .args(["plan", task.to_str().unwrap(), "--no-check", "-o"])
        .arg(&private)
        .assert()
        .success();
    let mode = std::fs::metadata(&private).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "the mode came back {mode:o}");
    assert!(std::fs::read_to_string(&private)
        .unwrap()
        .contains("handplan.plan/2"));

    let real = dir.path().join("real.json");
    std::fs::write(&real, "old").unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    handplan()
        .args(["plan", task.to_str().unwrap(), "--no-check", "-o"])
        .arg(&link)
        .assert()
        .success();
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(&real)
        .unwrap()
        .contains("handplan.plan/2"));
}

#[test]
fn a_fifo_is_written_to_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    handplan()
        .args(["export", "--format", "mjcf", "-o"])
        .arg(&fifo)
        .timeout(Duration::from_secs(30))
        .assert()
        .success();
    let read = reader.join().unwrap();
    assert!(String::from_utf8_lossy(&read).starts_with("<mujoco"));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
}

#[test]
fn a_signal_removes_the_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    // Enough points that the batch is still writing its temporary file when the signal comes.
    let points = dir.path().join("p.csv");
    let line = "0.02,0.03,0.12\n";
    std::fs::write(&points, line.repeat(3_000_000)).unwrap();
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let target = out_dir.join("out.jsonl");
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("handplan"))
        .args(["ik", "--finger", "index", "--points-file"])
        .arg(&points)
        .arg("-o")
        .arg(&target)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the temporary file to appear, then stop the command.
    let mut seen = false;
    for _ in 0..400 {
        let names: Vec<_> = std::fs::read_dir(&out_dir).unwrap().flatten().collect();
        if !names.is_empty() {
            seen = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(seen, "no temporary file appeared");
    let pid = child.id().to_string();
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(128 + 15), "{status}");
    let left: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn written_files_are_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    for run in ["a", "b"] {
        let out = dir.path().join(run);
        handplan()
            .arg("demo")
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        outputs.push(out);
    }
    for name in [
        "plan.json",
        "joints.csv",
        "plan.html",
        "joints.svg",
        "joints-tips.svg",
        "joints-forces.svg",
        "joints.png",
    ] {
        let a = std::fs::read(outputs[0].join(name)).unwrap();
        let b = std::fs::read(outputs[1].join(name)).unwrap();
        assert!(a == b, "{name} differs between two identical runs");
    }
}

/// A reader that goes away (`handplan model | head -1`) ends the command as SIGPIPE would
/// (exit 141), without a panic's message.
#[test]
fn a_closed_standard_output_is_not_a_panic() {
    let binary = assert_cmd::cargo::cargo_bin("handplan");
    let mut ended_by_the_pipe = 0;
    for _ in 0..3 {
        let mut child = std::process::Command::new(&binary)
            .arg("model")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end before the command writes.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
        match out.status.code() {
            Some(141) => ended_by_the_pipe += 1,
            Some(0) => {} // it wrote before the pipe closed
            other => panic!("exit {other:?}: {stderr}"),
        }
    }
    assert!(ended_by_the_pipe >= 1, "the pipe never closed first");
}
