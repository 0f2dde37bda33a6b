//! Bakes the policy into the firmware with rpl-tools, in f32 or (feature `q15`) in fixed point, and hands the
//! linker its memory map. The policy is the file named by `RPL_FIRMWARE_POLICY` (a `.rplw` from
//! `rpl-train train`), or by default the shipped policy (rpl-robot's), which the cross-target tests compare with.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-env-changed=RPL_FIRMWARE_POLICY");
    let (bytes, name) = match std::env::var_os("RPL_FIRMWARE_POLICY") {
        Some(path) => {
            let path = PathBuf::from(path);
            println!("cargo:rerun-if-changed={}", path.display());
            let bytes = std::fs::read(&path)
                .unwrap_or_else(|e| panic!("RPL_FIRMWARE_POLICY={}: cannot read it: {e}", path.display()));
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            (bytes, name)
        }
        // The shipped policy (rpl_tools::bake::default_policy: the same bytes for the tests and the firmware).
        None => (rpl_tools::bake::default_policy(), "default.rplw".to_owned()),
    };
    let format = if std::env::var_os("CARGO_FEATURE_Q15").is_some() {
        rpl_tools::bake::Format::Q15
    } else {
        rpl_tools::bake::Format::F32
    };
    let src = rpl_tools::bake::bake(&bytes, &name, format)
        .unwrap_or_else(|e| panic!("{name} is not a policy file rpl-tools can bake: {e}"));
    std::fs::write(out.join("policy.rs"), src).expect("writes the baked policy");
    std::fs::copy("memory.x", out.join("memory.x")).expect("copies memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
}
