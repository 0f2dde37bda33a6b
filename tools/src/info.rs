//! `rpl-tools weights info`: what a policy file holds.

use rpl_core::policy::PolicyWeights;
use rpl_core::rplw::{self, LayerSizes};

/// A JSON description of the file: its checksum status, and when intact its sizes, Params and metadata
/// and a few statistics of the weights.
pub fn describe(bytes: &[u8]) -> serde_json::Value {
    let mut w = Box::new(PolicyWeights::zeroed());
    match rplw::decode(bytes, &mut w) {
        Err(e) => serde_json::json!({ "bytes": bytes.len(), "status": "invalid", "error": e.to_string() }),
        Ok(info) => {
            let s = LayerSizes::of(info.layout);
            let finite = w.flat.iter().filter(|v| v.is_finite()).count();
            let max_abs = w
                .flat
                .iter()
                .filter(|v| v.is_finite())
                .fold(0.0f32, |m, v| m.max(v.abs()));
            let p = info.params;
            serde_json::json!({
                "bytes": bytes.len(),
                "status": "ok",
                "checksum": format!("{:08x}", info.checksum),
                "format_version": info.version,
                "observation": info.layout.name(),
                "sizes": { "obs": s.obs, "hidden1": s.hidden1, "hidden2": s.hidden2, "lstm": s.lstm, "action": s.action },
                "parameters": rpl_core::N_PARAMS,
                "stored_parameters": rplw::stored_params(info.layout),
                "finite_parameters": finite,
                "max_abs_parameter": max_abs,
                "metadata": {
                    "seed": info.meta.seed, "iteration": info.meta.iteration, "sigma": info.meta.sigma,
                    "datasets": info.meta.datasets, "note": info.meta.note,
                },
                "params": {
                    "dt": p.dt, "v_t_max": p.v_t_max, "v_r_max": p.v_r_max,
                    "ped_fov": [p.ped_fov_min, p.ped_fov_max], "ped_range": p.ped_range,
                    "obs_fov": [p.obs_fov_min, p.obs_fov_max], "obs_range": p.obs_range, "eps_rho": p.eps_rho,
                    "goal_radius": p.goal_radius, "ped_collision": p.ped_collision, "com_collision": p.com_collision,
                    "obs_collision": p.obs_collision, "stray_distance": p.stray_distance,
                    "reward_goal": p.reward_goal, "reward_failure": p.reward_failure,
                    "rotation_penalty": p.rotation_penalty,
                    "synthetic_companion_distance": p.synthetic_companion_distance, "noise_fraction": p.noise_fraction,
                },
            })
        }
    }
}
