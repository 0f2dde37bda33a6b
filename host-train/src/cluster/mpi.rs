//! [`Ranks`] over MPI (rsmpi, Open MPI): `mpirun -np N rpl-train train ...` with the `mpi` feature.
//!
//! A short shard sum (shards × length at most `SMALL` values) is one all-gather of every shard's partial,
//! added up by every rank. A longer one is a reduce-scatter in shard order followed by an all-gather: the vector is cut into one
//! slice per rank; every rank sends each slice of its shards' partials to the slice's owner (all-to-all), the
//! owner adds its slice over all shards in shard order, and the summed slices are gathered by everyone. Each
//! rank sends and receives about (shards / N + 1) · len values per sum, and the order of every addition is the
//! one [`super::OneProcess`] uses.
//!
//! A rank that dies ends the job: Open MPI's default error handler aborts every rank, and `mpirun` reports
//! which one failed. Only rank 0 writes files, each atomically, so the last checkpoint stays whole.

use super::{ordered_sum, owned, Ranks};
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::{Count, Threading};

/// Sums of at most this many values in all (shards × length) are all-gathered whole.
const SMALL: usize = 4096;

/// The job's processes (MPI_COMM_WORLD). MPI is finalised when it is dropped.
pub struct World {
    world: SimpleCommunicator,
    _universe: Universe,
}

impl World {
    /// Initialises MPI. Outside `mpirun` it is a world of one.
    pub fn init() -> Result<World, String> {
        // Collectives are called from one thread at a time (the training loop's), not always the main one.
        let (universe, provided) = mpi::initialize_with_threading(Threading::Serialized)
            .ok_or("MPI was already initialised in this process")?;
        if provided < Threading::Serialized {
            return Err(format!(
                "the MPI library gives thread support {provided:?}; rpl-train needs Serialized (its worker \
                 threads compute while one of them calls MPI)"
            ));
        }
        Ok(World {
            world: universe.world(),
            _universe: universe,
        })
    }
}

fn counts_and_displacements(counts: impl Iterator<Item = usize>) -> Result<(Vec<Count>, Vec<Count>), String> {
    let counts: Vec<Count> = counts
        .map(|c| Count::try_from(c).map_err(|_| format!("an MPI message of {c} values is too long")))
        .collect::<Result<_, _>>()?;
    let displs = counts
        .iter()
        .scan(0 as Count, |at, &c| {
            let here = *at;
            *at += c;
            Some(here)
        })
        .collect();
    Ok((counts, displs))
}

/// A message longer than MPI's count type is a bug of the caller's sizes (hundreds of millions of values).
fn expect_counts(r: Result<(Vec<Count>, Vec<Count>), String>) -> (Vec<Count>, Vec<Count>) {
    r.unwrap_or_else(|e| panic!("{e}"))
}

impl Ranks for World {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn sum_shards(&self, mine: Vec<Vec<f64>>, shards: usize, len: usize) -> Vec<f64> {
        let (rank, size) = (self.rank(), self.size());
        assert_eq!(
            mine.len(),
            owned(shards, rank, size).len(),
            "a rank sums its own shards"
        );
        if shards * len <= SMALL {
            // Short sums (the line search's surrogate and KL, losses, statistics): every rank gathers every
            // shard's partial and adds them itself, one all-gather instead of an all-to-all's N − 1 rounds.
            let flat: Vec<f64> = mine.iter().flat_map(|p| p[..len].iter().copied()).collect();
            let (counts, displs) = expect_counts(counts_and_displacements(
                (0..size).map(|i| owned(shards, i, size).len() * len),
            ));
            let mut all = vec![0.0f64; shards * len];
            self.world.all_gather_varcount_into(
                &flat[..],
                &mut PartitionMut::new(&mut all[..], &counts[..], &displs[..]),
            );
            let mut parts: Vec<&[f64]> = all.chunks_exact(len.max(1)).collect();
            return ordered_sum(&mut parts, len);
        }
        // Slice j of every one of my shards goes to rank j.
        let slice = |j: usize| owned(len, j, size);
        let mut send = Vec::with_capacity(mine.len() * len);
        for j in 0..size {
            for p in &mine {
                send.extend_from_slice(&p[slice(j)]);
            }
        }
        let (send_counts, send_displs) =
            expect_counts(counts_and_displacements((0..size).map(|j| mine.len() * slice(j).len())));
        // From rank i: its shards' parts of my slice, so the receive buffer is in shard order.
        let my = slice(rank).len();
        let (recv_counts, recv_displs) = expect_counts(counts_and_displacements(
            (0..size).map(|i| owned(shards, i, size).len() * my),
        ));
        let mut recv = vec![0.0f64; shards * my];
        self.world.all_to_all_varcount_into(
            &Partition::new(&send[..], &send_counts[..], &send_displs[..]),
            &mut PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]),
        );
        let mut parts: Vec<&[f64]> = (0..shards).map(|s| &recv[s * my..(s + 1) * my]).collect();
        let summed = ordered_sum(&mut parts, my);
        let (counts, displs) = expect_counts(counts_and_displacements((0..size).map(|j| slice(j).len())));
        let mut out = vec![0.0f64; len];
        self.world.all_gather_varcount_into(
            &summed[..],
            &mut PartitionMut::new(&mut out[..], &counts[..], &displs[..]),
        );
        out
    }

    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let size = self.size();
        let n = mine.len() as u64;
        let mut lengths = vec![0u64; size];
        self.world.all_gather_into(&n, &mut lengths[..]);
        let (counts, displs) = expect_counts(counts_and_displacements(lengths.iter().map(|&l| l as usize)));
        let mut all = vec![0u8; lengths.iter().sum::<u64>() as usize];
        self.world
            .all_gather_varcount_into(mine, &mut PartitionMut::new(&mut all[..], &counts[..], &displs[..]));
        let mut at = 0;
        lengths
            .iter()
            .map(|&l| {
                let piece = all[at..at + l as usize].to_vec();
                at += l as usize;
                piece
            })
            .collect()
    }

    fn broadcast(&self, bytes: &mut Vec<u8>) {
        let root = self.world.process_at_rank(0);
        let mut n = bytes.len() as u64;
        root.broadcast_into(&mut n);
        bytes.resize(n as usize, 0);
        root.broadcast_into(&mut bytes[..]);
    }
}
