//! Helpers shared by the integration tests.
use rpl_core::observation::Layout;
use rpl_core::policy::PolicyWeights;
use rpl_core::rplw::{self, Metadata};
use rpl_core::Params;

/// A policy file of pseudo-random weights (the tests need a policy that produces varied commands, not a
/// trained one).
pub fn policy_file(seed: u64) -> Vec<u8> {
    policy_file_as(seed, Layout::Paper)
}

/// [`policy_file`] taking `layout`'s observation.
pub fn policy_file_as(seed: u64, layout: Layout) -> Vec<u8> {
    let meta = Metadata {
        seed,
        iteration: 0,
        sigma: 0.05,
        datasets: "none",
        note: "rpl-runtime test",
    };
    let mut bytes = vec![0u8; rplw::encoded_len(layout, &Params::PAPER, &meta)];
    let n = rplw::encode(
        &PolicyWeights::pseudorandom(seed, 1.0),
        layout,
        &Params::PAPER,
        &meta,
        &mut bytes,
    )
    .expect("encodes");
    bytes.truncate(n);
    bytes
}
