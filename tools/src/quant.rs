//! How far the fixed-point policy's actions are from the f32 policy's, over recorded observation sequences
//! (the `/observation` topic of a run or simulator recording: one recording is one episode, both policies
//! start it with a zero state).

use rpl_core::observation::PAPER_DIM;
use rpl_core::policy::{self, LstmState, PolicyWeights};
use rpl_core::q15::{self, Q15State, Q15Weights};
use rpl_core::{Observation, OBS_DIM};
use serde_json::json;

/// The observations of a recording's `/observation` topic, in order.
pub fn observations(recording: &[u8]) -> Result<Vec<Observation>, String> {
    let mut out = Vec::new();
    for m in rpl_record::messages(recording) {
        let m = m.map_err(|e| e.to_string())?;
        if m.channel.topic != "/observation" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).map_err(|e| format!("/observation: {e}"))?;
        // 21 values (the paper layout; every recording made before the motion layout) or 27 (motion).
        let values = v["values"]
            .as_array()
            .filter(|a| a.len() == PAPER_DIM || a.len() == OBS_DIM)
            .ok_or("an /observation message without its 21 or 27 values")?;
        let mut o = [0.0f32; OBS_DIM];
        for (d, x) in o.iter_mut().zip(values) {
            // Recorded as f32 widened to f64: the cast back is exact.
            *d = x.as_f64().ok_or("a non-numeric observation value")? as f32;
        }
        out.push(Observation(o));
    }
    Ok(out)
}

/// Action differences |q15 − f32| over episodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ActionError {
    pub episodes: usize,
    pub steps: usize,
    pub mean_v_t: f64,
    pub max_v_t: f32,
    pub mean_v_r: f64,
    pub max_v_r: f32,
}

impl ActionError {
    pub fn to_json(&self) -> serde_json::Value {
        json!({ "episodes": self.episodes, "steps": self.steps,
            "v_t": { "mean": self.mean_v_t, "max": self.max_v_t },
            "v_r": { "mean": self.mean_v_r, "max": self.max_v_r } })
    }
}

/// Steps both formats of `w` through every episode and measures their action differences.
pub fn compare(w: &PolicyWeights, episodes: &[Vec<Observation>]) -> ActionError {
    let q = Box::new(Q15Weights::quantize(w));
    let mut e = ActionError {
        episodes: episodes.len(),
        ..Default::default()
    };
    for seq in episodes {
        let (mut sf, mut sq) = (LstmState::ZERO, Q15State::ZERO);
        for o in seq {
            let a = policy::step(w, &mut sf, o);
            let b = q15::step(&q, &mut sq, o);
            let (dt, dr) = ((a.v_t - b.v_t).abs(), (a.v_r - b.v_r).abs());
            e.mean_v_t += dt as f64;
            e.mean_v_r += dr as f64;
            e.max_v_t = e.max_v_t.max(dt);
            e.max_v_r = e.max_v_r.max(dr);
            e.steps += 1;
        }
    }
    if e.steps > 0 {
        e.mean_v_t /= e.steps as f64;
        e.mean_v_r /= e.steps as f64;
    }
    e
}
