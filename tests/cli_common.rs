//! Shared helpers of the `granular` command-line tests: the binary, scratch directories, and
//! the Python interpreter of the project's virtual environment.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn newest(dir: &Path) -> std::time::SystemTime {
    let mut t = std::time::SystemTime::UNIX_EPOCH;
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            let m = if p.is_dir() {
                newest(&p)
            } else {
                e.metadata().and_then(|m| m.modified()).unwrap_or(t)
            };
            t = t.max(m);
        }
    }
    t
}

/// The `granular` binary of this build. `cargo test --workspace` builds it (cli/Cargo.toml
/// registers tests/cli_bin_smoke.rs); when it is missing or older than the sources (a test run
/// of this package alone), it is built with the same cargo, profile and target directory.
pub fn granular() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().unwrap();
        let profile_dir = exe.parent().unwrap().parent().unwrap().to_path_buf();
        let bin = profile_dir.join("granular");
        let built = bin.metadata().and_then(|m| m.modified()).ok();
        let sources = [
            newest(&root().join("cli")),
            newest(&root().join("crates/granular")),
            newest(&root().join("crates/granular-core")),
            newest(&root().join("crates/rig")),
            newest(&root().join("crates/soil-mech")),
        ]
        .into_iter()
        .max()
        .unwrap();
        if built.is_some_and(|b| b >= sources) {
            return bin;
        }
        let target = profile_dir.parent().unwrap().to_path_buf();
        // The profile's directory is named for the profile, but for `dev`'s (`debug`).
        let profile = match profile_dir.file_name().unwrap().to_str().unwrap() {
            "debug" => "dev".to_string(),
            name => name.to_string(),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(root())
            .args(["build", "-q", "-p", "granular-cli", "--bin", "granular"])
            .args(["--profile", &profile])
            .env("CARGO_TARGET_DIR", &target);
        let st = cmd.status().expect("cargo build");
        assert!(st.success(), "building the granular binary failed");
        profile_dir.join("granular")
    })
}

/// Runs `granular ARGS` in the workspace root.
pub fn run(args: &[&str]) -> Output {
    Command::new(granular())
        .current_dir(root())
        .args(args)
        .output()
        .expect("run granular")
}

/// Runs `granular run FILE --out OUT --quiet EXTRA...`.
pub fn run_scenario(file: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", file, "--out", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    run(&args)
}

/// The path of a scratch directory under the target directory (not created).
pub fn scratch_path(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("cli-tests")
        .join(name)
}

/// A fresh scratch directory under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = scratch_path(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The Python of the project's virtual environment (scripts/setup.sh creates it).
pub fn python() -> PathBuf {
    let p = root().join(".venv/bin/python");
    assert!(
        p.exists(),
        "{} is missing: run scripts/setup.sh (make test does)",
        p.display()
    );
    p
}

/// stdout + stderr as text.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}
