//! The trainable networks against central finite differences and against rpl-core's forward pass.
use rpl_core::observation::{Observation, OBS_DIM};
use rpl_core::policy::{self as core_policy, layout, LstmState, PolicyWeights, ACT, N_PARAMS};
use rpl_train::nn::{policy, value};

fn pseudo(n: usize, seed: u64, scale: f32) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
        })
        .collect()
}

/// A pseudo-random direction of unit length (so the finite-difference step is the same size for every view).
fn direction(n: usize, seed: u64) -> Vec<f32> {
    let v = pseudo(n, seed, 1.0);
    let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.into_iter().map(|x| x / norm).collect()
}

fn params() -> Vec<f32> {
    let mut p = PolicyWeights::pseudorandom(77, 1.2).flat.to_vec();
    for k in 0..OBS_DIM {
        p[layout::OBS_SCALE][k] = 0.5 + 0.02 * k as f32;
        p[layout::OBS_SHIFT][k] = 0.1;
    }
    p
}

/// A packed batch of three trajectories of lengths 5, 3, 4 with pseudo-random observations.
fn batch() -> (policy::Packed, Vec<f32>) {
    let pack = policy::Packed::new(&[5, 3, 4]);
    let obs = pseudo(pack.rows() * OBS_DIM, 5, 2.0);
    (pack, obs)
}

fn objective(p: &[f32], pack: &policy::Packed, obs: &[f32], w: &[f32]) -> f64 {
    let mut c = policy::Cache::default();
    policy::forward(p, pack, obs, &mut c);
    c.mu.iter().zip(w).map(|(m, w)| *m as f64 * *w as f64).sum()
}

#[test]
fn policy_gradient_matches_finite_differences() {
    let p = params();
    let (pack, obs) = batch();
    let w = pseudo(pack.rows() * ACT, 9, 1.0);
    let mut c = policy::Cache::default();
    policy::forward(&p, &pack, &obs, &mut c);
    let mut g = vec![0.0f32; N_PARAMS];
    policy::backward(&p, &pack, &c, &w, &mut g);
    assert!(g[layout::OBS_SHIFT]
        .iter()
        .chain(&g[layout::OBS_SCALE])
        .all(|&x| x == 0.0));
    let eps = 1e-2f32;
    // Each named view on its own, then all at once.
    let views = [
        layout::W1,
        layout::B1,
        layout::W2,
        layout::B2,
        layout::W_LSTM,
        layout::B_LSTM,
        layout::W_HEAD,
        layout::B_HEAD,
    ];
    for (i, r) in views
        .iter()
        .cloned()
        .chain(std::iter::once(layout::W1.start..layout::B_HEAD.end))
        .enumerate()
    {
        let mut v = vec![0.0f32; N_PARAMS];
        v[r.clone()].copy_from_slice(&direction(r.len(), 100 + i as u64));
        let plus: Vec<f32> = p.iter().zip(&v).map(|(a, b)| a + eps * b).collect();
        let minus: Vec<f32> = p.iter().zip(&v).map(|(a, b)| a - eps * b).collect();
        let fd = (objective(&plus, &pack, &obs, &w) - objective(&minus, &pack, &obs, &w)) / (2.0 * eps as f64);
        let an: f64 = g.iter().zip(&v).map(|(a, b)| *a as f64 * *b as f64).sum();
        assert!(
            (fd - an).abs() <= 1e-3 * (1e-2 + an.abs()),
            "view {i} ({r:?}): finite difference {fd}, backward {an}"
        );
        // Forward mode agrees too: Σ w · (J v) = gᵀ v.
        let jv = policy::tangent(&p, &pack, &c, &v);
        let wjv: f64 = jv.iter().zip(&w).map(|(a, b)| *a as f64 * *b as f64).sum();
        assert!(
            (wjv - an).abs() <= 1e-4 * (1.0 + an.abs()),
            "view {i}: tangent {wjv}, backward {an}"
        );
        // And the tangent itself against finite differences of the mean.
        let (mut cp, mut cm) = (policy::Cache::default(), policy::Cache::default());
        policy::forward(&plus, &pack, &obs, &mut cp);
        policy::forward(&minus, &pack, &obs, &mut cm);
        for k in 0..jv.len() {
            let fdk = (cp.mu[k] - cm.mu[k]) / (2.0 * eps);
            assert!(
                (fdk - jv[k]).abs() <= 2e-3 * (1.0 + jv[k].abs()),
                "view {i} row value {k}: {fdk} vs {}",
                jv[k]
            );
        }
    }
}

#[test]
fn value_gradient_matches_finite_differences() {
    let n = value::layout::N_PARAMS;
    let p = pseudo(n, 3, 0.3);
    let rows = 7;
    let x = pseudo(rows * OBS_DIM, 4, 1.5);
    let w = pseudo(rows, 6, 1.0);
    let obj = |p: &[f32]| {
        let mut c = value::Cache::default();
        value::forward(p, &x, rows, &mut c);
        c.values()
            .iter()
            .zip(&w)
            .map(|(v, w)| (*v / value::OUTPUT_SCALE) as f64 * *w as f64)
            .sum::<f64>()
    };
    let mut c = value::Cache::default();
    value::forward(&p, &x, rows, &mut c);
    let mut g = vec![0.0f32; n];
    value::backward(&p, &c, &w, &mut g);
    for l in 0..value::layout::LAYERS {
        for r in [value::layout::weights(l), value::layout::bias(l)] {
            let mut v = vec![0.0f32; n];
            v[r.clone()].copy_from_slice(&direction(r.len(), 50 + l as u64));
            let eps = 1e-2f32;
            let plus: Vec<f32> = p.iter().zip(&v).map(|(a, b)| a + eps * b).collect();
            let minus: Vec<f32> = p.iter().zip(&v).map(|(a, b)| a - eps * b).collect();
            let fd = (obj(&plus) - obj(&minus)) / (2.0 * eps as f64);
            let an: f64 = g.iter().zip(&v).map(|(a, b)| *a as f64 * *b as f64).sum();
            assert!(
                (fd - an).abs() <= 1e-3 * (1e-2 + an.abs()),
                "layer {l} {r:?}: {fd} vs {an}"
            );
            let jv = value::tangent(&p, &c, &v);
            let wjv: f64 = jv.iter().zip(&w).map(|(a, b)| *a as f64 * *b as f64).sum();
            assert!(
                (wjv - an).abs() <= 1e-4 * (1.0 + an.abs()),
                "layer {l}: tangent {wjv} vs {an}"
            );
        }
    }
}

#[test]
fn trainable_forward_matches_rpl_core_within_1e_5() {
    let p = params();
    let lengths = [100usize, 60, 80];
    let pack = policy::Packed::new(&lengths);
    let per_traj: Vec<Vec<f32>> = lengths
        .iter()
        .enumerate()
        .map(|(i, &l)| pseudo(l * OBS_DIM, 30 + i as u64, 2.0))
        .collect();
    let mut obs = vec![0.0f32; pack.rows() * OBS_DIM];
    for (j, &orig) in pack.order.iter().enumerate() {
        for t in 0..lengths[orig] {
            let row = pack.row(j, t);
            obs[row * OBS_DIM..(row + 1) * OBS_DIM].copy_from_slice(&per_traj[orig][t * OBS_DIM..(t + 1) * OBS_DIM]);
        }
    }
    let mut c = policy::Cache::default();
    policy::forward(&p, &pack, &obs, &mut c);
    let mut weights = Box::new(PolicyWeights::zeroed());
    weights.flat.copy_from_slice(&p);
    let mut worst = 0.0f32;
    for (j, &orig) in pack.order.iter().enumerate() {
        let mut state = LstmState::ZERO;
        for t in 0..lengths[orig] {
            let o = Observation(core::array::from_fn(|k| per_traj[orig][t * OBS_DIM + k]));
            let a = core_policy::step(&weights, &mut state, &o);
            let row = pack.row(j, t);
            worst = worst
                .max((a.v_t - c.mu[row * 2]).abs())
                .max((a.v_r - c.mu[row * 2 + 1]).abs());
        }
    }
    assert!(worst < 1e-5, "largest difference {worst}");
}

/// A batch of many trajectories (several parallel groups per time step, weight gradients over more than
/// 1,024 rows) against each trajectory on its own: the same mean actions and tangents bit for bit (no pass
/// mixes rows), the gradient the sum of theirs up to rounding, and every figure the same on 1 and 3 threads.
#[test]
fn a_batch_is_its_trajectories_on_any_thread_count() {
    let p = params();
    let lengths: Vec<usize> = (0..70).map(|i| 1 + (i * 17) % 40).collect();
    let trajs: Vec<Vec<f32>> = lengths
        .iter()
        .enumerate()
        .map(|(i, &l)| pseudo(l * OBS_DIM, 100 + i as u64, 2.0))
        .collect();
    let pack = policy::Packed::new(&lengths);
    assert!(pack.rows() > 1024);
    let mut obs = vec![0.0f32; pack.rows() * OBS_DIM];
    for (pos, &j) in pack.order.iter().enumerate() {
        for t in 0..lengths[j] {
            let row = pack.row(pos, t);
            obs[row * OBS_DIM..(row + 1) * OBS_DIM].copy_from_slice(&trajs[j][t * OBS_DIM..(t + 1) * OBS_DIM]);
        }
    }
    let w = pseudo(pack.rows() * ACT, 9, 1.0);
    let v = direction(N_PARAMS, 11);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut c = policy::Cache::default();
            policy::forward(&p, &pack, &obs, &mut c);
            let mut g = vec![0.0f32; N_PARAMS];
            policy::backward(&p, &pack, &c, &w, &mut g);
            let jv = policy::tangent(&p, &pack, &c, &v);
            (c.mu.clone(), g, jv)
        })
    };
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let (mu, g, jv) = run(1);
    let (mu3, g3, jv3) = run(3);
    assert_eq!((bits(&mu), bits(&g), bits(&jv)), (bits(&mu3), bits(&g3), bits(&jv3)));
    let mut g_sum = vec![0.0f64; N_PARAMS];
    for (pos, &j) in pack.order.iter().enumerate() {
        let one = policy::Packed::new(&[lengths[j]]);
        let wj: Vec<f32> = (0..lengths[j])
            .flat_map(|t| {
                let row = pack.row(pos, t);
                w[row * ACT..(row + 1) * ACT].to_vec()
            })
            .collect();
        let mut c = policy::Cache::default();
        policy::forward(&p, &one, &trajs[j], &mut c);
        let jv_one = policy::tangent(&p, &one, &c, &v);
        let mut g_one = vec![0.0f32; N_PARAMS];
        policy::backward(&p, &one, &c, &wj, &mut g_one);
        for t in 0..lengths[j] {
            let row = pack.row(pos, t);
            assert_eq!(
                bits(&mu[row * ACT..(row + 1) * ACT]),
                bits(&c.mu[t * ACT..(t + 1) * ACT]),
                "mu, trajectory {j} step {t}"
            );
            assert_eq!(
                bits(&jv[row * ACT..(row + 1) * ACT]),
                bits(&jv_one[t * ACT..(t + 1) * ACT]),
                "tangent, trajectory {j} step {t}"
            );
        }
        for (s, x) in g_sum.iter_mut().zip(&g_one) {
            *s += *x as f64;
        }
    }
    let scale = g_sum.iter().map(|x| x.abs()).fold(0.0, f64::max);
    for (i, (&a, &b)) in g.iter().zip(&g_sum).enumerate() {
        assert!(
            (a as f64 - b).abs() <= 1e-4 * scale,
            "gradient {i}: batch {a}, sum of trajectories {b}"
        );
    }
}

/// The forward pass taken in pieces of time steps (as the line search takes it) gives the bits of one pass,
/// and a piece repeated after a pass at other weights (a rejected trial's cache) changes nothing.
#[test]
fn a_forward_pass_in_pieces_gives_the_bits_of_one_pass() {
    let p = params();
    let q = PolicyWeights::pseudorandom(78, 1.0).flat.to_vec();
    let lengths: Vec<usize> = (0..70).map(|i| 1 + (i * 17) % 40).collect();
    let pack = policy::Packed::new(&lengths);
    let obs = pseudo(pack.rows() * OBS_DIM, 12, 2.0);
    let mut whole = policy::Cache::default();
    policy::forward(&p, &pack, &obs, &mut whole);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for cuts in [
        vec![0, 1, pack.steps()],
        vec![0, 7, 8, 20, pack.steps()],
        vec![0, pack.steps()],
    ] {
        let mut pieces = policy::Cache::default();
        policy::forward(&q, &pack, &obs, &mut pieces);
        policy::forward_begin(&pack, &obs, &mut pieces);
        for w in cuts.windows(2) {
            policy::forward_steps(&p, &pack, &obs, &mut pieces, w[0]..w[1]);
        }
        assert_eq!(bits(&pieces.mu), bits(&whole.mu), "cuts {cuts:?}");
    }
}
