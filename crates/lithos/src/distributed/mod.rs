//! One run split among processes (spatial domain decomposition), with the bits of one
//! process.
//!
//! **What a rank holds.** The unit of ownership is the chunk of particles: `CHUNK`
//! consecutive particles of the run's order (`Particles::slot`, set by `World::initialize`
//! in the order of the cells, so a run of consecutive chunks is a compact slab of the
//! specimen, sliced along its slowest cell axis). Rank r owns the chunks
//! `r n / P .. (r + 1) n / P` of the n chunks for its life: particles may wander, their
//! chunk stays where it is. Besides its own particles a rank holds *ghosts*: copies of the
//! other ranks' particles within reach of its own (in a cell next to one of its particles'
//! cells, cells `2 r_max + skin` wide from the origin), refreshed every step (positions,
//! velocities, spins, orientations: `exchange`) and found again at every neighbour rebuild
//! (`refresh_ghosts`). Its arrays hold owned particles and ghosts together in slot order,
//! so that its pair list, in `(i, j)` order of local indices, lists the pairs it holds in
//! the run's order.
//!
//! **Why the same bits.** A pair between an owned particle and a ghost is listed and
//! evaluated by both ranks, with the same inputs and the same arithmetic; its tangential
//! spring evolves identically in both. Every owned particle has all its partners, and sums
//! their forces in increasing pair order, that is in increasing slot of the partner, as one
//! process does. Integration is per particle. The totals (ledger, walls) are sums per chunk in
//! order, then exact over the chunks (`reduce::ExactSum`), each chunk counted by its owner:
//! merged over the ranks they are the totals of one process. Maxima (the skin's displacement
//! check) are maxima. Pairs whose two particles are ghosts here are not listed.
//!
//! **Walls** are every rank's: each lists its own particles' contacts with them, and their
//! force on the particles and energies are exact sums merged over the ranks.
//!
//! **Bonds** are held by every rank that holds both their particles and owns one; both
//! evaluate them alike, and a break is logged, and its energy booked, by the owner of the
//! pair's first particle (the break log is the ranks' logs merged in the order of their
//! pairs: `breaks_in_run_order`).
//!
//! **What it does not hold yet.** Tools, finite elements, contact dashpots and periodic
//! directions are refused (`DistributeError`); the outputs are the caller's to gather.

pub mod comm;

use crate::dem::pairs::CHUNK;
use crate::dem::particles::Particles;
use crate::math::{Dim, Vector};
use crate::reduce::ExactSums;
use crate::world::World;
use comm::Comm;
use std::collections::HashMap;
use std::sync::Arc;

/// Why a world cannot be split (yet).
#[derive(Debug, thiserror::Error)]
pub enum DistributeError {
    #[error("a split run does not hold {what} yet: run it on one process")]
    Unsupported { what: &'static str },
    #[error("a world is split once, after `initialize` and before its first step")]
    NotInitialized,
}

/// A rank's share of a split world: its communicator, which particles it owns, and the
/// ghosts' exchange lists.
pub struct Split {
    pub comm: Arc<dyn Comm>,
    /// Per local particle: owned here (not a ghost).
    pub(crate) owned: Vec<bool>,
    /// The chunks this rank owns, `first..end` of the run's.
    chunks: std::ops::Range<usize>,
    /// Per rank: the local indices of owned particles whose copies it holds, in slot order.
    send: Vec<Vec<u32>>,
    /// Per rank: the local indices of the ghosts it owns, in the order it sends them.
    recv: Vec<Vec<u32>>,
    /// Width of the ghosts' cells, `2 r_max + skin` of the whole run.
    cell: f64,
}

impl Split {
    /// Whether run chunk `c` (a slot's `slot / CHUNK`) is this rank's.
    fn owns_chunk(&self, c: usize) -> bool {
        self.chunks.contains(&c)
    }
}

/// What a ghost receives of its owner every step: position, velocity, spin, orientation.
type Moving<D> = (<D as Dim>::V, <D as Dim>::V, <D as Dim>::A, <D as Dim>::R);

/// A rank's share of a total merged over the ranks of `split` (nothing on one process).
pub(crate) fn merge<const N: usize>(split: Option<&Split>, s: &mut ExactSums<N>) {
    if let Some(sp) = split {
        comm::merge_exact_over(&*sp.comm, s);
    }
}

/// The cell of a position for the ghosts' search: integer coordinates from the origin.
fn cell_of(x: [f64; 3], width: f64, dims: usize) -> [i64; 3] {
    let mut c = [0i64; 3];
    for k in 0..dims {
        c[k] = (x[k] / width).floor() as i64;
    }
    c
}

impl<D: Dim> World<D> {
    /// Splits an initialized world among the ranks of `comm`: every rank calls it on the
    /// same world (built from the same case), right after `initialize`, and keeps its own
    /// chunks and their ghosts. (It lists the pairs again over the rank's share, at the
    /// positions of `initialize`'s list: called later, that would be a rebuild one process
    /// does not make.)
    pub fn distribute(&mut self, comm: Arc<dyn Comm>) -> Result<(), DistributeError> {
        if !self.initialized || self.steps > 0 || self.split.is_some() {
            return Err(DistributeError::NotInitialized);
        }
        let refuse = |what| Err(DistributeError::Unsupported { what });
        if !self.tools.is_empty() {
            return refuse("tools");
        }
        if self.fem.is_some() {
            return refuse("finite elements");
        }
        if self.model.domain.any_periodic() {
            return refuse("periodic directions");
        }
        if self.model.contacts.damped() {
            return refuse("contact dashpots");
        }
        let n_chunks = self.particles.len().div_ceil(CHUNK);
        let (r, size) = (comm.rank(), comm.size());
        let chunks = r * n_chunks / size..(r + 1) * n_chunks / size;
        let cell = 2.0 * self.particles.max_radius() + self.model.skin;
        let owned = self
            .particles
            .slot
            .iter()
            .map(|&s| chunks.contains(&(s as usize / CHUNK)))
            .collect();
        self.split = Some(Split {
            comm,
            owned,
            chunks,
            send: vec![vec![]; size],
            recv: vec![vec![]; size],
            cell,
        });
        // the list over the rank's share, at the positions of the last build (the one the
        // single process made): not a rebuild of the run's
        self.rebuild_neighbours();
        self.timers.rebuilds -= 1;
        Ok(())
    }

    /// Whether local particle `k` is owned here (every particle on one process).
    pub fn owns(&self, k: usize) -> bool {
        self.split.as_ref().is_none_or(|s| s.owned[k])
    }

    /// The rank's share of the run's totals merged over the ranks (nothing on one process).
    pub(crate) fn merge_over_ranks<const N: usize>(&self, s: &mut ExactSums<N>) {
        merge(self.split.as_ref(), s);
    }

    /// The largest of every rank's `x`.
    pub(crate) fn max_over_ranks(&self, x: f64) -> f64 {
        match &self.split {
            Some(sp) => comm::all_max(&*sp.comm, x),
            None => x,
        }
    }

    /// Whether any rank's `x` is true.
    pub(crate) fn any_over_ranks(&self, x: bool) -> bool {
        match &self.split {
            Some(sp) => comm::all_any(&*sp.comm, x),
            None => x,
        }
    }

    /// The break log of the whole run: every rank's log, merged in the order one process
    /// logs them (by step, then in pair order: the slots of the pair's particles). On one
    /// process the log itself.
    pub fn breaks_in_run_order(&self) -> Vec<crate::world::BreakEvent<D>> {
        let Some(sp) = &self.split else {
            return self.breaks.clone();
        };
        let all = sp
            .comm
            .all_gather(postcard::to_stdvec(&self.breaks).expect("breaks encode"));
        let mut merged: Vec<crate::world::BreakEvent<D>> = all
            .iter()
            .flat_map(|b| {
                postcard::from_bytes::<Vec<crate::world::BreakEvent<D>>>(b)
                    .expect("a rank's breaks decode")
            })
            .collect();
        // stable: a flat joint's elements keep their order
        merged.sort_by_key(|e| (e.step, e.slots));
        merged
    }

    /// The ghosts' positions, velocities, spins and orientations from their owners, after
    /// the integration moved them (nothing on one process).
    pub(crate) fn exchange_ghosts(&mut self) {
        let Some(sp) = &self.split else {
            return;
        };
        let p = &self.particles;
        // the neighbours only: a rank sends to those whose cells touch its own, which send
        // back (the cells' adjacency is mutual)
        let out: Vec<(usize, Vec<u8>)> = (sp.send.iter().enumerate())
            .filter(|(_, list)| !list.is_empty())
            .map(|(q, list)| {
                let rows: Vec<Moving<D>> = list
                    .iter()
                    .map(|&k| {
                        let k = k as usize;
                        (p.x[k], p.v[k], p.w[k], p.rot[k])
                    })
                    .collect();
                (q, postcard::to_stdvec(&rows).expect("rows encode"))
            })
            .collect();
        let from: Vec<usize> = (0..sp.recv.len())
            .filter(|&q| !sp.recv[q].is_empty())
            .collect();
        let got = sp.comm.exchange(out, &from);
        let p = &mut self.particles;
        for (&q, bytes) in from.iter().zip(&got) {
            let list = &sp.recv[q];
            let rows: Vec<Moving<D>> = postcard::from_bytes(bytes).expect("a rank's rows decode");
            for (&k, (x, v, w, rot)) in list.iter().zip(rows) {
                let k = k as usize;
                (p.x[k], p.v[k], p.w[k], p.rot[k]) = (x, v, w, rot);
            }
        }
    }

    /// Finds the ghosts again (at a neighbour rebuild, before the list is made): drops the
    /// old ones, sends every rank copies of the owned particles within reach of its own,
    /// merges the copies received in slot order, and carries the pairs' histories over to
    /// the new local indices. Nothing on one process.
    pub(crate) fn refresh_ghosts(&mut self) {
        let Some(sp) = self.split.as_mut() else {
            return;
        };
        let p = &self.particles;
        let (size, me) = (sp.comm.size(), sp.comm.rank());
        let owned: Vec<usize> = (0..p.len()).filter(|&k| sp.owned[k]).collect();
        // every rank's occupied cells
        let cells = |k: usize| cell_of(p.x[k].to3(), sp.cell, D::D);
        let mut mine: Vec<[i64; 3]> = owned.iter().map(|&k| cells(k)).collect();
        mine.sort_unstable();
        mine.dedup();
        let all = sp
            .comm
            .all_gather(postcard::to_stdvec(&mine).expect("cells encode"));
        let mut ranks_of: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (q, b) in all.iter().enumerate() {
            if q == me {
                continue;
            }
            let theirs: Vec<[i64; 3]> = postcard::from_bytes(b).expect("cells decode");
            for c in theirs {
                ranks_of.entry(c).or_default().push(q);
            }
        }
        // what each rank needs of ours: particles in or next to one of its cells
        let mut send: Vec<Vec<u32>> = vec![vec![]; size];
        let reach: i64 = 1;
        let span = |d: usize| if d < D::D { -reach..=reach } else { 0..=0 };
        for &k in &owned {
            let c = cells(k);
            for dx in span(0) {
                for dy in span(1) {
                    for dz in span(2) {
                        let Some(qs) = ranks_of.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                            continue;
                        };
                        for &q in qs {
                            if send[q].last() != Some(&(k as u32)) {
                                send[q].push(k as u32);
                            }
                        }
                    }
                }
            }
        }
        let out: Vec<Vec<u8>> = send
            .iter()
            .map(|list| {
                let mut sub = Particles::<D>::default();
                for &k in list {
                    sub.push_from(p, k as usize);
                }
                postcard::to_stdvec(&sub).expect("particles encode")
            })
            .collect();
        let got = sp.comm.all_to_all(out);
        // the new local set: owned particles and the ghosts received, in slot order
        let mut next = Particles::<D>::default();
        // the rank each ghost came from (none: owned)
        let mut from: Vec<Option<usize>> = vec![];
        for &k in &owned {
            next.push_from(p, k);
            from.push(None);
        }
        for (q, b) in got.iter().enumerate() {
            let sub: Particles<D> = postcard::from_bytes(b).expect("a rank's particles decode");
            for row in 0..sub.len() {
                next.push_from(&sub, row);
                from.push(Some(q));
            }
        }
        let mut order: Vec<usize> = (0..next.len()).collect();
        order.sort_unstable_by_key(|&k| next.slot[k]);
        next.permute(&order);
        let mut recv: Vec<Vec<u32>> = vec![vec![]; size];
        for (new, &k) in order.iter().enumerate() {
            if let Some(q) = from[k] {
                recv[q].push(new as u32);
            }
        }
        // old local index -> new, for the owned particles and the ghosts kept: both sets
        // are in slot order, one walk maps them
        let mut new_of = vec![u32::MAX; p.len()];
        let mut at = 0;
        for (k, &s) in p.slot.iter().enumerate() {
            while at < next.len() && next.slot[at] < s {
                at += 1;
            }
            if at < next.len() && next.slot[at] == s {
                new_of[k] = at as u32;
            }
        }
        sp.owned = next
            .slot
            .iter()
            .map(|&s| sp.owns_chunk(s as usize / CHUNK))
            .collect();
        // the owned particles' new local indices, for the send lists
        sp.send = send
            .into_iter()
            .map(|l| l.into_iter().map(|k| new_of[k as usize]).collect())
            .collect();
        sp.recv = recv;
        // the bonds with both ends here and one of them owned, renumbered (a bond's partner
        // stays within reach while it holds; a broken one leaves the list at this rebuild);
        // the pair list's indices to them are the rebuild's to make
        let kept: Vec<usize> = (0..self.bonds.len())
            .filter(|&b| {
                let (i, j) = (
                    new_of[self.bonds[b].i as usize],
                    new_of[self.bonds[b].j as usize],
                );
                i != u32::MAX && j != u32::MAX && (sp.owned[i as usize] || sp.owned[j as usize])
            })
            .collect();
        self.bonds.permute(&kept);
        for b in self.bonds.iter_mut() {
            (b.i, b.j) = (new_of[b.i as usize], new_of[b.j as usize]);
        }
        self.pairs.keep_mapped(&new_of);
        // the walls touch owned particles only, which every rank keeps
        let new_index: Vec<usize> = new_of.iter().map(|&k| k as usize).collect();
        for w in self.walls.iter_mut() {
            w.renumber(&new_index);
        }
        self.particles = next;
    }

    /// Drops from the candidate pairs `(new_i, new_j)` those of two ghosts (nothing on one
    /// process).
    pub(crate) fn keep_held_pairs(&mut self) {
        let Some(sp) = &self.split else {
            return;
        };
        let s = &mut self.scratch;
        let mut w = 0;
        for k in 0..s.new_i.len() {
            let (i, j) = (s.new_i[k] as usize, s.new_j[k] as usize);
            if sp.owned[i] || sp.owned[j] {
                s.new_i[w] = s.new_i[k];
                s.new_j[w] = s.new_j[k];
                w += 1;
            }
        }
        s.new_i.truncate(w);
        s.new_j.truncate(w);
    }
}
