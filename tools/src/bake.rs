//! Baking: a policy file as Rust source.
//!
//! The output defines `POLICY` as a `static` (in flash on a microcontroller), `LAYOUT` (the observation it
//! takes), `PARAMS: rpl_core::Params` and `CHECKSUM: u32` (the file's CRC-32). `POLICY`'s type is the format's: `rpl_core::PolicyWeights` (f32) or
//! `rpl_core::q15::Q15Weights` (fixed point); both implement `rpl_core::policy::Inference`, so the code
//! that steps the baked policy is the same for either. Every f32 is written as `f32::from_bits(0x........)`,
//! so the baked values are the file's (or, for Q15, the quantiser's) to the bit. The same file always gives
//! the same source.

use rpl_core::observation::Layout;
use rpl_core::policy::PolicyWeights;
use rpl_core::q15::Q15Weights;
use rpl_core::rplw::{self, RplwError};
use rpl_core::Params;
use std::fmt::Write;

/// The number formats a policy can be baked in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// IEEE 754 single precision, run by `rpl_core::policy::step`.
    F32,
    /// Fixed point (`rpl_core::q15`: i16 weights with per-row exponents, i32 Q16 biases), run by
    /// `rpl_core::q15::step`; for controllers without an FPU.
    Q15,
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

/// The policy a firmware build bakes unless told otherwise, and the cross-crate tests with it: the one
/// `rpl-robot` runs ([`rpl_core::SHIPPED_POLICY`]), so the Cortex-M3 tests check the shipped policy.
pub fn default_policy() -> Vec<u8> {
    rpl_core::SHIPPED_POLICY.to_vec()
}

/// Bakes the policy file `bytes` (named `source_name` in the header comment) into Rust source.
pub fn bake(bytes: &[u8], source_name: &str, format: Format) -> Result<String, RplwError> {
    let mut w = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(bytes, &mut w)?;
    let mut s = String::new();
    let _ = writeln!(s, "// Baked by rpl-tools from {source_name}: do not edit.");
    let _ = writeln!(
        s,
        "// Training run seed {}, iteration {}, sigma {}, scenes: {}; {}",
        info.meta.seed, info.meta.iteration, info.meta.sigma, info.meta.datasets, info.meta.note
    );
    let _ = writeln!(s, "\n/// CRC-32 of the policy file this was baked from.");
    let _ = writeln!(s, "pub const CHECKSUM: u32 = 0x{:08x};", info.checksum);
    let _ = writeln!(s, "\n/// The observation the policy takes.");
    let layout = match info.layout {
        Layout::Paper => "Paper",
        Layout::Motion => "Motion",
    };
    let _ = writeln!(
        s,
        "pub const LAYOUT: rpl_core::observation::Layout = rpl_core::observation::Layout::{layout};"
    );
    let _ = writeln!(s, "\n/// The parameters the policy was trained with.");
    let _ = writeln!(
        s,
        "pub const PARAMS: rpl_core::Params = {};",
        params_source(&info.params)
    );
    match format {
        Format::F32 => {
            let _ = writeln!(
                s,
                "\n/// The policy's {} parameters, in rpl_core::policy's flat layout.",
                rpl_core::N_PARAMS
            );
            let _ = writeln!(
                s,
                "pub static POLICY: rpl_core::PolicyWeights = rpl_core::PolicyWeights {{ flat: ["
            );
            push_rows(&mut s, &w.flat, 6, |&v| bits(v));
            let _ = writeln!(s, "] }};");
        }
        Format::Q15 => {
            let q = Box::new(Q15Weights::quantize(&w));
            let _ = writeln!(
                s,
                "\n/// The policy in fixed point (rpl_core::q15), quantised from the file's f32 weights."
            );
            let _ = writeln!(
                s,
                "pub static POLICY: rpl_core::q15::Q15Weights = rpl_core::q15::Q15Weights {{"
            );
            for (name, v) in [("obs_shift", &q.obs_shift), ("obs_scale", &q.obs_scale)] {
                let _ = writeln!(s, "{name}: [");
                push_rows(&mut s, v, 6, |&x| bits(x));
                let _ = writeln!(s, "],");
            }
            layer_source(&mut s, "l1", &q.l1.w, &q.l1.exp, &q.l1.b);
            layer_source(&mut s, "l2", &q.l2.w, &q.l2.exp, &q.l2.b);
            layer_source(&mut s, "lstm", &q.lstm.w, &q.lstm.exp, &q.lstm.b);
            layer_source(&mut s, "head", &q.head.w, &q.head.exp, &q.head.b);
            let _ = writeln!(s, "}};");
        }
    }
    Ok(s)
}

/// `values` as lines of `per_line` items.
fn push_rows<T>(s: &mut String, values: &[T], per_line: usize, item: impl Fn(&T) -> String) {
    for chunk in values.chunks(per_line) {
        let line: Vec<String> = chunk.iter().map(&item).collect();
        let _ = writeln!(s, "    {},", line.join(", "));
    }
}

fn layer_source(s: &mut String, name: &str, w: &[i16], exp: &[i8], b: &[i32]) {
    let _ = writeln!(s, "{name}: rpl_core::q15::QLayer {{\nw: [");
    push_rows(s, w, 16, |v| v.to_string());
    let _ = writeln!(s, "],\nexp: [");
    push_rows(s, exp, 16, |v| v.to_string());
    let _ = writeln!(s, "],\nb: [");
    push_rows(s, b, 8, |v| v.to_string());
    let _ = writeln!(s, "],\n}},");
}
