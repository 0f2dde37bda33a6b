//! Training and evaluation over several processes (MPI ranks), with the bits of one process.
//!
//! The trainer never sums over processes; it sums over *shards*: an iteration's trajectories cut into a fixed
//! number of contiguous runs ([`Shards`], set when a run is created, `RunConfig::shards`). Every quantity that is
//! a sum over the batch (the policy gradient, each Fisher-vector product inside CG, the line search's surrogate
//! and KL, the value step's gradient, products and losses, the advantages' statistics) is computed shard by
//! shard, and the shards' partial results are added element by element in shard order ([`Ranks::sum_shards`]).
//! Which process computed a shard never enters the arithmetic, so a run gives the same bits on 1 process or on
//! N ≤ shards, on any number of threads. (This is OpenAI baselines' trpo_mpi, whose allreduce sums in an order
//! MPI leaves open, made order-exact.)
//!
//! [`OneProcess`] is the default; the `mpi` cargo feature adds `cluster::mpi::World` (Open MPI through rsmpi).

use std::ops::Range;

/// The processes of a run, and the two collective operations the trainer needs.
pub trait Ranks {
    /// This process's index, 0..size. Rank 0 reads and writes the run's files.
    fn rank(&self) -> usize;
    fn size(&self) -> usize;

    /// The element-wise sum, in shard order, of every shard's partial vector (each `len` long). `mine` holds
    /// the partials of this rank's shards ([`Shards::owned`]), in order. Every rank gets the whole sum.
    fn sum_shards(&self, mine: Vec<Vec<f64>>, shards: usize, len: usize) -> Vec<f64>;

    /// Every rank's bytes, in rank order.
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>>;

    /// Rank 0's bytes, on every rank (`bytes` is read on rank 0 and replaced on the others).
    fn broadcast(&self, bytes: &mut Vec<u8>);
}

/// A run in one process: every shard is local, nothing is sent.
#[derive(Clone, Copy, Debug, Default)]
pub struct OneProcess;

impl Ranks for OneProcess {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_shards(&self, mine: Vec<Vec<f64>>, shards: usize, len: usize) -> Vec<f64> {
        assert_eq!(mine.len(), shards, "one process holds every shard");
        let mut slices: Vec<&[f64]> = mine.iter().map(|p| &p[..len]).collect();
        ordered_sum(&mut slices, len)
    }
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        vec![mine.to_vec()]
    }
    fn broadcast(&self, _bytes: &mut Vec<u8>) {}
}

/// One process that counts the collective operations a run asks for (what a cluster would send): for
/// `rpl-train bench` and the scaling model of docs/cluster.md.
#[derive(Debug, Default)]
pub struct Counted {
    /// Shard sums asked for, and their lengths added up.
    pub sums: std::cell::Cell<usize>,
    pub summed_values: std::cell::Cell<usize>,
    /// All-gathers asked for, and the bytes this process contributed.
    pub gathers: std::cell::Cell<usize>,
    pub gathered_bytes: std::cell::Cell<usize>,
}

impl Ranks for Counted {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_shards(&self, mine: Vec<Vec<f64>>, shards: usize, len: usize) -> Vec<f64> {
        self.sums.set(self.sums.get() + 1);
        self.summed_values.set(self.summed_values.get() + len);
        OneProcess.sum_shards(mine, shards, len)
    }
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        self.gathers.set(self.gathers.get() + 1);
        self.gathered_bytes.set(self.gathered_bytes.get() + mine.len());
        vec![mine.to_vec()]
    }
    fn broadcast(&self, _bytes: &mut Vec<u8>) {}
}

/// Σ over `parts` (in their order) of each element: starting from the first part, so one part comes back
/// unchanged (a run of one shard keeps the bits of the unsharded trainer, −0.0 included).
pub fn ordered_sum(parts: &mut [&[f64]], len: usize) -> Vec<f64> {
    let mut out = match parts.first() {
        Some(first) => first[..len].to_vec(),
        None => return vec![0.0; len],
    };
    for p in &parts[1..] {
        for (o, &v) in out.iter_mut().zip(&p[..len]) {
            *o += v;
        }
    }
    out
}

/// [`Ranks::sum_shards`] of f32 vectors (gradients, Fisher-vector products): summed in f64, rounded once.
pub fn sum_shards_f32(ranks: &dyn Ranks, mine: Vec<Vec<f32>>, shards: usize, len: usize) -> Vec<f32> {
    let wide = mine
        .into_iter()
        .map(|p| p.into_iter().map(f64::from).collect())
        .collect();
    ranks
        .sum_shards(wide, shards, len)
        .into_iter()
        .map(|v| v as f32)
        .collect()
}

/// An iteration's trajectories cut into shards: contiguous runs in batch order, balanced by steps. The cut
/// depends on the trajectories' lengths and the shard count only.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shards {
    /// Trajectory indices of each shard.
    pub trajectories: Vec<Range<usize>>,
}

impl Shards {
    pub fn split(lengths: &[usize], count: usize) -> Shards {
        let count = count.max(1);
        let total: usize = lengths.iter().sum();
        let (mut at, mut steps) = (0, 0);
        let trajectories = (0..count)
            .map(|s| {
                let begin = at;
                // The shard ends where the running total first reaches its share of the steps.
                let target = total * (s + 1) / count;
                while at < lengths.len() && (steps < target || s + 1 == count) {
                    steps += lengths[at];
                    at += 1;
                }
                begin..at
            })
            .collect();
        Shards { trajectories }
    }

    pub fn count(&self) -> usize {
        self.trajectories.len()
    }

    /// The shards rank `rank` of `size` computes: a contiguous run, the same sizes ± 1.
    pub fn owned(&self, rank: usize, size: usize) -> Range<usize> {
        owned(self.count(), rank, size)
    }
}

/// The items `rank` of `size` takes of `count` (contiguous, rank order).
pub fn owned(count: usize, rank: usize, size: usize) -> Range<usize> {
    count * rank / size..count * (rank + 1) / size
}

/// A run's processes must be no more than its shards (a rank with no shard would idle).
pub fn check_size(ranks: &dyn Ranks, shards: usize) -> Result<(), String> {
    if ranks.size() > shards {
        return Err(format!(
            "{} processes for a run of {shards} shards: each process needs at least one shard (start the run \
             with --shards {} or more, or use fewer processes)",
            ranks.size(),
            ranks.size()
        ));
    }
    Ok(())
}

#[cfg(feature = "mpi")]
pub mod mpi;

/// This job's processes: MPI's world when built with the `mpi` feature (a world of one outside `mpirun`),
/// else one process. A build without MPI started by `mpirun` on several processes is refused: its copies
/// would each train the whole run and write the same files.
pub fn world() -> Result<Box<dyn Ranks>, String> {
    #[cfg(feature = "mpi")]
    {
        let world = mpi::World::init()?;
        check_same_build(&world)?;
        Ok(Box::new(world))
    }
    #[cfg(not(feature = "mpi"))]
    {
        // Open MPI's and MPICH's launchers tell each process the job's size.
        let launched = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
            .iter()
            .filter_map(|v| std::env::var(v).ok())
            .filter_map(|v| v.parse::<usize>().ok())
            .max()
            .unwrap_or(1);
        if launched > 1 {
            return Err(format!(
                "started as one of {launched} MPI processes, but this rpl-train was built without MPI: build it \
                 with `cargo build --release -p rpl-train --features mpi`"
            ));
        }
        Ok(Box::new(OneProcess))
    }
}

/// Every rank must run the same executable (nodes with different builds would compute different batches).
/// Compares the CRC-32 of each rank's executable file with rank 0's.
pub fn check_same_build(ranks: &dyn Ranks) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let bytes = std::fs::read(&exe).map_err(|e| format!("cannot read {}: {e}", exe.display()))?;
    let mine = rpl_core::rplw::crc32(&bytes).to_le_bytes();
    let all = ranks.all_gather(&mine);
    match all.iter().position(|b| b[..] != all[0][..]) {
        None => Ok(()),
        Some(r) => Err(format!(
            "rank {r} runs another build of rpl-train than rank 0 (executable CRC-32 {} against {}): install the \
             same build on every node",
            hex(&all[r]),
            hex(&all[0])
        )),
    }
}

fn hex(b: &[u8]) -> String {
    b.iter().rev().map(|x| format!("{x:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_contiguous_balanced_and_cover_the_batch() {
        let lengths: Vec<usize> = (0..677).map(|i| 20 + (i * 37) % 180).collect();
        for count in [1, 2, 3, 8, 16] {
            let s = Shards::split(&lengths, count);
            assert_eq!(s.count(), count);
            assert_eq!(s.trajectories[0].start, 0);
            assert_eq!(s.trajectories.last().unwrap().end, lengths.len());
            for w in s.trajectories.windows(2) {
                assert_eq!(w[0].end, w[1].start);
            }
            let total: usize = lengths.iter().sum();
            for r in &s.trajectories {
                let steps: usize = lengths[r.clone()].iter().sum();
                assert!(
                    steps.abs_diff(total / count) <= 200,
                    "{count} shards: {steps} of {total}"
                );
            }
        }
        // Fewer trajectories than shards: the last shards are empty, nothing is lost.
        let s = Shards::split(&[5, 5], 4);
        assert_eq!(s.trajectories.iter().map(|r| r.len()).sum::<usize>(), 2);
    }

    #[test]
    fn ranks_own_every_shard_once() {
        for size in 1..=5 {
            let mut next = 0;
            for rank in 0..size {
                let r = owned(8, rank, size);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, 8);
        }
    }

    #[test]
    fn one_shard_sums_to_itself_bit_for_bit() {
        let part = vec![-0.0, 1.5, f64::MIN_POSITIVE];
        let sum = OneProcess.sum_shards(vec![part.clone()], 1, 3);
        assert_eq!(
            sum.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            part.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        let sum = OneProcess.sum_shards(vec![vec![1.0, 2.0], vec![0.5, -2.0]], 2, 2);
        assert_eq!(sum, vec![1.5, 0.0]);
    }
}
