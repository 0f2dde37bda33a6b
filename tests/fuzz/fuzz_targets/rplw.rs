//! A `.rplw` policy file (rpl_core::rplw::decode): a file that decodes is encoded and decoded back to the same
//! policy.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_core::rplw::{decode, encode, encoded_len, Metadata, Policy};
use rpl_core::PolicyWeights;

fuzz_target!(|data: &[u8]| {
    let mut weights = Box::new(PolicyWeights::zeroed());
    let Ok(info) = decode(data, &mut weights) else {
        return;
    };
    let meta: Metadata<'_> = info.meta;
    let mut out = vec![0u8; encoded_len(info.layout, &info.params, &meta)];
    let n = encode(&weights, info.layout, &info.params, &meta, &mut out).expect("the exact length");
    let (a, b) = (
        Policy::decode(data).expect("decoded once"),
        Policy::decode(&out[..n]).expect("re-encoded"),
    );
    let differ = a
        .weights
        .flat
        .iter()
        .zip(b.weights.flat.iter())
        .position(|(x, y)| x.to_bits() != y.to_bits());
    assert_eq!(differ, None, "the first weight that differs after re-encoding");
    assert_eq!(
        (a.layout, a.params, a.seed, a.iteration),
        (b.layout, b.params, b.seed, b.iteration)
    );
});
