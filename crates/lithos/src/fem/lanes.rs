//! One-point elements eight at a time: the element pass of T3, T4 and the one-point Q4
//! and H8 (with their hourglass springs) evaluated over lanes of `LANES` elements.
//!
//! A one-point element's force pass is a few hundred multiply-adds on a few hundred bytes
//! of tables: scalar code spent as much time moving its small arrays as computing. Here
//! the tables of every block of `LANES` consecutive elements are stored lane-major
//! (`OnePointLanes`: node a, component j, then the block's elements), the block's nodal
//! displacements are gathered the same way, and the element's arithmetic (`core`) runs on
//! `Lane` values, which the compiler keeps in vector registers (compiled per level by
//! `simd::at_level!`). The material is asked for the block's stresses at once
//! (`Material::stress_lanes`). The same `core` with one lane is the scalar path: the
//! mesh's last elements short of a block, the time-step bound's element forces and the
//! hourglass energy, and the whole pass when the lanes are off; every lane does the same
//! operations in the same order, so the bits do not depend on the lanes
//! (`lanes_match_the_scalar_elements_*`). Blocks never straddle a work chunk (`CHUNK` is a
//! multiple of `LANES`).

// index loops: the element's arithmetic reads as its tensor notation (a, i, j, m)
#![allow(clippy::needless_range_loop)]

use super::hourglass::{base_vector, Hourglass};
use super::material::{Material, Voigt};
use crate::math::{Dim, Vector};
use crate::simd::{at_level, Lane, Level};

/// Calls `$f::<D, M, N, NPE, MODES>(args)` with the shape of the tables' elements as
/// constants (dimension, nodes, hourglass modes), so that every loop unrolls over the
/// nodes: the one list of the shapes the kernel takes.
macro_rules! by_shape {
    ($t:expr, $f:ident::<$d:ident, $m:ident>($($a:expr),* $(,)?)) => {
        match ($t.d, $t.npe) {
            (2, 3) => $f::<$d, $m, 2, 3, 0>($($a),*),
            (2, _) => $f::<$d, $m, 2, 4, 1>($($a),*),
            (_, 4) => $f::<$d, $m, 3, 4, 0>($($a),*),
            _ => $f::<$d, $m, 3, 8, 4>($($a),*),
        }
    };
}

/// Elements a block evaluates at once: one AVX-512 register of f64 (two AVX2 ones).
pub const LANES: usize = 8;

/// A value per lane.
pub type Lanes = [f64; LANES];

/// The one-point tables of every block, lane-major; the last block padded with zeros.
#[derive(Clone, Debug)]
pub struct OnePointLanes {
    /// Nodes per element, dimension, hourglass modes (0 for T3 and T4).
    npe: usize,
    d: usize,
    modes: usize,
    /// `dN_a/dx_j` (the mean gradient `g_a,j` of a one-point Q4 or H8) of block b at
    /// `(b * npe + a) * d + j`.
    grad: Vec<Lanes>,
    /// `X_m,j` of block b at `(b * modes + m) * d + j`.
    x: Vec<Lanes>,
}

impl OnePointLanes {
    /// From the element-major point gradients `grad` (`npe` per element, one point an
    /// element) and the hourglass modes, if any.
    pub fn new(grad: &[[f64; 3]], npe: usize, d: usize, hourglass: Option<&Hourglass>) -> Self {
        let elements = grad.len() / npe;
        let blocks = elements.div_ceil(LANES);
        let modes = hourglass.map_or(0, |h| h.modes());
        let mut g = vec![[0.0; LANES]; blocks * npe * d];
        let mut x = vec![[0.0; LANES]; blocks * modes * d];
        for e in 0..elements {
            let (b, l) = (e / LANES, e % LANES);
            for a in 0..npe {
                for j in 0..d {
                    g[(b * npe + a) * d + j][l] = grad[e * npe + a][j];
                }
            }
            if let Some(h) = hourglass {
                for m in 0..modes {
                    for j in 0..d {
                        x[(b * modes + m) * d + j][l] = h.x(e, m)[j];
                    }
                }
            }
        }
        Self {
            npe,
            d,
            modes,
            grad: g,
            x,
        }
    }
}

/// Where a run's nodal forces go: added into the nodes in element order (one thread),
/// or into the elements' own slots (the parallel pass, gathered afterwards).
pub enum Sink<'a, V> {
    Nodes(&'a mut [V]),
    Slots(&'a mut [[f64; 3]]),
}

impl<V: Vector> Sink<'_, V> {
    /// The nodal forces `fe` of an element of nodes `nodes`, the run's `k`-th: added into
    /// the nodes, or written to the element's slots.
    #[inline(always)]
    pub fn put<D: Dim<V = V>>(&mut self, k: usize, nodes: &[u32], fe: &[[f64; 3]]) {
        match self {
            Sink::Nodes(f) => {
                for (fa, &node) in fe.iter().zip(nodes) {
                    f[node as usize] += D::v_from(&fa[..D::D]);
                }
            }
            Sink::Slots(slots) => {
                let npe = nodes.len();
                slots[k * npe..(k + 1) * npe].copy_from_slice(fe);
            }
        }
    }
}

/// What the element pass reads: the tables and the state of the whole subdomain.
pub struct LaneKernel<'a, D: Dim, M: Material> {
    pub t: &'a OnePointLanes,
    pub material: &'a M,
    pub conn: &'a [u32],
    pub u: &'a [D::V],
    /// Point weight and volume of every element, and the hourglass stiffness (empty
    /// without springs).
    pub w: &'a [f64],
    pub dvol: &'a [f64],
    pub k: &'a [f64],
}

/// The strains, stresses and states of a run of elements, by integration point (one an
/// element for the one-point elements).
pub struct PointsOut<'a, S> {
    pub strain: &'a mut [Voigt],
    pub stress: &'a mut [Voigt],
    pub state: &'a mut [S],
}

impl<D: Dim, M: Material> LaneKernel<'_, D, M> {
    /// Elements `first..first + out.strain.len()` (`first` a multiple of `LANES`): their
    /// forces into `sink` (for `Slots`, the run's own slots from its first element's),
    /// their points into `out`; returns their strain energies summed in element order onto
    /// `energy`. Whole blocks take the lanes at `level`, the rest (all of it with `None`)
    /// one element at a time.
    pub fn run(
        &self,
        level: Option<Level>,
        first: usize,
        out: PointsOut<'_, M::State>,
        sink: Sink<'_, D::V>,
        energy: f64,
    ) -> f64 {
        let k = self;
        let lanes = level.is_some();
        at_level!(
            level.unwrap_or(Level::Base),
            run_shape::<D: Dim, M: Material>(
                k: &LaneKernel<'_, D, M>,
                lanes: bool,
                first: usize,
                out: PointsOut<'_, M::State>,
                sink: Sink<'_, D::V>,
                energy: f64,
            ) -> f64
        )
    }

    /// Element e's nodal forces for the nodal displacements `ue`, added to `fe`, with a
    /// fresh material state, its point weighted by `weight`; returns (strain energy, the
    /// springs' share). The time-step bound's and the hourglass energy's element.
    pub fn element(
        &self,
        e: usize,
        ue: &[[f64; 3]],
        weight: f64,
        fe: &mut [[f64; 3]],
    ) -> (f64, f64) {
        by_shape!(self.t, element_at::<D, M>(self, e, ue, weight, fe))
    }
}

fn element_at<D: Dim, M: Material, const N: usize, const NPE: usize, const MODES: usize>(
    k: &LaneKernel<'_, D, M>,
    e: usize,
    ue: &[[f64; 3]],
    weight: f64,
    fe: &mut [[f64; 3]],
) -> (f64, f64) {
    let mut u = [[Lane([0.0]); N]; NPE];
    for (ua, x) in u.iter_mut().zip(ue) {
        for i in 0..N {
            ua[i] = Lane([x[i]]);
        }
    }
    let kh = if MODES > 0 { k.k[e] } else { 0.0 };
    let mut state = [M::State::default()];
    let o = core::<M, 1, N, NPE, MODES>(
        k.t,
        k.material,
        e,
        &u,
        Lane([weight]),
        Lane([k.dvol[e]]),
        Lane([kh]),
        &mut state,
    );
    for (fa, oa) in fe.iter_mut().zip(&o.f) {
        for i in 0..N {
            fa[i] += oa[i].0[0];
        }
    }
    (o.energy.0[0], o.hourglass.0[0])
}

#[inline(always)]
fn run_shape<D: Dim, M: Material>(
    k: &LaneKernel<'_, D, M>,
    lanes: bool,
    first: usize,
    out: PointsOut<'_, M::State>,
    sink: Sink<'_, D::V>,
    energy: f64,
) -> f64 {
    by_shape!(
        k.t,
        run_elements::<D, M>(k, lanes, first, out, sink, energy)
    )
}

#[inline(always)]
fn run_elements<D: Dim, M: Material, const N: usize, const NPE: usize, const MODES: usize>(
    k: &LaneKernel<'_, D, M>,
    lanes: bool,
    first: usize,
    mut out: PointsOut<'_, M::State>,
    mut sink: Sink<'_, D::V>,
    mut energy: f64,
) -> f64 {
    debug_assert_eq!((k.t.d, k.t.npe, k.t.modes), (N, NPE, MODES));
    debug_assert_eq!(first % LANES, 0);
    let count = out.strain.len();
    let full = if lanes { count / LANES * LANES } else { 0 };
    for c in (0..full).step_by(LANES) {
        energy = run_group::<D, M, LANES, N, NPE, MODES>(k, first, c, &mut out, &mut sink, energy);
    }
    for c in full..count {
        energy = run_group::<D, M, 1, N, NPE, MODES>(k, first, c, &mut out, &mut sink, energy);
    }
    energy
}

/// `W` elements from `first + c`: gathered, evaluated, written out, summed onto `energy`.
#[inline(always)]
fn run_group<
    D: Dim,
    M: Material,
    const W: usize,
    const N: usize,
    const NPE: usize,
    const MODES: usize,
>(
    k: &LaneKernel<'_, D, M>,
    first: usize,
    c: usize,
    out: &mut PointsOut<'_, M::State>,
    sink: &mut Sink<'_, D::V>,
    mut energy: f64,
) -> f64 {
    let e0 = first + c;
    // the nodal displacements, lane-major
    let mut ue = [[Lane([0.0; W]); N]; NPE];
    for l in 0..W {
        let e = e0 + l;
        for (a, &node) in k.conn[e * NPE..(e + 1) * NPE].iter().enumerate() {
            let x = k.u[node as usize].to3();
            for i in 0..N {
                ue[a][i].0[l] = x[i];
            }
        }
    }
    let lanes = |v: &[f64]| Lane::<W>(v[e0..e0 + W].try_into().expect("W elements"));
    let kh = if MODES > 0 {
        lanes(k.k)
    } else {
        Lane([0.0; W])
    };
    let o = core::<M, W, N, NPE, MODES>(
        k.t,
        k.material,
        e0,
        &ue,
        lanes(k.w),
        lanes(k.dvol),
        kh,
        &mut out.state[c..c + W],
    );
    for q in 0..6 {
        for l in 0..W {
            out.strain[c + l][q] = o.eps[q][l];
            out.stress[c + l][q] = o.s[q][l];
        }
    }
    for l in 0..W {
        energy += o.energy.0[l];
        let e = e0 + l;
        let mut fe = [[0.0; 3]; NPE];
        for (fa, oa) in fe.iter_mut().zip(&o.f) {
            for i in 0..N {
                fa[i] = oa[i].0[l];
            }
        }
        sink.put::<D>(c + l, &k.conn[e * NPE..(e + 1) * NPE], &fe);
    }
    energy
}

/// What `core` gives for its `W` elements.
struct CoreOut<const W: usize, const N: usize, const NPE: usize> {
    /// Nodal forces.
    f: [[Lane<W>; N]; NPE],
    /// Strain (completed by the material) and stress.
    eps: [[f64; W]; 6],
    s: [[f64; W]; 6],
    /// Strain energy, the springs' included, and the springs' alone.
    energy: Lane<W>,
    hourglass: Lane<W>,
}

/// Elements `e0..e0 + W` (within one block): strain, stress, forces and energies from the
/// nodal displacements `ue`, the point weights `w`, volumes `dvol` and spring stiffnesses
/// `kh` (eq. 29 at the one point; the springs as `hourglass.rs` writes them).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn core<M: Material, const W: usize, const N: usize, const NPE: usize, const MODES: usize>(
    t: &OnePointLanes,
    material: &M,
    e0: usize,
    ue: &[[Lane<W>; N]; NPE],
    w: Lane<W>,
    dvol: Lane<W>,
    kh: Lane<W>,
    state: &mut [M::State],
) -> CoreOut<W, N, NPE> {
    let (b, l0) = (e0 / LANES, e0 % LANES);
    let ld = |v: &[Lanes], i: usize| Lane::<W>(v[i][l0..l0 + W].try_into().expect("W lanes"));
    let g = |a: usize, j: usize| ld(&t.grad, (b * NPE + a) * N + j);
    let zero = Lane([0.0; W]);
    // H_ij = sum_a u_a,i g_a,j, over the nodes in order from 0
    let mut h = [[zero; 3]; 3];
    for a in 0..NPE {
        for i in 0..N {
            for j in 0..N {
                h[i][j] += ue[a][i] * g(a, j);
            }
        }
    }
    let mut eps = [
        h[0][0].0,
        h[1][1].0,
        h[2][2].0,
        (h[1][2] + h[2][1]).0,
        (h[0][2] + h[2][0]).0,
        (h[0][1] + h[1][0]).0,
    ];
    let s = material.stress_lanes(&mut eps, state);
    let wdv = w * dvol;
    // the point's energy 0.5 wdv sum_c s_c eps_c (`Iterator::sum` starts from -0.0); the
    // element's energy starts from 0.0 and adds its point's
    let mut se = Lane([-0.0; W]);
    for c in 0..6 {
        se += Lane(s[c]) * Lane(eps[c]);
    }
    let mut energy = zero + Lane([0.5; W]) * wdv * se;
    // the tensor the gradients carry to the nodes: w dV sigma_ij (and - P_ij, below)
    const SIG: [[usize; 3]; 3] = [[0, 5, 4], [5, 1, 3], [4, 3, 2]];
    let mut ws = [[zero; 3]; 3];
    for i in 0..N {
        for j in 0..N {
            ws[i][j] = wdv * Lane(s[SIG[i][j]]);
        }
    }
    let mut hourglass = zero;
    let mut kq = [[zero; N]; MODES];
    if MODES > 0 {
        // q_m,i = sum_a h_a,m u_a,i - X_m . H_i (hourglass.rs); the h_a,m are ±1, so the
        // products are exact and fold into additions
        let x = |m: usize, j: usize| ld(&t.x, (b * MODES + m) * N + j);
        let kk = w * kh;
        let mut q = [[zero; N]; MODES];
        for m in 0..MODES {
            for i in 0..N {
                let mut hu = zero;
                for a in 0..NPE {
                    hu += Lane([base_vector(NPE, a, m); W]) * ue[a][i];
                }
                let mut xh = zero;
                for j in 0..N {
                    xh += x(m, j) * h[i][j];
                }
                q[m][i] = hu - xh;
                kq[m][i] = kk * q[m][i];
            }
        }
        // the springs' energy k |q|^2 / 2, mode by mode
        for qm in &q {
            let mut q2 = Lane([-0.0; W]);
            for &qi in qm {
                q2 += qi * qi;
            }
            hourglass += Lane([0.5; W]) * kk * q2;
        }
        energy += hourglass;
        // P_ij = sum_m kq_m,i X_m,j
        for i in 0..N {
            for j in 0..N {
                let mut p = zero;
                for (m, kqm) in kq.iter().enumerate() {
                    p += kqm[i] * x(m, j);
                }
                ws[i][j] = ws[i][j] - p;
            }
        }
    }
    // f_a,i = sum_j ws_ij g_a,j + sum_m h_a,m kq_m,i
    let mut f = [[zero; N]; NPE];
    for a in 0..NPE {
        for i in 0..N {
            for j in 0..N {
                f[a][i] += ws[i][j] * g(a, j);
            }
            for (m, kqm) in kq.iter().enumerate() {
                f[a][i] += Lane([base_vector(NPE, a, m); W]) * kqm[i];
            }
        }
    }
    CoreOut {
        f,
        eps,
        s,
        energy,
        hourglass,
    }
}

#[cfg(test)]
mod tests {
    use super::super::element::ElementKind;
    use super::super::material::{Kinematics2D, LinearElastic};
    use super::super::mesh::{cuboid, rectangle, Mesh};
    use super::super::solid::{Integration, Solid, DEFAULT_HOURGLASS};
    use crate::math::{Dim, Vector, D2, D3};
    use crate::simd::Level;

    /// A deterministic value in [-1, 1) from two integers (no generator needed).
    fn hash(a: usize, b: usize) -> f64 {
        let mut x = (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (b as u64 + 0x632B_E59B);
        x ^= x >> 31;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 29;
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// Every output of the element pass, as bits.
    fn pass<D: Dim>(s: &mut Solid<D, LinearElastic>) -> Vec<u64> {
        let energy = s.internal_forces();
        let mut bits = vec![energy.to_bits()];
        for f in &s.f_int {
            bits.extend(f.to3().iter().map(|c| c.to_bits()));
        }
        for v in s.strain.iter().chain(&s.stress) {
            bits.extend(v.iter().map(|c| c.to_bits()));
        }
        bits
    }

    /// The lanes give the one-element-at-a-time pass's forces, strains, stresses and
    /// energy bit for bit, on every level, on 1 and 2 threads: distorted meshes of more
    /// than one work chunk whose element count leaves a partial block, random
    /// displacements (and a zero one, for the signs of zeros) and random point weights.
    fn lanes_match<D: Dim>(mut mesh: Mesh, integration: Integration, plane: Option<Kinematics2D>) {
        let h = 0.2 / (mesh.elements() as f64).powf(1.0 / D::D as f64);
        for (a, x) in mesh.nodes.iter_mut().enumerate() {
            for (i, c) in x.iter_mut().enumerate().take(D::D) {
                *c += 0.2 * h * hash(a, i);
            }
        }
        assert!(mesh.elements() > 256 && !mesh.elements().is_multiple_of(super::LANES));
        let mat = LinearElastic::new(7e10, 0.27, 2700.0, plane);
        let mut s = Solid::<D, LinearElastic>::with_integration(mesh, mat, integration)
            .expect("a valid mesh");
        for (k, w) in s.ip_weight.iter_mut().enumerate() {
            *w = 0.75 + 0.25 * hash(k, 7);
        }
        for zero in [true, false] {
            for (a, u) in s.u.iter_mut().enumerate() {
                let c: Vec<f64> = (0..D::D)
                    .map(|i| if zero { 0.0 } else { 1e-4 * hash(a, 10 + i) })
                    .collect();
                *u = D::v_from(&c);
            }
            let run = |s: &mut Solid<D, LinearElastic>, level: Option<Level>, threads: usize| {
                s.use_lanes(level);
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("a thread pool");
                pool.install(|| pass(s))
            };
            let reference = run(&mut s, None, 1);
            for level in Level::available() {
                for threads in [1, 2] {
                    assert!(
                        run(&mut s, Some(level), threads) == reference,
                        "{level:?} on {threads} threads (zero field: {zero})"
                    );
                }
            }
        }
    }

    fn reduced() -> Integration {
        Integration::Reduced {
            hourglass: DEFAULT_HOURGLASS,
        }
    }

    #[test]
    fn lanes_match_the_scalar_elements_h8_and_t4() {
        let h8 = cuboid([0.0; 3], [0.9, 0.7, 0.5], [9, 7, 5], ElementKind::Hex8).unwrap();
        lanes_match::<D3>(h8, reduced(), None);
        let t4 = cuboid([0.0; 3], [0.5, 0.5, 0.3], [5, 5, 3], ElementKind::Tet4).unwrap();
        lanes_match::<D3>(t4, Integration::Full, None);
    }

    #[test]
    fn lanes_match_the_scalar_elements_q4_and_t3() {
        let q4 = || rectangle([0.0; 2], [2.3, 1.3], 23, 13, ElementKind::Quad4).unwrap();
        lanes_match::<D2>(q4(), reduced(), Some(Kinematics2D::PlaneStrain));
        lanes_match::<D2>(q4(), reduced(), Some(Kinematics2D::PlaneStress));
        let t3 = rectangle([0.0; 2], [1.3, 1.1], 13, 11, ElementKind::Tri3).unwrap();
        lanes_match::<D2>(t3, Integration::Full, Some(Kinematics2D::PlaneStress));
    }
}
