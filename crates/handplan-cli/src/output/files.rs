//! Writing a command's outputs all or nothing.
//!
//! A command stages every file it writes ([`Outputs::stage`]): each goes to a temporary file
//! beside its target, and only when all are written does [`Outputs::commit`] rename them into
//! place, so that a failure on the third file leaves the first two as they were. What users
//! expect of an output path holds too:
//! - a device or a FIFO (`-o /dev/null`, `-o /dev/stdout`) is written to, never replaced (as a
//!   stream, like stdout: it sees the output as it is made);
//! - an existing file keeps its mode; a read-only one is refused, not replaced;
//! - a symbolic link is followed: the file it names is replaced, the link stays;
//! - an output that is one of the command's inputs (`plan t.toml -o t.toml`) is refused;
//! - temporary files are removed when the command fails, and on SIGINT, SIGTERM or SIGHUP.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::Failure;

/// The temporary files in flight, for the signal handler to remove.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Installs the handler that removes the temporary files in flight when the process is told to
/// stop (SIGINT, SIGTERM, SIGHUP), then exits with 128 + the signal's number, as a shell does.
pub fn remove_temporaries_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            remove_temporaries();
            std::process::exit(128 + signal);
        }
    });
}

/// Removes the temporary files of the writes in flight (a command ending before it could finish
/// them).
pub fn remove_temporaries() {
    let paths = IN_FLIGHT.lock().map(|p| p.clone()).unwrap_or_default();
    for path in paths {
        let _ = std::fs::remove_file(path);
    }
}

fn track(path: &Path) {
    if let Ok(mut paths) = IN_FLIGHT.lock() {
        paths.push(path.to_path_buf());
    }
}

fn untrack(path: &Path) {
    if let Ok(mut paths) = IN_FLIGHT.lock() {
        paths.retain(|p| p != path);
    }
}

/// Where one staged output goes.
enum Staged {
    /// A regular file (or a new one): renamed over the target at commit.
    Replace {
        target: PathBuf,
        temp: tempfile::TempPath,
    },
    /// A device or FIFO, already written.
    Streamed,
}

/// The files one command writes, staged until all are ready.
pub struct Outputs {
    json: bool,
    /// The files the command reads (`(device, inode)` of each), which it must not overwrite.
    inputs: Vec<(PathBuf, (u64, u64))>,
    staged: Vec<Staged>,
    /// What each staged output was asked for as (for messages and the summary).
    asked: Vec<PathBuf>,
}

/// `(device, inode)` of an existing file.
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

impl Outputs {
    /// No outputs yet; failures carry `json` (an error object on stdout).
    pub fn new(json: bool) -> Outputs {
        Outputs {
            json,
            inputs: Vec::new(),
            staged: Vec::new(),
            asked: Vec::new(),
        }
    }

    /// Marks `path` as an input of the command: staging an output onto it is refused.
    pub fn input(&mut self, path: &Path) {
        if let Some(id) = identity(path) {
            self.inputs.push((path.to_path_buf(), id));
        }
    }

    fn io(&self, path: &Path, what: &str, error: impl std::fmt::Display) -> Failure {
        Failure::new(
            "io",
            format!("cannot write {}: {what}{error}", path.display()),
            self.json,
        )
    }

    /// Writes one output through `write` into a temporary file (nothing reaches `path` before
    /// [`Outputs::commit`]). Refused: an output onto an input or onto another output, a
    /// read-only target, a folder.
    pub fn stage(
        &mut self,
        path: &Path,
        write: impl FnOnce(&mut dyn Write) -> Result<(), Failure>,
    ) -> Result<(), Failure> {
        if let Some(id) = identity(path) {
            if let Some((input, _)) = self.inputs.iter().find(|(_, i)| *i == id) {
                return Err(Failure::new(
                    "usage",
                    format!(
                        "the output {} is the input {}: writing it would destroy what is being \
                         read; give another output path",
                        path.display(),
                        input.display()
                    ),
                    self.json,
                ));
            }
            if self.asked.iter().any(|a| identity(a) == Some(id)) {
                return Err(Failure::new(
                    "usage",
                    format!(
                        "{} is given as two of the outputs; give each its own path",
                        path.display()
                    ),
                    self.json,
                ));
            }
        } else if self.asked.iter().any(|a| a == path) {
            return Err(Failure::new(
                "usage",
                format!(
                    "{} is given as two of the outputs; give each its own path",
                    path.display()
                ),
                self.json,
            ));
        }
        // Follow a symbolic link: the file it names is the one to replace.
        let target = match std::fs::symlink_metadata(path) {
            Ok(m) if m.file_type().is_symlink() => {
                std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
            }
            _ => path.to_path_buf(),
        };
        let existing = std::fs::metadata(&target).ok();
        let staged = match &existing {
            Some(m) if m.is_dir() => {
                return Err(self.io(path, "it is a folder; give a file path", ""));
            }
            Some(m) if !m.is_file() => {
                // A device or FIFO is a stream, like stdout: written as the output is made (a
                // reader of a FIFO sees it come; /dev/null costs nothing), so not all or nothing.
                let mut out = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&target)
                    .map_err(|e| self.io(path, "", e))?;
                write_through(&mut out, path, self.json, write)?;
                Staged::Streamed
            }
            _ => {
                if let Some(m) = &existing {
                    if m.permissions().readonly() {
                        return Err(self.io(
                            path,
                            "it is read-only; make it writable (chmod u+w) or give another path",
                            "",
                        ));
                    }
                }
                let folder = match target.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                let stem = target
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let prefix = format!(".{stem}.");
                let mut builder = tempfile::Builder::new();
                builder.prefix(&prefix).suffix(".handplan-tmp");
                {
                    use std::os::unix::fs::PermissionsExt;
                    // An existing file keeps its mode; a new one is 0666 less the umask, as
                    // `std::fs::write` would make it.
                    let mode = existing.as_ref().map_or(0o666, |m| m.permissions().mode());
                    builder.permissions(std::fs::Permissions::from_mode(mode));
                }
                let mut temp = builder
                    .tempfile_in(&folder)
                    .map_err(|e| self.io(path, "", e))?;
                track(temp.path());
                let result = write_through(temp.as_file_mut(), path, self.json, write)
                    .and_then(|()| temp.as_file().sync_all().map_err(|e| self.io(path, "", e)));
                if let Err(e) = result {
                    untrack(temp.path());
                    return Err(e);
                }
                // The mode again: the umask applied at creation must not narrow an existing
                // file's.
                if let Some(m) = &existing {
                    let _ = temp.as_file().set_permissions(m.permissions());
                }
                Staged::Replace {
                    target,
                    temp: temp.into_temp_path(),
                }
            }
        };
        self.staged.push(staged);
        self.asked.push(path.to_path_buf());
        Ok(())
    }

    /// [`Outputs::stage`] of bytes already made.
    pub fn stage_bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<(), Failure> {
        let json = self.json;
        self.stage(path, |w| {
            w.write_all(bytes).map_err(|e| {
                Failure::new("io", format!("cannot write {}: {e}", path.display()), json)
            })
        })
    }

    /// Puts every staged output in place, in the order staged; returns the paths as asked.
    pub fn commit(self) -> Result<Vec<PathBuf>, Failure> {
        let json = self.json;
        for staged in self.staged {
            match staged {
                Staged::Replace { target, temp } => {
                    let temp_path = temp.to_path_buf();
                    let result = temp.persist(&target);
                    untrack(&temp_path);
                    result.map_err(|e| {
                        Failure::new(
                            "io",
                            format!("cannot write {}: {}", target.display(), e.error),
                            json,
                        )
                    })?;
                }
                Staged::Streamed => {}
            }
        }
        Ok(self.asked)
    }
}

/// Runs `write` on a buffered writer over `file` and flushes it.
fn write_through(
    file: &mut File,
    path: &Path,
    json: bool,
    write: impl FnOnce(&mut dyn Write) -> Result<(), Failure>,
) -> Result<(), Failure> {
    let mut buffered = BufWriter::with_capacity(1 << 16, file);
    write(&mut buffered)?;
    buffered
        .flush()
        .map_err(|e| Failure::new("io", format!("cannot write {}: {e}", path.display()), json))
}
