//! What the command-line tests share.

use std::process::Command;

/// Runs `rpl-train ARGS`, which must succeed, and returns its standard output.
pub fn rpl_train(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_rpl-train"))
        .args(args)
        .output()
        .expect("rpl-train runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}
