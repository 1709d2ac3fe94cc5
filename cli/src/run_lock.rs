//! One run per output directory: `granular run` and `resume` hold `DIR/granular.lock` (the
//! process id, created atomically) for their lifetime. A second run into the same directory is
//! refused while the holder lives; the lock of a process that no longer runs (killed with
//! SIGKILL, a crashed node) is taken over with a message. The file holds the process id and its
//! start time (Linux: `/proc/PID/stat`), so that another process that was given the same id
//! later is not taken for the holder.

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

/// The start time of a running process (clock ticks after boot, field 22 of `/proc/PID/stat`);
/// `None` when no such process runs, or off Linux.
fn start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(19)?.parse().ok()
}

/// Whether the holder named by a lock file's text (`PID START`) still runs: a process with the
/// id and the same start time (Linux; a lock without a start time, of an older granular, by the
/// id alone). Elsewhere a lock is never stale.
fn alive(text: &str) -> bool {
    let mut words = text.split_whitespace();
    let Some(Ok(pid)) = words.next().map(str::parse::<u32>) else {
        return false;
    };
    if !cfg!(target_os = "linux") {
        return true;
    }
    match (start_time(pid), words.next().map(str::parse::<u64>)) {
        (None, _) => false,
        (Some(now), Some(Ok(then))) => now == then,
        (Some(_), _) => true,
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
                    let pid = std::process::id();
                    let start = start_time(pid).map_or(String::new(), |t| format!(" {t}"));
                    writeln!(f, "{pid}{start}").map_err(failed)?;
                    f.sync_all().map_err(failed)?;
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let holder = text.split_whitespace().next().map(str::parse::<u32>);
                    match holder.unwrap_or(Ok(0)) {
                        Ok(pid) if alive(&text) => {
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
        let pid = std::process::id();
        assert_eq!(text.trim(), format!("{pid} {}", start_time(pid).unwrap()));
        drop(taken);
        // A running process that is not the holder: the id reused after the holder died (issue
        // 18, hostile pass D8: pid 1 in a lock blocked the directory forever).
        std::fs::write(
            dir.join(LOCK_FILE),
            format!("1 {}\n", start_time(1).unwrap() + 1),
        )
        .unwrap();
        let taken = RunLock::acquire(&dir, true).unwrap();
        drop(taken);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
