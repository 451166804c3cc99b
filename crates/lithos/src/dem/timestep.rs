//! The critical time step, eqs. (16)-(18), as a guaranteed bound.
//!
//! Central difference is stable for `dt <= 2 / omega_max`, omega_max^2 the largest eigenvalue
//! of `M^-1/2 K M^-1/2` over all translational and rotational degrees of freedom. A
//! per-contact estimate is not a bound (on a hexagonal lattice it is about twice too large),
//! so lithos bounds the eigenvalue by the block Gershgorin theorem: with one block per
//! particle's translation and one per its rotation,
//! `lambda_max <= max_a sum_b ||A_ab||_2`, `A = M^-1/2 K M^-1/2`.
//!
//! A pair with normal `n`, stiffnesses `k_n, k_t` and contact-point distances `s_i, s_j`
//! contributes (docs/theory.md derives it):
//! - diagonal: translation `D = k_t I + (k_n - k_t) n n^T`, rotation `k_t s_i^2 (I - n n^T)`
//!   (2D: `k_t s_i^2`), translation-rotation coupling `k_t s_i [n]x` (summed over the pairs
//!   before taking norms: on a symmetric lattice they cancel);
//! - off-diagonal norms: `max(k_n, k_t)` (u-u), `k_t s_j` (u_i-theta_j), `k_t s_i` (theta_i-u_j),
//!   `k_t s_i s_j` (theta-theta).
//!
//! Every listed pair counts, touching or not (any of them may touch before the next rebuild),
//! intact bonds with the bond's stiffness, the rest with the contact law's; walls and tools
//! add diagonal terms. Prescribed and fixed particles are not degrees of freedom: their
//! off-diagonal blocks drop out.

use super::contact::{effective_radius, Bonds, ContactLaw};
use super::pairs::{Pairs, NO_BOND};
use super::particles::{Motion, Particles};
use super::species::ContactTable;
use super::tool::Tool;
use super::walls::Wall;
use crate::math::{Dim, Vector};
use rayon::prelude::*;

/// Row sums of one block (a particle's translation or rotation, or a node's translation).
#[derive(Clone, Copy, Default)]
struct Rows {
    /// Symmetric 3x3 diagonal block (xx, yy, zz, xy, xz, yz); a 2D rotation in slot 0.
    diag: [f64; 6],
    /// Sum of k_t s n (translation-rotation coupling of a free particle with itself; kept in
    /// its translation row, used for both of its rows).
    coupling: [f64; 3],
    /// Sum of the off-diagonal block norms, each over sqrt(m_X m_Y).
    off: f64,
}

fn add_sym(m: &mut [f64; 6], a: f64, b: f64, n: [f64; 3]) {
    // a I + b n n^T
    m[0] += a + b * n[0] * n[0];
    m[1] += a + b * n[1] * n[1];
    m[2] += a + b * n[2] * n[2];
    m[3] += b * n[0] * n[1];
    m[4] += b * n[0] * n[2];
    m[5] += b * n[1] * n[2];
}

/// Upper bound on the spectral radius of a symmetric 3x3 block: its largest absolute row sum.
pub(crate) fn sym_norm_bound(m: &[f64; 6], d: usize) -> f64 {
    if d == 2 {
        let r0 = m[0].abs() + m[3].abs();
        let r1 = m[3].abs() + m[1].abs();
        return r0.max(r1);
    }
    let r0 = m[0].abs() + m[3].abs() + m[4].abs();
    let r1 = m[3].abs() + m[1].abs() + m[5].abs();
    let r2 = m[4].abs() + m[5].abs() + m[2].abs();
    r0.max(r1).max(r2)
}

/// Where a particle's translation is a degree of freedom of the bound.
#[derive(Clone, Copy)]
pub enum Translation<'a> {
    /// Its own block (a free particle).
    Own,
    /// Extra degrees of freedom with weights (a particle constrained to an outside body's
    /// nodes: the coupling's interpolation, eq. 72).
    Nodes(&'a [u32], &'a [f64]),
    /// None (fixed, prescribed).
    None,
}

/// Degrees of freedom beyond the particles' own, given by whoever constrains them (the
/// coupling: `coupling::Coupling::omega_max_squared`): nodes with their (augmented) masses,
/// where each constrained particle's translation goes, and the nodes' stiffness blocks.
pub struct ExtraDofs<'a> {
    pub node_mass: &'a [f64],
    pub translation: &'a (dyn Fn(usize) -> Translation<'a> + Sync),
    /// Calls `visit(a, b, block)` for every nodal stiffness block K_ab (d x d, row-major
    /// in a 3x3) of every element; `a == b` for the diagonal ones.
    pub elements: &'a (dyn Fn(&mut BlockVisitor) + Sync),
}

/// What `ExtraDofs::elements` calls per nodal block: `(a, b, K_ab)`. A plain closure type, so
/// that the discrete elements need nothing of the finite elements' code (the coupling passes
/// the solid's own iteration, which has the same signature).
pub type BlockVisitor<'a> = dyn FnMut(usize, usize, &[[f64; 3]; 3]) + 'a;

/// Guaranteed upper bound on omega_max^2 of the particle network, or, with `coupled`, of the
/// network extended by the extra degrees of freedom (the coupled system of particles and
/// nodes, the constrained particles eliminated, eq. 86): block Gershgorin over free particles' translations and rotations,
/// constrained particles' rotations and the nodes, with the pairs' blocks mapped through the
/// shape functions and the elements' blocks added.
///
/// With no free particle (and no coupling) the bound is taken as if all particles were free,
/// so that a run of driven particles only still gets a step that would resolve their contacts.
#[allow(clippy::too_many_arguments)]
pub fn omega_max_squared<D: Dim>(
    p: &Particles<D>,
    pairs: &Pairs<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    walls: &[Wall<D>],
    tools: &[Tool<D>],
    domain: &super::grid::Domain,
    coupled: Option<&ExtraDofs>,
    rows: &RowSelection,
) -> f64 {
    let lam = (rows.all_max)(bound(
        p, pairs, bonds, laws, walls, tools, domain, false, coupled, rows.held,
    ));
    if lam > 0.0 || coupled.is_some() {
        lam
    } else {
        (rows.all_max)(bound(
            p, pairs, bonds, laws, walls, tools, domain, true, None, rows.held,
        ))
    }
}

/// Whose rows the bound takes (`held`: a split run's own particles, not its ghosts, whose
/// rows miss the pairs it does not hold; none: every particle), and how the ranks' maxima
/// are merged (`all_max`; the identity on one process).
pub struct RowSelection<'a> {
    pub held: Option<&'a [bool]>,
    pub all_max: &'a (dyn Fn(f64) -> f64 + Sync),
}

impl RowSelection<'static> {
    /// Every particle's rows, on one process.
    pub const ALL: RowSelection<'static> = RowSelection {
        held: None,
        all_max: &|x| x,
    };
}

#[allow(clippy::too_many_arguments)]
fn bound<D: Dim>(
    p: &Particles<D>,
    pairs: &Pairs<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    walls: &[Wall<D>],
    tools: &[Tool<D>],
    domain: &super::grid::Domain,
    all_free: bool,
    coupled: Option<&ExtraDofs>,
    held: Option<&[bool]>,
) -> f64 {
    let held = |a: usize| held.is_none_or(|h| h[a]);
    // Rows are summed particle by particle, each from its own pairs (the list's adjacency)
    // and rigid contacts, and taken into the maximum at once: only the nodes' rows are kept
    // for the whole pass. (A row for every particle's translation and rotation, 160 B a
    // particle, was the peak of a run's memory, at every rebuild.) Each row receives its
    // terms in the order of the whole-list pass it replaced: pairs in list order, then walls,
    // then tools.
    let n = p.len();
    let nn = coupled.map_or(0, |c| c.node_mass.len());
    let local;
    let (offsets, refs) = if pairs.adjacency_is_current(n) {
        (&pairs.offsets, &pairs.refs)
    } else {
        // a list changed without its adjacency (not by `rebuild` or `renumber`)
        local = super::pairs::adjacency(&pairs.i, &pairs.j, n);
        (&local.0, &local.1)
    };
    // blocks: translations 0..n, rotations n..2n, nodes 2n..2n+nn
    let mut node_rows = vec![Rows::default(); nn];
    let mass = |x: usize| -> f64 {
        if x < n {
            p.mass[x]
        } else if x < 2 * n {
            p.inertia[x - n]
        } else {
            coupled.map_or(1.0, |c| c.node_mass[x - 2 * n])
        }
    };
    let own = |k: usize| all_free || p.motion[k] == Motion::Free;
    // the blocks a particle's translation lives in, with weights
    let translation = |k: usize, out: &mut Vec<(usize, f64)>| {
        out.clear();
        if own(k) {
            out.push((k, 1.0));
        } else if let Some(c) = coupled {
            if let Translation::Nodes(nodes, w) = (c.translation)(k) {
                out.extend(nodes.iter().zip(w).map(|(&a, &w)| (2 * n + a as usize, w)));
            }
        }
    };
    // a particle's rotation: free and constrained (rotation not assigned) particles
    let rotation = |k: usize| (own(k) || p.motion[k] == Motion::Constrained).then_some(n + k);
    // the rigid bodies' contacts, by particle (a jaw's normal depends on where the particle
    // is; a tool's is that of the nearest point of its surface), walls before tools
    let mut rigid: Vec<(usize, f64, [f64; 3], &ContactLaw)> = walls
        .iter()
        .flat_map(|w| {
            w.contacts.iter().map(move |&c| {
                let (dist, nv) = w.gap_normal(p.x[c as usize]);
                (c as usize, dist, nv.to3(), &w.law)
            })
        })
        .chain(tools.iter().flat_map(|tl| {
            tl.state.contacts.iter().filter_map(move |&c| {
                let (dist, nv) = tl.gap_normal(p.x[c as usize])?;
                Some((c as usize, dist, nv.to3(), &tl.law))
            })
        }))
        .collect();
    // stable: a particle's contacts keep their order
    rigid.sort_by_key(|r| r.0);
    // where each particle's rigid contacts start in `rigid`
    let mut rigid_start = vec![0usize; n + 1];
    for r in &rigid {
        rigid_start[r.0 + 1] += 1;
    }
    for a in 0..n {
        rigid_start[a + 1] += rigid_start[a];
    }
    // particle a's two rows, taken into the bound: its term of the maximum; the nodes' rows
    // receive its terms towards them
    let particle = |a: usize,
                    ta: &mut Vec<(usize, f64)>,
                    tb: &mut Vec<(usize, f64)>,
                    node_rows: &mut [Rows]|
     -> f64 {
        let mut lam: f64 = 0.0;
        // a's two rows; `row(x)` is the one of block x that a's terms go to
        let (mut t_row, mut r_row) = (Rows::default(), Rows::default());
        let ra = rotation(a);
        translation(a, ta);
        macro_rules! row {
            ($x:expr) => {{
                let x: usize = $x;
                if x == a {
                    &mut t_row
                } else if x == n + a {
                    &mut r_row
                } else {
                    &mut node_rows[x - 2 * n]
                }
            }};
        }
        for &rf in &refs[offsets[a] as usize..offsets[a + 1] as usize] {
            let k = (rf >> 1) as usize;
            let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
            let branch = domain.delta::<D>(p.x[i], p.x[j]);
            let d = branch.norm();
            if d == 0.0 {
                continue;
            }
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let (kn, kt, bend, twist) = match pairs.bond[k] {
                b if b != NO_BOND && bonds[b as usize].intact => {
                    let s = bonds.model(&bonds[b as usize]).stiffness::<D>(ri, rj);
                    (s.kn, s.kt, s.bend, s.twist)
                }
                // the contact model's bound at the pair's overlap now (Hertz stiffens with it)
                _ => {
                    let (kn, kt) = laws
                        .for_pair(&p.species, i, j)
                        .bound_stiffness((ri + rj - d).max(0.0), effective_radius(ri, rj));
                    (kn, kt, 0.0, 0.0)
                }
            };
            // a coupling's weighted pair is that much softer
            let wgt = pairs.weight.get(k).copied().unwrap_or(1.0);
            let (kn, kt, bend, twist) = (kn * wgt, kt * wgt, bend * wgt, twist * wgt);
            let nv = (branch * (1.0 / d)).to3();
            let s_i = (0.5 * (d + p.radius[i] - p.radius[j])).max(p.radius[i]);
            let s_j = (d - 0.5 * (d + p.radius[i] - p.radius[j])).max(p.radius[j]);
            let kmax = kn.max(kt);
            // a's side of the pair
            let (b, sa, sb, sign) = if rf & 1 == 0 {
                (j, s_i, s_j, 1.0)
            } else {
                (i, s_j, s_i, -1.0)
            };
            translation(b, tb);
            let rb = rotation(b);
            // rows of a's translation blocks
            for &(x, wx) in ta.iter() {
                // its own diagonal block D = kt I + (kn - kt) n n^T, mapped
                for &(y, wy) in ta.iter() {
                    if x == y {
                        add_sym(&mut row!(x).diag, wx * wy * kt, wx * wy * (kn - kt), nv);
                    } else {
                        row!(x).off += wx * wy * kmax / (mass(x) * mass(y)).sqrt();
                    }
                }
                // -D towards b
                for &(y, wy) in tb.iter() {
                    if x == y {
                        add_sym(&mut row!(x).diag, -wx * wy * kt, -wx * wy * (kn - kt), nv);
                    } else {
                        row!(x).off += wx * wy * kmax / (mass(x) * mass(y)).sqrt();
                    }
                }
                if let Some(r) = ra {
                    if x == a {
                        // a free particle's own translation-rotation coupling, summed as a
                        // vector (on a symmetric lattice the pairs cancel)
                        for (c, nq) in t_row.coupling.iter_mut().zip(nv) {
                            *c += sign * kt * sa * nq;
                        }
                    } else {
                        row!(x).off += wx * kt * sa / (mass(x) * mass(r)).sqrt();
                    }
                }
                if let Some(r) = rb {
                    row!(x).off += wx * kt * sb / (mass(x) * mass(r)).sqrt();
                }
            }
            // the row of a's rotation: the springs' lever, and a cemented bond's resistance
            // to relative bending `bend (I - n n^T)` and twist `twist n n^T`, a block of norm
            // `max(bend, twist)` towards b's rotation
            if let Some(r) = ra {
                if D::DR == 1 {
                    r_row.diag[0] += kt * sa * sa + bend;
                } else {
                    add_sym(
                        &mut r_row.diag,
                        kt * sa * sa + bend,
                        -kt * sa * sa + twist - bend,
                        nv,
                    );
                }
                // (a free particle's own coupling is in its translation row's vector)
                for &(y, wy) in ta.iter().filter(|(y, _)| *y != a) {
                    r_row.off += wy * kt * sa / (mass(r) * mass(y)).sqrt();
                }
                for &(y, wy) in tb.iter() {
                    r_row.off += wy * kt * sa / (mass(r) * mass(y)).sqrt();
                }
                if let Some(q) = rb {
                    r_row.off += (kt * sa * sb + bend.max(twist)) / (mass(r) * mass(q)).sqrt();
                }
            }
        }
        // a's contacts with walls and tools
        for &(_, dist, nv, law) in &rigid[rigid_start[a]..rigid_start[a + 1]] {
            let s = p.radius[a];
            let (w_kn, w_kt) = law.bound_stiffness((s - dist).max(0.0), s);
            for &(x, wx) in ta.iter() {
                for &(y, wy) in ta.iter() {
                    if x == y {
                        add_sym(
                            &mut row!(x).diag,
                            wx * wy * w_kt,
                            wx * wy * (w_kn - w_kt),
                            nv,
                        );
                    } else {
                        row!(x).off += wx * wy * w_kn.max(w_kt) / (mass(x) * mass(y)).sqrt();
                    }
                }
            }
            if let Some(r) = ra {
                if D::DR == 1 {
                    r_row.diag[0] += w_kt * s * s;
                } else {
                    add_sym(&mut r_row.diag, w_kt * s * s, -w_kt * s * s, nv);
                }
                for &(x, wx) in ta.iter() {
                    // lever from the centre to the contact point is -s n (pairs: +s_i n for i)
                    if x == a {
                        for (cv, nq) in t_row.coupling.iter_mut().zip(nv) {
                            *cv -= w_kt * s * nq;
                        }
                    } else {
                        let t = wx * w_kt * s / (mass(x) * mass(r)).sqrt();
                        row!(x).off += t;
                        r_row.off += t;
                    }
                }
            }
        }
        // a's rows into the bound
        let (m, jj) = (p.mass[a], p.inertia[a]);
        let diag_r = if D::DR == 1 {
            r_row.diag[0].abs()
        } else {
            sym_norm_bound(&r_row.diag, 3)
        };
        if own(a) {
            let t = &t_row;
            let c = (t.coupling[0].powi(2) + t.coupling[1].powi(2) + t.coupling[2].powi(2)).sqrt();
            let row_t = sym_norm_bound(&t.diag, D::D) / m + c / (m * jj).sqrt() + t.off;
            let row_r = diag_r / jj + c / (m * jj).sqrt() + r_row.off;
            lam = lam.max(row_t).max(row_r);
        } else if ra.is_some() {
            lam = lam.max(diag_r / jj + r_row.off);
        }
        lam
    };
    // Without nodes every particle's rows are its own: the particles in parallel (the
    // maximum of the same terms in any order: the same bits). The nodes' rows gather terms
    // from many particles, summed in particle order: serial then.
    let mut lam: f64 = if nn == 0 {
        (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map_init(
                || (vec![], vec![]),
                |(ta, tb), a| {
                    if held(a) {
                        particle(a, ta, tb, &mut [])
                    } else {
                        0.0
                    }
                },
            )
            .reduce(|| 0.0, f64::max)
    } else {
        let (mut ta, mut tb) = (vec![], vec![]);
        (0..n).fold(0.0, |lam, a| {
            lam.max(particle(a, &mut ta, &mut tb, &mut node_rows))
        })
    };
    if let Some(c) = coupled {
        (c.elements)(&mut |a: usize, b: usize, k: &[[f64; 3]; 3]| {
            let (x, y) = (2 * n + a, 2 * n + b);
            if a == b {
                let m = &mut node_rows[a].diag;
                m[0] += k[0][0];
                m[1] += k[1][1];
                m[2] += k[2][2];
                m[3] += 0.5 * (k[0][1] + k[1][0]);
                m[4] += 0.5 * (k[0][2] + k[2][0]);
                m[5] += 0.5 * (k[1][2] + k[2][1]);
            } else {
                let norm = k
                    .iter()
                    .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
                    .fold(0.0, f64::max);
                node_rows[a].off += norm / (mass(x) * mass(y)).sqrt();
            }
        });
    }
    for (a, r) in node_rows.iter().enumerate() {
        lam = lam.max(sym_norm_bound(&r.diag, D::D) / mass(2 * n + a) + r.off);
    }
    lam
}

/// Critical time step 2 / omega_max from the bound (infinite with nothing to integrate),
/// times the dashpots' factor (`ContactTable::step_factor`: the single contact's exact rule
/// for its largest damping ratio).
#[allow(clippy::too_many_arguments)]
pub fn critical_time_step<D: Dim>(
    p: &Particles<D>,
    pairs: &Pairs<D>,
    bonds: &Bonds<D>,
    laws: &ContactTable,
    walls: &[Wall<D>],
    tools: &[Tool<D>],
    domain: &super::grid::Domain,
    rows: &RowSelection,
) -> f64 {
    let lam = omega_max_squared(p, pairs, bonds, laws, walls, tools, domain, None, rows);
    if lam > 0.0 {
        2.0 / lam.sqrt() * laws.step_factor()
    } else {
        f64::INFINITY
    }
}
