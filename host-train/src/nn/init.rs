//! The networks' starting points: the fixed input normalisation and the seeded initial weights of both
//! networks. The draws are keyed by the run's seed alone ([`derive()`]), so a seed fixes iteration 0.

use super::value;
use crate::seed::derive;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rpl_core::observation::{index, Layout, OBS_DIM};
use rpl_core::policy::{layout, H1, H2, LSTM, N_PARAMS};
use rpl_core::Params;

/// Pedestrians' velocities are divided by this (m/s): brisk walking.
const PEDESTRIAN_SPEED_SCALE: f32 = 2.0;

/// The fixed input normalisation: distances by their ranges, angles by π, the robot's velocities by their
/// limits, pedestrians' by [`PEDESTRIAN_SPEED_SCALE`]; inputs `layout` does not use by 0.
fn input_scale(params: &Params, layout: Layout) -> [f32; OBS_DIM] {
    use index::*;
    let pi = core::f32::consts::PI;
    let mut s = [1.0 / pi; OBS_DIM];
    for (k, v) in s.iter_mut().enumerate().skip(PED_VEL) {
        *v = if k < layout.dim() {
            1.0 / PEDESTRIAN_SPEED_SCALE
        } else {
            0.0
        };
    }
    s[GOAL_D] = 0.1;
    s[V_T] = 1.0 / params.v_t_max;
    s[V_R] = 1.0 / params.v_r_max;
    for j in 0..rpl_core::N_PED {
        s[PED + 2 * j] = 1.0 / params.ped_range;
    }
    s[COM_D] = 1.0 / params.stray_distance;
    for at in [OBS_FRONT, OBS_LEFT_NEAR, OBS_RIGHT_NEAR, OBS_LEFT_FAR, OBS_RIGHT_FAR] {
        s[at] = 1.0 / params.obs_range;
    }
    s
}

fn xavier(rng: &mut ChaCha8Rng, out: &mut [f32], fan_in: usize, fan_out: usize, gain: f32) {
    let limit = gain * (6.0 / (fan_in + fan_out) as f32).sqrt();
    let u = Uniform::new(-limit, limit).expect("finite limits");
    for v in out {
        *v = u.sample(rng);
    }
}

/// Initial policy: Xavier-uniform weights, zero biases but a forget-gate bias of 1 (the usual LSTM
/// start), a head 100 times smaller than Xavier whose bias starts the robot at half speed straight ahead,
/// and the fixed input normalisation. The first layer's rows of inputs `observation` does not use stay 0 (and
/// the random draws are those of the paper's 21-input network for the paper layout).
pub fn init_policy(params: &Params, seed: u64, observation: Layout) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, u64::MAX, 1));
    let mut p = vec![0.0f32; N_PARAMS];
    let dim = observation.dim();
    p[layout::OBS_SCALE].copy_from_slice(&input_scale(params, observation));
    xavier(&mut rng, &mut p[layout::W1][..dim * H1], dim, H1, 1.0);
    xavier(&mut rng, &mut p[layout::W2], H1, H2, 1.0);
    xavier(&mut rng, &mut p[layout::W_LSTM], H2 + LSTM, LSTM, 1.0);
    p[layout::B_LSTM][LSTM..2 * LSTM].fill(1.0);
    xavier(&mut rng, &mut p[layout::W_HEAD], LSTM, 2, 0.01);
    p[layout::B_HEAD][0] = 0.5 * params.v_t_max;
    p
}

/// Initial value network: Xavier-uniform, the output layer 100 times smaller; as in [`init_policy`], the
/// first layer's rows of unused inputs stay 0.
pub fn init_value(seed: u64, observation: Layout) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, u64::MAX, 2));
    let mut p = vec![0.0f32; value::layout::N_PARAMS];
    let sizes = [observation.dim(), 256, 64, 16, 1];
    for l in 0..value::layout::LAYERS {
        let gain = if l + 1 == value::layout::LAYERS { 0.01 } else { 1.0 };
        let w = &mut p[value::layout::weights(l)];
        xavier(
            &mut rng,
            &mut w[..sizes[l] * sizes[l + 1]],
            sizes[l],
            sizes[l + 1],
            gain,
        );
    }
    p
}
