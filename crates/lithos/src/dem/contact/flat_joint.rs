//! Potyondy's flat-jointed interface (2012): bonded elements in total form, unbonded ones
//! compression-only with an incremental frictional spring each.
//!
//! The interface is the parallel bond's section (`parallel`: radius `R = lambda min(r_i, r_j)`
//! in the contact plane, stiffness per unit area `kn = E / (r_i + r_j)`, `ks = ratio kn`),
//! split into elements: in 2D `N` segments of length `2R / N` along the section; in 3D
//! `N_r` rings times `N_alpha` sectors of the disc. Each element is bonded or not:
//!
//! - a **bonded** element is the parallel bond's cement over its area, integrated exactly by a
//!   rule for quadratics on the element (2D: two Gauss points; 3D: four points on the
//!   element's principal axes at `sqrt(2 I / A)` from its centroid), so that a fully bonded
//!   joint has the stiffness of the parallel bond exactly (`kn A`, `ks A`, `kn I`, `ks J`);
//! - it breaks when the stresses at its centroid pass its strengths: `sigma > sigma_c`
//!   (tension) or `tau > c + tan(phi_b) max(0, -sigma)` (shear);
//! - an **unbonded** element (broken, or left unbonded at installation) carries compression
//!   only, at the same points, with a gap `g` (0, or the installation gap of an element that
//!   was never bonded): `sigma = kn min(0, u_n + g)`; and an incremental shear spring of
//!   stiffness `ks A_e` at its centroid, advanced and capped by `|F_s| <= mu F_n` (Coulomb, the
//!   joint's friction `mu`) exactly as an ordinary contact's (`slide`). The spring is the
//!   element's history, a world vector; it acts at the point midway between the element's
//!   material points on the two particles, so that angular momentum is kept.
//!
//! The normal springs and the bonded elements are the exact gradient of their energy; the
//! shear springs book their friction by the contacts' trapezoidal rule; so the ledger closes
//! as for the other laws. (A slip kept as a total displacement instead would grow without
//! bound as the grains slide apart, and with it the rotational stiffness of its lever.) An
//! interface whose elements are all broken keeps
//! resisting rotation and sliding through its compressed elements, so broken grains
//! interlock; it becomes an ordinary contact only when it has fully opened (no element in
//! compression).

use super::parallel::SectionFrame;
use super::parts::{harmonic, BondPart, BondStiffness};
use super::{slide, Bond, BondLoad, BondState, PairEvent, PairGeometry};
use crate::math::{splitmix64, Dim, Vector};
use std::sync::atomic::{AtomicU64, Ordering};

/// The most elements an interface may have (a bit each in the bond's masks).
pub const MAX_ELEMENTS: usize = 64;

/// The flat-jointed interface's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FlatJoint {
    /// Effective modulus `E` (Pa): normal stiffness per unit area `E / (r_i + r_j)`.
    pub modulus: f64,
    /// `ks / kn`.
    pub shear_ratio: f64,
    /// `lambda`: the interface's radius over the smaller particle's.
    pub radius_multiplier: f64,
    /// Elements: in 2D all of them along the segment; in 3D the rings.
    pub elements_radial: u16,
    /// 3D: sectors of each ring (1 in 2D).
    pub elements_around: u16,
    /// An element's tensile strength `sigma_c` (Pa).
    pub tensile_strength: f64,
    /// An element's cohesion `c` (Pa).
    pub cohesion: f64,
    /// `tan(phi_b)`: growth of a bonded element's shear strength with compression.
    pub friction: f64,
    /// `mu`: the friction coefficient of unbonded elements.
    pub joint_friction: f64,
    /// The fraction of elements left unbonded at installation (drawn per element from the
    /// seed and the particles' ids).
    pub unbonded_fraction: f64,
    /// The gap (m) of the elements left unbonded at installation (0: in touch).
    pub installation_gap: f64,
    pub seed: u64,
}

/// One element of the interface, in the section's coordinates `(a, b)` (along `t` and `u`,
/// `SectionFrame`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Element {
    pub centroid: [f64; 2],
    pub area: f64,
    /// The rule's points (2 in 2D, 4 in 3D), each of weight `area / count`.
    pub points: [[f64; 2]; 4],
    pub count: usize,
}

impl FlatJoint {
    /// Elements in the interface.
    pub fn elements<D: Dim>(&self) -> usize {
        if D::D == 2 {
            self.elements_radial as usize
        } else {
            self.elements_radial as usize * self.elements_around as usize
        }
    }

    /// The stiffnesses per unit area and the interface's radius for particles of radii `r_i`,
    /// `r_j`.
    #[inline(always)]
    pub fn springs(&self, r_i: f64, r_j: f64) -> (f64, f64, f64) {
        let kn = self.modulus / (r_i + r_j);
        (
            kn,
            kn * self.shear_ratio,
            self.radius_multiplier * r_i.min(r_j),
        )
    }

    /// Element `e` of an interface of radius `radius`. 2D: segments from `-R` to `R`. 3D:
    /// element `e` is ring `e / N_alpha` (from the centre out), sector `e % N_alpha` (from
    /// `t`, anticlockwise about the normal); an annular sector of radii `r0, r1` and
    /// half-angle `g` has area `g (r1^2 - r0^2)`, its centroid at `2 sin g (r1^3 - r0^3) /
    /// (3 A)` on its bisector and second moments about the centroid
    /// `(r1^4 - r0^4)/4 (g + sin g cos g) - A xbar^2` (radial) and `(r1^4 - r0^4)/4 (g -
    /// sin g cos g)` (across).
    pub fn element<D: Dim>(&self, e: usize, radius: f64) -> Element {
        if D::D == 2 {
            let n = self.elements_radial as f64;
            let h = 2.0 * radius / n;
            let c = -radius + (e as f64 + 0.5) * h;
            let o = h / (2.0 * 3f64.sqrt());
            Element {
                centroid: [c, 0.0],
                area: h,
                points: [[c - o, 0.0], [c + o, 0.0], [0.0; 2], [0.0; 2]],
                count: 2,
            }
        } else {
            let (nr, na) = (self.elements_radial as usize, self.elements_around as usize);
            let (ring, sector) = (e / na, e % na);
            let r0 = radius * ring as f64 / nr as f64;
            let r1 = radius * (ring + 1) as f64 / nr as f64;
            let g = std::f64::consts::PI / na as f64;
            // a whole ring (one sector) is symmetric: its centroid is the centre, exactly
            let (sg, cg) = if na == 1 { (0.0, -1.0) } else { g.sin_cos() };
            let area = g * (r1 * r1 - r0 * r0);
            let xbar = 2.0 * sg * (r1.powi(3) - r0.powi(3)) / (3.0 * area);
            let q = (r1.powi(4) - r0.powi(4)) / 4.0;
            let i_rad = q * (g + sg * cg) - area * xbar * xbar;
            let i_tan = q * (g - sg * cg);
            let (sa, ca) = ((2.0 * sector as f64 + 1.0) * g).sin_cos();
            let (dr, dt) = ((2.0 * i_rad / area).sqrt(), (2.0 * i_tan / area).sqrt());
            let c = [xbar * ca, xbar * sa];
            Element {
                centroid: c,
                area,
                points: [
                    [c[0] + dr * ca, c[1] + dr * sa],
                    [c[0] - dr * ca, c[1] - dr * sa],
                    [c[0] - dt * sa, c[1] + dt * ca],
                    [c[0] + dt * sa, c[1] - dt * ca],
                ],
                count: 4,
            }
        }
    }

    /// The elements of the bond between particles `gid_i`, `gid_j` left unbonded at
    /// installation, as a mask: element `e` with probability `unbonded_fraction`, from a
    /// hash of the ids, the element and the seed (independent of the order bonds are made).
    pub fn unbonded_at_installation<D: Dim>(&self, gid_i: u64, gid_j: u64) -> u64 {
        if self.unbonded_fraction <= 0.0 {
            return 0;
        }
        let (lo, hi) = (gid_i.min(gid_j), gid_i.max(gid_j));
        let base = splitmix64(splitmix64(self.seed ^ 0xF1A7_101E) ^ lo) ^ hi;
        (0..self.elements::<D>())
            .filter(|&e| {
                let h = splitmix64(base ^ (e as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64 <= self.unbonded_fraction
            })
            .fold(0, |m, e| m | 1u64 << e)
    }
}

/// The elements' history of every flat joint of a world: per joint its bonded and gapped
/// masks, then per element the shear spring of an unbonded element (a world vector). Each joint's words are written only by its own pair, in the
/// force pass (springs) and the break stage (masks); the cells are atomics so that the parallel
/// force pass may write them through a shared reference (relaxed: each word has one writer,
/// and the pass's end orders it before any read).
#[derive(Debug, Default)]
pub struct JointCells {
    words: Vec<AtomicU64>,
}

impl Clone for JointCells {
    fn clone(&self) -> Self {
        Self {
            words: self
                .words
                .iter()
                .map(|w| AtomicU64::new(w.load(Ordering::Relaxed)))
                .collect(),
        }
    }
}

impl serde::Serialize for JointCells {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v: Vec<u64> = self
            .words
            .iter()
            .map(|w| w.load(Ordering::Relaxed))
            .collect();
        v.serialize(s)
    }
}

impl<'de> serde::Deserialize<'de> for JointCells {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let v = Vec::<u64>::deserialize(d)?;
        Ok(Self {
            words: v.into_iter().map(AtomicU64::new).collect(),
        })
    }
}

/// A joint's words: `[bonded, gapped, then per element its shear spring (D)]`.
const HEADER: usize = 2;

impl JointCells {
    /// Reserves the words of a joint of `elements` elements, bonded but for `unbonded`
    /// (which have the installation gap if `gapped`); returns its offset.
    pub fn add<D: Dim>(&mut self, elements: usize, unbonded: u64, gapped: bool) -> u32 {
        let o = self.words.len();
        let all = if elements == 64 {
            u64::MAX
        } else {
            (1u64 << elements) - 1
        };
        self.words.push(AtomicU64::new(all & !unbonded));
        self.words
            .push(AtomicU64::new(if gapped { unbonded } else { 0 }));
        self.words
            .extend((0..elements * D::D).map(|_| AtomicU64::new(0f64.to_bits())));
        u32::try_from(o).expect("too many flat-joint elements")
    }

    pub fn len(&self) -> usize {
        self.words.len()
    }

    /// The words of the joint at `joint` with `springs` spring words: header and springs.
    pub fn words(&self, joint: u32, springs: usize) -> Vec<u64> {
        let o = joint as usize;
        (self.words[o..o + HEADER + springs].iter())
            .map(|w| w.load(Ordering::Relaxed))
            .collect()
    }

    /// Sets the words of the joint at `joint` (as `words` gave them).
    pub fn set_words(&self, joint: u32, words: &[u64]) {
        for (w, &v) in self.words[joint as usize..].iter().zip(words) {
            w.store(v, Ordering::Relaxed);
        }
    }
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    #[inline(always)]
    pub fn bonded(&self, joint: u32) -> u64 {
        self.words[joint as usize].load(Ordering::Relaxed)
    }
    #[inline(always)]
    pub fn gapped(&self, joint: u32) -> u64 {
        self.words[joint as usize + 1].load(Ordering::Relaxed)
    }
    pub fn set_bonded(&self, joint: u32, mask: u64) {
        self.words[joint as usize].store(mask, Ordering::Relaxed)
    }

    #[inline(always)]
    fn vector<D: Dim>(&self, at: usize) -> D::V {
        let mut c = [0.0; 3];
        for (k, x) in c.iter_mut().enumerate().take(D::D) {
            *x = f64::from_bits(self.words[at + k].load(Ordering::Relaxed));
        }
        D::v_from(&c[..D::D])
    }
    #[inline(always)]
    fn set_vector<D: Dim>(&self, at: usize, v: D::V) {
        let c = v.to3();
        // 2D vectors pad to [x, y, 0]
        for (k, x) in c.iter().enumerate().take(D::D) {
            self.words[at + k].store(x.to_bits(), Ordering::Relaxed);
        }
    }

    /// Element `e`'s shear spring.
    #[inline(always)]
    pub fn shear<D: Dim>(&self, joint: u32, e: usize) -> D::V {
        self.vector::<D>(joint as usize + HEADER + e * D::D)
    }
    #[inline(always)]
    pub fn set_shear<D: Dim>(&self, joint: u32, e: usize, u: D::V) {
        self.set_vector::<D>(joint as usize + HEADER + e * D::D, u);
    }
}

/// The joint's kinematics at x^n: the section frame and the displacement of j's material
/// point relative to i's at the section's centre, `delta0`, and its change across the
/// section, `(t_j - t_i, u_j - u_i)` per unit length.
struct Kinematics<D: Dim> {
    frame: SectionFrame<D>,
    delta0: D::V,
    dt: D::V,
    du: D::V,
    n: D::V,
    inv_d: f64,
}

impl<D: Dim> Kinematics<D> {
    #[inline(always)]
    fn of(bond: &Bond<D>, g: &PairGeometry<D>, rot_i: D::R, rot_j: D::R) -> Self {
        let frame = SectionFrame::of(bond, rot_i, rot_j);
        Self {
            delta0: g.branch + frame.p_j - frame.p_i,
            dt: frame.t_j - frame.t_i,
            du: frame.u_j - frame.u_i,
            frame,
            n: g.n,
            inv_d: 1.0 / g.dist,
        }
    }
    /// The relative displacement at section point `(a, b)`.
    #[inline(always)]
    fn delta(&self, [a, b]: [f64; 2]) -> D::V {
        self.delta0 + self.dt * a + self.du * b
    }
    /// The levers from each centre to the point midway between the material points at
    /// section point `(a, b)` on the two particles (a shear spring's point of action).
    #[inline(always)]
    fn midway(&self, pt: [f64; 2]) -> (D::V, D::V) {
        let (l_i, l_j) = self.levers(pt);
        let half = self.delta(pt) * 0.5;
        (l_i + half, l_j - half)
    }
    /// The levers to section point `(a, b)` from each centre.
    #[inline(always)]
    fn levers(&self, [a, b]: [f64; 2]) -> (D::V, D::V) {
        let f = &self.frame;
        (f.p_i + f.t_i * a + f.u_i * b, f.p_j + f.t_j * a + f.u_j * b)
    }
}

/// The sums of the joint's springs.
struct Sums<D: Dim> {
    f: D::V,
    ti: D::A,
    tj: D::A,
    energy: f64,
    /// Resultant normal force (tension positive) and shear force.
    normal: f64,
    shear: D::V,
}

impl<D: Dim> Sums<D> {
    fn zero() -> Self {
        Self {
            f: D::V::zero(),
            ti: D::A::zero(),
            tj: D::A::zero(),
            energy: 0.0,
            normal: 0.0,
            shear: D::V::zero(),
        }
    }

    /// One spring at a section point of levers `(l_i, l_j)` with displacement `x` (the
    /// point's): energy `1/2 kn_w m^2 + 1/2 ks_w |s|^2`, `s` the part of `x` in
    /// the current tangent plane, `m` the normal opening `x . n` (bonded) or its compressive
    /// part with the gap. Force and torques are its exact gradient (the normal's turn with
    /// the branch included, as in `point_bond_state`): on j `-(phi + (kn_w m - ks_w x.n) s /
    /// d)` with `phi = kn_w m n + ks_w s`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn spring(
        &mut self,
        k: &Kinematics<D>,
        x: D::V,
        (l_i, l_j): (D::V, D::V),
        kn_w: f64,
        ks_w: f64,
        gap: Option<f64>,
    ) -> f64 {
        let xn = x.dot(k.n);
        let s = x - k.n * xn;
        let m = match gap {
            None => xn,
            Some(g) => (xn + g).min(0.0),
        };
        let phi = k.n * (kn_w * m) + s * ks_w;
        self.f -= phi + s * ((kn_w * m - ks_w * xn) * k.inv_d);
        self.ti += D::cross(l_i, phi);
        self.tj -= D::cross(l_j, phi);
        self.energy += 0.5 * (kn_w * m * m + ks_w * s.norm2());
        self.normal += kn_w * m;
        self.shear += s * ks_w;
        m
    }
}

/// What one evaluation of a joint gives beyond its `BondState`: what happened to it, and
/// the friction dissipated by the unbonded elements' springs (the break stage finds the
/// broken elements again, `breaks`).
#[derive(Clone, Copy, Debug, Default)]
pub struct JointStep {
    pub event: PairEvent,
    pub dissipated: f64,
}

impl FlatJoint {
    /// Element `el`'s strength test on the stresses at its centroid (times the bond's scatter
    /// `factor`).
    #[inline(always)]
    fn element_failure<D: Dim>(
        &self,
        k: &Kinematics<D>,
        el: &Element,
        factor: f64,
        kn: f64,
        ks: f64,
    ) -> PairEvent {
        let x = k.delta(el.centroid);
        let xn = x.dot(k.n);
        BondLoad {
            tension: kn * xn,
            shear: ks * (x - k.n * xn).norm(),
            normal: kn * xn,
        }
        .failure(
            self.tensile_strength * factor,
            self.cohesion * factor,
            self.friction,
        )
    }

    /// The elements of mask `bonded` whose centroid stresses pass their strengths, as a mask,
    /// and the mode of the first.
    fn failures<D: Dim>(
        &self,
        k: &Kinematics<D>,
        bonded: u64,
        factor: f64,
        (kn, ks, radius): (f64, f64, f64),
    ) -> (u64, PairEvent) {
        let (mut broken, mut first) = (0u64, PairEvent::None);
        let mut m = bonded;
        while m != 0 {
            let e = m.trailing_zeros() as usize;
            m &= m - 1;
            let ev = self.element_failure(k, &self.element::<D>(e, radius), factor, kn, ks);
            if ev != PairEvent::None {
                broken |= 1 << e;
                if first == PairEvent::None {
                    first = ev;
                }
            }
        }
        (broken, first)
    }

    /// The gap of unbonded element `e`: the installation gap if it was left unbonded with one
    /// (`gapped`), else 0 (a broken element's surfaces met at bonding).
    #[inline(always)]
    fn gap(&self, gapped: u64, e: usize) -> f64 {
        if gapped >> e & 1 == 1 {
            self.installation_gap
        } else {
            0.0
        }
    }

    /// Element `e`'s springs added to `sums`: bonded, the cement at its rule's points; else
    /// compression only at them with gap `gap`, and its shear spring of `cells`. Returns
    /// whether an unbonded element is in compression.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn element_forces<D: Dim>(
        sums: &mut Sums<D>,
        k: &Kinematics<D>,
        (cells, joint, e): (&JointCells, u32, usize),
        el: &Element,
        bonded: bool,
        gap: f64,
        kn: f64,
        ks: f64,
    ) -> bool {
        let w = el.area / el.count as f64;
        if bonded {
            for &pt in &el.points[..el.count] {
                sums.spring(k, k.delta(pt), k.levers(pt), kn * w, ks * w, None);
            }
            return false;
        }
        let mut closed = false;
        for &pt in &el.points[..el.count] {
            let m = sums.spring(k, k.delta(pt), k.levers(pt), kn * w, 0.0, Some(gap));
            closed |= m < 0.0;
        }
        let phi = cells.shear::<D>(joint, e) * (ks * el.area);
        let (l_i, l_j) = k.midway(el.centroid);
        sums.f -= phi;
        sums.ti += D::cross(l_i, phi);
        sums.tj -= D::cross(l_j, phi);
        sums.energy += 0.5 * phi.norm2() / (ks * el.area);
        sums.shear += phi;
        closed
    }

    /// The joint's forces with elements `bonded` bonded, the others frictional with the
    /// shear springs of `cells` (the state at rest: nothing advanced), and whether an
    /// unbonded element is in compression.
    fn forces<D: Dim>(
        &self,
        k: &Kinematics<D>,
        cells: &JointCells,
        joint: u32,
        bonded: u64,
        (kn, ks, radius): (f64, f64, f64),
    ) -> (Sums<D>, bool) {
        let mut sums = Sums::zero();
        let gapped = cells.gapped(joint);
        let mut closed = false;
        for e in 0..self.elements::<D>() {
            let el = self.element::<D>(e, radius);
            closed |= Self::element_forces(
                &mut sums,
                k,
                (cells, joint, e),
                &el,
                bonded >> e & 1 == 1,
                self.gap(gapped, e),
                kn,
                ks,
            );
        }
        (sums, closed)
    }

    /// Advances the shear spring of unbonded element `e` (`just_broken`: it starts from its
    /// shear displacement at the break capped by friction, as a broken bond's contact does)
    /// by one step with the relative velocity `vel = (v_i, v_j, w_i, w_j)` of its points
    /// (`slide`). Returns the friction dissipated (by an element already unbonded; a break's
    /// is in its release).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn element_advance<D: Dim>(
        &self,
        k: &Kinematics<D>,
        (cells, joint, e): (&JointCells, u32, usize),
        el: &Element,
        gap: f64,
        just_broken: bool,
        (v_i, v_j, w_i, w_j): (D::V, D::V, D::A, D::A),
        (twist, dt): (f64, f64),
        kn: f64,
        ks: f64,
    ) -> f64 {
        let w = el.area / el.count as f64;
        // the element's compressive force
        let compression: f64 = el.points[..el.count]
            .iter()
            .map(|&pt| -kn * w * (k.delta(pt).dot(k.n) + gap).min(0.0))
            .sum();
        let k_s = ks * el.area;
        let limit = self.joint_friction * compression;
        let mut dissipated = 0.0;
        let u = if just_broken {
            let x = k.delta(el.centroid);
            let u = x - k.n * x.dot(k.n);
            let m = u.norm();
            if k_s * m > limit {
                u * (limit / (k_s * m))
            } else {
                u
            }
        } else {
            let (l_i, l_j) = k.midway(el.centroid);
            let v_rel = v_j + D::ang_cross(w_j, l_j) - v_i - D::ang_cross(w_i, l_i);
            let mut u = cells.shear::<D>(joint, e);
            dissipated = slide::<D>(&mut u, k.n, v_rel, twist, dt, k_s, limit).0;
            u
        };
        cells.set_shear::<D>(joint, e, u);
        dissipated
    }

    fn bond_state<D: Dim>(sums: Sums<D>, k: &Kinematics<D>) -> BondState<D> {
        let ut = k.delta0 - k.n * k.delta0.dot(k.n);
        BondState {
            fn_tension: sums.normal,
            ut,
            ft: sums.shear.norm(),
            energy: sums.energy,
            f: sums.f,
            ti: sums.ti,
            tj: sums.tj,
            load: BondLoad {
                tension: sums.normal,
                shear: sums.shear.norm(),
                normal: sums.normal,
            },
        }
    }

    /// The force pass's step of a joint: the elements that break at x^n, the springs
    /// advanced, and the joint's force with the broken elements frictional. The event is a
    /// break (of the first broken element's mode), or `JointOpened` when no element is
    /// bonded or compressed: the pair is an ordinary contact from this step on (so that a
    /// joint whose elements have turned away never keeps the grains from meeting).
    #[allow(clippy::too_many_arguments)]
    pub fn step<D: Dim>(
        &self,
        bond: &Bond<D>,
        cells: &JointCells,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
        vel: (D::V, D::V, D::A, D::A),
        dt: f64,
        breakable: bool,
    ) -> (BondState<D>, JointStep) {
        // one pass over the elements: each tested, advanced and summed in turn (the same
        // sums, in the same order, as `failures` then `forces` give the break stage)
        let k = Kinematics::of(bond, g, rot_i, rot_j);
        let (kn, ks, radius) = self.springs(r_i, r_j);
        let joint = bond.joint;
        let (bonded, gapped) = (cells.bonded(joint), cells.gapped(joint));
        let twist = 0.5 * (D::ang_along(vel.2, k.n) + D::ang_along(vel.3, k.n));
        let (mut broken, mut event, mut dissipated) = (0u64, PairEvent::None, 0.0);
        let mut sums = Sums::zero();
        let mut closed = false;
        for e in 0..self.elements::<D>() {
            let el = self.element::<D>(e, radius);
            let was_bonded = bonded >> e & 1 == 1;
            let mut just_broken = false;
            if was_bonded && breakable {
                let ev = self.element_failure(&k, &el, bond.strength_factor, kn, ks);
                if ev != PairEvent::None {
                    broken |= 1 << e;
                    just_broken = true;
                    if event == PairEvent::None {
                        event = ev;
                    }
                }
            }
            let gap = self.gap(gapped, e);
            if !was_bonded || just_broken {
                dissipated += self.element_advance(
                    &k,
                    (cells, joint, e),
                    &el,
                    gap,
                    just_broken,
                    vel,
                    (twist, dt),
                    kn,
                    ks,
                );
            }
            closed |= Self::element_forces(
                &mut sums,
                &k,
                (cells, joint, e),
                &el,
                was_bonded && !just_broken,
                gap,
                kn,
                ks,
            );
        }
        let now = bonded & !broken;
        if event == PairEvent::None && now == 0 && !closed {
            event = PairEvent::JointOpened;
        }
        (Self::bond_state(sums, &k), JointStep { event, dissipated })
    }

    /// The break stage's view of a step: the joint's state before the step's breaks and
    /// after them, and the broken elements (the same test as `step`, on the same numbers).
    #[allow(clippy::too_many_arguments)]
    pub fn breaks<D: Dim>(
        &self,
        bond: &Bond<D>,
        cells: &JointCells,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
    ) -> (BondState<D>, BondState<D>, u64) {
        let k = Kinematics::of(bond, g, rot_i, rot_j);
        let (kn, ks, radius) = self.springs(r_i, r_j);
        let bonded = cells.bonded(bond.joint);
        let (broken, _) = if bond.unbreakable {
            (0, PairEvent::None)
        } else {
            self.failures(&k, bonded, bond.strength_factor, (kn, ks, radius))
        };
        let (before, _) = self.forces(&k, cells, bond.joint, bonded, (kn, ks, radius));
        let (after, _) = self.forces(&k, cells, bond.joint, bonded & !broken, (kn, ks, radius));
        (
            Self::bond_state(before, &k),
            Self::bond_state(after, &k),
            broken,
        )
    }

    /// Element `e`'s centroid in the world, relative to particle i's centre, and its stresses
    /// `(sigma, tau)` at x^n as a bonded element (for the break log).
    #[allow(clippy::too_many_arguments)]
    pub fn element_report<D: Dim>(
        &self,
        bond: &Bond<D>,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
        e: usize,
    ) -> (D::V, f64, f64, f64) {
        let k = Kinematics::of(bond, g, rot_i, rot_j);
        let (kn, ks, radius) = self.springs(r_i, r_j);
        let el = self.element::<D>(e, radius);
        let x = k.delta(el.centroid);
        let xn = x.dot(k.n);
        (
            k.levers(el.centroid).0,
            kn * xn,
            ks * (x - k.n * xn).norm(),
            el.area,
        )
    }
}

impl BondPart for FlatJoint {
    const NAME: &'static str = "flat_joint";

    /// The joint at rest with its elements' current state (`forces`).
    #[inline(always)]
    fn state<D: Dim>(
        &self,
        bond: &Bond<D>,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
        cells: &JointCells,
    ) -> BondState<D> {
        let k = Kinematics::of(bond, g, rot_i, rot_j);
        let (kn, ks, radius) = self.springs(r_i, r_j);
        let bonded = cells.bonded(bond.joint);
        let (sums, _) = self.forces(&k, cells, bond.joint, bonded, (kn, ks, radius));
        Self::bond_state(sums, &k)
    }

    /// An element's test (`failures` applies it per element at its centroid).
    fn failure(&self, load: &BondLoad, factor: f64) -> PairEvent {
        load.failure(
            self.tensile_strength * factor,
            self.cohesion * factor,
            self.friction,
        )
    }

    /// A fully bonded joint's, the parallel bond's cement: `kn A`, `ks A`, `kn I`, `ks J`
    /// (an unbonded element is no stiffer than a bonded one).
    fn stiffness<D: Dim>(&self, r_i: f64, r_j: f64) -> BondStiffness {
        let (kn, ks, radius) = self.springs(r_i, r_j);
        let sec = super::parallel::Section::of::<D>(radius);
        BondStiffness {
            kn: kn * sec.area,
            kt: ks * sec.area,
            bend: kn * sec.inertia,
            twist: ks * sec.polar,
        }
    }

    fn strength<D: Dim>(&self, r_i: f64, r_j: f64) -> (f64, f64) {
        let (_, _, radius) = self.springs(r_i, r_j);
        let sec = super::parallel::Section::of::<D>(radius);
        (self.tensile_strength * sec.area, self.cohesion * sec.area)
    }

    /// Moduli in series, the smaller interface and element count, the weaker strengths.
    fn mix(&self, other: &Self) -> Self {
        Self {
            modulus: harmonic(self.modulus, other.modulus),
            shear_ratio: self.shear_ratio.min(other.shear_ratio),
            radius_multiplier: self.radius_multiplier.min(other.radius_multiplier),
            elements_radial: self.elements_radial.min(other.elements_radial),
            elements_around: self.elements_around.min(other.elements_around),
            tensile_strength: self.tensile_strength.min(other.tensile_strength),
            cohesion: self.cohesion.min(other.cohesion),
            friction: self.friction.min(other.friction),
            joint_friction: self.joint_friction.min(other.joint_friction),
            unbonded_fraction: self.unbonded_fraction.max(other.unbonded_fraction),
            installation_gap: self.installation_gap.max(other.installation_gap),
            seed: self.seed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};

    fn joint(nr: u16, na: u16) -> FlatJoint {
        FlatJoint {
            modulus: 1e9,
            shear_ratio: 0.4,
            radius_multiplier: 1.0,
            elements_radial: nr,
            elements_around: na,
            tensile_strength: 1e6,
            cohesion: 2e6,
            friction: 0.0,
            joint_friction: 0.5,
            unbonded_fraction: 0.0,
            installation_gap: 0.0,
            seed: 1,
        }
    }

    /// The elements tile the section and their rules reproduce its area and second
    /// moments: in 2D 2R and 2R^3/3, in 3D pi R^2 and pi R^4/4 about each diameter (the
    /// annular sectors' closed forms, summed over rings and sectors).
    #[test]
    fn the_elements_tile_the_section() {
        let r: f64 = 0.7;
        for (d2, fj) in [
            (true, joint(1, 1)),
            (true, joint(5, 1)),
            (false, joint(1, 1)),
            (false, joint(1, 3)),
            (false, joint(2, 6)),
            (false, joint(3, 4)),
        ] {
            let (n, want_a, want_i) = if d2 {
                (fj.elements::<D2>(), 2.0 * r, 2.0 * r.powi(3) / 3.0)
            } else {
                let a = std::f64::consts::PI * r * r;
                (fj.elements::<D3>(), a, a * r * r / 4.0)
            };
            let (mut a, mut ia, mut ib, mut iab, mut ca, mut cb) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for e in 0..n {
                let el = if d2 {
                    fj.element::<D2>(e, r)
                } else {
                    fj.element::<D3>(e, r)
                };
                let w = el.area / el.count as f64;
                let (mut ma, mut mb) = (0.0, 0.0);
                for p in &el.points[..el.count] {
                    a += w;
                    ia += w * p[0] * p[0];
                    ib += w * p[1] * p[1];
                    iab += w * p[0] * p[1];
                    ca += w * p[0];
                    cb += w * p[1];
                    ma += p[0] / el.count as f64;
                    mb += p[1] / el.count as f64;
                }
                // the rule's points are centred on the element's centroid
                assert!((ma - el.centroid[0]).abs() < 1e-15 && (mb - el.centroid[1]).abs() < 1e-15);
            }
            assert!((a / want_a - 1.0).abs() < 1e-14, "area {a} {want_a}");
            assert!((ia / want_i - 1.0).abs() < 1e-13, "I_a {ia} {want_i}");
            assert!(ca.abs() < 1e-15 && cb.abs() < 1e-15 && iab.abs() < 1e-15);
            if !d2 {
                assert!((ib / want_i - 1.0).abs() < 1e-13, "I_b {ib} {want_i}");
            }
        }
    }

    /// The unbonded fraction is drawn per element: about the fraction asked, over many
    /// joints, and the same for the pair in either order.
    #[test]
    fn the_unbonded_fraction_is_drawn_per_element() {
        let fj = FlatJoint {
            unbonded_fraction: 0.3,
            ..joint(2, 5)
        };
        let n = 2000u64;
        let unbonded: u32 = (0..n)
            .map(|k| fj.unbonded_at_installation::<D3>(k, k + 7).count_ones())
            .sum();
        let f = unbonded as f64 / (n as f64 * 10.0);
        // 20000 draws: the standard deviation of the fraction is 0.0032
        assert!((f - 0.3).abs() < 0.015, "{f}");
        assert_eq!(
            fj.unbonded_at_installation::<D3>(3, 9),
            fj.unbonded_at_installation::<D3>(9, 3)
        );
        assert_eq!(joint(2, 5).unbonded_at_installation::<D3>(3, 9), 0);
    }

    /// The joint's force and torques are the exact gradient of its energy (central
    /// differences of the energy over the partners' positions and rotations), with elements
    /// bonded, unbonded in compression and open; in 2D and 3D.
    fn gradient_is_exact<D: Dim>(fj: FlatJoint, bonded: u64, pos: &[f64], turn: &[f64]) {
        use super::super::make_bond;
        let (r_i, r_j) = (1.0e-3, 1.2e-3);
        let x_i = D::V::zero();
        let x_j = D::v_from(&pos[..D::D]);
        let g0 = PairGeometry::<D>::new(x_j - x_i, r_i, r_j);
        let rot0 = D::rot_identity();
        let bond = make_bond::<D>(0, 1, 0, 1, &g0, rot0, rot0, 0, false, 1.0);
        let mut cells = JointCells::default();
        let mut bond = bond;
        bond.joint = cells.add::<D>(
            fj.elements::<D>(),
            !bonded & ((1u64 << fj.elements::<D>()) - 1),
            false,
        );
        // (the unbonded elements' shear springs are no potential: their force is the
        // spring's, their work booked by `slide`; they are at zero here)
        // the deformed state: j moved and both turned; `dth(v, k)` is v about axis k (2D: z)
        let unit = |m: usize| {
            let mut u = [0.0; 3];
            u[m] = 1.0;
            D::v_from(&u[..D::D])
        };
        let dth = |v: f64, k: usize| -> D::A {
            if D::D == 2 {
                D::cross(unit(0), unit(1)) * v
            } else {
                D::cross(unit((k + 1) % 3), unit((k + 2) % 3)) * v
            }
        };
        let ang = turn[0];
        let rot_i = D::rot_integrate(rot0, dth(ang * 0.5, if D::D == 2 { 2 } else { 0 }));
        let rot_j = D::rot_integrate(rot0, dth(-ang, if D::D == 2 { 2 } else { 1 }));
        let x_j = x_j + D::v_from(&[-2.0e-7, 1.5e-7, 0.7e-7][..D::D]);
        let energy = |xj: D::V, ri: D::R, rj: D::R| {
            let g = PairGeometry::<D>::new(xj - x_i, r_i, r_j);
            fj.state(&bond, &g, ri, rj, r_i, r_j, &cells).energy
        };
        let g = PairGeometry::<D>::new(x_j - x_i, r_i, r_j);
        let s = fj.state(&bond, &g, rot_i, rot_j, r_i, r_j, &cells);
        assert!(s.energy > 0.0);
        let h = 1e-12;
        let fa = s.f.to3();
        for k in 0..D::D {
            let mut d = [0.0; 3];
            d[k] = h;
            let dv = D::v_from(&d[..D::D]);
            let de = (energy(x_j + dv, rot_i, rot_j) - energy(x_j - dv, rot_i, rot_j)) / (2.0 * h);
            assert!(
                (fa[k] + de).abs() <= 1e-6 * s.f.norm(),
                "force {k}: {} {}",
                fa[k],
                -de
            );
        }
        let axes = if D::D == 2 { vec![2] } else { vec![0, 1, 2] };
        let (ti, tj) = (s.ti.to3(), s.tj.to3());
        let hr = 1e-9;
        for &k in &axes {
            let de_i = (energy(x_j, D::rot_integrate(rot_i, dth(hr, k)), rot_j)
                - energy(x_j, D::rot_integrate(rot_i, dth(-hr, k)), rot_j))
                / (2.0 * hr);
            let de_j = (energy(x_j, rot_i, D::rot_integrate(rot_j, dth(hr, k)))
                - energy(x_j, rot_i, D::rot_integrate(rot_j, dth(-hr, k))))
                / (2.0 * hr);
            let scale = s.f.norm() * r_i;
            assert!(
                (ti[k] + de_i).abs() <= 1e-6 * scale,
                "torque i {k}: {} {}",
                ti[k],
                -de_i
            );
            assert!(
                (tj[k] + de_j).abs() <= 1e-6 * scale,
                "torque j {k}: {} {}",
                tj[k],
                -de_j
            );
        }
    }

    #[test]
    fn forces_are_the_energy_gradient() {
        let fj = FlatJoint {
            installation_gap: 0.0,
            ..joint(3, 1)
        };
        let pos = [2.2e-3 - 1e-7, 0.0, 0.0];
        for bonded in [0b111u64, 0b001, 0b000] {
            gradient_is_exact::<D2>(fj, bonded, &pos, &[1e-4]);
        }
        let fj3 = joint(2, 3);
        for bonded in [0b111111u64, 0b000101, 0] {
            gradient_is_exact::<D3>(fj3, bonded, &pos, &[1e-4, 0.0, 0.0]);
        }
    }
}
