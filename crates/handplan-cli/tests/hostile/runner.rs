//! Running one hostile case and checking the promises every case must keep.

use std::ffi::OsString;
use std::io::{Read, Write};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// One command run with hostile input.
pub struct Case {
    /// What the case is (shown when it fails).
    pub name: String,
    /// The arguments after `handplan`.
    pub args: Vec<OsString>,
    /// The folder it runs in.
    pub cwd: PathBuf,
    /// The exit codes it may end with.
    pub codes: Vec<i32>,
    /// Text the message on stderr must contain (a field or a flag), when it fails.
    pub names: Option<String>,
    /// Files that must be exactly as they were afterwards (bytes and mode).
    pub protect: Vec<PathBuf>,
    /// Paths that must not exist afterwards.
    pub absent: Vec<PathBuf>,
    /// The time bound.
    pub timeout: Duration,
}

impl Case {
    /// A case with the default bound (30 s in this debug build) and nothing protected.
    pub fn new(name: impl Into<String>, cwd: &Path, args: &[&str], codes: &[i32]) -> Case {
        Case {
            name: name.into(),
            args: args.iter().map(OsString::from).collect(),
            cwd: cwd.to_path_buf(),
            codes: codes.to_vec(),
            names: None,
            protect: Vec::new(),
            absent: Vec::new(),
            timeout: Duration::from_secs(30),
        }
    }

    /// The message must name `text`.
    pub fn naming(mut self, text: &str) -> Case {
        self.names = Some(text.to_string());
        self
    }

    /// `path` must be unchanged.
    pub fn protecting(mut self, path: &Path) -> Case {
        self.protect.push(path.to_path_buf());
        self
    }

    /// `path` must not exist afterwards.
    pub fn leaving_absent(mut self, path: &Path) -> Case {
        self.absent.push(path.to_path_buf());
        self
    }
}

fn snapshot(path: &Path) -> Option<(Vec<u8>, u32)> {
    let mode = std::fs::metadata(path).ok()?.permissions().mode();
    let bytes = std::fs::read(path).unwrap_or_default();
    Some((bytes, mode))
}

/// Runs `case`; the broken promises, if any.
fn run(case: &Case) -> Vec<String> {
    let mut broken = Vec::new();
    let before: Vec<_> = case.protect.iter().map(|p| snapshot(p)).collect();
    let binary = assert_cmd::cargo::cargo_bin("handplan");
    let started = Instant::now();
    let mut child = match Command::new(&binary)
        .args(&case.args)
        .current_dir(&case.cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
    {
        Ok(child) => child,
        Err(e) => return vec![format!("cannot start handplan: {e}")],
    };
    // Drain both pipes on threads, so that a chatty child cannot block on a full pipe.
    let mut out_pipe = child.stdout.take().unwrap();
    let mut err_pipe = child.stderr.take().unwrap();
    let out_thread = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = out_pipe.read_to_end(&mut v);
        v
    });
    let err_thread = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = err_pipe.read_to_end(&mut v);
        v
    });
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if started.elapsed() > case.timeout => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => {
                broken.push(format!("wait failed: {e}"));
                break None;
            }
        }
    };
    let stdout = out_thread.join().unwrap_or_default();
    let stderr = err_thread.join().unwrap_or_default();
    let stderr_text = String::from_utf8_lossy(&stderr);
    let Some(status) = status else {
        broken.push(format!("did not end within {:?} (a hang)", case.timeout));
        return broken;
    };
    let code = match status.code() {
        Some(code) => code,
        None => {
            broken.push(format!("killed by a signal ({status})"));
            return broken;
        }
    };
    if code == 101 {
        broken.push(format!("panicked: {stderr_text}"));
    }
    if !case.codes.contains(&code) {
        broken.push(format!(
            "exit code {code}, expected one of {:?}; stderr: {}",
            case.codes,
            stderr_text.chars().take(400).collect::<String>()
        ));
    }
    let json = case.args.iter().any(|a| a == "--json");
    if json && (code == 1 || code == 2) {
        let last = String::from_utf8_lossy(&stdout)
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(str::to_string)
            .unwrap_or_default();
        let object: Option<serde_json::Value> = serde_json::from_str(&last).ok();
        let ok = object
            .as_ref()
            .is_some_and(|o| o["error"]["kind"].is_string() && o["error"]["message"].is_string());
        if !ok {
            broken.push(format!(
                "--json failure without an error object on stdout: {last:?}"
            ));
        }
    }
    if code != 0 && !stderr_text.contains("error") {
        broken.push(format!(
            "failed without a message on stderr: {stderr_text:?}"
        ));
    }
    if let (Some(text), true) = (&case.names, code != 0) {
        if !stderr_text.contains(text.as_str()) {
            broken.push(format!("the message does not name `{text}`: {stderr_text}"));
        }
    }
    if stderr.contains(&0x1b) {
        broken.push("an ESC byte reached the terminal".to_string());
    }
    let longest_digits = stderr
        .split(|b| !b.is_ascii_digit())
        .map(<[u8]>::len)
        .max()
        .unwrap_or(0);
    if longest_digits > 40 {
        broken.push(format!(
            "a number of {longest_digits} digits in the message (print it in exponent form)"
        ));
    }
    if stderr.len() > 20_000 {
        broken.push(format!("a flood of {} bytes on stderr", stderr.len()));
    }
    for (path, was) in case.protect.iter().zip(&before) {
        if &snapshot(path) != was {
            broken.push(format!("{} was changed or lost", path.display()));
        }
    }
    for path in &case.absent {
        if path.exists() {
            broken.push(format!(
                "{} was written by a failed command",
                path.display()
            ));
        }
    }
    if let Some(left) = leftover_temporary(&case.cwd) {
        broken.push(format!(
            "a temporary file was left behind: {}",
            left.display()
        ));
    }
    broken
}

/// A temporary output file anywhere under `dir`, if one is left.
fn leftover_temporary(dir: &Path) -> Option<PathBuf> {
    let entries = std::fs::read_dir(dir).ok()?;
    for entry in entries.flatten() {
        let path = entry.path();
        if path.to_string_lossy().contains(".handplan-tmp") {
            return Some(path);
        }
        if entry.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            if let Some(found) = leftover_temporary(&path) {
                return Some(found);
            }
        }
    }
    None
}

/// Runs every case on two threads; a line per broken case.
pub fn run_all(cases: &[Case]) -> Vec<String> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(case) = cases.get(i) else { break };
                let broken = run(case);
                if !broken.is_empty() {
                    let line = format!(
                        "- [{}] handplan {}: {}",
                        case.name,
                        case.args
                            .iter()
                            .map(|a| a.to_string_lossy().chars().take(80).collect::<String>())
                            .collect::<Vec<_>>()
                            .join(" "),
                        broken.join("; ")
                    );
                    failures.lock().unwrap().push(line);
                }
            });
        }
    });
    let mut failures = failures.into_inner().unwrap();
    failures.sort();
    failures
}

/// Writes `bytes` to `dir/name` and returns the path.
pub fn file(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(bytes.as_ref()).unwrap();
    path
}

/// A fresh folder `dir/name`.
pub fn folder(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::create_dir_all(&path).unwrap();
    path
}

/// `text` with `from` replaced by `to`, once; `from` must be there (a mutation that does not
/// happen would make a case that tests nothing).
pub fn mutate(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.contains(from),
        "the mutation's `{from}` is not in the text"
    );
    text.replacen(from, to, 1)
}

/// The path as a string argument.
pub fn arg(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}
