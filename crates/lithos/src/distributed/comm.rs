//! How the processes of a split run talk: a small message interface (`Comm`) that MPI
//! implements for runs on many machines (the `lithos-cli` crate's `mpi` feature), and
//! `Threads`, the same interface between threads of one process, with which the tests run a
//! split world on any number of ranks without MPI.

use crate::reduce::ExactSums;
use std::sync::{Arc, Barrier, Mutex};

/// The collective operations a split world needs. Every rank calls each one in the same
/// order (they are collective); each returns when every rank has called it.
pub trait Comm: Send + Sync {
    /// This process's rank, 0..size.
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// Every rank's `mine`, in rank order.
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>>;
    /// Sends `out[q]` to rank q; returns what each rank sent to this one, in rank order.
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>>;

    /// Sends each `(rank, bytes)` of `out` and returns what each rank of `from` sent this one,
    /// in `from`'s order: the neighbours' messages only (the ranks must agree on who sends
    /// to whom). By default through `all_to_all`; MPI sends them point to point.
    fn exchange(&self, out: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>> {
        let mut all = vec![vec![]; self.size()];
        for (q, b) in out {
            all[q] = b;
        }
        let mut got = self.all_to_all(all);
        from.iter().map(|&q| std::mem::take(&mut got[q])).collect()
    }

    /// Every rank's `v` added element by element (integers: the same in any order), into
    /// `v`. By default through `all_gather`; MPI's reduction does it in log P steps.
    fn all_sum_i64(&self, v: &mut [i64]) {
        let mine = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        let all = self.all_gather(mine);
        v.fill(0);
        for b in &all {
            for (x, c) in v.iter_mut().zip(b.chunks_exact(8)) {
                *x += i64::from_le_bytes(c.try_into().expect("8 bytes"));
            }
        }
    }

    /// The time this end has spent in the calls above (sending, receiving and waiting for
    /// the others), where it keeps it (`Timed`); zero otherwise.
    fn busy(&self) -> std::time::Duration {
        std::time::Duration::ZERO
    }

    /// The largest of every rank's `x` (NaN if any is).
    fn all_max_f64(&self, x: f64) -> f64 {
        self.all_gather(x.to_le_bytes().to_vec())
            .iter()
            .map(|b| f64::from_le_bytes(b[..8].try_into().expect("8 bytes")))
            .fold(f64::NEG_INFINITY, |a, b| {
                if a.is_nan() || b.is_nan() {
                    f64::NAN
                } else {
                    a.max(b)
                }
            })
    }
}

/// Every rank's `mine`, in rank order (collective): `Comm::all_gather` of its encoding.
pub fn gather<T: serde::Serialize + serde::de::DeserializeOwned>(
    comm: &dyn Comm,
    mine: &T,
) -> Vec<T> {
    let all = comm.all_gather(postcard::to_stdvec(mine).expect("a rank's value encodes"));
    (all.iter())
        .map(|b| postcard::from_bytes(b).expect("a rank's value decodes"))
        .collect()
}

/// The exact sums of every rank merged (`ExactSum::merge`: the same bits whatever the ranks
/// held): their digits added as integers over the ranks (`Comm::all_sum_i64`).
pub fn merge_exact_over<const N: usize>(comm: &dyn Comm, s: &mut ExactSums<N>) {
    let mut d = s.to_digits();
    comm.all_sum_i64(&mut d);
    *s = ExactSums::from_digits(&d);
}

/// The largest of every rank's `x`.
pub fn all_max(comm: &dyn Comm, x: f64) -> f64 {
    comm.all_max_f64(x)
}

/// Whether any rank's `x` is true.
pub fn all_any(comm: &dyn Comm, x: bool) -> bool {
    let mut v = [x as i64];
    comm.all_sum_i64(&mut v);
    v[0] > 0
}

/// A communicator that keeps the time its calls take (`Comm::busy`): a split run's messages,
/// and the waits for the slowest rank they include. Each call is passed on as it is.
pub struct Timed {
    inner: Arc<dyn Comm>,
    nanos: std::sync::atomic::AtomicU64,
}

impl Timed {
    pub fn new(inner: Arc<dyn Comm>) -> Self {
        Timed {
            inner,
            nanos: Default::default(),
        }
    }

    fn timed<R>(&self, f: impl FnOnce(&dyn Comm) -> R) -> R {
        let t0 = std::time::Instant::now();
        let r = f(&*self.inner);
        let ns = t0.elapsed().as_nanos() as u64;
        self.nanos
            .fetch_add(ns, std::sync::atomic::Ordering::Relaxed);
        r
    }
}

impl Comm for Timed {
    fn rank(&self) -> usize {
        self.inner.rank()
    }
    fn size(&self) -> usize {
        self.inner.size()
    }
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        self.timed(|c| c.all_gather(mine))
    }
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        self.timed(|c| c.all_to_all(out))
    }
    fn exchange(&self, out: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>> {
        self.timed(|c| c.exchange(out, from))
    }
    fn all_sum_i64(&self, v: &mut [i64]) {
        self.timed(|c| c.all_sum_i64(v))
    }
    fn all_max_f64(&self, x: f64) -> f64 {
        self.timed(|c| c.all_max_f64(x))
    }
    fn busy(&self) -> std::time::Duration {
        let ns = self.nanos.load(std::sync::atomic::Ordering::Relaxed);
        std::time::Duration::from_nanos(ns) + self.inner.busy()
    }
}

/// Ranks as threads of one process: `Threads::new(n)` gives the n ranks' ends, one for each
/// thread that steps a rank's world.
pub struct Threads {
    rank: usize,
    shared: Arc<Shared>,
}

struct Shared {
    size: usize,
    barrier: Barrier,
    /// `boxes[from][to]`, filled before the barrier, read after it.
    boxes: Mutex<Vec<Vec<Vec<u8>>>>,
}

impl Threads {
    pub fn new(size: usize) -> Vec<Threads> {
        let shared = Arc::new(Shared {
            size,
            barrier: Barrier::new(size),
            boxes: Mutex::new(vec![vec![vec![]; size]; size]),
        });
        (0..size)
            .map(|rank| Threads {
                rank,
                shared: shared.clone(),
            })
            .collect()
    }
}

impl Comm for Threads {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.shared.size
    }
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let out = vec![mine; self.size()];
        self.all_to_all(out)
    }
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let s = &self.shared;
        assert_eq!(out.len(), s.size, "one message a rank");
        s.boxes.lock().expect("mailbox")[self.rank] = out;
        s.barrier.wait();
        let got = {
            let boxes = s.boxes.lock().expect("mailbox");
            (0..s.size)
                .map(|from| boxes[from][self.rank].clone())
                .collect()
        };
        // nobody writes the next round before everyone has read this one
        s.barrier.wait();
        got
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reduce::ExactSums;

    /// The time in messages includes the wait for a late rank: rank 1 comes to the gather
    /// 60 ms late, rank 0 has waited that long in it, rank 1 hardly at all; the results are
    /// those of the plain ends.
    #[test]
    fn timed_ends_keep_their_time_in_messages() {
        let ends: Vec<Timed> = (Threads::new(2).into_iter())
            .map(|c| Timed::new(Arc::new(c)))
            .collect();
        let busy: Vec<f64> = std::thread::scope(|sc| {
            let hs: Vec<_> = (ends.iter())
                .map(|c| {
                    sc.spawn(move || {
                        if c.rank() == 1 {
                            std::thread::sleep(std::time::Duration::from_millis(60));
                        }
                        let got = c.all_gather(vec![c.rank() as u8]);
                        assert_eq!(got, vec![vec![0], vec![1]]);
                        c.busy().as_secs_f64()
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert!(busy[0] >= 0.055, "{busy:?}");
        assert!(busy[1] < 0.5 * busy[0], "{busy:?}");
    }

    #[test]
    fn threads_exchange_and_reduce() {
        let ends = Threads::new(3);
        std::thread::scope(|sc| {
            for c in &ends {
                sc.spawn(move || {
                    let r = c.rank();
                    let got = c.all_to_all((0..3).map(|q| vec![r as u8, q as u8]).collect());
                    assert_eq!(
                        got,
                        (0..3).map(|q| vec![q as u8, r as u8]).collect::<Vec<_>>()
                    );
                    assert_eq!(all_max(c, r as f64), 2.0);
                    assert!(all_any(c, r == 1) && !all_any(c, false));
                    // 0.1 + 1e20 + ... in three ranks' shares: the exact total
                    let mut s = ExactSums::<1>::default();
                    s.add([[0.1, 1e20, -1e20][r]]);
                    merge_exact_over(c, &mut s);
                    assert_eq!(s.values()[0], 0.1);
                });
            }
        });
    }
}
