//! The persistent pair store: every listed neighbour pair with its history (tangential spring,
//! bond), and the force pass that sums the pairs' forces per particle.
//!
//! Determinism: every particle sums its pairs' contributions in increasing pair order from
//! zero, whatever the number of threads. On one thread the pass adds them straight into the
//! sums; on several it splits the list into one run of whole chunks a thread, each run adds
//! the pairs of the particles it alone touches straight into sums of its own, and only the
//! pairs of particles shared by two runs write per-pair slots, which each such particle sums
//! in the order of its adjacency list (`ParallelPlan`). Energies are summed per chunk of
//! pairs, in pair order, and the chunks' sums exactly (`reduce::ExactSum`). A chunk holds at
//! most `CHUNK` pairs whose first particles `i` lie in one chunk of particles, counted from
//! that particle chunk's first pair (`Pairs::chunks`): its members depend on that particle
//! chunk's pairs alone, not on the pairs listed before it, so that whoever holds a chunk of
//! particles with its pairs sums their energies to the same bits. No float reduction depends
//! on how threads were scheduled or how the particles are shared out.

use super::contact::{
    capped_shear, effective_radius, frictional_contact, opening_dissipation, BondModel, Bonds,
    ContactLaw, PairEvent, PairForce, PairGeometry,
};
use super::grid::Domain;
use super::lanes::{Block, Level, BLOCK};
use super::particles::Motion;
use super::species::ContactTable;
use crate::math::{Dim, Vector};
use rayon::prelude::*;

/// Marks a pair that carries no bond.
pub const NO_BOND: u32 = u32::MAX;
/// Work unit of the parallel loops; fixed so that results do not depend on the thread count.
/// Small enough that a lab specimen of a few thousand particles splits evenly over the
/// threads (at 1024 the paper's 4996-disc UCS sample was 5 chunks, 3 : 2 on two threads, and
/// ran slower there than on one); 128 measured no faster (docs/PERFORMANCE.md).
pub const CHUNK: usize = 256;

/// Energies summed over the pairs of one chunk (`Pairs::chunks`), and its bonds that broke.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairEnergy {
    pub bond: f64,
    pub contact: f64,
    pub friction_dissipated: f64,
    /// The dashpots' dissipation over [n-1/2, n] (`World` books it; the kernel leaves it 0).
    pub dashpot_dissipated: f64,
    /// Pairs of the chunk flagged in `event` this step: the break stage visits only the
    /// chunks that have some, not every pair.
    pub breaks: u32,
}

/// The pair list with its history: state (checkpointed), except the per-step force slots
/// and chunk sums, which the force stage refills (`ensure_scratch` sizes them).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Pairs<D: Dim> {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// Index into the bond list, or `NO_BOND`.
    pub bond: Vec<u32>,
    /// Incremental tangential spring of an unbonded contact.
    pub shear: Vec<D::V>,
    pub event: Vec<PairEvent>,
    /// Weight of each pair's force, torques and energies (the coupling's 1 - alpha at the
    /// contact point); empty: every pair counts fully.
    pub weight: Vec<f64>,
    /// The chunks of the list: chunk c is pairs `chunks[c]..chunks[c + 1]`, at most `CHUNK`
    /// pairs with their `i` in one chunk of particles (module doc).
    #[serde(skip)]
    chunks: Vec<u32>,
    #[serde(skip)]
    pub chunk_energy: Vec<PairEnergy>,
    /// Adjacency (CSR): for particle p, `refs[offsets[p]..offsets[p+1]]` are `2*pair + side`
    /// (side 0: p is i, side 1: p is j), in increasing pair order.
    pub offsets: Vec<u32>,
    pub refs: Vec<u32>,
    /// How the parallel force pass shares the list among threads (rebuilt with the list).
    #[serde(skip)]
    plan: ParallelPlan<D>,
    /// The vectorised pass's instruction set (`lanes`), none: every pair by `pair_force`.
    #[serde(skip)]
    lanes: LaneChoice,
}

/// The CPU's widest level by default (`Pairs::use_lanes` sets another, for the tests and
/// the benchmarks that compare them).
#[derive(Clone, Copy, Debug)]
struct LaneChoice(Option<Level>);

impl Default for LaneChoice {
    fn default() -> Self {
        LaneChoice(Some(Level::detected()))
    }
}

/// No run owns this particle: its pairs fall in more than one run (`SHARED`) or it has none.
const SHARED: u32 = u32::MAX;
const NO_PAIRS: u32 = u32::MAX - 1;

/// The parallel force pass's split of the pair list: `runs` contiguous runs of whole chunks,
/// one a thread. A particle whose pairs all fall in one run is that run's own: the run adds
/// its pairs' forces straight into a sum of its own, in pair order from zero, as the serial
/// pass does. Only the pairs of a particle shared by two runs write a slot, which the
/// pass then sums per particle in the same order. With particles renumbered in cell order a particle's partners
/// have nearby indices, so few particles are shared (those near a run's ends); the result is
/// the same bits for any number of runs.
#[derive(Clone, Debug, Default)]
struct ParallelPlan<D: Dim> {
    /// Built for this many threads and this list (`valid` cleared when the list changes).
    threads: usize,
    valid: bool,
    /// Run r is pairs `run_start[r]..run_start[r + 1]`, chunks
    /// `run_chunks[r]..run_chunks[r + 1]`.
    run_start: Vec<usize>,
    run_chunks: Vec<usize>,
    /// Per pair: bit 0 set if i is shared, bit 1 if j is.
    side: Vec<u8>,
    /// Per pair with a shared side: its slot in its run's `slots`.
    slot: Vec<u32>,
    /// Per particle: the run that owns it, `SHARED` or `NO_PAIRS`.
    owner: Vec<u32>,
    runs: Vec<Run<D>>,
}

/// One run's sums over the span of particle indices it owns (from `first`), and the slots
/// of its pairs with a shared side.
#[derive(Clone, Debug, Default)]
struct Run<D: Dim> {
    first: usize,
    f: Vec<D::V>,
    t: Vec<D::A>,
    slots: Vec<PairForce<D>>,
}

impl<D: Dim> Default for Pairs<D> {
    fn default() -> Self {
        Self {
            i: vec![],
            j: vec![],
            bond: vec![],
            shear: vec![],
            event: vec![],
            weight: vec![],
            chunks: vec![0],
            chunk_energy: vec![],
            offsets: vec![0],
            refs: vec![],
            plan: ParallelPlan::default(),
            lanes: LaneChoice::default(),
        }
    }
}

impl<D: Dim> Pairs<D> {
    pub fn len(&self) -> usize {
        self.i.len()
    }

    /// Evaluates plain contacts with the vectorised pass at `level` (none: one at a time);
    /// the same bits either way.
    pub fn use_lanes(&mut self, level: Option<Level>) {
        self.lanes = LaneChoice(level);
    }
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Sizes the per-step scratch (force slots, chunk sums) for the list, as a restored list
    /// comes without it.
    pub fn ensure_scratch(&mut self) {
        self.cut_chunks();
        self.plan.valid = false;
    }

    /// Cuts the list into its chunks (`chunks`): a new one at each chunk of particles (of
    /// `i`, the list being in `(i, j)` order; `i / CHUNK`, the particle's chunk when one
    /// process holds every particle) and after every `CHUNK` pairs of one; sizes the chunks'
    /// sums.
    fn cut_chunks(&mut self) {
        self.cut_chunks_of(|i| i / CHUNK);
    }

    /// The same with the particle's chunk `chunk_of(i)` given.
    fn cut_chunks_of(&mut self, chunk_of: impl Fn(usize) -> usize) {
        let i = &self.i;
        crate::chunks::cut(
            i.len(),
            CHUNK,
            |k| chunk_of(i[k] as usize),
            &mut self.chunks,
        );
        self.chunk_energy.clear();
        self.chunk_energy
            .resize(self.chunks.len() - 1, PairEnergy::default());
        self.plan.valid = false;
    }

    /// The pairs of chunk `c`.
    fn chunk_range(&self, c: usize) -> std::ops::Range<usize> {
        self.chunks[c] as usize..self.chunks[c + 1] as usize
    }

    /// Replaces the list by the neighbour pairs `(new_i, new_j)` (sorted) plus every intact
    /// bond, carrying each surviving pair's tangential history over.
    pub fn rebuild(&mut self, new_i: &[u32], new_j: &[u32], bonds: &Bonds<D>, n_particles: usize) {
        let mut bond_keys: Vec<(u32, u32, u32)> = bonds
            .iter()
            .enumerate()
            .filter(|(_, b)| b.intact)
            .map(|(k, b)| (b.i.min(b.j), b.i.max(b.j), k as u32))
            .collect();
        bond_keys.sort_unstable();
        let old_i = std::mem::take(&mut self.i);
        let old_j = std::mem::take(&mut self.j);
        let old_shear = std::mem::take(&mut self.shear);
        let cap = new_i.len() + bond_keys.len();
        let (mut ni, mut nj, mut nb, mut ns) = (
            Vec::with_capacity(cap),
            Vec::with_capacity(cap),
            Vec::with_capacity(cap),
            Vec::with_capacity(cap),
        );
        let (mut a, mut b, mut o) = (0usize, 0usize, 0usize);
        loop {
            let ka = (a < new_i.len()).then(|| (new_i[a], new_j[a]));
            let kb = (b < bond_keys.len()).then(|| (bond_keys[b].0, bond_keys[b].1));
            let (key, bond) = match (ka, kb) {
                (None, None) => break,
                (Some(x), None) => {
                    a += 1;
                    (x, NO_BOND)
                }
                (None, Some(y)) => {
                    b += 1;
                    (y, bond_keys[b - 1].2)
                }
                (Some(x), Some(y)) => {
                    if x < y {
                        a += 1;
                        (x, NO_BOND)
                    } else if y < x {
                        b += 1;
                        (y, bond_keys[b - 1].2)
                    } else {
                        a += 1;
                        b += 1;
                        (x, bond_keys[b - 1].2)
                    }
                }
            };
            while o < old_i.len() && (old_i[o], old_j[o]) < key {
                o += 1;
            }
            let sh = if o < old_i.len() && (old_i[o], old_j[o]) == key {
                old_shear[o]
            } else {
                D::V::zero()
            };
            ni.push(key.0);
            nj.push(key.1);
            nb.push(bond);
            ns.push(sh);
        }
        self.i = ni;
        self.j = nj;
        self.bond = nb;
        self.shear = ns;
        self.weight.clear(); // the owner of the weights fills them for the new list
        self.plan.valid = false;
        let n = self.i.len();
        self.event.clear();
        self.event.resize(n, PairEvent::None);
        self.cut_chunks();
        self.rebuild_adjacency(n_particles);
    }

    /// Whether the adjacency (`offsets`, `refs`) is that of the list over `n_particles`.
    pub fn adjacency_is_current(&self, n_particles: usize) -> bool {
        self.offsets.len() == n_particles + 1
            && self.refs.len() == 2 * self.len()
            && self.offsets[n_particles] as usize == self.refs.len()
    }

    /// Rebuilds the adjacency (`adjacency`) of the list.
    fn rebuild_adjacency(&mut self, n_particles: usize) {
        (self.offsets, self.refs) = adjacency(&self.i, &self.j, n_particles);
    }

    /// Renumbers the particles (`new_of[old]`), keeping `i < j` (a swapped pair's tangential
    /// history changes sign: it is j's displacement relative to i's) and the `(i, j)` order.
    pub fn renumber(&mut self, new_of: &[usize]) {
        let mut rows: Vec<(u32, u32, u32, D::V)> = (0..self.len())
            .map(|k| {
                let (a, b) = (
                    new_of[self.i[k] as usize] as u32,
                    new_of[self.j[k] as usize] as u32,
                );
                if a < b {
                    (a, b, self.bond[k], self.shear[k])
                } else {
                    (b, a, self.bond[k], -self.shear[k])
                }
            })
            .collect();
        rows.sort_unstable_by_key(|r| (r.0, r.1));
        self.weight.clear();
        self.plan.valid = false;
        self.i = rows.iter().map(|r| r.0).collect();
        self.j = rows.iter().map(|r| r.1).collect();
        self.bond = rows.iter().map(|r| r.2).collect();
        self.shear = rows.iter().map(|r| r.3).collect();
        self.cut_chunks();
        self.rebuild_adjacency(new_of.len());
    }

    /// Keeps the tangential springs of the pairs whose two particles `new_of` maps
    /// (`u32::MAX`: gone), under their new indices; `new_of` keeps the particles' order, so
    /// the pairs stay in `(i, j)` order. What `rebuild` reads of the old list, and all the
    /// list is good for until it runs (a split run's new local indices): bonds, events,
    /// weights and adjacency are `rebuild`'s to make.
    pub(crate) fn keep_mapped(&mut self, new_of: &[u32]) {
        let mut w = 0;
        for k in 0..self.len() {
            let (a, b) = (new_of[self.i[k] as usize], new_of[self.j[k] as usize]);
            if a == u32::MAX || b == u32::MAX {
                continue;
            }
            debug_assert!(a < b);
            (self.i[w], self.j[w], self.shear[w]) = (a, b, self.shear[k]);
            w += 1;
        }
        self.i.truncate(w);
        self.j.truncate(w);
        self.shear.truncate(w);
        self.bond.clear();
        self.event.clear();
        self.weight.clear();
        self.plan.valid = false;
    }

    /// A list made of its columns (sorted by `(i, j)`; `weight` empty where every pair
    /// counts fully), over `n_particles` particles: a split run's share of a whole list, or
    /// the whole list gathered from the shares (`distributed`).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        i: Vec<u32>,
        j: Vec<u32>,
        bond: Vec<u32>,
        shear: Vec<D::V>,
        event: Vec<PairEvent>,
        weight: Vec<f64>,
        n_particles: usize,
    ) -> Self {
        debug_assert!((1..i.len()).all(|k| (i[k - 1], j[k - 1]) < (i[k], j[k])));
        debug_assert!(weight.is_empty() || weight.len() == i.len());
        let mut p = Self {
            i,
            j,
            bond,
            shear,
            event,
            weight,
            ..Self::default()
        };
        p.cut_chunks();
        p.rebuild_adjacency(n_particles);
        p
    }

    /// Cuts the chunks by the particles' chunks in the run (`slot / CHUNK`), for a list
    /// over a split run's local indices (`cut_chunks`).
    pub fn cut_chunks_by_slot(&mut self, slot: &[u32]) {
        self.cut_chunks_of(|i| slot[i] as usize / CHUNK);
    }

    /// Splits the list into one run of whole chunks a thread and finds which particles each
    /// run owns (`ParallelPlan`); O(particles + pairs), once a list.
    fn plan_runs(&mut self, threads: usize) {
        let np = self.offsets.len() - 1;
        let n_chunks = self.chunks.len() - 1;
        let plan = &mut self.plan;
        plan.threads = threads;
        plan.valid = true;
        // as many chunks a run, the last run the rest
        let per_run = n_chunks.div_ceil(threads).max(1);
        let runs = n_chunks.div_ceil(per_run);
        plan.run_chunks.clear();
        plan.run_chunks
            .extend((0..=runs).map(|r| (r * per_run).min(n_chunks)));
        plan.run_start.clear();
        plan.run_start
            .extend(plan.run_chunks.iter().map(|&c| self.chunks[c] as usize));
        plan.owner.clear();
        plan.owner.extend((0..np).map(|p| {
            let r = &self.refs[self.offsets[p] as usize..self.offsets[p + 1] as usize];
            match (r.first(), r.last()) {
                (Some(&a), Some(&b)) => {
                    // refs are in increasing pair order: the first and last pair bound the rest
                    let rs = &plan.run_start;
                    let (ra, rb) = (run_of(rs, (a >> 1) as usize), run_of(rs, (b >> 1) as usize));
                    if ra == rb {
                        ra as u32
                    } else {
                        SHARED
                    }
                }
                _ => NO_PAIRS,
            }
        }));
        let owner = &plan.owner;
        plan.side.clear();
        plan.side.extend(self.i.iter().zip(&self.j).map(|(&i, &j)| {
            (owner[i as usize] == SHARED) as u8 | ((owner[j as usize] == SHARED) as u8) << 1
        }));
        // each run's span of particle indices (the sums it adds into) and its slots
        plan.runs.resize_with(runs, Default::default);
        plan.runs.truncate(runs);
        let mut span = vec![(usize::MAX, 0usize); runs];
        for (p, &o) in owner.iter().enumerate() {
            if o < NO_PAIRS {
                let s = &mut span[o as usize];
                *s = (s.0.min(p), s.1.max(p + 1));
            }
        }
        // slots numbered in pair order within each run (none for a pair with no shared side)
        let mut slots = vec![0u32; runs];
        plan.slot.clear();
        plan.slot
            .extend(plan.side.iter().enumerate().map(|(k, &side)| {
                if side == 0 {
                    return u32::MAX;
                }
                let n = &mut slots[run_of(&plan.run_start, k)];
                *n += 1;
                *n - 1
            }));
        for ((run, (lo, hi)), &n) in plan.runs.iter_mut().zip(span).zip(&slots) {
            let len = hi.saturating_sub(lo);
            run.first = if len == 0 { 0 } else { lo };
            run.f.clear();
            run.f.resize(len, D::V::zero());
            run.t.clear();
            run.t.resize(len, D::A::zero());
            run.slots.clear();
            run.slots.resize(n as usize, PairForce::default());
        }
    }

    /// Evaluates every pair at x^n (eqs. 19-24) in parallel runs of chunks (`ParallelPlan`)
    /// and sums the forces and torques per particle into `f`, `t` (overwritten): each
    /// particle receives its pairs' contributions in increasing pair order from zero, the
    /// same bits as `compute_forces_serial` on any number of threads. Bonds that exceed their
    /// strength (eqs. 22-23) are flagged in `event` and already act as contacts this step.
    /// Returns the time spent summing the shared particles' slots.
    #[allow(clippy::too_many_arguments)]
    pub fn compute_forces(
        &mut self,
        kin: &Kinematics<D>,
        bonds: &Bonds<D>,
        laws: &ContactTable,
        domain: &Domain,
        dt: f64,
        f: &mut [D::V],
        t: &mut [D::A],
    ) -> std::time::Duration {
        let threads = rayon::current_num_threads();
        if !self.plan.valid || self.plan.threads != threads {
            self.plan_runs(threads);
        }
        let (pi, pj, pb, weights) = (&self.i, &self.j, &self.bond, &self.weight);
        let lanes = self.lanes.0;
        let chunks = &self.chunks;
        let plan = &mut self.plan;
        let (side, slot) = (&plan.side, &plan.slot);
        let bounds = RunBounds {
            pairs: &plan.run_start,
            chunks: &plan.run_chunks,
        };
        let work = RunWork {
            shear: &mut self.shear,
            event: &mut self.event,
            energy: &mut self.chunk_energy,
        };
        for_each_run(bounds, work, &mut plan.runs, &|r, work, run| {
            run.f.fill(D::V::zero());
            run.t.fill(D::A::zero());
            let sums = RunSums {
                f: &mut run.f,
                t: &mut run.t,
                first: run.first,
                side,
                slot,
                slots: &mut run.slots,
            };
            let c = bounds.chunks[r]..=bounds.chunks[r + 1];
            let cut = PairsCut {
                start: bounds.pairs[r],
                chunks: &chunks[c],
                i: pi,
                j: pj,
                bond: pb,
                weight: weights,
                shear: work.shear,
                event: work.event,
                energy: work.energy,
            };
            sum_pairs(kin, bonds, laws, domain, dt, lanes, cut, sums);
        });
        let t0 = std::time::Instant::now();
        let (offsets, refs, plan) = (&self.offsets, &self.refs, &self.plan);
        f.par_chunks_mut(CHUNK)
            .zip(t.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (fc, tc))| {
                let base = c * CHUNK;
                for (k, (fp, tp)) in fc.iter_mut().zip(tc.iter_mut()).enumerate() {
                    let p = base + k;
                    match plan.owner[p] {
                        NO_PAIRS => {
                            *fp = D::V::zero();
                            *tp = D::A::zero();
                        }
                        SHARED => {
                            // the slots, in adjacency (= pair) order
                            let mut fs = D::V::zero();
                            let mut ts = D::A::zero();
                            for &r in &refs[offsets[p] as usize..offsets[p + 1] as usize] {
                                let g = (r >> 1) as usize;
                                let run = &plan.runs[run_of(&plan.run_start, g)];
                                let o = &run.slots[plan.slot[g] as usize];
                                if r & 1 == 0 {
                                    fs -= o.f;
                                    ts += o.ti;
                                } else {
                                    fs += o.f;
                                    ts += o.tj;
                                }
                            }
                            *fp = fs;
                            *tp = ts;
                        }
                        run => {
                            let run = &plan.runs[run as usize];
                            *fp = run.f[p - run.first];
                            *tp = run.t[p - run.first];
                        }
                    }
                }
            });
        t0.elapsed()
    }

    /// The same evaluation on one thread: the whole list one run whose sums are `f`, `t`
    /// (overwritten), with no slots and no second pass; the same bits as `compute_forces`.
    #[allow(clippy::too_many_arguments)]
    pub fn compute_forces_serial(
        &mut self,
        kin: &Kinematics<D>,
        bonds: &Bonds<D>,
        laws: &ContactTable,
        domain: &Domain,
        dt: f64,
        f: &mut [D::V],
        t: &mut [D::A],
    ) {
        f.fill(D::V::zero());
        t.fill(D::A::zero());
        let sums = RunSums {
            f,
            t,
            first: 0,
            side: &[],
            slot: &[],
            slots: &mut [],
        };
        let cut = PairsCut {
            start: 0,
            chunks: &self.chunks,
            i: &self.i,
            j: &self.j,
            bond: &self.bond,
            weight: &self.weight,
            shear: &mut self.shear,
            event: &mut self.event,
            energy: &mut self.chunk_energy,
        };
        sum_pairs(kin, bonds, laws, domain, dt, self.lanes.0, cut, sums);
    }

    /// Calls `visit(i, j, force on j, contact point)` for every pair with a non-zero force at
    /// the current positions, evaluated as at rest (no tangential increment, histories left
    /// as they are). The contact point lies on the branch line, shared by both partners.
    /// The forces are the material's, unweighted: in a coupling's overlap zone a pair's share
    /// `1 - alpha` of the virtual work is not a property of the particles' material, and the
    /// averaged stress there is compared with the elements' full stress.
    pub fn for_each_force(
        &self,
        kin: &Kinematics<D>,
        bonds: &Bonds<D>,
        laws: &ContactTable,
        domain: &Domain,
        mut visit: impl FnMut(usize, usize, D::V, D::V),
    ) {
        let mut e = PairEnergy::default();
        for k in 0..self.len() {
            let (i, j, b) = (self.i[k], self.j[k], self.bond[k]);
            let mut sh = self.shear[k];
            let mut ev = PairEvent::None;
            let o = pair_force(
                kin, bonds, laws, domain, 0.0, i, j, b, &mut sh, &mut ev, 1.0, &mut e,
            );
            if o.f == D::V::zero() {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let g = PairGeometry::<D>::new(
                domain.delta::<D>(kin.x[i], kin.x[j]),
                kin.radius[i],
                kin.radius[j],
            );
            visit(i, j, o.f, kin.x[i] + g.n * g.s_i);
        }
    }

    /// The contacts' dashpot forces (`contact::damping`) at v^(n-1/2), summed per particle
    /// into `out` (overwritten) over its pairs in adjacency order: parallel over the
    /// particles, the same bits on any number of threads. Each pair is evaluated from both
    /// sides with the same arithmetic, so that its two forces are exact opposites. Intact
    /// bonds carry no dashpot; a fixed or prescribed partner counts as infinitely heavy (a
    /// pair of two such has none).
    #[allow(clippy::too_many_arguments)]
    pub fn dashpot_forces(
        &self,
        kin: &Kinematics<D>,
        mass: &[f64],
        motion: &[Motion],
        bonds: &Bonds<D>,
        laws: &ContactTable,
        domain: &Domain,
        out: &mut [D::V],
    ) {
        let heavy = |k: usize| matches!(motion[k], Motion::Fixed | Motion::Prescribed);
        let (offsets, refs) = (&self.offsets, &self.refs);
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                for (q, f) in chunk.iter_mut().enumerate() {
                    let p = c * CHUNK + q;
                    let mut sum = D::V::zero();
                    for &r in &refs[offsets[p] as usize..offsets[p + 1] as usize] {
                        let k = (r / 2) as usize;
                        let (i, j) = (self.i[k] as usize, self.j[k] as usize);
                        let b = self.bond[k];
                        if b != NO_BOND && bonds[b as usize].intact {
                            continue;
                        }
                        let law = laws.for_pair(kin.species, i, j);
                        let branch = domain.delta::<D>(kin.x[i], kin.x[j]);
                        let touch = kin.radius[i] + kin.radius[j];
                        let d2 = branch.norm2();
                        if law.damping.ratio() == 0.0 || d2 >= touch * touch {
                            continue;
                        }
                        let m_star = match (heavy(i), heavy(j)) {
                            (false, false) => mass[i] * mass[j] / (mass[i] + mass[j]),
                            (true, false) => mass[j],
                            (false, true) => mass[i],
                            (true, true) => continue,
                        };
                        let g =
                            PairGeometry::<D>::with_norm2(branch, d2, kin.radius[i], kin.radius[j]);
                        let r_star = effective_radius(kin.radius[i], kin.radius[j]);
                        let c = law.dashpot(touch - g.dist, r_star, m_star);
                        // on j: -c v_n n, v_n the centres' separating speed
                        let f_j = g.n * (-c * (kin.v[j] - kin.v[i]).dot(g.n));
                        if r & 1 == 0 {
                            sum -= f_j;
                        } else {
                            sum += f_j;
                        }
                    }
                    *f = sum;
                }
            });
    }

    /// The pair ranges of the chunks in which the last evaluation flagged a break: the break
    /// stage looks only at these, not at every pair (and allocates nothing in a step without
    /// a break).
    pub fn chunks_with_breaks(&self) -> Vec<std::ops::Range<usize>> {
        (0..self.chunk_energy.len())
            .filter(|&c| self.chunk_energy[c].breaks > 0)
            .map(|c| self.chunk_range(c))
            .collect()
    }

    /// Energies of the last evaluation: per chunk in pair order, the chunks' sums exactly
    /// (`reduce::ExactSum`).
    pub fn energy(&self) -> PairEnergy {
        Self::energy_of(&self.energy_sums(|_| true))
    }

    /// The exact sums (bond, contact, friction) over the chunks whose first particle `i`
    /// passes `counted` (a split run counts the chunks of the particles it owns).
    pub fn energy_sums(&self, counted: impl Fn(usize) -> bool) -> crate::reduce::ExactSums<3> {
        let mut s = crate::reduce::ExactSums::<3>::default();
        for (c, e) in self.chunk_energy.iter().enumerate() {
            let first = self.chunks[c] as usize;
            if counted(self.i[first] as usize) {
                s.add([e.bond, e.contact, e.friction_dissipated]);
            }
        }
        s
    }

    /// The energies of `energy_sums`' totals.
    pub fn energy_of(s: &crate::reduce::ExactSums<3>) -> PairEnergy {
        let [bond, contact, friction_dissipated] = s.values();
        PairEnergy {
            bond,
            contact,
            friction_dissipated,
            ..Default::default()
        }
    }
}

/// The run holding pair `k`, of runs starting at `run_start` (`ParallelPlan`).
fn run_of(run_start: &[usize], k: usize) -> usize {
    run_start.partition_point(|&s| s <= k) - 1
}

/// Where the runs `r..` of a parallel force pass begin and end (`ParallelPlan`).
#[derive(Clone, Copy)]
struct RunBounds<'a> {
    pairs: &'a [usize],
    chunks: &'a [usize],
}

/// The per-pair and per-chunk arrays a run writes, for its pairs and chunks.
struct RunWork<'a, D: Dim> {
    shear: &'a mut [D::V],
    event: &'a mut [PairEvent],
    energy: &'a mut [PairEnergy],
}

/// Calls `visit(r, work, run)` for every run in parallel, each with its own stretch of
/// `work`: the runs are of unequal lengths (whole chunks), so the arrays are cut at their
/// bounds (`chunks::split_join`).
fn for_each_run<D: Dim, F>(bounds: RunBounds, work: RunWork<D>, runs: &mut [Run<D>], visit: &F)
where
    F: Fn(usize, RunWork<D>, &mut Run<D>) + Sync,
{
    crate::chunks::split_join(
        0..runs.len(),
        1,
        (work, runs),
        &|(w, runs): (RunWork<D>, &mut [Run<D>]), lo, mid| {
            let pairs = bounds.pairs[mid] - bounds.pairs[lo];
            let chunks = bounds.chunks[mid] - bounds.chunks[lo];
            let (s0, s1) = w.shear.split_at_mut(pairs);
            let (e0, e1) = w.event.split_at_mut(pairs);
            let (g0, g1) = w.energy.split_at_mut(chunks);
            let (r0, r1) = runs.split_at_mut(mid - lo);
            let half = |shear, event, energy| RunWork {
                shear,
                event,
                energy,
            };
            ((half(s0, e0, g0), r0), (half(s1, e1, g1), r1))
        },
        &|r, (w, runs)| visit(r.start, w, &mut runs[0]),
    );
}

/// What the pair loop reads of the particles.
pub struct Kinematics<'a, D: Dim> {
    pub x: &'a [D::V],
    pub v: &'a [D::V],
    pub w: &'a [D::A],
    pub rot: &'a [D::R],
    pub radius: &'a [f64],
    pub species: &'a [u8],
}

impl<'a, D: Dim> Kinematics<'a, D> {
    /// The particles' motion as the pair computations read it.
    pub fn of(p: &'a super::particles::Particles<D>) -> Self {
        Self {
            x: &p.x,
            v: &p.v,
            w: &p.w,
            rot: &p.rot,
            radius: &p.radius,
            species: &p.species,
        }
    }
}

/// The adjacency (CSR) of the pairs `(i[k], j[k])` over `n_particles`: `(offsets, refs)`,
/// particle p's pairs `refs[offsets[p]..offsets[p+1]]` as `2*pair + side` (side 0: p is i,
/// side 1: p is j), in increasing pair order.
pub fn adjacency(i: &[u32], j: &[u32], n_particles: usize) -> (Vec<u32>, Vec<u32>) {
    let n = i.len();
    let mut offsets = vec![0u32; n_particles + 1];
    for k in 0..n {
        offsets[i[k] as usize + 1] += 1;
        offsets[j[k] as usize + 1] += 1;
    }
    for p in 0..n_particles {
        offsets[p + 1] += offsets[p];
    }
    let mut refs = vec![0u32; 2 * n];
    let mut fill: Vec<u32> = offsets[..n_particles].to_vec();
    for k in 0..n {
        let (pi, pj) = (i[k] as usize, j[k] as usize);
        refs[fill[pi] as usize] = 2 * k as u32;
        fill[pi] += 1;
        refs[fill[pj] as usize] = 2 * k as u32 + 1;
        fill[pj] += 1;
    }
    (offsets, refs)
}

/// A stretch of the pair list, `start..start + shear.len()` in whole chunks (`chunks` their
/// bounds in the whole list, one more than `energy`, their sums), with the list's index
/// arrays whole.
struct PairsCut<'a, D: Dim> {
    start: usize,
    chunks: &'a [u32],
    i: &'a [u32],
    j: &'a [u32],
    bond: &'a [u32],
    weight: &'a [f64],
    shear: &'a mut [D::V],
    event: &'a mut [PairEvent],
    energy: &'a mut [PairEnergy],
}

/// Where a stretch's forces go: the sums `f`, `t` of particles `first..`, except a side
/// flagged in `side` (bit 0: i, bit 1: j; `side` empty: none), whose pair writes its force
/// to `slots[slot[k]]` instead (`ParallelPlan`).
struct RunSums<'a, D: Dim> {
    f: &'a mut [D::V],
    t: &'a mut [D::A],
    first: usize,
    side: &'a [u8],
    slot: &'a [u32],
    slots: &'a mut [PairForce<D>],
}

/// Evaluates the pairs of `cut` in order (eqs. 19-24) and adds each force into `sums`: a
/// particle's contributions arrive in increasing pair order, the one order in which lithos
/// sums them on any number of threads. Energies are summed per chunk, in pair order.
///
/// A chunk goes in spans of `lanes::BLOCK` pairs: the span's plain contacts (unbonded,
/// overlapping, of the law of its first) are staged and evaluated together in SIMD registers
/// (`lanes`), then every pair of the span is added in order, the others evaluated there by
/// `pair_force`; the same bits as evaluating every pair by `pair_force`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sum_pairs<D: Dim>(
    kin: &Kinematics<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    domain: &Domain,
    dt: f64,
    level: Option<Level>,
    mut cut: PairsCut<D>,
    mut sums: RunSums<D>,
) {
    let mut block = Block::default();
    for c in 0..cut.energy.len() {
        let local = cut.chunks[c] as usize - cut.start..cut.chunks[c + 1] as usize - cut.start;
        // a chunk of mostly bonded pairs has few plain contacts to stage (counted only when
        // the lanes are on)
        let g = cut.start + local.start..cut.start + local.end;
        let few_bonds = || 4 * cut.bond[g].iter().filter(|&&b| b != NO_BOND).count() < local.len();
        cut.energy[c] = match level.filter(|_| few_bonds()) {
            Some(level) => sum_chunk_in_lanes(
                kin, bonds, laws, domain, dt, level, &mut cut, &mut sums, local, &mut block,
            ),
            None => sum_chunk(kin, bonds, laws, domain, dt, &mut cut, &mut sums, local),
        };
    }
}

/// The pairs `local` of `cut` one at a time, their energies summed.
// The kernel's loop state is unpacked into locals before the loop: read through a struct in
// the loop the kernel's inputs cost 7 % (the compiler then reloads them).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sum_chunk<D: Dim>(
    kin: &Kinematics<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    domain: &Domain,
    dt: f64,
    cut: &mut PairsCut<D>,
    sums: &mut RunSums<D>,
    local: std::ops::Range<usize>,
) -> PairEnergy {
    let (pi, pj, pb, weight) = (cut.i, cut.j, cut.bond, cut.weight);
    let (shear, event) = (&mut *cut.shear, &mut *cut.event);
    let (f, t, first) = (&mut *sums.f, &mut *sums.t, sums.first);
    let (side, slot, slots) = (sums.side, sums.slot, &mut *sums.slots);
    let mut e = PairEnergy::default();
    let g0 = cut.start + local.start;
    let g = g0..g0 + local.len();
    for (k, (((sh, ev), &i), (&j, &b))) in shear[local.clone()]
        .iter_mut()
        .zip(event[local].iter_mut())
        .zip(&pi[g.clone()])
        .zip(pj[g.clone()].iter().zip(&pb[g]))
        .enumerate()
    {
        let q = g0 + k;
        let wgt = weight.get(q).copied().unwrap_or(1.0);
        let o = pair_force(kin, bonds, laws, domain, dt, i, j, b, sh, ev, wgt, &mut e);
        let flags = side.get(q).copied().unwrap_or(0);
        add_pair(q, i, j, flags, &o, f, t, first, slot, slots);
    }
    e
}

/// The same in spans of `BLOCK` pairs: the span's plain contacts of one law (that of its
/// first, the others left to `pair_force`) staged in `block` and evaluated at `level`, then
/// every pair added in order.
/// Compiled on its own, so that the one-at-a-time loop of bonded chunks keeps its code.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn sum_chunk_in_lanes<D: Dim>(
    kin: &Kinematics<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    domain: &Domain,
    dt: f64,
    level: Level,
    cut: &mut PairsCut<D>,
    sums: &mut RunSums<D>,
    local: std::ops::Range<usize>,
    block: &mut Block,
) -> PairEnergy {
    let (start, pi, pj, pb, weight) = (cut.start, cut.i, cut.j, cut.bond, cut.weight);
    let (shear, event) = (&mut *cut.shear, &mut *cut.event);
    let (f, t, first) = (&mut *sums.f, &mut *sums.t, sums.first);
    let (side, slot, slots) = (sums.side, sums.slot, &mut *sums.slots);
    let mut e = PairEnergy::default();
    let end = local.end;
    for span in local.step_by(BLOCK) {
        let span = span..(span + BLOCK).min(end);
        // stage the span's plain contacts
        let mut kind = [NOTHING; BLOCK];
        block.len = 0;
        // the block's one law: the table's only one, or the span's first contact's
        let mut law = laws.only_law();
        let one_law = law.is_some();
        for (k, kd) in span.clone().zip(kind.iter_mut()) {
            let q = start + k;
            // an intact bond is `pair_force`'s; a broken one's pair is a contact
            let b = pb[q];
            if b != NO_BOND && bonds[b as usize].intact {
                *kd = SCALAR;
                continue;
            }
            let (i, j) = (pi[q] as usize, pj[q] as usize);
            let branch = domain.delta::<D>(kin.x[i], kin.x[j]);
            let touch = kin.radius[i] + kin.radius[j];
            let d2 = branch.norm2();
            if b != NO_BOND && d2 >= touch * touch {
                // apart by the squares: `pair_force` decides by the rounded distance
                *kd = SCALAR;
            } else if d2 < touch * touch {
                if !one_law {
                    let own = laws.for_pair(kin.species, i, j);
                    if !std::ptr::eq(*law.get_or_insert(own), own) {
                        *kd = SCALAR;
                        continue;
                    }
                }
                let wgt = weight.get(q).copied().unwrap_or(1.0);
                *kd = block.push::<D>(
                    branch,
                    d2,
                    touch,
                    (kin.radius[i], kin.radius[j]),
                    (kin.v[i], kin.v[j]),
                    (kin.w[i], kin.w[j]),
                    shear[k],
                    wgt,
                ) as u8;
            } else if shear[k] != D::V::zero() {
                *kd = SCALAR;
            }
        }
        if let Some(law) = law {
            block.eval::<D>(law, dt, level);
        }
        // add the span's pairs in order
        for (k, &kd) in span.zip(kind.iter()) {
            let q = start + k;
            let (i, j) = (pi[q], pj[q]);
            let flags = side.get(q).copied().unwrap_or(0);
            let m = kd as usize;
            let o = if kd == NOTHING {
                // apart, no spring: no force (adding a zero would not change a sum)
                event[k] = PairEvent::None;
                if flags == 0 {
                    continue;
                }
                PairForce::default()
            } else if m < BLOCK && block.ok[m] {
                event[k] = PairEvent::None;
                shear[k] = block.shear::<D>(m);
                e.contact += block.energy[m];
                e.friction_dissipated += block.dissipated[m];
                block.force::<D>(m)
            } else {
                let wgt = weight.get(q).copied().unwrap_or(1.0);
                let (sh, ev) = (&mut shear[k], &mut event[k]);
                pair_force(
                    kin, bonds, laws, domain, dt, i, j, pb[q], sh, ev, wgt, &mut e,
                )
            };
            add_pair(q, i, j, flags, &o, f, t, first, slot, slots);
        }
    }
    e
}

/// A span's pair with nothing to stage, and one `pair_force` evaluates (`sum_pairs`).
const NOTHING: u8 = u8::MAX;
const SCALAR: u8 = u8::MAX - 1;

/// Adds pair `q`'s force `o` into the run's sums, or for a side flagged shared in `flags`
/// writes it to the pair's slot (`ParallelPlan`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_pair<D: Dim>(
    q: usize,
    i: u32,
    j: u32,
    flags: u8,
    o: &PairForce<D>,
    f: &mut [D::V],
    t: &mut [D::A],
    first: usize,
    slot: &[u32],
    slots: &mut [PairForce<D>],
) {
    if flags & 1 == 0 {
        let p = i as usize - first;
        f[p] -= o.f;
        t[p] += o.ti;
    }
    if flags & 2 == 0 {
        let p = j as usize - first;
        f[p] += o.f;
        t[p] += o.tj;
    }
    if flags != 0 {
        slots[slot[q] as usize] = *o;
    }
}

/// Velocity of j's contact point relative to i's, at v^(n-1/2):
/// `w_j x (-s_j n) - w_i x (s_i n) = -(s_j w_j + s_i w_i) x n` added to `v_j - v_i`.
#[inline(always)]
fn contact_velocity<D: Dim>(p: &Kinematics<D>, g: &PairGeometry<D>, i: usize, j: usize) -> D::V {
    p.v[j] - p.v[i] - D::ang_cross(p.w[j] * g.s_j + p.w[i] * g.s_i, g.n)
}

/// A contact that opened this step: its tangential spring is booked as friction
/// (`opening_dissipation`) and cleared.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn book_opening<D: Dim>(
    p: &Kinematics<D>,
    g: &PairGeometry<D>,
    i: usize,
    j: usize,
    law: &ContactLaw,
    dt: f64,
    wgt: f64,
    sh: &mut D::V,
    e: &mut PairEnergy,
) {
    let v_rel = contact_velocity(p, g, i, j);
    e.friction_dissipated += wgt * opening_dissipation::<D>(law, g.n, *sh, v_rel, dt);
    *sh = D::V::zero();
}

/// Force and torques of one pair at x^n: an intact bond (total form, eqs. 20-23) or an
/// unbonded contact (eqs. 20, 21, 24), times the pair's weight `wgt` (1 but in a coupling's
/// overlap zone). Updates the pair's tangential spring and flags a breakage in `ev` (judged
/// on the unweighted force: the bond's strength is that of the material); adds the pair's
/// weighted energies to `e`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_force<D: Dim>(
    p: &Kinematics<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    domain: &Domain,
    dt: f64,
    i: u32,
    j: u32,
    b: u32,
    sh: &mut D::V,
    ev: &mut PairEvent,
    wgt: f64,
    e: &mut PairEnergy,
) -> PairForce<D> {
    let (i, j) = (i as usize, j as usize);
    *ev = PairEvent::None;
    let branch = domain.delta::<D>(p.x[i], p.x[j]);
    let touch = p.radius[i] + p.radius[j];
    let d2 = branch.norm2();
    if b == NO_BOND && d2 >= touch * touch {
        // listed neighbours not in contact (the common case): no force
        // (most such pairs have no spring left: no store for them)
        if *sh != D::V::zero() {
            let g = PairGeometry::<D>::with_norm2(branch, d2, p.radius[i], p.radius[j]);
            let law = laws.for_pair(p.species, i, j);
            book_opening(p, &g, i, j, law, dt, wgt, sh, e);
        }
        return PairForce::default();
    }
    let law = laws.for_pair(p.species, i, j);
    let g = PairGeometry::<D>::with_norm2(branch, d2, p.radius[i], p.radius[j]);
    let mut breaking = false;
    if b != NO_BOND {
        let bond = &bonds[b as usize];
        if bond.intact {
            let mut opened = false;
            if let BondModel::FlatJoint(fj) = bonds.model(bond) {
                // a flat joint stays the pair's law through its elements' breaks
                let (s, st) = fj.step(
                    bond,
                    &bonds.joints,
                    &g,
                    p.rot[i],
                    p.rot[j],
                    p.radius[i],
                    p.radius[j],
                    (p.v[i], p.v[j], p.w[i], p.w[j]),
                    dt,
                    !bond.unbreakable,
                );
                e.friction_dissipated += wgt * st.dissipated;
                if st.event != PairEvent::JointOpened {
                    e.bond += wgt * s.energy;
                    if st.event != PairEvent::None {
                        *ev = st.event;
                        e.breaks += 1;
                    }
                    return PairForce {
                        f: s.f * wgt,
                        ti: s.ti * wgt,
                        tj: s.tj * wgt,
                    };
                }
                // fully open: an ordinary contact from this step on, as a broken bond's
                *ev = PairEvent::JointOpened;
                e.breaks += 1;
                *sh = D::V::zero();
                opened = true;
            }
            if !opened {
                let s = bonds.state(bond, &g, p.rot[i], p.rot[j], p.radius[i], p.radius[j]);
                let event = bonds.failure(bond, &s);
                if event == PairEvent::None {
                    e.bond += wgt * s.energy;
                    return PairForce {
                        f: s.f * wgt,
                        ti: s.ti * wgt,
                        tj: s.tj * wgt,
                    };
                }
                *ev = event;
                e.breaks += 1;
                // The broken pair is an ordinary contact from this step on; its tangential
                // spring starts from the bond's, capped by friction.
                let r_star = effective_radius(p.radius[i], p.radius[j]);
                *sh = capped_shear::<D>(law, touch - g.dist, r_star, s.ut);
            }
            breaking = true;
        }
    }
    let overlap = touch - g.dist;
    if overlap <= 0.0 {
        if breaking {
            *sh = D::V::zero();
        } else if *sh != D::V::zero() {
            // a broken bond's contact that opened
            book_opening(p, &g, i, j, law, dt, wgt, sh, e);
        }
        return PairForce::default();
    }
    let (v_rel, twist) = if breaking {
        (D::V::zero(), 0.0)
    } else {
        (
            contact_velocity(p, &g, i, j),
            0.5 * (D::ang_along(p.w[i], g.n) + D::ang_along(p.w[j], g.n)),
        )
    };
    let r_star = effective_radius(p.radius[i], p.radius[j]);
    let r = frictional_contact::<D>(law, g.n, overlap, r_star, v_rel, twist, dt, sh);
    let (ti, tj) = g.torques(r.f);
    e.contact += wgt * r.energy;
    e.friction_dissipated += wgt * r.dissipated;
    PairForce {
        f: r.f * wgt,
        ti: ti * wgt,
        tj: tj * wgt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};
    use glam::DVec2;
    use rand::{RngExt, SeedableRng};

    /// The force pass on `threads` threads (one: the serial pass), unbounded domain.
    fn force_pass<D: Dim>(
        p: &mut Pairs<D>,
        threads: usize,
        kin: &Kinematics<D>,
        bonds: &Bonds<D>,
        laws: &ContactTable,
        dt: f64,
        (f, t): (&mut [D::V], &mut [D::A]),
    ) {
        let domain = Domain::default();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            if threads == 1 {
                p.compute_forces_serial(kin, bonds, laws, &domain, dt, f, t);
            } else {
                p.compute_forces(kin, bonds, laws, &domain, dt, f, t);
            }
        });
    }

    /// A cluster of particles with every pair closer than 2.3 radii listed: in contact or
    /// apart, springs zero, small, tilted off the tangent plane or past friction, spins up
    /// to twists beyond the series' range, a pair of coincident centres, and (with
    /// `weighted`) coupling weights, one species or two (of different laws, mixed, at
    /// random). The vectorised pass at every level this CPU has, on one thread and on two,
    /// gives the bits of the pass that evaluates each pair alone.
    fn lanes_match_the_scalar_pass<D: Dim>(laws: ContactTable, weighted: bool) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let n = 600;
        let side = if D::D == 2 { 24.0 } else { 7.5 };
        let mut x: Vec<D::V> = (0..n)
            .map(|_| D::v_from(&[0.0; 3].map(|_: f64| rng.random::<f64>() * side)[..D::D]))
            .collect();
        x[1] = x[0]; // coincident centres
        let radius: Vec<f64> = (0..n).map(|_| 0.5 + 0.05 * rng.random::<f64>()).collect();
        let v: Vec<D::V> = (0..n)
            .map(|_| D::v_from(&[0.0; 3].map(|_: f64| rng.random::<f64>() - 0.5)[..D::D]))
            .collect();
        // spins: most small, some large enough that twist dt passes the series' 1e-4
        let w: Vec<D::A> = (0..n)
            .map(|k| {
                let s = if k % 7 == 0 { 3e3 } else { 1.0 };
                D::a_from(&[0.0; 3].map(|_: f64| s * (rng.random::<f64>() - 0.5))[..D::DR])
            })
            .collect();
        let (mut i, mut j) = (vec![], vec![]);
        for a in 0..n {
            for b in a + 1..n {
                if (x[b] - x[a]).norm() < 2.3 * 0.5 {
                    i.push(a as u32);
                    j.push(b as u32);
                }
            }
        }
        let bonds = Bonds::<D>::default();
        let mut pairs = Pairs::<D>::default();
        pairs.rebuild(&i, &j, &bonds, n);
        assert!(pairs.len() > 2 * CHUNK, "{} pairs", pairs.len());
        // springs in the tangent plane but for a normal part of relative size `tilt`: most
        // as a step leaves them (x = tilt^2 well below the series' 1e-6), some far off it
        let mut kinds = [0usize; 4];
        for (k, sh) in pairs.shear.iter_mut().enumerate() {
            let scale = [0.0, 1e-6, 1e-4, 1e-2, 1e-5][k % 5];
            let tilt = [1e-5, 1e-5, 3e-4, 0.3, 2.0][(k / 5) % 5];
            let r = D::v_from(&[0.0; 3].map(|_: f64| rng.random::<f64>() - 0.5)[..D::D]);
            let (a, b) = (x[pairs.i[k] as usize], x[pairs.j[k] as usize]);
            let d = b - a;
            let nrm = if d.norm2() > 0.0 {
                d * (1.0 / d.norm())
            } else {
                d
            };
            let t = r - nrm * r.dot(nrm);
            *sh = (t + nrm * (tilt * t.norm())) * scale;
            let touching = d.norm() < radius[pairs.i[k] as usize] + radius[pairs.j[k] as usize];
            kinds[match (touching, scale > 0.0, tilt < 1e-3) {
                (false, true, _) => 0, // apart with a spring: booked as friction
                (true, true, true) => 1,
                (true, true, false) => 2,
                _ => 3,
            }] += 1;
        }
        assert!(kinds.iter().all(|&c| c > 10), "{kinds:?}");
        if weighted {
            pairs.weight = (0..pairs.len()).map(|_| rng.random::<f64>()).collect();
        }
        let rot = vec![D::rot_identity(); n];
        let species: Vec<u8> = (0..n)
            .map(|_| rng.random_range(0..laws.len() as u8))
            .collect();
        let kin = Kinematics::<D> {
            x: &x,
            v: &v,
            w: &w,
            rot: &rot,
            radius: &radius,
            species: &species,
        };
        let dt = 1e-7;
        let run = |level: Option<Level>, threads: usize| {
            let mut p = pairs.clone();
            p.ensure_scratch();
            p.use_lanes(level);
            let (mut f, mut t) = (vec![D::V::zero(); n], vec![D::A::zero(); n]);
            force_pass(&mut p, threads, &kin, &bonds, &laws, dt, (&mut f, &mut t));
            let e = p.energy();
            let mut bits: Vec<u64> = vec![e.contact.to_bits(), e.friction_dissipated.to_bits()];
            for q in 0..n {
                bits.extend(f[q].to3().map(f64::to_bits));
                bits.extend(t[q].to3().map(f64::to_bits));
            }
            for sh in &p.shear {
                bits.extend(sh.to3().map(f64::to_bits));
            }
            (bits, e)
        };
        let (want, e) = run(None, 1);
        // the cases the pass must hand back or select are there
        assert!(e.contact > 0.0 && e.friction_dissipated > 0.0, "{e:?}");
        for level in Level::available() {
            for threads in [1, 2, 3] {
                let (got, _) = run(Some(level), threads);
                let diff = want.iter().zip(&got).filter(|(a, b)| a != b).count();
                assert_eq!(
                    diff, 0,
                    "{level:?}, {threads} threads: {diff} values differ"
                );
            }
        }
    }

    #[test]
    fn lanes_match_the_scalar_pass_2d_linear() {
        let law = ContactLaw::linear(1e6, 4e5, 0.5);
        lanes_match_the_scalar_pass::<D2>(ContactTable::single(law), false);
    }

    #[test]
    fn lanes_match_the_scalar_pass_2d_two_species() {
        let (a, b) = (
            ContactLaw::linear(1e6, 4e5, 0.5),
            ContactLaw::linear(3e6, 1e6, 0.3),
        );
        let laws = ContactTable::new(&[("a".into(), a), ("b".into(), b)], &[]).unwrap();
        lanes_match_the_scalar_pass::<D2>(laws, true);
    }

    #[test]
    fn lanes_match_the_scalar_pass_3d_linear_weighted() {
        let law = ContactLaw::linear(1e6, 4e5, 0.5);
        lanes_match_the_scalar_pass::<D3>(ContactTable::single(law), true);
    }

    #[test]
    fn lanes_match_the_scalar_pass_3d_hertz() {
        let law = ContactLaw::hertz_mindlin(7e10, 0.25, 0.3, 0.01);
        lanes_match_the_scalar_pass::<D3>(ContactTable::single(law), false);
    }

    /// A chunk of pairs holds pairs of one chunk of particles, counted from its first pair:
    /// a list without the pairs of the first chunk of particles (as a process that does not
    /// hold it lists them) gives every other chunk the same pairs and the same energies to the
    /// bit, on one thread and on three.
    #[test]
    fn a_chunks_energies_depend_on_its_particle_chunks_pairs_alone() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let n = 4 * CHUNK;
        let mut particles = crate::dem::particles::Particles::<D2>::default();
        for _ in 0..n {
            let x = DVec2::new(rng.random::<f64>() * 30.0, rng.random::<f64>() * 30.0);
            let k = particles.push(x, 0.5, 2600.0, false);
            particles.v[k] = DVec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
        }
        let kin = Kinematics::of(&particles);
        let x = &particles.x;
        let (mut i, mut j) = (vec![], vec![]);
        for a in 0..n {
            for b in a + 1..n {
                if (x[b] - x[a]).length() < 1.5 {
                    i.push(a as u32);
                    j.push(b as u32);
                }
            }
        }
        let laws = ContactTable::single(ContactLaw::linear(1e6, 4e5, 0.5));
        let bonds = Bonds::<D2>::default();
        // the chunks' energies, keyed by (particle chunk, ordinal within it)
        let chunk_energies = |keep: &dyn Fn(u32) -> bool, threads: usize| {
            let (si, sj): (Vec<u32>, Vec<u32>) = i
                .iter()
                .zip(&j)
                .filter(|(a, _)| keep(**a))
                .map(|(a, b)| (*a, *b))
                .unzip();
            let mut p = Pairs::<D2>::default();
            p.rebuild(&si, &sj, &bonds, n);
            // springs from the pair's own particles, whoever lists it
            for k in 0..p.len() {
                let (a, b) = (p.i[k] as usize, p.j[k] as usize);
                p.shear[k] = (x[b] - x[a]).perp() * 1e-3;
            }
            let (mut f, mut t) = (vec![DVec2::ZERO; n], vec![0.0; n]);
            force_pass(&mut p, threads, &kin, &bonds, &laws, 1e-6, (&mut f, &mut t));
            let mut out = std::collections::BTreeMap::new();
            for c in 0..p.chunk_energy.len() {
                let r = p.chunk_range(c);
                assert!(r.len() <= CHUNK && !r.is_empty());
                let pc = p.i[r.start] as usize / CHUNK;
                assert_eq!(p.i[r.end - 1] as usize / CHUNK, pc, "chunk {c} straddles");
                let ordinal = out.keys().filter(|(q, _)| *q == pc).count();
                let e = p.chunk_energy[c];
                out.insert(
                    (pc, ordinal),
                    [e.contact, e.friction_dissipated].map(f64::to_bits),
                );
            }
            out
        };
        let all = chunk_energies(&|_| true, 1);
        let first = CHUNK as u32;
        assert!(
            all.keys().filter(|(pc, _)| *pc == 1).count() >= 2,
            "{:?}",
            all.keys()
        );
        // energies to compare: most chunks have contacts and opening springs (a chunk's last
        // few pairs may have none)
        let live = all.values().filter(|e| e[0] != 0 && e[1] != 0).count();
        assert!(2 * live > all.len(), "{live} of {}", all.len());
        for threads in [1, 3] {
            let rest = chunk_energies(&|a| a >= first, threads);
            let want: std::collections::BTreeMap<_, _> = all
                .iter()
                .filter(|(k, _)| k.0 >= 1)
                .map(|(k, v)| (*k, *v))
                .collect();
            assert_eq!(rest, want, "{threads} threads");
        }
    }

    /// A chain of particles, pair k joining k and k + 1, split into two runs: only the
    /// particle at the runs' seam has pairs in both, so it alone is shared; the others are
    /// their run's own, in spans that cover them.
    #[test]
    fn the_runs_share_only_the_particles_at_their_seams() {
        let n = 3 * CHUNK; // pairs: three chunks, runs of two chunks
        let (i, j): (Vec<u32>, Vec<u32>) = (0..n as u32).map(|k| (k, k + 1)).unzip();
        let mut p = Pairs::<D2>::default();
        p.rebuild(&i, &j, &Bonds::default(), n + 1);
        p.plan_runs(2);
        let seam = 2 * CHUNK; // pair 2 CHUNK - 1 ends at it, pair 2 CHUNK starts at it
        assert_eq!(p.plan.run_start, vec![0, 2 * CHUNK, n]);
        for (q, &o) in p.plan.owner.iter().enumerate() {
            let want = match q {
                _ if q == seam => SHARED,
                _ if q < seam => 0,
                _ => 1,
            };
            assert_eq!(o, want, "particle {q}");
        }
        let flagged: Vec<(usize, u8)> = (0..n)
            .filter(|&k| p.plan.side[k] != 0)
            .map(|k| (k, p.plan.side[k]))
            .collect();
        assert_eq!(flagged, vec![(seam - 1, 2), (seam, 1)]);
        let runs = &p.plan.runs;
        assert_eq!((runs[0].first, runs[0].f.len()), (0, seam));
        assert_eq!(
            (runs[1].first, runs[1].f.len()),
            (seam + 1, n + 1 - (seam + 1))
        );
        // the seam's two pairs hold the only slots, one in each run
        assert_eq!((runs[0].slots.len(), runs[1].slots.len()), (1, 1));
        assert_eq!((p.plan.slot[seam - 1], p.plan.slot[seam]), (0, 0));
        // one run: nothing shared
        p.plan_runs(1);
        assert!(p.plan.owner.iter().all(|&o| o == 0) && p.plan.side.iter().all(|&s| s == 0));
    }
}
