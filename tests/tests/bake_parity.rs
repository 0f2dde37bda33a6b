//! A baked policy gives bit-identical actions to the file it was baked from, over an observation sequence
//! recorded from the simulator.
use rpl_core::policy::{self, Inference, LstmState, PolicyWeights};
use rpl_core::q15::{self, Q15State, Q15Weights};
use rpl_core::{rplw, Observation, Params};
use rpl_tests::{baked, baked_q15, FIXTURE};
use rpl_train::planner::{Planner, Straight, View};
use rpl_train::rollout::{episode_spec, NOISE};
use rpl_train::scene::{corridor, EpisodeConfig};
use rpl_train::seed::derive;
use rpl_train::sim::{Episode, Simulator};

/// The observations of a few corridor episodes driven by the straight planner.
fn recorded_observations() -> Vec<Vec<Observation>> {
    let params = Params::PAPER;
    let scene = corridor::scene(&params);
    let sim = Simulator::new(&scene, params);
    let config = EpisodeConfig::default();
    (0..4)
        .map(|k| {
            let spec = episode_spec(&scene, &sim, &config, 21, k).expect("corridor episodes always exist");
            let mut ep = Episode::new(&sim, spec, derive(21, k, NOISE));
            let mut planner = Straight;
            let mut seq = Vec::new();
            while ep.outcome().is_none() {
                let sensed = ep.sense();
                seq.push(sensed.obs);
                let view = View::new(&ep, &sensed);
                let a = planner.act(&view);
                ep.step(a);
            }
            seq
        })
        .collect()
}

#[test]
fn baked_and_file_weights_give_bit_identical_actions() {
    let mut loaded = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(FIXTURE, &mut loaded).expect("the fixture decodes");
    assert_eq!(info.checksum, baked::CHECKSUM);
    assert_eq!(info.params, baked::PARAMS);
    assert!(loaded
        .flat
        .iter()
        .zip(baked::POLICY.flat.iter())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let mut steps = 0;
    for seq in recorded_observations() {
        let (mut s_file, mut s_baked) = (LstmState::ZERO, LstmState::ZERO);
        for o in &seq {
            let a = policy::step(&loaded, &mut s_file, o);
            let b = policy::step(&baked::POLICY, &mut s_baked, o);
            assert_eq!((a.v_t.to_bits(), a.v_r.to_bits()), (b.v_t.to_bits(), b.v_r.to_bits()));
            steps += 1;
        }
        assert_eq!(s_file, s_baked);
    }
    assert!(steps > 100, "{steps} steps compared");
}

#[test]
fn the_q15_bake_is_the_quantised_file_and_steps_like_it() {
    let mut loaded = Box::new(PolicyWeights::zeroed());
    rplw::decode(FIXTURE, &mut loaded).expect("the fixture decodes");
    let q = Box::new(Q15Weights::quantize(&loaded));
    assert_eq!(*q, baked_q15::POLICY);
    assert_eq!(baked_q15::CHECKSUM, baked::CHECKSUM);
    let mut steps = 0;
    for seq in recorded_observations() {
        let (mut s_file, mut s_baked) = (Q15State::ZERO, Q15State::ZERO);
        for o in &seq {
            let a = q15::step(&q, &mut s_file, o);
            let b = baked_q15::POLICY.step(&mut s_baked, o);
            assert_eq!((a.v_t.to_bits(), a.v_r.to_bits()), (b.v_t.to_bits(), b.v_r.to_bits()));
            steps += 1;
        }
        assert_eq!(s_file, s_baked);
    }
    assert!(steps > 100, "{steps} steps compared");
}

#[test]
fn baking_is_deterministic_and_rejects_damaged_files() {
    let a = rpl_tools_bake(FIXTURE).expect("bakes");
    let b = rpl_tools_bake(FIXTURE).expect("bakes");
    assert_eq!(a, b);
    assert!(a.contains("pub static POLICY: rpl_core::PolicyWeights"));
    let mut bad = FIXTURE.to_vec();
    bad[300] ^= 0x10;
    assert!(rpl_tools_bake(&bad).is_err());
    let q = rpl_tools::bake::bake(FIXTURE, "fixture.rplw", rpl_tools::bake::Format::Q15).expect("bakes");
    assert_eq!(
        q,
        rpl_tools::bake::bake(FIXTURE, "fixture.rplw", rpl_tools::bake::Format::Q15).expect("bakes")
    );
    assert!(q.contains("pub static POLICY: rpl_core::q15::Q15Weights"));
}

fn rpl_tools_bake(bytes: &[u8]) -> Result<String, rplw::RplwError> {
    rpl_tools::bake::bake(bytes, "fixture.rplw", rpl_tools::bake::Format::F32)
}
