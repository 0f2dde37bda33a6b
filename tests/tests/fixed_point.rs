//! The fixed-point policy (rpl_core::q15) against the f32 policy it was quantised from, for the policy
//! rpl-robot runs, over the observation sequences of the committed recordings.
use rpl_core::PolicyWeights;
use rpl_tools::quant::{compare, observations};

#[test]
fn the_built_in_policy_in_q15_acts_within_a_millimetre_per_second_of_f32() {
    let mut w = Box::new(PolicyWeights::zeroed());
    rpl_core::rplw::decode(rpl_core::SHIPPED_POLICY, &mut w).expect("the built-in policy decodes");
    let episodes: Vec<_> = [
        &include_bytes!("../fixtures/pty_run.mcap")[..],
        &include_bytes!("../fixtures/sim_corridor_scn.mcap")[..],
        &include_bytes!("../fixtures/sim_corridor_solo.mcap")[..],
    ]
    .iter()
    .map(|b| observations(b).expect("a recording with observations"))
    .collect();
    let e = compare(&w, &episodes);
    eprintln!("{}", e.to_json());
    assert!(e.steps > 100, "{} steps", e.steps);
    // What the base is told: a wheel's speed differs from f32's by at most |Δv_T| + |Δv_R|·B/2, and the
    // Kobuki's Base Control command resolves 1 mm/s. On these fixtures (203 steps, re-recorded on 2026-12-16):
    // max 2.3e-4 m/s and 4.2e-3 rad/s, 7.1e-4 m/s at a wheel; docs/performance.md has paper-seed0 over 8,102 steps.
    let wheel = e.max_v_t as f64 + e.max_v_r as f64 * rpl_runtime::kobuki::WHEEL_BASE_M / 2.0;
    assert!(wheel < 1e-3, "{wheel} m/s at a wheel: {e:?}");
    assert!(e.mean_v_t < 5e-4 && e.mean_v_r < 1e-3, "{e:?}");
}
