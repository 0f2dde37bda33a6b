//! Bakes the fixed test policy with rpl-tools (as a firmware build bakes a trained one) and hands the
//! linker its memory map.
use rpl_core::policy::PolicyWeights;
use rpl_core::rplw::{self, Metadata};
use rpl_core::Params;
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The same fixture as rpl-tests' build.rs, so the host side of the comparison has it baked too.
    let weights = PolicyWeights::pseudorandom(31, 1.3);
    let meta = Metadata {
        seed: 31,
        iteration: 0,
        sigma: 0.05,
        datasets: "none",
        note: "rpl-tests fixture",
    };
    let mut bytes = vec![0u8; rplw::encoded_len(&Params::PAPER, &meta)];
    let n = rplw::encode(&weights, &Params::PAPER, &meta, &mut bytes).expect("encodes");
    bytes.truncate(n);
    let src = rpl_tools::bake::bake(&bytes, "fixture.rplw", rpl_tools::bake::Format::F32).expect("bakes");
    std::fs::write(out.join("policy.rs"), src).expect("writes the baked policy");
    std::fs::copy("memory.x", out.join("memory.x")).expect("copies memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
}
