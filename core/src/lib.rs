//! rpl-core: everything that must behave identically in the simulator and on the robot, once.
//!
//! `#![no_std]` and without alloc (the `alloc` feature adds only `rplw::Policy`, in [`rplw`], a decoded file that owns
//! its weights), so the same code runs in host-train, in robot-runtime and on a Cortex-M3 (`thumbv7m-none-eabi`).
//! Module map:
//!
//! - [`params`]: every constant of the paper (Sec. III, V) in one [`Params`] value.
//! - [`geometry`]: poses, points, polar coordinates relative to the robot (Eqs. 5-6), angle wrapping.
//! - [`kinematics`]: actions, velocity limits, the exact unicycle step (Eqs. 1-4).
//! - [`link`]: the serial protocol of a policy on a microcontroller: observation in, action out.
//! - [`laser`]: the URG-04LX scan geometry (steps, beam angles, range limits).
//! - [`observation`]: the 21-value observation (Eq. 11, Eqs. 12-18) and the obstacle features.
//! - [`termination`]: the terminal conditions (Eqs. 19-23), their precedence, and the reward (Eq. 24).
//! - [`policy`]: the MLP + LSTM forward pass over borrowed weights and a caller-held state.
//! - [`lstm`]: the LSTM cell of one row, once: forward (robot and trainer), backward and tangent (trainer).
//! - [`q15`]: the same policy in fixed point (Q15 weights, i64 sums, a tanh table), for controllers without an
//!   FPU; [`policy::Inference`] steps either.
//! - [`rplw`]: the `.rplw` policy file (magic, version, sizes, Params, metadata, weights, CRC-32).
//! - [`tracking`]: the constant-velocity Kalman filter of a tracked person (robot tracker and simulator).
//! - [`orca`]: ORCA (RVO2), the paper's baseline, and the safety filter's solver.
//! - [`search`]: the receding-horizon search (the ceiling ladder's, and the policy's predictive filter).
//! - [`shield`]: the learned policy's command behind ORCA as a safety filter (a departure from the paper), on
//!   the robot and in the simulator alike.
//! - [`math`]: exp, tanh, sigmoid with the same bits on every target.
//!
//! # The paper's symbols in code
//!
//! | paper | code |
//! |---|---|
//! | ρ_r = (x_r, y_r), φ_r | [`Pose`] `{ x, y, phi }` |
//! | a = [v_T, v_R] | [`Action`] `{ v_t, v_r }` |
//! | (d(ρ), φ(ρ)) | [`Polar`] `{ d, phi }` from [`Pose::polar_of`] |
//! | d_g, φ_g | `Observation::goal()` |
//! | p̂_ped, n_ped | `Observation::pedestrian(j)`, [`N_PED`] |
//! | p̂_com | `Observation::companion()` |
//! | p̂_obs: d^F, (d, φ)^{L⁻, R⁻, L⁺, R⁺} | [`ObstacleFeatures`] `{ front, left_near, right_near, left_far, right_far }` |
//! | d⁺_ped, d⁺_obs = d̄_obs, ε_ρ | `Params::{ped_range, obs_range, eps_rho}` |
//! | φ^±_ped, φ^±_obs | `Params::{ped_fov_min, ped_fov_max, obs_fov_min, obs_fov_max}` |
//! | v̄_T, v̄_R, Δt | `Params::{v_t_max, v_r_max, dt}` |
//! | P_θ(a∣o) = N(μ, σ²I) | [`policy::step`] gives μ |
//!
//! # Speed
//!
//! One policy step of the full network (55,276 parameters, 110k FLOP) takes **6.2 µs** on the development
//! machine (2-core x86_64, default target features: SSE2), measured with
//! `cargo bench -p rpl-core --bench policy_step` (criterion, median). Each output is summed in a fixed order
//! and the dense kernel vectorises across outputs, so the speed costs no bit of determinism: the same step
//! gives the same bits on a Cortex-M3 (tested under qemu by rpl-tests' `cortex_m.rs`).
//!
//! On a Cortex-M3 without an FPU the f32 step costs 7.5-8.4 million instructions (soft-float; more than the
//! 100 ms period at 72 MHz), the fixed-point step of [`q15`] 270,849-270,946 (at least 3.8 ms), counted by
//! `rpl-tools firmware-instructions` on qemu; on the host the Q15 step takes 26.7 µs
//! (`cargo bench -p rpl-core --bench policy_step -- q15`).

#![no_std]
#![forbid(unsafe_code)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod geometry;
pub mod kinematics;
pub mod laser;
pub mod link;
pub mod lstm;
pub mod math;
pub mod observation;
pub mod orca;
pub mod params;
pub mod policy;
pub mod q15;
pub mod rplw;
pub mod search;
pub mod shield;
pub mod termination;
pub mod tracking;

pub use geometry::{wrap_angle, Point, Polar, Pose};
pub use kinematics::Action;
pub use observation::{Observation, ObstacleFeatures, OBS_DIM};
pub use params::{Params, N_PED};
pub use policy::{LstmState, PolicyWeights, N_PARAMS};
pub use termination::{Outcome, TrueDistances};

/// The shipped policy, the one every part of rpl runs unless told otherwise: `rpl-robot run`, `rpl-train sim` and
/// `eval`, and the firmware build (`policies/companion-solo-seed0.rplw`, the paper's observation and network). Made
/// by `rpl-train imitate` (DAgger, a departure from the paper) from three teachers: with a walking companion, a
/// network trained by PO-TRPO behind the robot's filters from a straight-driving start (it keeps its companion as
/// the filters driving straight do, `policies/scn-teacher-seed0.rplw`); alone, a network trained by PO-TRPO behind
/// the filters from an earlier shipped one (`policies/solo-teacher-seed0.rplw`); in the corridor, the policy shipped
/// before it (`policies/companion-seed0.rplw`). Its recipe: `policies/README.md`; its evaluation: docs/shielded.md.
/// `rpl-robot run` and
/// `rpl-train sim` drive it behind [`shield`] and the search (the firmware runs the network alone). It lives here,
/// beside the `.rplw` format, because the trainer and the robot share rpl-core and nothing else. The paper's own
/// run stays in `policies/paper-seed0.rplw`. An unused `static` costs the firmware no flash (the linker drops it).
pub const SHIPPED_POLICY: &[u8] = include_bytes!("../policies/companion-solo-seed0.rplw");
