//! One run per output directory: `granular run` and `resume` hold `DIR/granular.lock` (the
//! process id, created atomically) for their lifetime. A second run into the same directory is
//! refused while the holder lives; the lock of a process that no longer runs (killed with
//! SIGKILL, a crashed node) is taken over with a message.

use crate::CliError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The lock file's name in a run directory.
pub const LOCK_FILE: &str = "granular.lock";

/// A held lock; dropping it removes the lock file.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
}

/// Whether a process with this id runs (Linux: `/proc/PID`; elsewhere a lock is never stale).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

impl RunLock {
    /// Takes the lock of `dir` (which exists), or says which live process holds it (exit 2).
    pub fn acquire(dir: &Path, quiet: bool) -> Result<RunLock, CliError> {
        let path = dir.join(LOCK_FILE);
        let failed = |e: std::io::Error| CliError::Run(format!("{}: {e}", path.display()));
        // Two tries: the second after a stale lock was removed.
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{}", std::process::id()).map_err(failed)?;
                    f.sync_all().map_err(failed)?;
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    match text.trim().parse::<u32>() {
                        Ok(pid) if alive(pid) => {
                            return Err(CliError::Input(format!(
                                "{} is in use by granular process {pid} (its {LOCK_FILE}): one \
                                 run per output directory",
                                dir.display()
                            )))
                        }
                        holder => {
                            if !quiet {
                                let who = holder
                                    .map_or("an unreadable process id".to_string(), |p| {
                                        format!("process {p}")
                                    });
                                eprintln!(
                                    "note: taking over {} of {who}, which no longer runs",
                                    path.display()
                                );
                            }
                            std::fs::remove_file(&path).map_err(failed)?;
                        }
                    }
                }
                Err(e) => return Err(failed(e)),
            }
        }
        Err(CliError::Input(format!(
            "{}: another process took the lock at the same moment: one run per output directory",
            path.display()
        )))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_holder_is_refused_and_a_dead_one_taken_over() {
        let dir = std::env::temp_dir().join(format!("granular-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let held = RunLock::acquire(&dir, true).unwrap();
        let e = RunLock::acquire(&dir, true).unwrap_err();
        assert!(
            matches!(&e, CliError::Input(m) if m.contains(&format!("in use by granular process {}", std::process::id()))),
            "{e:?}"
        );
        drop(held);
        assert!(!dir.join(LOCK_FILE).exists(), "released on drop");
        // A process id that cannot run (above Linux's pid_max of 2^22).
        std::fs::write(dir.join(LOCK_FILE), "4194305\n").unwrap();
        let taken = RunLock::acquire(&dir, true).unwrap();
        let text = std::fs::read_to_string(dir.join(LOCK_FILE)).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
        drop(taken);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
