//! The `mpi` feature: lithos's collective operations (`lithos::distributed::comm::Comm`)
//! over MPI (rsmpi, on the system's MPI library), for `mpirun -np N lithos ...`.

use lithos::distributed::comm::Comm;
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;

/// MPI_COMM_WORLD as a `Comm`.
pub struct MpiComm {
    world: SimpleCommunicator,
}

// SAFETY: the communicator is a handle that MPI lets any thread use when it was started at
// `Threading::Serialized` or above (checked in `start`); lithos calls the collectives from
// one thread at a time (the thread that steps the world), in the same order on every rank.
unsafe impl Send for MpiComm {}
unsafe impl Sync for MpiComm {}

/// Starts MPI (once, for the program's life): the universe, to keep until the end (dropping
/// it finalizes MPI), and the world's communicator; none if MPI cannot start or gives less
/// than serialized threading.
pub fn start() -> Option<(mpi::environment::Universe, MpiComm)> {
    let (universe, level) = mpi::initialize_with_threading(mpi::Threading::Serialized)?;
    if level < mpi::Threading::Serialized {
        return None;
    }
    let world = universe.world();
    Some((universe, MpiComm { world }))
}

/// Offsets of consecutive blocks of the given sizes.
fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |at, &c| {
            let d = *at;
            *at += c;
            Some(d)
        })
        .collect()
}

/// `flat` cut into blocks of `counts`.
fn split(flat: &[u8], counts: &[Count]) -> Vec<Vec<u8>> {
    let mut at = 0usize;
    counts
        .iter()
        .map(|&c| {
            let b = flat[at..at + c as usize].to_vec();
            at += c as usize;
            b
        })
        .collect()
}

fn count(n: usize) -> Count {
    Count::try_from(n).expect("a message under 2 GiB")
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }
    fn size(&self) -> usize {
        self.world.size() as usize
    }
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let mut counts = vec![0 as Count; self.size()];
        self.world
            .all_gather_into(&count(mine.len()), &mut counts[..]);
        let displs = displacements(&counts);
        let mut flat = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
        {
            let mut into = PartitionMut::new(&mut flat[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(&mine[..], &mut into);
        }
        split(&flat, &counts)
    }
    fn all_sum_i64(&self, v: &mut [i64]) {
        let mine = v.to_vec();
        self.world
            .all_reduce_into(&mine[..], v, SystemOperation::sum());
    }
    fn all_max_f64(&self, x: f64) -> f64 {
        let mut m = x;
        self.world
            .all_reduce_into(&x, &mut m, SystemOperation::max());
        m
    }
    fn exchange(&self, out: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>> {
        // the sends started, then the receives in `from`'s order (one message a source, so
        // the order of arrival does not matter), then the sends completed
        mpi::request::scope(|scope| {
            let sends: Vec<_> = out
                .iter()
                .map(|(q, b)| {
                    self.world
                        .process_at_rank(*q as i32)
                        .immediate_send(scope, &b[..])
                })
                .collect();
            let got = from
                .iter()
                .map(|&q| self.world.process_at_rank(q as i32).receive_vec::<u8>().0)
                .collect();
            for s in sends {
                s.wait();
            }
            got
        })
    }
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(out.len(), self.size(), "one message a rank");
        let send_counts: Vec<Count> = out.iter().map(|b| count(b.len())).collect();
        let mut recv_counts = vec![0 as Count; self.size()];
        self.world
            .all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let (sd, rd) = (displacements(&send_counts), displacements(&recv_counts));
        let flat_out = out.concat();
        let mut flat = vec![0u8; recv_counts.iter().map(|&c| c as usize).sum()];
        {
            let from = Partition::new(&flat_out[..], &send_counts[..], &sd[..]);
            let mut into = PartitionMut::new(&mut flat[..], &recv_counts[..], &rd[..]);
            self.world.all_to_all_varcount_into(&from, &mut into);
        }
        split(&flat, &recv_counts)
    }
}
