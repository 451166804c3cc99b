//! Contact laws, eqs. (19)-(24), and the force of one pair.
//!
//! Sign conventions (docs/theory.md): the normal `n` points from particle i to particle j;
//! the force computed is the force **on j** (on i it is the opposite); the contact point lies
//! on the branch line at `x_i + s_i n`, `s_i = (d + r_i - r_j)/2`, shared by both partners so
//! that angular momentum is conserved exactly. The tangential displacement `u_t` is that of
//! j's contact point relative to i's; the tangential force on j is `-k_t u_t`.

use crate::math::{splitmix64, Dim, Vector};

pub mod bond;
pub mod damping;
pub mod flat_joint;
pub mod hertz;
pub mod linear;
pub mod parallel;
pub mod parts;

pub use flat_joint::JointCells;
pub use parts::{BondModel, BondStiffness, Damping, Normal, Tangential};

/// Unbonded contact, composed of parts (`parts`): a normal part (compression only), a
/// tangential part (the incremental spring's stiffness) and Coulomb friction capping the
/// tangential force (eqs. 21, 24). The one place that turns an overlap and the pair's
/// effective radius into forces, stiffnesses and energies, for the force kernel, the walls,
/// the break stage, the time-step bound and the energy ledger alike.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactLaw {
    pub normal: Normal,
    pub tangential: Tangential,
    /// Coulomb friction coefficient mu.
    pub friction: f64,
    /// The normal dashpot (none by default).
    pub damping: Damping,
}

/// What the springs give at one overlap.
#[derive(Clone, Copy, Debug)]
pub struct ContactSprings {
    /// Normal force magnitude (compression).
    pub fn_mag: f64,
    /// Tangential stiffness at this overlap.
    pub kt: f64,
    /// Elastic energy of the normal spring.
    pub normal_energy: f64,
}

/// The effective radius of two spheres in contact, `r_i r_j / (r_i + r_j)`.
#[inline(always)]
pub fn effective_radius(r_i: f64, r_j: f64) -> f64 {
    r_i * r_j / (r_i + r_j)
}

impl ContactLaw {
    /// The paper's linear law.
    pub fn linear(kn: f64, kt: f64, friction: f64) -> Self {
        Self {
            normal: Normal::Linear(linear::LinearNormal { kn }),
            tangential: Tangential::Linear(linear::LinearTangential { kt }),
            friction,
            damping: Damping::default(),
        }
    }

    /// Hertz-Mindlin for spheres of Young's modulus `e` and Poisson's ratio `nu`.
    pub fn hertz_mindlin(e: f64, nu: f64, friction: f64, bound_overlap: f64) -> Self {
        Self {
            normal: Normal::Hertz(hertz::HertzNormal::of(e, nu, bound_overlap)),
            tangential: Tangential::Mindlin(hertz::MindlinTangential::of(e, nu, bound_overlap)),
            friction,
            damping: Damping::default(),
        }
    }

    /// The same law with a normal dashpot that gives a head-on impact the restitution `e`
    /// (0 < e <= 1; 1: none), by the normal part's law (`damping`).
    pub fn with_restitution(self, e: f64) -> Self {
        Self {
            damping: Damping::Viscous(damping::ViscousNormal {
                ratio: self.normal.damping_ratio(e),
            }),
            ..self
        }
    }

    /// The dashpot's coefficient `c = 2 zeta sqrt(m* k_n)` at `overlap` for reduced mass
    /// `m_star` (0 without damping).
    #[inline(always)]
    pub fn dashpot(&self, overlap: f64, r_star: f64, m_star: f64) -> f64 {
        let zeta = self.damping.ratio();
        if zeta == 0.0 {
            0.0
        } else {
            2.0 * zeta * (m_star * self.normal.stiffness(overlap, r_star)).sqrt()
        }
    }

    /// The linear springs' stiffnesses `(k_n, k_t)`, if both parts are linear.
    pub fn linear_stiffness(&self) -> Option<(f64, f64)> {
        match (self.normal, self.tangential) {
            (Normal::Linear(n), Tangential::Linear(t)) => Some((n.kn, t.kt)),
            _ => None,
        }
    }

    /// The law's parts by name ("linear + linear", "hertz + mindlin").
    pub fn name(&self) -> String {
        format!("{} + {}", self.normal.name(), self.tangential.name())
    }

    /// The springs at overlap `overlap > 0` of a pair of effective radius `r_star`.
    #[inline(always)]
    pub fn springs(&self, overlap: f64, r_star: f64) -> ContactSprings {
        let n = self.normal.spring(overlap, r_star);
        ContactSprings {
            fn_mag: n.fn_mag,
            kt: self.tangential.stiffness(overlap, r_star),
            normal_energy: n.energy,
        }
    }

    /// Upper bounds of the tangent stiffnesses (dF_n/d delta, k_t) of a contact at overlap
    /// `overlap` (0 for a listed pair apart) for the time-step bound.
    pub fn bound_stiffness(&self, overlap: f64, r_star: f64) -> (f64, f64) {
        (
            self.normal.bound_stiffness(overlap, r_star),
            self.tangential.bound_stiffness(overlap, r_star),
        )
    }

    /// The tangential stiffness with which an opening contact's spring is booked as friction
    /// (`opening_dissipation`).
    #[inline(always)]
    pub fn opening_kt(&self) -> f64 {
        self.tangential.opening_stiffness()
    }

    /// The law of a contact between two bodies of laws `self` and `other` (`dem::species`):
    /// each part mixed, the smaller friction; none for parts of different types.
    pub fn mix(&self, other: &Self) -> Option<Self> {
        Some(Self {
            normal: self.normal.mix(&other.normal)?,
            tangential: self.tangential.mix(&other.tangential)?,
            friction: self.friction.min(other.friction),
            damping: self.damping.mix(&other.damping)?,
        })
    }
}

/// The law bonds are made with: its registered part (`parts::BondPart`; the paper's is
/// `bond::BrittleBond`, eqs. 20-23), and whether it may break at all. The bonds keep the part
/// once, in `Bonds::models`, and an index to it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondLaw {
    pub model: BondModel,
    /// Never breaks (e.g. inside a coupling overlap).
    pub unbreakable: bool,
}

impl BondLaw {
    /// The paper's brittle bond with springs `kn`, `kt`, strengths `rn`, `rt` and the
    /// Mohr-Coulomb growth `mu_b` of the shear strength (0: eq. 23).
    pub fn brittle(kn: f64, kt: f64, rn: f64, rt: f64, mu_b: f64) -> Self {
        Self {
            model: BondModel::Brittle(bond::BrittleBond {
                kn,
                kt,
                strength_normal: rn,
                strength_tangential: rt,
                shear_friction: mu_b,
            }),
            unbreakable: false,
        }
    }

    /// The translational springs `(k_n, k_t)` of a bond between particles of radii `r_i`,
    /// `r_j` (a cemented bond's include its cross-section's).
    #[inline(always)]
    pub fn stiffness<D: Dim>(&self, r_i: f64, r_j: f64) -> (f64, f64) {
        let k = self.model.stiffness::<D>(r_i, r_j);
        (k.kn, k.kt)
    }
}

/// A bond between two particles, with its reference state: the bonded state is stress free.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Bond<D: Dim> {
    /// Global ids of the partners (stable across reordering).
    pub gid_i: u64,
    pub gid_j: u64,
    /// Local indices of the partners.
    pub i: u32,
    pub j: u32,
    /// Reference distance between the centres.
    pub d0: f64,
    /// Vectors from each centre to the bond's contact point at bonding, in the particle's body
    /// frame. Rotated by the current orientation they give the material points whose relative
    /// displacement is the bond's total shear displacement.
    pub body_i: D::V,
    pub body_j: D::V,
    /// The section's in-plane reference of a cemented bond (`parallel`; the paper's bond does
    /// not use it): each particle's is `Dim::perpendicular` of its body-frame normal, a fixed
    /// function of it; j's turned about the normal by this angle is i's, so that both glue the
    /// same material points. Zero for bonds made between unrotated particles (and always in 2D).
    pub plane_twist: f64,
    /// The bond's model: its index in `Bonds::models`.
    pub model: u16,
    /// A flat joint's words in `Bonds::joints` (`NO_JOINT` for the other models).
    pub joint: u32,
    /// Never breaks (e.g. inside a coupling overlap).
    pub unbreakable: bool,
    pub intact: bool,
    /// The factor on the model's strengths (Weibull scatter, `WeibullScatter`; 1 without).
    pub strength_factor: f64,
}

/// The bonds of a world and the models they use. A case has one bond model (or a few), so each
/// bond holds an index to it rather than a copy: the bonds stay small for the force pass.
/// Derefs to the list of bonds.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Bonds<D: Dim> {
    list: Vec<Bond<D>>,
    pub models: Vec<BondModel>,
    /// The flat joints' element states (`flat_joint`).
    pub joints: flat_joint::JointCells,
}

/// `Bond::joint` of a bond that is not a flat joint.
pub const NO_JOINT: u32 = u32::MAX;

impl<D: Dim> std::ops::Deref for Bonds<D> {
    type Target = Vec<Bond<D>>;
    fn deref(&self) -> &Vec<Bond<D>> {
        &self.list
    }
}

impl<'a, D: Dim> IntoIterator for &'a Bonds<D> {
    type Item = &'a Bond<D>;
    type IntoIter = std::slice::Iter<'a, Bond<D>>;
    fn into_iter(self) -> Self::IntoIter {
        self.list.iter()
    }
}

impl<D: Dim> std::ops::DerefMut for Bonds<D> {
    fn deref_mut(&mut self) -> &mut Vec<Bond<D>> {
        &mut self.list
    }
}

impl<D: Dim> Bonds<D> {
    /// The index of `model` in the table, added if new.
    pub fn model_index(&mut self, model: BondModel) -> u16 {
        match self.models.iter().position(|m| *m == model) {
            Some(k) => k as u16,
            None => {
                assert!(
                    self.models.len() < u16::MAX as usize,
                    "too many bond models"
                );
                self.models.push(model);
                (self.models.len() - 1) as u16
            }
        }
    }

    /// Bonds of the given list, models and flat-joint words (the whole list gathered from a
    /// split run's shares).
    pub fn from_parts(
        list: Vec<Bond<D>>,
        models: Vec<BondModel>,
        joints: flat_joint::JointCells,
    ) -> Self {
        Self {
            list,
            models,
            joints,
        }
    }

    /// The words of bond `b`'s flat joint (none for other models): its elements' bonds,
    /// gaps and springs.
    pub fn joint_words(&self, b: &Bond<D>) -> Vec<u64> {
        match self.model(b) {
            BondModel::FlatJoint(fj) if b.joint != NO_JOINT => {
                self.joints.words(b.joint, fj.elements::<D>() * D::D)
            }
            _ => vec![],
        }
    }

    /// Reorders the bonds: new slot `k` takes old slot `order[k]` (their flat-joint cells stay
    /// where they are, each bond keeping its index to them).
    pub fn permute(&mut self, order: &[usize]) {
        crate::math::permute(&mut self.list, order);
    }

    /// Adds `bond`, with its elements' words if its model is a flat joint (those left
    /// unbonded at installation drawn by the model).
    pub fn add(&mut self, mut bond: Bond<D>) {
        if let BondModel::FlatJoint(fj) = self.models[bond.model as usize] {
            let unbonded = fj.unbonded_at_installation::<D>(bond.gid_i, bond.gid_j);
            bond.joint =
                self.joints
                    .add::<D>(fj.elements::<D>(), unbonded, fj.installation_gap > 0.0);
        }
        self.list.push(bond);
    }

    /// The model of bond `b`.
    #[inline(always)]
    pub fn model(&self, b: &Bond<D>) -> &BondModel {
        &self.models[b.model as usize]
    }

    /// The bond's force at x^n (`bond_state`).
    #[inline(always)]
    pub fn state(
        &self,
        b: &Bond<D>,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
    ) -> BondState<D> {
        self.model(b)
            .state(b, g, rot_i, rot_j, r_i, r_j, &self.joints)
    }

    /// Whether bond `b` in state `s` breaks, and how (never, if unbreakable).
    #[inline(always)]
    pub fn failure(&self, b: &Bond<D>, s: &BondState<D>) -> PairEvent {
        if b.unbreakable {
            PairEvent::None
        } else {
            self.model(b).failure(&s.load, b.strength_factor)
        }
    }

    /// The translational springs `(k_n, k_t)` of bond `b` between particles of radii `r_i`,
    /// `r_j` (a cemented bond's include its cross-section's).
    pub fn stiffness(&self, b: &Bond<D>, r_i: f64, r_j: f64) -> (f64, f64) {
        let k = self.model(b).stiffness::<D>(r_i, r_j);
        (k.kn, k.kt)
    }

    /// The strengths `(R_n, R_t)` of bond `b` as forces, its scatter included.
    pub fn strength(&self, b: &Bond<D>, r_i: f64, r_j: f64) -> (f64, f64) {
        let (rn, rt) = self.model(b).strength::<D>(r_i, r_j);
        (rn * b.strength_factor, rt * b.strength_factor)
    }
}

/// What happened to a bonded pair in the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum PairEvent {
    #[default]
    None,
    BrokeTension,
    BrokeShear,
    /// A flat joint with no element bonded or in compression, its centres apart: an
    /// ordinary contact from now on (no crack).
    JointOpened,
}

/// Result of one pair's force evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairForce<D: Dim> {
    /// Force on j.
    pub f: D::V,
    /// Torques on i and j.
    pub ti: D::A,
    pub tj: D::A,
}

/// Geometry of a pair at x^n.
#[derive(Clone, Copy, Debug)]
pub struct PairGeometry<D: Dim> {
    /// Branch vector x_j - x_i (minimum image).
    pub branch: D::V,
    pub dist: f64,
    /// Unit normal from i to j.
    pub n: D::V,
    /// Distances from the centres to the contact point along the branch line.
    pub s_i: f64,
    pub s_j: f64,
}

impl<D: Dim> PairGeometry<D> {
    #[inline(always)]
    pub fn new(branch: D::V, r_i: f64, r_j: f64) -> Self {
        Self::with_norm2(branch, branch.norm2(), r_i, r_j)
    }

    /// The same, with `|branch|^2` already at hand.
    #[inline(always)]
    pub fn with_norm2(branch: D::V, d2: f64, r_i: f64, r_j: f64) -> Self {
        let (dist, n) = if d2 > 0.0 {
            let inv = 1.0 / d2.sqrt();
            (d2 * inv, branch * inv)
        } else {
            (0.0, D::v_from(&[1.0, 0.0, 0.0][..D::D]))
        };
        let s_i = 0.5 * (dist + r_i - r_j);
        Self {
            branch,
            dist,
            n,
            s_i,
            s_j: dist - s_i,
        }
    }
    /// Torques on i and j of the force `f` on j applied at the shared contact point.
    #[inline(always)]
    pub fn torques(&self, f: D::V) -> (D::A, D::A) {
        let c = D::cross(self.n, f);
        (c * (-self.s_i), c * (-self.s_j))
    }
}

/// Outcome of the frictional contact law for one contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutcome<D: Dim> {
    /// Force on the second body (j, or the particle against a wall).
    pub f: D::V,
    pub energy: f64,
    pub dissipated: f64,
    pub fn_mag: f64,
}

/// The incremental tangential spring `u` of a contact of normal `n` (the displacement of the
/// second body's point relative to the first's) advanced by one step and capped by friction:
/// carried onto the current tangent plane (keeping its length) and turned with the pair by
/// `twist dt` about `n`, incremented by the tangential part of `v_rel dt`, and slid back onto
/// `k_t |u| <= limit`. Returns the friction dissipated and `|u|^2`. Shared by the contacts
/// (`frictional_contact`) and a flat joint's unbonded elements (`flat_joint`).
#[inline(always)]
pub fn slide<D: Dim>(
    shear: &mut D::V,
    n: D::V,
    v_rel: D::V,
    twist: f64,
    dt: f64,
    kt: f64,
    limit: f64,
) -> (f64, f64) {
    let mut u = *shear;
    let u2 = u.norm2();
    if u2 > 0.0 {
        // onto the new tangent plane, length kept: (u - u_n n) sqrt(u2 / (u2 - u_n^2)); the
        // normal turns little in a step, so the series in x = u_n^2/u2 serves (exact to
        // round-off for x < 1e-6) and spares a square root
        let un = u.dot(n);
        let x = un * un / u2;
        let scale = if x < 1e-6 {
            1.0 + x * (0.5 + 0.375 * x)
        } else if x < 1.0 {
            (1.0 / (1.0 - x)).sqrt()
        } else {
            0.0
        };
        u = (u - n * un) * scale;
        if twist != 0.0 {
            u = D::twist_tangent(n, twist * dt, u);
        }
    }
    let u_old = u;
    let vt = v_rel - n * v_rel.dot(n);
    u += vt * dt;
    let mut dissipated = 0.0;
    let mut ut2 = u.norm2();
    if kt * kt * ut2 > limit * limit {
        // slide back onto the friction limit: u <- c u_trial
        let c = limit / (kt * ut2.sqrt());
        // Work of the tangential force over the step by the trapezoidal rule, minus the
        // change of the spring's energy: the same rule as the energy ledger, so that the
        // balance closes (0.5 kt (1-c)(u_old . u_trial + c |u_trial|^2), zero for c = 1).
        dissipated = 0.5 * kt * (1.0 - c) * (u_old.dot(u) + c * ut2);
        u = u * c;
        ut2 *= c * c;
    }
    *shear = u;
    (dissipated, ut2)
}

/// Unbonded contact with overlap `overlap > 0` (eqs. 20, 21, 24), updating the incremental
/// tangential spring `shear` in place. `v_rel` is the velocity of the second body's contact
/// point relative to the first's; `twist` the mean spin about `n` of the pair.
///
/// The history is objective: it is first carried onto the current tangent plane (keeping its
/// length) and turned with the pair about `n`, then incremented by the tangential relative
/// motion of this step. When `k_t |u_t| > mu F_n` it slides: `u_t` is scaled back onto the
/// friction limit, and the work of the tangential force not stored in the spring is
/// dissipated.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn frictional_contact<D: Dim>(
    law: &ContactLaw,
    n: D::V,
    overlap: f64,
    r_star: f64,
    v_rel: D::V,
    twist: f64,
    dt: f64,
    shear: &mut D::V,
) -> ContactOutcome<D> {
    let springs = law.springs(overlap, r_star);
    let (fn_mag, kt) = (springs.fn_mag, springs.kt);
    let (dissipated, ut2) = slide::<D>(shear, n, v_rel, twist, dt, kt, law.friction * fn_mag);
    let u = *shear;
    let f = contact_force::<D>(&springs, n, u);
    ContactOutcome {
        f,
        energy: springs.normal_energy + 0.5 * kt * ut2,
        dissipated,
        fn_mag,
    }
}

/// The force on the second body of an unbonded contact with springs `springs` and
/// tangential spring `shear` (eqs. 20, 21): `F_n n - k_t u_t`.
#[inline(always)]
pub fn contact_force<D: Dim>(springs: &ContactSprings, n: D::V, shear: D::V) -> D::V {
    n * springs.fn_mag - shear * springs.kt
}

/// The force and elastic energy of an unbonded contact at rest (no history advanced).
#[inline]
pub fn contact_at_rest<D: Dim>(
    law: &ContactLaw,
    n: D::V,
    overlap: f64,
    r_star: f64,
    shear: D::V,
) -> (D::V, f64) {
    let s = law.springs(overlap, r_star);
    (
        contact_force::<D>(&s, n, shear),
        s.normal_energy + 0.5 * s.kt * shear.norm2(),
    )
}

/// Friction dissipated by a contact that opened in this step, whose tangential spring `shear`
/// (level n-1) is gone at level n. As the surfaces part, the normal force and with it the
/// friction limit `mu F_n` fall to zero, so the spring slides back to zero before they
/// separate: what its force did not return as work over the step (the ledger's trapezoidal
/// rule) is dissipated. This is the slide formula of `frictional_contact` with `c = 0`:
/// `1/2 k_t u_old . (u_old + du)`, `du` the tangential relative displacement of the step.
/// A cold path: most listed pairs are apart with no spring left.
#[cold]
#[inline(never)]
pub fn opening_dissipation<D: Dim>(
    law: &ContactLaw,
    n: D::V,
    shear: D::V,
    v_rel: D::V,
    dt: f64,
) -> f64 {
    let du = (v_rel - n * v_rel.dot(n)) * dt;
    0.5 * law.opening_kt() * shear.dot(shear + du)
}

/// The tangential spring left by a bond that broke: its shear displacement, capped by friction.
#[inline(always)]
pub fn capped_shear<D: Dim>(law: &ContactLaw, overlap: f64, r_star: f64, ut: D::V) -> D::V {
    if overlap <= 0.0 {
        return D::V::zero();
    }
    let limit = match law.linear_stiffness() {
        // (this order of the products: the linear law's bits as before)
        Some((kn, kt)) => law.friction * kn * overlap / kt,
        None => {
            let s = law.springs(overlap, r_star);
            law.friction * s.fn_mag / s.kt
        }
    };
    let m = ut.norm();
    if m > limit {
        ut * (limit / m)
    } else {
        ut
    }
}

/// Everything a bond computes at x^n.
#[derive(Clone, Copy, Debug)]
pub struct BondState<D: Dim> {
    /// Normal force, tension positive (eq. 20).
    pub fn_tension: f64,
    /// Total tangential displacement u_t (eq. 21).
    pub ut: D::V,
    /// The tangential spring force's magnitude, k_t |u_t|.
    pub ft: f64,
    pub energy: f64,
    /// Force on j and torques on i and j.
    pub f: D::V,
    pub ti: D::A,
    pub tj: D::A,
    /// What the bond's strength is judged on.
    pub load: BondLoad,
}

/// The measures a bond's strength test reads (`parts::BondPart::failure`): forces for the
/// paper's bond, the peak stresses over the cross-section for a cemented one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondLoad {
    /// Judged against the tensile strength (tension positive).
    pub tension: f64,
    /// Judged against the shear strength (magnitude).
    pub shear: f64,
    /// The normal load whose compression (negative part) raises the shear strength by the
    /// bond's friction.
    pub normal: f64,
}

impl BondLoad {
    /// The brittle test shared by the bond models: the bond holds while `tension <=
    /// tensile` and `shear <= cohesion + friction max(0, -normal)`; past both it is booked
    /// as a tensile break (the paper's order).
    #[inline(always)]
    pub fn failure(&self, tensile: f64, cohesion: f64, friction: f64) -> PairEvent {
        let shear_strength = cohesion + friction * (-self.normal).max(0.0);
        if self.tension <= tensile && self.shear <= shear_strength {
            PairEvent::None
        } else if self.tension > tensile {
            PairEvent::BrokeTension
        } else {
            PairEvent::BrokeShear
        }
    }
}

/// The bond's material vectors to the contact point turned with their particles of
/// orientations `rot_i`, `rot_j`: `(R_i b_i, R_j b_j)`.
#[inline(always)]
pub fn levers<D: Dim>(bond: &Bond<D>, rot_i: D::R, rot_j: D::R) -> (D::V, D::V) {
    (
        D::rot_apply(rot_i, bond.body_i),
        D::rot_apply(rot_j, bond.body_j),
    )
}

/// The paper's bond (eqs. 20-21) with springs `kn`, `kt`, also the point springs a cemented
/// bond carries beside its cross-section (`parallel`). Bond force in total form: normal from
/// the change of distance, tangential from the relative
/// displacement `Delta` of the two material points that met at bonding (each particle's
/// rotation and the rotation of the branch vector since bonding), projected on the current
/// tangent plane: `u_t = Delta - (Delta . n) n`. Path independent.
///
/// Forces and torques are the exact gradient of `E = 1/2 k_n u_n^2 + 1/2 k_t |u_t|^2`
/// (docs/theory.md): on j `F = -k_n u_n n + (1 - Delta.n / d) f_t` with `f_t = -k_t u_t`,
/// torques `p_j x f_t` on j and `-p_i x f_t` on i, `p` the rotated material vectors. So a
/// bonded network conserves energy up to the integrator's exact time-centred invariant, and
/// angular momentum exactly (the torques about the origin sum to `u_t x f_t = 0`).
#[inline(always)]
///
/// `p_i`, `p_j` are the bond's material vectors turned with their particles,
/// `R_i b_i` and `R_j b_j` (`levers`).
pub fn point_bond_state<D: Dim>(
    bond: &Bond<D>,
    g: &PairGeometry<D>,
    (p_i, p_j): (D::V, D::V),
    kn: f64,
    kt: f64,
) -> BondState<D> {
    let un = g.dist - bond.d0;
    let rel = g.branch + p_j - p_i;
    let rel_n = rel.dot(g.n);
    let ut = rel - g.n * rel_n;
    let fn_tension = kn * un;
    let f_t = ut * (-kt);
    let f = g.n * (-fn_tension) + f_t * (1.0 - rel_n / g.dist);
    let ft = kt * ut.norm();
    BondState {
        fn_tension,
        ut,
        ft,
        energy: 0.5 * kn * un * un + 0.5 * kt * ut.norm2(),
        f,
        ti: -D::cross(p_i, f_t),
        tj: D::cross(p_j, f_t),
        load: BondLoad {
            tension: fn_tension,
            shear: ft,
            normal: fn_tension,
        },
    }
}

/// Creates a bond between i and j in their current configuration (stress free), of model
/// `model` (its index in `Bonds::models`).
#[allow(clippy::too_many_arguments)]
pub fn make_bond<D: Dim>(
    i: usize,
    j: usize,
    gid_i: u64,
    gid_j: u64,
    g: &PairGeometry<D>,
    rot_i: D::R,
    rot_j: D::R,
    model: u16,
    unbreakable: bool,
    strength_factor: f64,
) -> Bond<D> {
    let body_i = D::rot_inv_apply(rot_i, g.n * g.s_i);
    let body_j = D::rot_inv_apply(rot_j, g.n * (-g.s_j));
    Bond {
        gid_i,
        gid_j,
        i: i as u32,
        j: j as u32,
        d0: g.dist,
        body_i,
        body_j,
        plane_twist: parallel::plane_twist::<D>(body_i, body_j, rot_i, rot_j),
        model,
        joint: NO_JOINT,
        unbreakable,
        intact: true,
        strength_factor,
    }
}

/// Weibull scatter of bond strengths: each bond's `R_n`, `R_t` are the law's values (the
/// Weibull scale, the 63rd percentile) times `(-ln(1 - U))^(1/m)`, with `U` drawn from a hash
/// of the two particles' global ids and the seed, so that a bond's strength does not depend
/// on the order in which bonds are made or on the threads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeibullScatter {
    /// Weibull modulus m (shape).
    pub modulus: f64,
    pub seed: u64,
}

impl WeibullScatter {
    /// The strength factor of the bond between particles `a` and `b` (global ids).
    pub fn factor(&self, a: u64, b: u64) -> f64 {
        let (lo, hi) = (a.min(b), a.max(b));
        let h = splitmix64(splitmix64(self.seed ^ lo.wrapping_mul(0x9E37_79B9_7F4A_7C15)) ^ hi);
        // uniform in (0, 1): 53 random bits, never 0
        let u = ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        (-(1.0 - u).ln()).powf(1.0 / self.modulus)
    }
}
