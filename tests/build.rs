//! Bakes a fixed pseudo-random policy with rpl-tools, the way a firmware build bakes a trained one, so the
//! tests can compare the baked static weights with the same file loaded at run time.
use rpl_core::policy::PolicyWeights;
use rpl_core::rplw::{self, Metadata};
use rpl_core::Params;
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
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
    std::fs::write(out.join("fixture.rplw"), &bytes).expect("writes the fixture");
    let src = rpl_tools::bake::bake(&bytes, "fixture.rplw", rpl_tools::bake::Format::F32).expect("bakes");
    std::fs::write(out.join("baked_policy.rs"), src).expect("writes the baked source");
    println!("cargo:rerun-if-changed=build.rs");
}
