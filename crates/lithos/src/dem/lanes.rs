//! The force pass's plain contacts, several at a time in SIMD registers.
//!
//! Most listed pairs of a granular run are unbonded contacts of one law: the pair pass
//! (`dem::pairs`) stages blocks of them as a structure of arrays (`Block`), evaluates a block
//! four lanes at a time (`F4`, one vector instruction an operation), and then adds the
//! forces in pair order as before. The loop is compiled three times, for AVX-512, AVX2 and
//! the x86-64 baseline (or the target's own), and the CPU picks one at run time (`Level`),
//! so that one binary serves every machine.
//!
//! Every lane computes what the scalar pass computes, operation for operation in the same
//! order (`PairGeometry::with_norm2`, `contact_velocity`, the law's parts, `slide`, the
//! torques): its branches become selects, and as Rust never fuses a product into an add,
//! each lane gives the scalar pass's bits on every level (`lanes_match_the_scalar_pass_*`
//! in `dem::pairs` hold them to it). A lane the block cannot take (coincident centres,
//! no overlap once the distance is rounded, a twist too large for the series) is flagged
//! and left to the scalar pass, which finds the pair's history untouched.

use super::contact::parts::{Normal, NormalPart, Tangential, TangentialPart};
use super::contact::{ContactLaw, PairForce};
use crate::math::{Dim, Vector};
use crate::simd::at_level;
pub use crate::simd::Level;

/// Pairs a block stages: small enough that its arrays (about 15 KiB) stay in the L1 cache.
pub const BLOCK: usize = 64;

type Lanes = [f64; BLOCK];
type Lanes3 = [[f64; BLOCK]; 3];

/// A block of plain contacts: the inputs of each (`push`), then, after `eval`, whether the
/// lane took it (`ok`), its force and torques (`force`), its advanced tangential spring
/// (`shear`) and its weighted energy and dissipation.
pub struct Block {
    pub len: usize,
    branch: Lanes3,
    d2: Lanes,
    touch: Lanes,
    r_i: Lanes,
    r_j: Lanes,
    wgt: Lanes,
    /// `v_j - v_i`, `w_i`, `w_j`.
    dv: Lanes3,
    w_i: Lanes3,
    w_j: Lanes3,
    /// The pair's spring at n-1, then at n.
    u: Lanes3,
    pub ok: [bool; BLOCK],
    f: Lanes3,
    t_i: Lanes3,
    t_j: Lanes3,
    /// `wgt` times the stored elastic energy and the friction dissipated of the step.
    pub energy: Lanes,
    pub dissipated: Lanes,
}

#[inline(always)]
fn get_v<D: Dim>(a: &Lanes3, m: usize) -> D::V {
    let c = [a[0][m], a[1][m], a[2][m]];
    D::v_from(&c[..D::D])
}

#[inline(always)]
fn put_v<D: Dim>(a: &mut Lanes3, m: usize, v: D::V) {
    let c = v.to3();
    for (k, ak) in a.iter_mut().enumerate().take(D::D) {
        ak[m] = c[k];
    }
}

/// Angular vectors: one component in 2D (`to3`'s z slot), three in 3D.
#[inline(always)]
fn get_a<D: Dim>(a: &Lanes3, m: usize) -> D::A {
    if D::DR == 1 {
        D::a_from(&[a[0][m]])
    } else {
        D::a_from(&[a[0][m], a[1][m], a[2][m]])
    }
}

#[inline(always)]
fn put_a<D: Dim>(a: &mut Lanes3, m: usize, w: D::A) {
    let c = w.to3();
    if D::DR == 1 {
        a[0][m] = c[2];
    } else {
        for k in 0..3 {
            a[k][m] = c[k];
        }
    }
}

impl Default for Block {
    fn default() -> Self {
        let z = [0.0; BLOCK];
        let z3 = [z; 3];
        Self {
            len: 0,
            branch: z3,
            d2: z,
            touch: z,
            r_i: z,
            r_j: z,
            wgt: z,
            dv: z3,
            w_i: z3,
            w_j: z3,
            u: z3,
            ok: [false; BLOCK],
            f: z3,
            t_i: z3,
            t_j: z3,
            energy: z,
            dissipated: z,
        }
    }
}

impl Block {
    /// Stages a contact (the caller keeps which pair it is): returns its lane.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn push<D: Dim>(
        &mut self,
        branch: D::V,
        d2: f64,
        touch: f64,
        r: (f64, f64),
        v: (D::V, D::V),
        w: (D::A, D::A),
        u: D::V,
        wgt: f64,
    ) -> usize {
        let m = self.len;
        put_v::<D>(&mut self.branch, m, branch);
        self.d2[m] = d2;
        self.touch[m] = touch;
        (self.r_i[m], self.r_j[m]) = r;
        // v_j - v_i, the first operation of the scalar pass's `contact_velocity`
        put_v::<D>(&mut self.dv, m, v.1 - v.0);
        put_a::<D>(&mut self.w_i, m, w.0);
        put_a::<D>(&mut self.w_j, m, w.1);
        put_v::<D>(&mut self.u, m, u);
        self.wgt[m] = wgt;
        self.len += 1;
        m
    }

    /// Lane `m`'s force on j and torques, weighted.
    #[inline(always)]
    pub fn force<D: Dim>(&self, m: usize) -> PairForce<D> {
        PairForce {
            f: get_v::<D>(&self.f, m),
            ti: get_a::<D>(&self.t_i, m),
            tj: get_a::<D>(&self.t_j, m),
        }
    }

    /// Lane `m`'s tangential spring at n.
    #[inline(always)]
    pub fn shear<D: Dim>(&self, m: usize) -> D::V {
        get_v::<D>(&self.u, m)
    }

    /// Evaluates the staged lanes (eqs. 20, 21, 24) with `law` at `level`.
    pub fn eval<D: Dim>(&mut self, law: &ContactLaw, dt: f64, level: Level) {
        let friction = law.friction;
        super::contact::parts::each_normal!(&law.normal, normal => {
            super::contact::parts::each_tangential!(&law.tangential, tangential => {
                eval_at::<D, _, _>(level, self, normal, tangential, friction, dt)
            })
        })
    }
}

/// `eval_lanes` at `level`, for the law's parts `N`, `T`.
#[inline(always)]
fn eval_at<D: Dim, N: NormalPart, T: TangentialPart>(
    level: Level,
    b: &mut Block,
    normal: &N,
    tangential: &T,
    friction: f64,
    dt: f64,
) {
    at_level!(
        level,
        eval_lanes::<D: Dim, N: NormalPart, T: TangentialPart>(
            b: &mut Block,
            normal: &N,
            tangential: &T,
            friction: f64,
            dt: f64,
        )
    )
}

/// Four lanes of `f64`: each operation written out lane by lane, which the compiler turns
/// into one vector instruction (or two at the SSE2 baseline). Written by hand as stable Rust
/// has no portable SIMD type, and the crates that have one fix their width when compiled,
/// not when run.
#[derive(Clone, Copy)]
struct F4([f64; 4]);

/// A lane mask.
#[derive(Clone, Copy)]
struct M4([bool; 4]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl std::ops::$tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                let (a, b) = (self.0, o.0);
                F4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl F4 {
    #[inline(always)]
    fn splat(x: f64) -> F4 {
        F4([x; 4])
    }
    #[inline(always)]
    fn load(a: &Lanes, m: usize) -> F4 {
        F4([a[m], a[m + 1], a[m + 2], a[m + 3]])
    }
    #[inline(always)]
    fn store(self, a: &mut Lanes, m: usize) {
        a[m..m + 4].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn neg(self) -> F4 {
        let a = self.0;
        F4([-a[0], -a[1], -a[2], -a[3]])
    }
    #[inline(always)]
    fn sqrt(self) -> F4 {
        let a = self.0;
        F4([a[0].sqrt(), a[1].sqrt(), a[2].sqrt(), a[3].sqrt()])
    }
    #[inline(always)]
    fn lt(self, o: F4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] < b[0], a[1] < b[1], a[2] < b[2], a[3] < b[3]])
    }
    #[inline(always)]
    fn gt(self, o: F4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] > b[0], a[1] > b[1], a[2] > b[2], a[3] > b[3]])
    }
    #[inline(always)]
    fn ne(self, o: F4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] != b[0], a[1] != b[1], a[2] != b[2], a[3] != b[3]])
    }
    #[inline(always)]
    fn ge(self, o: F4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] >= b[0], a[1] >= b[1], a[2] >= b[2], a[3] >= b[3]])
    }
}

impl M4 {
    #[inline(always)]
    fn and(self, o: M4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] & b[0], a[1] & b[1], a[2] & b[2], a[3] & b[3]])
    }
    #[inline(always)]
    fn not(self) -> M4 {
        let a = self.0;
        M4([!a[0], !a[1], !a[2], !a[3]])
    }
    #[inline(always)]
    fn any(self) -> bool {
        let a = self.0;
        a[0] | a[1] | a[2] | a[3]
    }
    /// `a` where set, else `b`.
    #[inline(always)]
    fn select(self, a: F4, b: F4) -> F4 {
        let (m, a, b) = (self.0, a.0, b.0);
        let pick = |l: usize| if m[l] { a[l] } else { b[l] };
        F4([pick(0), pick(1), pick(2), pick(3)])
    }
    #[inline(always)]
    fn select_v(self, a: V4, b: V4) -> V4 {
        V4([
            self.select(a.0[0], b.0[0]),
            self.select(a.0[1], b.0[1]),
            self.select(a.0[2], b.0[2]),
        ])
    }
}

/// Four lanes of a vector (linear, or angular in 3D; 2D angular vectors are one `F4`): the
/// components past `D::D` stay unused. Each operation is the one of `glam` that the scalar
/// pass calls, component by component in the same order.
#[derive(Clone, Copy)]
struct V4([F4; 3]);

impl V4 {
    #[inline(always)]
    fn load(a: &Lanes3, m: usize) -> V4 {
        V4([F4::load(&a[0], m), F4::load(&a[1], m), F4::load(&a[2], m)])
    }
    #[inline(always)]
    fn store<D: Dim>(self, a: &mut Lanes3, m: usize) {
        for (c, ak) in self.0.iter().zip(a.iter_mut()).take(D::D) {
            c.store(ak, m);
        }
    }
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        let (a, b) = (self.0, o.0);
        V4([a[0] + b[0], a[1] + b[1], a[2] + b[2]])
    }
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        let (a, b) = (self.0, o.0);
        V4([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
    }
    #[inline(always)]
    fn scale(self, s: F4) -> V4 {
        let a = self.0;
        V4([a[0] * s, a[1] * s, a[2] * s])
    }
    /// `glam`'s dot: `(x x' + y y') + z z'`.
    #[inline(always)]
    fn dot<D: Dim>(self, o: V4) -> F4 {
        let xy = self.0[0] * o.0[0] + self.0[1] * o.0[1];
        if D::D == 2 {
            xy
        } else {
            xy + self.0[2] * o.0[2]
        }
    }
    /// `glam`'s `DVec3::cross`.
    #[inline(always)]
    fn cross3(self, o: V4) -> V4 {
        let (a, b) = (self.0, o.0);
        V4([
            a[1] * b[2] - b[1] * a[2],
            a[2] * b[0] - b[2] * a[0],
            a[0] * b[1] - b[0] * a[1],
        ])
    }
}

/// `D::ang_cross(w, r)`: 2D `(-w r_y, w r_x)` with `w` in component 0; 3D `w x r`.
#[inline(always)]
fn ang_cross<D: Dim>(w: V4, r: V4) -> V4 {
    if D::DR == 1 {
        let w = w.0[0];
        V4([w.neg() * r.0[1], w * r.0[0], F4::splat(0.0)])
    } else {
        w.cross3(r)
    }
}

/// `D::cross(a, b)`: 2D `a_x b_y - a_y b_x` into component 0; 3D `a x b`.
#[inline(always)]
fn cross<D: Dim>(a: V4, b: V4) -> V4 {
    if D::D == 2 {
        V4([
            a.0[0] * b.0[1] - a.0[1] * b.0[0],
            F4::splat(0.0),
            F4::splat(0.0),
        ])
    } else {
        a.cross3(b)
    }
}

/// An angular vector times a scalar (2D: the one component).
#[inline(always)]
fn ang_scale<D: Dim>(w: V4, s: F4) -> V4 {
    if D::DR == 1 {
        V4([w.0[0] * s, F4::splat(0.0), F4::splat(0.0)])
    } else {
        w.scale(s)
    }
}

#[inline(always)]
fn ang_add<D: Dim>(a: V4, b: V4) -> V4 {
    if D::DR == 1 {
        V4([a.0[0] + b.0[0], F4::splat(0.0), F4::splat(0.0)])
    } else {
        a.add(b)
    }
}

/// The lanes' loop, four at a time: `pairs::pair_force` for an unbonded contact
/// (`PairGeometry::with_norm2`, `contact_velocity`, `frictional_contact` with `slide` and
/// the small-angle series of `D::twist_tangent`, `PairGeometry::torques`), each operation as the scalar pass
/// does it, its branches as selects.
#[inline(always)]
fn eval_lanes<D: Dim, N: NormalPart, T: TangentialPart>(
    b: &mut Block,
    normal: &N,
    tangential: &T,
    friction: f64,
    dt: f64,
) {
    let zero = F4::splat(0.0);
    let one = F4::splat(1.0);
    let half = F4::splat(0.5);
    let dt4 = F4::splat(dt);
    // the unused lanes of the last group: zeros, flagged not taken
    let n_lanes = b.len.min(BLOCK);
    for m in n_lanes..n_lanes.next_multiple_of(4).min(BLOCK) {
        b.d2[m] = 0.0;
    }
    for m in (0..n_lanes).step_by(4) {
        let (r_i, r_j) = (F4::load(&b.r_i, m), F4::load(&b.r_j, m));
        let d2 = F4::load(&b.d2, m);
        let branch = V4::load(&b.branch, m);
        // PairGeometry::with_norm2
        let inv = one / d2.sqrt();
        let positive = d2.gt(zero);
        let dist = positive.select(d2 * inv, zero);
        let x_axis = V4([one, zero, zero]);
        let n = positive.select_v(branch.scale(inv), x_axis);
        let s_i = half * (dist + r_i - r_j);
        let s_j = dist - s_i;
        let overlap = F4::load(&b.touch, m) - dist;
        let (w_i, w_j) = (V4::load(&b.w_i, m), V4::load(&b.w_j, m));
        // contact_velocity
        let spin = ang_add::<D>(ang_scale::<D>(w_j, s_j), ang_scale::<D>(w_i, s_i));
        let v_rel = V4::load(&b.dv, m).sub(ang_cross::<D>(spin, n));
        let twist = if D::DR == 1 {
            half * (zero + zero)
        } else {
            half * (w_i.dot::<D>(n) + w_j.dot::<D>(n))
        };
        let r_star = r_i * r_j / (r_i + r_j);
        // the law's parts, lane by lane
        let (mut fn_mag, mut kt, mut normal_energy) = ([0.0; 4], [0.0; 4], [0.0; 4]);
        for l in 0..4 {
            let s = normal.spring(overlap.0[l], r_star.0[l]);
            (fn_mag[l], normal_energy[l]) = (s.fn_mag, s.energy);
            kt[l] = tangential.stiffness(overlap.0[l], r_star.0[l]);
        }
        let (fn_mag, kt, normal_energy) = (F4(fn_mag), F4(kt), F4(normal_energy));
        let limit = F4::splat(friction) * fn_mag;
        // slide: onto the new tangent plane, length kept, turned by the twist
        let mut u = V4::load(&b.u, m);
        let u2 = u.dot::<D>(u);
        let un = u.dot::<D>(n);
        let x = un * un / u2;
        let series = one + x * (half + F4::splat(0.375) * x);
        let small = x.lt(F4::splat(1e-6));
        let stays = u2.gt(zero);
        // the divider is the loop's narrowest unit: its rare branches are taken only if a
        // lane needs them (a lane not taking one discards it)
        let outer = if small.not().and(stays).any() {
            x.lt(one).select((one / (one - x)).sqrt(), zero)
        } else {
            zero
        };
        let scale = small.select(series, outer);
        let carried = u.sub(n.scale(un)).scale(scale);
        let turning = twist.ne(zero);
        let angle = twist * dt4;
        let turned = if D::D == 3 {
            // D3::twist_tangent's series for angle^2 < 1e-8
            let a2 = angle * angle;
            carried
                .scale(one - half * a2)
                .add(n.cross3(carried).scale(angle))
        } else {
            carried
        };
        u = stays.select_v(turning.select_v(turned, carried), u);
        let too_far = stays.and(turning).and((angle * angle).ge(F4::splat(1e-8)));
        let ok = positive.and(overlap.gt(zero)).and(too_far.not());
        let u_old = u;
        let vt = v_rel.sub(n.scale(v_rel.dot::<D>(n)));
        u = u.add(vt.scale(dt4));
        let mut ut2 = u.dot::<D>(u);
        let slides = (kt * kt * ut2).gt(limit * limit);
        let mut dissipated = zero;
        if slides.any() {
            let c = limit / (kt * ut2.sqrt());
            dissipated = slides.select(half * kt * (one - c) * (u_old.dot::<D>(u) + c * ut2), zero);
            u = slides.select_v(u.scale(c), u);
            ut2 = slides.select(ut2 * (c * c), ut2);
        }
        // contact_force, the energy, the torques
        let f = n.scale(fn_mag).sub(u.scale(kt));
        let energy = normal_energy + half * kt * ut2;
        let t = cross::<D>(n, f);
        let wgt = F4::load(&b.wgt, m);
        let (t_i, t_j) = (
            ang_scale::<D>(ang_scale::<D>(t, s_i.neg()), wgt),
            ang_scale::<D>(ang_scale::<D>(t, s_j.neg()), wgt),
        );
        u.store::<D>(&mut b.u, m);
        f.scale(wgt).store::<D>(&mut b.f, m);
        if D::DR == 1 {
            t_i.0[0].store(&mut b.t_i[0], m);
            t_j.0[0].store(&mut b.t_j[0], m);
        } else {
            t_i.store::<D>(&mut b.t_i, m);
            t_j.store::<D>(&mut b.t_j, m);
        }
        (wgt * energy).store(&mut b.energy, m);
        (wgt * dissipated).store(&mut b.dissipated, m);
        b.ok[m..m + 4].copy_from_slice(&ok.0);
    }
}
