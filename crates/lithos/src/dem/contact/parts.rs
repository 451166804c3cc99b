//! The parts a contact law is composed of, and their registration.
//!
//! A law is a normal part (the force of an overlap and its stored energy), a tangential part
//! (the stiffness of the incremental tangential spring) and Coulomb friction capping it
//! (`ContactLaw`). Each part is a type implementing its trait in a file of its own; the
//! `register!` lines below make the enum that a law holds and that the kernel matches, so
//! that adding a part is its file, one line here, and its test.

use super::bond::BrittleBond;
use super::damping::ViscousNormal;
use super::flat_joint::{FlatJoint, JointCells};
use super::hertz::{HertzNormal, MindlinTangential};
use super::linear::{LinearNormal, LinearTangential};
use super::parallel::ParallelBond;
use super::{Bond, BondLoad, BondState, PairEvent, PairGeometry};
use crate::math::Dim;

/// What a normal part gives at one overlap.
#[derive(Clone, Copy, Debug)]
pub struct NormalSpring {
    /// Normal force magnitude (compression).
    pub fn_mag: f64,
    /// Elastic energy stored in the normal spring.
    pub energy: f64,
}

/// The normal part of a contact law.
pub trait NormalPart: Copy {
    /// The case file's name of the part.
    const NAME: &'static str;
    /// Force and stored energy at overlap `overlap > 0` of a pair of effective radius
    /// `r_star`.
    fn spring(&self, overlap: f64, r_star: f64) -> NormalSpring;
    /// The tangent stiffness dF_n/d delta at `overlap > 0` (the dashpot's scale).
    fn stiffness(&self, overlap: f64, r_star: f64) -> f64;
    /// The damping ratio that gives a head-on impact the restitution `e` (`damping`).
    fn damping_ratio(e: f64) -> f64;
    /// An upper bound of the tangent stiffness dF_n/d delta at `overlap` (0 for a listed pair
    /// apart), for the time-step bound.
    fn bound_stiffness(&self, overlap: f64, r_star: f64) -> f64;
    /// The part of a contact between two bodies of parts `self` and `other` (dem::species).
    fn mix(&self, other: &Self) -> Self;
}

/// The tangential part of a contact law.
pub trait TangentialPart: Copy {
    const NAME: &'static str;
    /// The tangential spring's stiffness at overlap `overlap > 0`.
    fn stiffness(&self, overlap: f64, r_star: f64) -> f64;
    /// An upper bound of the stiffness at `overlap`, for the time-step bound.
    fn bound_stiffness(&self, overlap: f64, r_star: f64) -> f64;
    /// The stiffness with which an opening contact's spring is booked as friction
    /// (`opening_dissipation`).
    fn opening_stiffness(&self) -> f64;
    fn mix(&self, other: &Self) -> Self;
}

/// The damping part: a dashpot on the normal relative motion (`damping`).
pub trait DampingPart: Copy {
    const NAME: &'static str;
    /// The damping ratio zeta, relative to the critical damping `2 sqrt(m* k_n)`.
    fn ratio(&self) -> f64;
    fn mix(&self, other: &Self) -> Self;
}

/// The stiffnesses of a bond at rest, for the time-step bound and the estimates that need
/// one (the lab's loading speed, the averaged stiffness): translational `kn`, `kt` (N/m; 2D
/// per unit thickness) as springs at the contact point, and the rotational stiffnesses of
/// the relative bending and twist of the partners (N m/rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondStiffness {
    pub kn: f64,
    pub kt: f64,
    pub bend: f64,
    pub twist: f64,
}

/// The bond part: the force law of a bonded pair and the strength test that turns it into
/// an ordinary contact (`dem::pairs` breaks it, `World::process_breaks` books the release).
pub trait BondPart: Copy {
    const NAME: &'static str;
    /// Force, torques, energy and strength measures of the bonded pair in total form, for
    /// particles of orientations `rot_i`, `rot_j` and radii `r_i`, `r_j`: the exact
    /// gradient of the stored energy, so that the ledger closes. `joints` holds the flat
    /// joints' element states (the other models have none).
    #[allow(clippy::too_many_arguments)]
    fn state<D: Dim>(
        &self,
        bond: &Bond<D>,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
        joints: &JointCells,
    ) -> BondState<D>;
    /// What happens to a bond under `load` with its strengths times `factor` (the bond's
    /// scatter): it holds (`PairEvent::None`) or breaks, and how.
    fn failure(&self, load: &BondLoad, factor: f64) -> PairEvent;
    /// The stiffnesses at rest of a bond between particles of radii `r_i`, `r_j`.
    fn stiffness<D: Dim>(&self, r_i: f64, r_j: f64) -> BondStiffness;
    /// The strengths `(R_n, R_t)` as forces (for reports and the lab's stress scales).
    fn strength<D: Dim>(&self, r_i: f64, r_j: f64) -> (f64, f64);
    fn mix(&self, other: &Self) -> Self;
}

/// A harmonic mean `2 x y / (x + y)`, exact for equal values (0 if both are 0): the mixing
/// rule of stiffnesses and moduli in series (dem::species).
pub fn harmonic(x: f64, y: f64) -> f64 {
    if x == y {
        x
    } else if x + y == 0.0 {
        0.0
    } else {
        2.0 * x * y / (x + y)
    }
}

/// The enum of a part's registered types, and `$dispatch!(value, p => expr)`, which
/// evaluates `expr` with `p` bound to the registered part inside `value` whatever its type
/// (the trait's methods are then written once, below). `$d` is a `$` passed in, so that the
/// generated macro can have variables of its own.
macro_rules! register {
    ($d:tt $(#[$doc:meta])* $enum:ident: $trait:ident, $dispatch:ident {
        $($variant:ident($ty:ty),)*
    }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        pub enum $enum {
            $($variant($ty),)*
        }

        macro_rules! $dispatch {
            ($d s:expr, $d p:ident => $d body:expr) => {
                match $d s {
                    $($enum::$variant($d p) => $d body,)*
                }
            };
        }

        $(impl From<$ty> for $enum {
            fn from(p: $ty) -> Self {
                $enum::$variant(p)
            }
        })*

        impl $enum {
            /// The part's name in the case file.
            pub fn name(&self) -> &'static str {
                match self {
                    $($enum::$variant(_) => <$ty as $trait>::NAME,)*
                }
            }

            /// The mixed part of two bodies; none for parts of different types.
            pub fn mix(&self, other: &Self) -> Option<Self> {
                match (self, other) {
                    $(($enum::$variant(a), $enum::$variant(b)) => Some($enum::$variant(a.mix(b))),)*
                    #[allow(unreachable_patterns)]
                    _ => None,
                }
            }
        }
    };
}

// The registration: one line a part.
register! { $
    /// The normal part of a law.
    Normal: NormalPart, each_normal {
        Linear(LinearNormal),
        Hertz(HertzNormal),
    }
}

register! { $
    /// The tangential part of a law.
    Tangential: TangentialPart, each_tangential {
        Linear(LinearTangential),
        Mindlin(MindlinTangential),
    }
}

// The vectorised contact pass (`dem::lanes`) compiles its loop for the parts of the law.
pub(crate) use each_normal;
pub(crate) use each_tangential;

register! { $
    /// The damping part of a law.
    Damping: DampingPart, each_damping {
        Viscous(ViscousNormal),
    }
}

register! { $
    /// The bond part of a law.
    BondModel: BondPart, each_bond {
        Brittle(BrittleBond),
        Parallel(ParallelBond),
        FlatJoint(FlatJoint),
    }
}

impl Normal {
    #[inline(always)]
    pub fn spring(&self, overlap: f64, r_star: f64) -> NormalSpring {
        each_normal!(self, p => p.spring(overlap, r_star))
    }

    pub fn bound_stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        each_normal!(self, p => p.bound_stiffness(overlap, r_star))
    }

    #[inline(always)]
    pub fn stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        each_normal!(self, p => p.stiffness(overlap, r_star))
    }

    /// The damping ratio of this part's law for restitution `e`.
    pub fn damping_ratio(&self, e: f64) -> f64 {
        fn of<P: NormalPart>(_: &P, e: f64) -> f64 {
            P::damping_ratio(e)
        }
        each_normal!(self, p => of(p, e))
    }
}

impl Damping {
    #[inline(always)]
    pub fn ratio(&self) -> f64 {
        each_damping!(self, p => p.ratio())
    }
}

impl Default for Damping {
    /// No damping.
    fn default() -> Self {
        Damping::Viscous(ViscousNormal { ratio: 0.0 })
    }
}

impl Tangential {
    #[inline(always)]
    pub fn stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        each_tangential!(self, p => p.stiffness(overlap, r_star))
    }

    pub fn bound_stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        each_tangential!(self, p => p.bound_stiffness(overlap, r_star))
    }

    #[inline(always)]
    pub fn opening_stiffness(&self) -> f64 {
        each_tangential!(self, p => p.opening_stiffness())
    }
}

impl BondModel {
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn state<D: Dim>(
        &self,
        bond: &Bond<D>,
        g: &PairGeometry<D>,
        rot_i: D::R,
        rot_j: D::R,
        r_i: f64,
        r_j: f64,
        joints: &JointCells,
    ) -> BondState<D> {
        each_bond!(self, p => p.state(bond, g, rot_i, rot_j, r_i, r_j, joints))
    }

    #[inline(always)]
    pub fn stiffness<D: Dim>(&self, r_i: f64, r_j: f64) -> BondStiffness {
        each_bond!(self, p => p.stiffness::<D>(r_i, r_j))
    }

    #[inline(always)]
    pub fn failure(&self, load: &BondLoad, factor: f64) -> PairEvent {
        each_bond!(self, p => p.failure(load, factor))
    }

    pub fn strength<D: Dim>(&self, r_i: f64, r_j: f64) -> (f64, f64) {
        each_bond!(self, p => p.strength::<D>(r_i, r_j))
    }
}

#[cfg(test)]
mod tests {
    use super::super::ContactLaw;
    use super::*;

    /// The parts compose independently: Hertz's normal force with a constant tangential
    /// stiffness, each as its own closed form, and the bound of each part its own.
    #[test]
    fn parts_compose_independently() {
        let (e, nu, kt, r_star, overlap) = (7e10, 0.25, 3e6, 2e-3, 1e-6);
        let law = ContactLaw {
            normal: Normal::Hertz(HertzNormal::of(e, nu, 0.01)),
            tangential: Tangential::Linear(LinearTangential { kt }),
            friction: 0.5,
            damping: Damping::default(),
        };
        let s = law.springs(overlap, r_star);
        let e_star = e / (2.0 * (1.0 - nu * nu));
        let f = 4.0 / 3.0 * e_star * r_star.sqrt() * overlap.powf(1.5);
        assert!((s.fn_mag / f - 1.0).abs() < 1e-14, "{} {f}", s.fn_mag);
        assert!((s.normal_energy / (0.4 * f * overlap) - 1.0).abs() < 1e-14);
        assert_eq!(s.kt, kt);
        let (kn_b, kt_b) = law.bound_stiffness(0.0, r_star);
        let a = (r_star * 0.01 * r_star).sqrt();
        assert!((kn_b / (2.0 * e_star * a) - 1.0).abs() < 1e-14);
        assert_eq!(kt_b, kt);
        assert_eq!(law.opening_kt(), kt);
        assert_eq!(law.name(), "hertz + linear");
        assert_eq!(law.linear_stiffness(), None);
        // parts of different types do not mix; equal ones mix to themselves
        assert!(law.mix(&ContactLaw::linear(1e6, 1e5, 0.5)).is_none());
        assert_eq!(law.mix(&law), Some(law));
    }
}
