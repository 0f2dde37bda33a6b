//! rpl-tests: tests that cross crate boundaries (see `tests/`).
//!
//! [`baked`] is a fixed policy baked by `rpl-tools bake` at build time (see `build.rs`), and [`FIXTURE`] the
//! policy file it was baked from.

/// The baked fixture policy: `POLICY`, `PARAMS`, `CHECKSUM`.
pub mod baked {
    include!(concat!(env!("OUT_DIR"), "/baked_policy.rs"));
}

/// The same fixture baked in fixed point (`--format q15`).
pub mod baked_q15 {
    include!(concat!(env!("OUT_DIR"), "/baked_policy_q15.rs"));
}

/// The `.rplw` file the baked policy came from.
pub static FIXTURE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/fixture.rplw"));
