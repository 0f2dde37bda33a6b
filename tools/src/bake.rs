//! Baking: a policy file as Rust source.
//!
//! The output defines `POLICY: rpl_core::PolicyWeights` as a `static` (in flash on a microcontroller),
//! `PARAMS: rpl_core::Params` and `CHECKSUM: u32` (the file's CRC-32). Every f32 is written as
//! `f32::from_bits(0x........)`, so the baked values are the file's to the bit. The same file always gives
//! the same source.

use rpl_core::policy::PolicyWeights;
use rpl_core::rplw::{self, RplwError};
use rpl_core::Params;
use std::fmt::Write;

/// The number formats a policy can be baked in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// IEEE 754 single precision, run by `rpl_core::policy::step`.
    F32,
}

fn bits(v: f32) -> String {
    format!("f32::from_bits(0x{:08x})", v.to_bits())
}

/// Rust source for `params`, every field by its exact bits. (A struct literal: if `Params` gains a field,
/// this stops compiling rather than baking a policy without it.)
pub fn params_source(p: &Params) -> String {
    let Params {
        dt,
        v_t_max,
        v_r_max,
        ped_fov_min,
        ped_fov_max,
        ped_range,
        obs_fov_min,
        obs_fov_max,
        obs_range,
        eps_rho,
        goal_radius,
        ped_collision,
        com_collision,
        obs_collision,
        stray_distance,
        reward_goal,
        reward_failure,
        rotation_penalty,
        synthetic_companion_distance,
        noise_fraction,
    } = *p;
    let fields = [
        ("dt", dt),
        ("v_t_max", v_t_max),
        ("v_r_max", v_r_max),
        ("ped_fov_min", ped_fov_min),
        ("ped_fov_max", ped_fov_max),
        ("ped_range", ped_range),
        ("obs_fov_min", obs_fov_min),
        ("obs_fov_max", obs_fov_max),
        ("obs_range", obs_range),
        ("eps_rho", eps_rho),
        ("goal_radius", goal_radius),
        ("ped_collision", ped_collision),
        ("com_collision", com_collision),
        ("obs_collision", obs_collision),
        ("stray_distance", stray_distance),
        ("reward_goal", reward_goal),
        ("reward_failure", reward_failure),
        ("rotation_penalty", rotation_penalty),
        ("synthetic_companion_distance", synthetic_companion_distance),
        ("noise_fraction", noise_fraction),
    ];
    let mut s = String::from("rpl_core::Params {\n");
    for (name, v) in fields {
        let _ = writeln!(s, "    {name}: {}, // {v:?}", bits(v));
    }
    s.push('}');
    s
}

/// A policy file's bytes (rpl-core encodes into a buffer; this sizes it).
pub fn encode_to_vec(weights: &PolicyWeights, params: &Params, meta: &rplw::Metadata<'_>) -> Vec<u8> {
    let mut bytes = vec![0u8; rplw::encoded_len(params, meta)];
    // The buffer has exactly the encoded length, so encoding cannot fail.
    let n = rplw::encode(weights, params, meta, &mut bytes).unwrap_or(0);
    bytes.truncate(n);
    bytes
}

/// The fixed pseudo-random policy file that the cross-crate tests and the firmware example bake (the same
/// bytes in both, so the host side of a comparison has the firmware's weights).
pub fn test_fixture() -> Vec<u8> {
    let meta = rplw::Metadata {
        seed: 31,
        iteration: 0,
        sigma: 0.05,
        datasets: "none",
        note: "rpl-tests fixture",
    };
    encode_to_vec(&PolicyWeights::pseudorandom(31, 1.3), &Params::PAPER, &meta)
}

/// Bakes the policy file `bytes` (named `source_name` in the header comment) into Rust source.
pub fn bake(bytes: &[u8], source_name: &str, format: Format) -> Result<String, RplwError> {
    let mut w = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(bytes, &mut w)?;
    let Format::F32 = format;
    let mut s = String::new();
    let _ = writeln!(s, "// Baked by rpl-tools from {source_name}: do not edit.");
    let _ = writeln!(
        s,
        "// Training run seed {}, iteration {}, sigma {}, scenes: {}; {}",
        info.meta.seed, info.meta.iteration, info.meta.sigma, info.meta.datasets, info.meta.note
    );
    let _ = writeln!(s, "\n/// CRC-32 of the policy file this was baked from.");
    let _ = writeln!(s, "pub const CHECKSUM: u32 = 0x{:08x};", info.checksum);
    let _ = writeln!(s, "\n/// The parameters the policy was trained with.");
    let _ = writeln!(
        s,
        "pub const PARAMS: rpl_core::Params = {};",
        params_source(&info.params)
    );
    let _ = writeln!(
        s,
        "\n/// The policy's {} parameters, in rpl_core::policy's flat layout.",
        rpl_core::N_PARAMS
    );
    let _ = writeln!(
        s,
        "pub static POLICY: rpl_core::PolicyWeights = rpl_core::PolicyWeights {{ flat: ["
    );
    for chunk in w.flat.chunks(6) {
        let line: Vec<String> = chunk.iter().map(|&v| bits(v)).collect();
        let _ = writeln!(s, "    {},", line.join(", "));
    }
    let _ = writeln!(s, "] }};");
    Ok(s)
}
