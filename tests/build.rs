//! Bakes the shipped policy with rpl-tools, as the firmware build does by default, so the tests can compare
//! the baked static weights with the same file loaded at run time, and the host's steps with the firmware's.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The shipped policy (rpl_tools::bake::default_policy: the same bytes for the tests and the firmware).
    let bytes = rpl_tools::bake::default_policy();
    std::fs::write(out.join("fixture.rplw"), &bytes).expect("writes the fixture");
    let src = rpl_tools::bake::bake(&bytes, "fixture.rplw", rpl_tools::bake::Format::F32).expect("bakes");
    std::fs::write(out.join("baked_policy.rs"), src).expect("writes the baked source");
    let q15 = rpl_tools::bake::bake(&bytes, "fixture.rplw", rpl_tools::bake::Format::Q15).expect("bakes");
    std::fs::write(out.join("baked_policy_q15.rs"), q15).expect("writes the baked source");
    println!("cargo:rerun-if-changed=build.rs");
}
