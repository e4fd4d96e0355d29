//! Helpers the end-to-end tests share: the binary under test, scratch folders, and what a run
//! printed when it succeeded or was refused.
#![allow(dead_code)] // each test file uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};

/// The `granvdf` binary, without the test hooks a parent test may have set.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_granvdf"));
    c.env_remove("GRANVDF_PAUSE_AT")
        .env_remove("GRANVDF_FAIL_WRITE");
    c
}

/// Runs `granvdf ARGS` to its end.
pub fn granvdf(args: &[&str]) -> Output {
    bin().args(args).output().expect("granvdf runs")
}

/// A path under the temporary folder named for this test binary, this process and `name`,
/// with nothing at it.
pub fn absent(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let stem = exe.file_stem().unwrap_or_default().to_string_lossy();
    let test = stem.split('-').next().unwrap_or("test");
    let d = std::env::temp_dir().join(format!("granvdf-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// An empty scratch folder (see [`absent`]).
pub fn tmp(name: &str) -> PathBuf {
    let d = absent(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The stdout of a run that must succeed (its stderr in the panic otherwise).
pub fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "granvdf failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The stderr of a run that must be refused.
pub fn refused(out: Output) -> String {
    assert!(!out.status.success(), "granvdf should have refused");
    String::from_utf8_lossy(&out.stderr).into_owned()
}
