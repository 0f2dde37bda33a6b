//! Bakes a fixed pseudo-random policy with rpl-tools, the way a firmware build bakes a trained one, so the
//! tests can compare the baked static weights with the same file loaded at run time.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The fixture of rpl_tools::bake::test_fixture (the same bytes for the tests and the firmware).
    let bytes = rpl_tools::bake::test_fixture();
    std::fs::write(out.join("fixture.rplw"), &bytes).expect("writes the fixture");
    let src = rpl_tools::bake::bake(&bytes, "fixture.rplw", rpl_tools::bake::Format::F32).expect("bakes");
    std::fs::write(out.join("baked_policy.rs"), src).expect("writes the baked source");
    let q15 = rpl_tools::bake::bake(&bytes, "fixture.rplw", rpl_tools::bake::Format::Q15).expect("bakes");
    std::fs::write(out.join("baked_policy_q15.rs"), q15).expect("writes the baked source");
    println!("cargo:rerun-if-changed=build.rs");
}
