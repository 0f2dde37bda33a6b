//! The trainer's matrix products at the shapes one pass over a 50,000-step batch runs (27-256-64-LSTM64-2),
//! in FLOP per second (criterion's "elem/s"), on rayon's threads (`RAYON_NUM_THREADS` sets how many): which
//! shape leaves the vector unit idle. `RPL_ISA=avx2|portable` narrows the unit.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rpl_train::nn::gemm::{gemm, gemm_packed, Mat, PackedB};
use rpl_train::nn::{dense_backward, dense_forward, dense_tanh_forward};

fn fill(n: usize, seed: usize) -> Vec<f32> {
    (0..n).map(|i| (((i + seed) * 37) % 19) as f32 / 9.0 - 1.0).collect()
}

const ROWS: usize = 50_000;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("gemm");
    group.sample_size(20);
    // Layers over the whole batch: y = x W + b (and, for the first, with its tanh).
    for (n_in, n_out) in [(27, 256), (256, 64), (64, 256), (64, 2)] {
        let (x, w, b) = (fill(ROWS * n_in, 1), fill(n_in * n_out, 2), fill(n_out, 3));
        let mut y = vec![0.0f32; ROWS * n_out];
        group.throughput(Throughput::Elements((2 * ROWS * n_in * n_out) as u64));
        group.bench_function(BenchmarkId::new("layer_forward", format!("{n_in}x{n_out}")), |bch| {
            bch.iter(|| dense_forward(&x, ROWS, &w, &b, &mut y))
        });
        if (n_in, n_out) == (27, 256) {
            group.bench_function(
                BenchmarkId::new("layer_tanh_forward", format!("{n_in}x{n_out}")),
                |bch| bch.iter(|| dense_tanh_forward(&x, ROWS, &w, &b, &mut y)),
            );
        }
        // Backward: dW = xᵀ dy (a sum over the batch's rows) and dx = dy Wᵀ.
        let dy = fill(ROWS * n_out, 4);
        let (mut dw, mut db, mut dx) = (
            vec![0.0f32; n_in * n_out],
            vec![0.0f32; n_out],
            vec![0.0f32; ROWS * n_in],
        );
        group.throughput(Throughput::Elements((4 * ROWS * n_in * n_out) as u64));
        group.bench_function(BenchmarkId::new("layer_backward", format!("{n_in}x{n_out}")), |bch| {
            bch.iter(|| dense_backward(&x, ROWS, &w, &dy, &mut dw, &mut db, Some(&mut dx)))
        });
        group.throughput(Throughput::Elements((2 * ROWS * n_in * n_out) as u64));
        group.bench_function(BenchmarkId::new("weight_gradient", format!("{n_in}x{n_out}")), |bch| {
            bch.iter(|| {
                gemm(
                    1.0,
                    Mat::new(&x, ROWS, n_in).t(),
                    Mat::new(&dy, ROWS, n_out),
                    0.0,
                    &mut dw,
                    n_out,
                )
            })
        });
    }
    // One recurrent step: 250 rows' h_{t-1} Wh added into their gates (64 → 256), in two halves on the threads
    // as the forward pass runs them; and its backward dh_{t-1} = dz Whᵀ (256 → 64).
    let (m, k, n) = (250, 64, 256);
    let (h, wh) = (fill(m * k, 5), fill(k * n, 6));
    let packed = PackedB::new(Mat::new(&wh, k, n));
    let mut z = fill(m * n, 7);
    group.throughput(Throughput::Elements((2 * m * k * n) as u64));
    group.bench_function("recurrent_step_forward/250x64x256", |bch| {
        bch.iter(|| {
            let (top, bottom) = z.split_at_mut(125 * n);
            rayon::join(
                || gemm_packed(1.0, Mat::new(&h, 125, k), &packed, 1.0, top),
                || gemm_packed(1.0, Mat::new(&h[125 * k..], 125, k), &packed, 1.0, bottom),
            );
        })
    });
    let mut dh = vec![0.0f32; m * k];
    group.bench_function("recurrent_step_backward/250x256x64", |bch| {
        bch.iter(|| gemm(1.0, Mat::new(&z, m, n), Mat::new(&wh, k, n).t(), 0.0, &mut dh, k))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
