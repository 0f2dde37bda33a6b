#!/usr/bin/env python3
"""The scaling model of docs/cluster.md: seconds per PO-TRPO iteration on N MPI ranks, from
what was measured on one machine and two assumed networks.

Measured (Intel Xeon, 2 vCPUs, AVX-512, 2026-12-16):
  T1[S]  one iteration on ONE core with S shards (rpl-train train --data ../shared/datasets --threads 1
         --shards S, the mean of 3 iterations, target/mpi build): the whole batch's work cut into S shards;
  sums   what one iteration asks the network for (rpl-train bench, line (e), 8 shards): 38 shard sums, 24 of
         them vectors (the policy's and the value network's gradient and 11 Fisher-vector products each)
         holding 977,987 values in all, 14 of at most 2 values; the batch's trajectories are 11.5 MB, sent in
         waves of max(32, N) episodes (about 677 episodes per batch).
Model: with S = N shards (the fewest that give every rank one), rank r computes shard r, so
  T(N) = T1[N] / N + latency + bytes / bandwidth,
  latency = 24 (alpha (N - 1) + alpha log2 N)      vector sums: an all-to-all (pairwise, N - 1 rounds), an all-gather
          + 14 alpha log2 N                         short sums: one all-gather
          + 2 waves alpha log2 N                    trajectories: the lengths, then the bytes, per wave
  bytes   = 2 * 8 * 977,987 + 11.5e6                each rank sends and receives about one vector per sum, and
                                                    receives the whole batch's trajectories.
Not modelled: work every rank repeats (decoding the batch, CG's vector updates: a few ms), load imbalance
within a wave or a shard, and the Fisher's share (every 10th trajectory: about 68 of them, so beyond ~68 ranks
some ranks hold none and the Fisher-vector products stop dividing).
The networks are assumptions (typical MPI figures), not measurements: 10 GbE with TCP (alpha = 25 us, 1.1 GB/s)
and 100 Gb/s InfiniBand (alpha = 1.5 us, 11 GB/s).
"""
import math

T1 = {1: 3.11, 8: 3.33, 32: 4.20, 128: 6.35, 256: 7.97}
VECTOR_SUMS, SHORT_SUMS, SUMMED_VALUES, TRAJECTORY_BYTES, EPISODES = 24, 14, 977_987, 11.5e6, 677
NETWORKS = {"10 GbE (assumed: 25 us, 1.1 GB/s)": (25e-6, 1.1e9), "InfiniBand (assumed: 1.5 us, 11 GB/s)": (1.5e-6, 11e9)}


def seconds(n, alpha, bandwidth):
    if n == 1:
        return T1[1]
    log = math.log2(n)
    waves = math.ceil(EPISODES / max(32, n))
    latency = VECTOR_SUMS * alpha * (n - 1 + log) + SHORT_SUMS * alpha * log + 2 * waves * alpha * log
    data = 2 * 8 * SUMMED_VALUES + TRAJECTORY_BYTES
    return T1[n] / n + latency + data / bandwidth


print("| ranks N (= shards) | compute T1[N]/N | " + " | ".join(f"{k}: s/it (speed-up)" for k in NETWORKS) + " |")
print("|---|---|" + "---|" * len(NETWORKS))
for n in sorted(T1):
    cells = [f"{seconds(n, a, b):.3f} ({T1[1] / seconds(n, a, b):.1f}x)" for a, b in NETWORKS.values()]
    print(f"| {n} | {T1[n] / n:.3f} s | " + " | ".join(cells) + " |")
