//! Running the `shardfall` binary from the integration tests (each test file compiles
//! this module on its own, so not every file uses every helper).
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs `shardfall ARGS…` to completion.
pub fn shardfall(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shardfall"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The run's standard error, lossily decoded.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The run's standard output, lossily decoded.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts the run succeeded, showing both streams when it did not.
#[track_caller]
pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        stdout(out),
        stderr(out)
    );
}
