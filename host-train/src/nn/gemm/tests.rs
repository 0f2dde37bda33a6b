//! The matrix products against a plain reference, on every shape class and on the vector paths this machine has.

use super::*;

fn fill(n: usize, seed: usize) -> Vec<f32> {
    (0..n)
        .map(|i| (((i + seed) * 37) % 19) as f32 / 9.0 - 1.0 + 1e-3 * (i % 7) as f32)
        .collect()
}

/// The module's definition, element by element: fma chains over k in order (in blocks of K_BLOCK from
/// REDUCE_K on, their sums added in order), then α·acc + β·c.
fn definition(alpha: f32, a: Mat<'_>, b: Mat<'_>, beta: f32, c: &mut [f32]) {
    for i in 0..a.rows {
        for j in 0..b.cols {
            let chain = |ls: std::ops::Range<usize>| ls.fold(0.0f32, |acc, l| a.at(i, l).mul_add(b.at(l, j), acc));
            let k = a.cols;
            let acc = if k < REDUCE_K {
                chain(0..k)
            } else {
                (0..k).step_by(K_BLOCK).fold(0.0f32, |s, l0| {
                    let block = chain(l0..k.min(l0 + K_BLOCK));
                    if l0 == 0 {
                        block
                    } else {
                        s + block
                    }
                })
            };
            let o = &mut c[i * b.cols + j];
            *o = if beta != 0.0 {
                alpha * acc + beta * *o
            } else {
                alpha * acc
            };
        }
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Every instruction set this CPU has, both loops (k across REDUCE_K), transposed operands, remainder
/// tiles in both directions, α and β: the bits of the definition, on 1 and 3 threads.
#[test]
fn every_instruction_set_gives_the_bits_of_the_definition() {
    let shapes = [
        (1, 1, 1),
        (5, 7, 3),
        (13, 64, 2),
        (300, 21, 256),
        (21, 300, 33),
        (250, 64, 64),
        (64, REDUCE_K + 700, 40),
        (27, 2 * K_BLOCK + 3, 17),
        (REDUCE_ROWS + 5, REDUCE_K, 2),
        // No inner dimension (a weight gradient over an empty shard), C taller than a block of rows.
        (300, 0, 33),
    ];
    let pools: Vec<_> = [1, 3]
        .into_iter()
        .map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap())
        .collect();
    for &(m, k, n) in &shapes {
        let (a_data, b_data, c0) = (fill(m * k, 1), fill(k * n, 2), fill(m * n, 3));
        for (ta, tb) in [(false, false), (true, false), (false, true)] {
            let a = if ta {
                Mat::new(&a_data, k, m).t()
            } else {
                Mat::new(&a_data, m, k)
            };
            let b = if tb {
                Mat::new(&b_data, n, k).t()
            } else {
                Mat::new(&b_data, k, n)
            };
            for (alpha, beta) in [(1.0, 0.0), (1.0, 1.0), (0.5, 0.25)] {
                let mut want = c0.clone();
                definition(alpha, a, b, beta, &mut want);
                for isa in Isa::available() {
                    for pool in &pools {
                        let mut c = c0.clone();
                        pool.install(|| gemm_with(isa, alpha, a, b, beta, &mut c, n));
                        assert_eq!(
                            bits(&c),
                            bits(&want),
                            "{isa:?} {m}x{k}x{n} ta {ta} tb {tb} α {alpha} β {beta}"
                        );
                    }
                }
            }
        }
    }
}

/// The definition is a product: within f32 rounding of an f64 sum, also over 5,000 terms.
#[test]
fn products_match_a_sum_in_f64() {
    for &(m, k, n) in &[(300, 21, 256), (64, 5000, 70)] {
        let (a, b) = (fill(m * k, 4), fill(k * n, 5));
        let mut c = vec![0.0f32; m * n];
        gemm(1.0, Mat::new(&a, m, k), Mat::new(&b, k, n), 0.0, &mut c, n);
        for i in 0..m {
            for j in 0..n {
                let want: f64 = (0..k).map(|l| a[i * k + l] as f64 * b[l * n + j] as f64).sum();
                let scale: f64 = (0..k).map(|l| (a[i * k + l] as f64 * b[l * n + j] as f64).abs()).sum();
                let got = c[i * n + j] as f64;
                assert!(
                    (got - want).abs() <= 1e-6 * k as f64 * scale.max(1.0),
                    "{m}x{k}x{n} ({i},{j}): {got} vs {want}"
                );
            }
        }
    }
}

/// A batch's product (blocks of BATCH_BLOCK rows) gives the bits of the same rows computed 100 at a time
/// (blocks of BLOCK), and a packed B reused gives the bits of a fresh one: the blocking is free to choose
/// for speed.
#[test]
fn the_block_size_does_not_change_the_bits() {
    let (m, k, n) = (16 * BATCH_BLOCK + 37, 300, 64);
    let (a, b, c0) = (fill(m * k, 6), fill(k * n, 7), fill(m * n, 8));
    let mut whole = c0.clone();
    gemm(1.0, Mat::new(&a, m, k), Mat::new(&b, k, n), 1.0, &mut whole, n);
    let mut pieces = c0;
    let packed = PackedB::new(Mat::new(&b, k, n));
    for r0 in (0..m).step_by(100) {
        let rows = 100.min(m - r0);
        gemm_packed(
            1.0,
            Mat::new(&a[r0 * k..], rows, k),
            &packed,
            1.0,
            &mut pieces[r0 * n..(r0 + rows) * n],
        );
    }
    assert_eq!(bits(&whole), bits(&pieces));
}

/// Products that share B give the bits of one product at a time: A's of different heights (remainder
/// tiles, tasks that span two A's, A's taller than B is wide), transposed as the weight gradients are, on
/// 1 and 3 threads.
#[test]
fn products_sharing_b_give_the_bits_of_one_at_a_time() {
    let pools: Vec<_> = [1, 3]
        .into_iter()
        .map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap())
        .collect();
    for &(heights, k, n) in &[
        (&[64usize, 64][..], REDUCE_K + 700, 256),
        (&[27, 5, 50][..], 2 * K_BLOCK + 3, 70),
        (&[3][..], REDUCE_K, 17),
        (&[40, 300][..], REDUCE_K, 64),
        (&[8, 8][..], 100, 33),
    ] {
        let b_data = fill(k * n, 9);
        let b = Mat::new(&b_data, k, n);
        let a_data: Vec<Vec<f32>> = heights.iter().enumerate().map(|(i, &m)| fill(m * k, 10 + i)).collect();
        let a: Vec<Mat<'_>> = a_data
            .iter()
            .zip(heights)
            .map(|(d, &m)| Mat::new(d, k, m).t())
            .collect();
        let mut want: Vec<Vec<f32>> = heights.iter().map(|&m| vec![0.0f32; m * n]).collect();
        for (a, c) in a.iter().zip(&mut want) {
            gemm(1.0, *a, b, 0.0, c, n);
        }
        for pool in &pools {
            let got = pool.install(|| reduce_sums_shared(Isa::best(), &a, b));
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(bits(g), bits(w), "heights {heights:?} k {k} n {n}");
            }
        }
    }
}

/// A product's chains taken block by block of [`reduction_blocks`] ([`block_chains`], several products
/// at once) and added in block order are its bits, above and below `REDUCE_K`; in reverse order they are
/// not (so the test can tell).
#[test]
fn chains_block_by_block_added_in_order_are_the_product() {
    for k in [REDUCE_K + 3 * K_BLOCK + 17, REDUCE_K - 1, 600] {
        let (m1, m2, n) = (30, 7, 40);
        let (a1, a2, b) = (fill(k * m1, 1), fill(k * m2, 2), fill(k * n, 3));
        let mut want1 = vec![0.0f32; m1 * n];
        gemm(1.0, Mat::new(&a1, k, m1).t(), Mat::new(&b, k, n), 0.0, &mut want1, n);
        let mut want2 = vec![0.0f32; m2 * n];
        gemm(1.0, Mat::new(&a2, k, m2).t(), Mat::new(&b, k, n), 0.0, &mut want2, n);
        let blocks: Vec<Vec<Vec<f32>>> = reduction_blocks(k)
            .map(|ks| {
                fn rows<'d>(d: &'d [f32], w: usize, ks: &Range<usize>) -> Mat<'d> {
                    Mat::new(&d[ks.start * w..ks.end * w], ks.len(), w)
                }
                let (mut c1, mut c2) = (vec![0.0f32; m1 * n], vec![0.0f32; m2 * n]);
                block_chains(
                    &[
                        (&[rows(&a1, m1, &ks).t()], rows(&b, n, &ks)),
                        (&[rows(&a2, m2, &ks).t()], rows(&b, n, &ks)),
                    ],
                    &mut [&mut [&mut c1], &mut [&mut c2]],
                );
                vec![c1, c2]
            })
            .collect();
        let add = |order: &mut dyn Iterator<Item = &Vec<Vec<f32>>>, which: usize| {
            let mut total: Option<Vec<f32>> = None;
            for blk in order {
                total = Some(match total {
                    None => blk[which].clone(),
                    Some(t) => t.iter().zip(&blk[which]).map(|(s, x)| s + x).collect(),
                });
            }
            total.unwrap_or_default()
        };
        assert_eq!(bits(&add(&mut blocks.iter(), 0)), bits(&want1), "k {k}");
        assert_eq!(bits(&add(&mut blocks.iter(), 1)), bits(&want2), "k {k}");
        if blocks.len() > 2 {
            assert_ne!(bits(&add(&mut blocks.iter().rev(), 0)), bits(&want1), "k {k}");
        }
    }
}
