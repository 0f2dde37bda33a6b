//! The trajectories one MPI rank sends another (rpl_train::trpo::batch::decode): what decodes encodes back to
//! the same bytes (the format has one spelling).
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_train::trpo::batch::{decode, encode};

fuzz_target!(|data: &[u8]| {
    if let Ok(trajectories) = decode(data) {
        assert_eq!(encode(&trajectories), data);
    }
});
