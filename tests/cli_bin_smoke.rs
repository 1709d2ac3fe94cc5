//! Registered by cli/Cargo.toml (not tests/Cargo.toml) so that `cargo test --workspace` builds
//! the `granular` binary with the other test targets; the tests of tests/cli_*.rs then find it
//! built. Checks that the binary starts and lists its commands.

#[test]
fn granular_binary_lists_its_commands() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_granular"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(o.status.success());
    let t = String::from_utf8_lossy(&o.stdout);
    for c in ["check", "run", "resume", "inspect", "bench", "soil"] {
        assert!(t.contains(c), "--help lacks {c}: {t}");
    }
}
