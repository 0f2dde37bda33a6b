//! Bakes the fixed test policy with rpl-tools (as a firmware build bakes a trained one), in f32 or with the
//! `q15` feature in fixed point, and hands the linker its memory map.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The fixture of rpl_tools::bake::test_fixture (the same bytes for the tests and the firmware).
    let bytes = rpl_tools::bake::test_fixture();
    let format = if std::env::var_os("CARGO_FEATURE_Q15").is_some() {
        rpl_tools::bake::Format::Q15
    } else {
        rpl_tools::bake::Format::F32
    };
    let src = rpl_tools::bake::bake(&bytes, "fixture.rplw", format).expect("bakes");
    std::fs::write(out.join("policy.rs"), src).expect("writes the baked policy");
    std::fs::copy("memory.x", out.join("memory.x")).expect("copies memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
}
