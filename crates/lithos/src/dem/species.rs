//! Species: kinds of particles with their own contact parameters, and the table of the law of
//! every pair of them. The law between two species is made from theirs by
//! `ContactLaw::mix`, each part by its own rule (`dem::contact::parts`):
//!
//! A species' law is the law of a contact between two particles of that species. The law of
//! a contact between species a and b is, unless the case gives it explicitly:
//! - linear springs: the two particles' half-contacts in series. A contact of one species is
//!   two half-springs of stiffness 2 k in series, so `k_ab = 2 k_a k_b / (k_a + k_b)` (the
//!   harmonic mean; `k_aa = k_a`), for k_n and k_t alike;
//! - Hertz-Mindlin: the effective moduli of two elastic bodies,
//!   `1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b` and
//!   `1/G* = 2 (2 - nu_a)(1 + nu_a)/E_a + 2 (2 - nu_b)(1 + nu_b)/E_b`, written with each
//!   species' own `E*_a = E_a / (2 (1 - nu_a^2))` and `G*_a = E_a / (4 (2 - nu_a)(1 + nu_a))`
//!   as the harmonic means `E*_ab = 2 E*_a E*_b / (E*_a + E*_b)` (and the same for G*);
//! - friction: the smaller coefficient (the weaker surface slides first, as Yade's
//!   `FrictPhys` takes the smaller angle);
//! - Hertz's bound overlap: the smaller (the stiffer bound).
//!
//! The table holds the law of every ordered pair, so that the force kernel looks one up by
//! the two species' indices; a table of one species needs no lookup at all.

use super::contact::ContactLaw;

/// Why two species' laws cannot be mixed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MixError {
    #[error(
        "species \"{a}\" and \"{b}\" have contact laws of different parts ({model_a} and \
         {model_b}); give their law explicitly, or one model for both"
    )]
    Models {
        a: String,
        b: String,
        model_a: String,
        model_b: String,
    },
    #[error("at most {max} species, not {count}")]
    TooMany { count: usize, max: usize },
    #[error("no species")]
    Empty,
}

/// The contact law of every pair of species.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactTable {
    names: Vec<String>,
    /// `laws[a * n + b]`: the law of a contact between species a and b (symmetric).
    laws: Vec<ContactLaw>,
    /// The largest damping ratio of the laws (asked every step: kept, not searched).
    max_damping_ratio: f64,
}

fn max_damping_ratio(laws: &[ContactLaw]) -> f64 {
    laws.iter().map(|l| l.damping.ratio()).fold(0.0, f64::max)
}

impl ContactTable {
    /// The largest number of species (their index is a byte per particle).
    pub const MAX: usize = 256;

    /// One species, "default", of law `law`.
    pub fn single(law: ContactLaw) -> Self {
        Self {
            names: vec!["default".into()],
            laws: vec![law],
            max_damping_ratio: max_damping_ratio(&[law]),
        }
    }

    /// The table of `species` (name and own law, species 0 first), the pairs mixed but those
    /// in `explicit` (species indices and their law).
    pub fn new(
        species: &[(String, ContactLaw)],
        explicit: &[(usize, usize, ContactLaw)],
    ) -> Result<Self, MixError> {
        let n = species.len();
        if n == 0 {
            return Err(MixError::Empty);
        }
        if n > Self::MAX {
            return Err(MixError::TooMany {
                count: n,
                max: Self::MAX,
            });
        }
        let mut laws = Vec::with_capacity(n * n);
        for (ia, (na, a)) in species.iter().enumerate() {
            for (ib, (nb, b)) in species.iter().enumerate() {
                // the last one given for the pair, either way round
                let given = explicit
                    .iter()
                    .rev()
                    .find(|&&(i, j, _)| (i, j) == (ia, ib) || (i, j) == (ib, ia))
                    .map(|e| e.2);
                let law = match given {
                    Some(l) => l,
                    None => a.mix(b).ok_or_else(|| MixError::Models {
                        a: na.clone(),
                        b: nb.clone(),
                        model_a: a.name(),
                        model_b: b.name(),
                    })?,
                };
                laws.push(law);
            }
        }
        Ok(Self {
            names: species.iter().map(|s| s.0.clone()).collect(),
            max_damping_ratio: max_damping_ratio(&laws),
            laws,
        })
    }

    /// The number of species.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Species 0's own law: the law of a run of one species, and the representative law of
    /// defaults that need one (a wall's, a platen's, a default loading speed).
    pub fn base(&self) -> &ContactLaw {
        &self.laws[0]
    }

    /// The law between species `a` and `b`.
    #[inline(always)]
    pub fn law(&self, a: u8, b: u8) -> &ContactLaw {
        &self.laws[a as usize * self.names.len() + b as usize]
    }

    /// The one law of a table of one species (the vectorised contact pass takes its pairs).
    pub fn only_law(&self) -> Option<&ContactLaw> {
        (self.laws.len() == 1).then(|| &self.laws[0])
    }

    /// The law between particles `i` and `j` of species `species`: no lookup when there is
    /// one species (the common case costs the kernel nothing).
    #[inline(always)]
    pub fn for_pair(&self, species: &[u8], i: usize, j: usize) -> &ContactLaw {
        if self.laws.len() == 1 {
            &self.laws[0]
        } else {
            self.law(species[i], species[j])
        }
    }

    /// Whether any law has a dashpot (`contact::damping`).
    pub fn damped(&self) -> bool {
        self.max_damping_ratio > 0.0
    }

    /// The factor the dashpots take off the critical step: that of the largest damping
    /// ratio (`damping::step_factor`; 1 without damping).
    pub fn step_factor(&self) -> f64 {
        crate::dem::contact::damping::step_factor(self.max_damping_ratio)
    }

    /// Every pair's law (for bounds over all of them).
    pub fn laws(&self) -> &[ContactLaw] {
        &self.laws
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(v: &[(&str, ContactLaw)]) -> Vec<(String, ContactLaw)> {
        v.iter().map(|(n, l)| (n.to_string(), *l)).collect()
    }

    #[test]
    fn linear_species_mix_as_springs_in_series() {
        let a = ContactLaw::linear(1e6, 4e5, 0.5);
        let b = ContactLaw::linear(3e6, 2e5, 0.3);
        let t = ContactTable::new(&named(&[("a", a), ("b", b)]), &[]).unwrap();
        assert_eq!(*t.law(0, 0), a);
        assert_eq!(*t.law(1, 1), b);
        assert_eq!(t.law(0, 1), t.law(1, 0));
        let ab = t.law(0, 1);
        // two half-springs 2 k_a and 2 k_b in series
        let series = |x: f64, y: f64| 1.0 / (1.0 / (2.0 * x) + 1.0 / (2.0 * y));
        let (kn, kt) = ab.linear_stiffness().unwrap();
        assert!((kn / series(1e6, 3e6) - 1.0).abs() < 1e-15, "{kn}");
        assert!((kt / series(4e5, 2e5) - 1.0).abs() < 1e-15, "{kt}");
        assert_eq!(ab.friction, 0.3);
    }

    #[test]
    fn hertz_species_mix_as_two_elastic_bodies() {
        let (e1, nu1, e2, nu2) = (70e9, 0.33, 210e9, 0.29);
        let a = ContactLaw::hertz_mindlin(e1, nu1, 0.4, 0.01);
        let b = ContactLaw::hertz_mindlin(e2, nu2, 0.6, 0.02);
        let t = ContactTable::new(&named(&[("al", a), ("steel", b)]), &[]).unwrap();
        use crate::dem::contact::{Normal, Tangential};
        let (Normal::Hertz(n), Tangential::Mindlin(m)) =
            (t.law(0, 1).normal, t.law(0, 1).tangential)
        else {
            panic!("not Hertz-Mindlin")
        };
        let (e_star, g_star, bound_overlap) = (n.e_star, m.g_star, n.bound_overlap);
        // the textbook effective moduli of two bodies
        let e_ref = 1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2);
        let g_ref =
            1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / e1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / e2);
        assert!((e_star / e_ref - 1.0).abs() < 1e-14, "{e_star} {e_ref}");
        assert!((g_star / g_ref - 1.0).abs() < 1e-14, "{g_star} {g_ref}");
        assert_eq!(bound_overlap, 0.01);
        assert_eq!(t.law(0, 1).friction, 0.4);
        assert_eq!(*t.law(1, 1), b);
    }

    #[test]
    fn explicit_pairs_override_and_models_must_agree() {
        let a = ContactLaw::linear(1e6, 4e5, 0.5);
        let h = ContactLaw::hertz_mindlin(1e9, 0.3, 0.5, 0.01);
        let e = ContactTable::new(&named(&[("a", a), ("h", h)]), &[]).unwrap_err();
        assert!(matches!(e, MixError::Models { .. }), "{e}");
        let given = ContactLaw::linear(5e5, 1e5, 0.1);
        let t = ContactTable::new(&named(&[("a", a), ("h", h)]), &[(1, 0, given)]).unwrap();
        assert_eq!(*t.law(0, 1), given);
        assert_eq!(*t.law(1, 0), given);
        assert_eq!(*t.law(1, 1), h);
        let one = ContactTable::single(a);
        assert_eq!(*one.for_pair(&[7, 9], 0, 1), a);
    }
}
