//! The refinement passes (`[calibration] refine`): the full tests at the parameters found, on
//! the sweep seeds, and each matched lever moved by the miss they show.
//!
//! The sweeps measure each relation where it is cheapest or cleanest: nu and Phi_E in elastic
//! runs (bonds unbreakable, a small strain), sigma_t / UCS at the sweeps' reference stiffness
//! and strength. The full tests at the parameters found differ from these by what the sweeps
//! leave out: the elements and bonds that break before the 40-60 % band where E and nu are
//! read (a flat joint's, most), and the ratio's dependence on the strength-to-stiffness ratio,
//! which the strength stage has moved. A pass takes each difference as an offset that does
//! not depend on the lever (its value at the current point) and inverts the sweep's curve for
//! the target less that offset:
//!
//! - sigma_t / UCS: the ratio's lever (R_s / R_n, the bonding gap) from the ratio's curve,
//!   shifted by `measured - curve(x)`;
//! - nu: its lever (k_s / k_n) from the elastic nu curve, shifted the same way;
//! - E: `k_n = E / (Phi_E(x') rho)`, `rho = E_full / (Phi_E(x) k_n)` the full test's E over the
//!   elastic one (stresses set breaking, so at fixed strengths E scales with the stiffness);
//! - the strength: `R_n <- R_n target / measured`, eq. (59)'s proportionality, with the change
//!   the ratio's lever makes to UCS (its sweep measured UCS too) taken out beforehand.
//!
//! With offsets that do not depend on the levers one pass lands on every target (the unit
//! test); with real ones each pass removes most of the miss.

use super::{column, Knob, Measured, Micro};
use crate::calibration::{fit::FitError, Answer, Sweep};
use crate::io::case::Property;
use serde_json::{json, Value};

/// The means over the sweep seeds of the full tests at one point.
#[derive(Clone, Copy, Debug)]
pub(super) struct FullTests {
    pub e: f64,
    /// In the reading matched.
    pub nu: f64,
    pub ucs: f64,
    /// NaN without a Brazilian disc.
    pub sigma_t: f64,
}

impl FullTests {
    /// `ms` seed by seed, `nt` tests each (UCS, then the Brazilian); `reading` gives nu in the
    /// reading matched from a run's in-plane nu.
    pub fn of(ms: &[Measured], nt: usize, reading: impl Fn(f64) -> f64) -> Self {
        Self {
            e: column(ms, nt, 0, |m| m.e).mean,
            nu: column(ms, nt, 0, |m| reading(m.nu2)).mean,
            ucs: column(ms, nt, 0, |m| m.ucs).mean,
            sigma_t: if nt > 1 {
                column(ms, nt, 1, |m| m.sigma_t).mean
            } else {
                f64::NAN
            },
        }
    }

    pub fn json(&self) -> Value {
        json!({
            "youngs_modulus_pa": self.e,
            "poisson_ratio": self.nu,
            "peak_stress_pa": self.ucs,
            "tensile_strength_pa": if self.sigma_t.is_finite() { json!(self.sigma_t) } else { Value::Null },
        })
    }
}

/// What a pass knows: the targets being matched, and the curves the levers came from.
pub(super) struct Refinement<'a> {
    /// A property's target, `None` where it is not matched.
    pub targets: &'a dyn Fn(Property) -> Option<f64>,
    /// The lever sigma_t / UCS set, its curve of the ratio and of UCS.
    pub ratio: Option<(Knob, &'a Sweep, &'a Sweep)>,
    /// The lever nu set and its (elastic) curve.
    pub nu: Option<(Knob, &'a Sweep)>,
    /// Phi_E = E / k_n (elastic) over `phi_lever`.
    pub phi_e: &'a Sweep,
    pub phi_lever: Knob,
    /// The strength R_n was matched to (UCS or sigma_t).
    pub strength: Option<Property>,
}

/// The lever value a curve gives for `target` (its answer; the middle of a band where the
/// lever is not identifiable, `x` kept where the target is out of the curve's reach), and a
/// note where it was not a plain value.
fn invert(
    sweep: &Sweep,
    target: f64,
    x: f64,
    name: &str,
    notes: &mut Vec<String>,
) -> Result<f64, FitError> {
    Ok(match sweep.answer(target)? {
        Answer::Value { x, .. } => x,
        Answer::NotIdentifiable { lo, hi } => {
            notes.push(format!(
                "{name} not identifiable to better than [{lo:.4}, {hi:.4}]: set to its middle"
            ));
            0.5 * (lo + hi)
        }
        Answer::OutOfReach { min, max } => {
            notes.push(format!(
                "{name}: the shifted target {target:.4} lies outside the curve's {min:.4} to \
                 {max:.4}: kept at {x:.4}"
            ));
            x
        }
    })
}

/// One pass: `m` moved by the misses of `full` (the module's text); the notes say where a
/// lever could not be moved as asked.
pub(super) fn refine_levers(
    m: &mut Micro,
    full: &FullTests,
    r: Refinement,
) -> Result<Vec<String>, FitError> {
    let mut notes = vec![];
    let target = r.targets;
    // sigma_t / UCS, and the change its lever makes to each strength
    let (mut ucs_factor, mut st_factor) = (1.0, 1.0);
    if let (Some((knob, ratio, ucs)), Some(st), Some(u)) =
        (r.ratio, target(Property::SigmaT), target(Property::Ucs))
    {
        let x0 = knob.get(m);
        let offset = full.sigma_t / full.ucs - ratio.value_at(x0)?;
        let x1 = invert(ratio, st / u - offset, x0, knob.name(), &mut notes)?;
        ucs_factor = ucs.value_at(x1)? / ucs.value_at(x0)?;
        st_factor = ucs_factor * ratio.value_at(x1)? / ratio.value_at(x0)?;
        knob.set(m, x1);
    }
    // nu, then E at nu's new lever
    let phi0 = r.phi_e.value_at(r.phi_lever.get(m))?;
    if let (Some((knob, nu)), Some(t)) = (r.nu, target(Property::Nu)) {
        let x0 = knob.get(m);
        let offset = full.nu - nu.value_at(x0)?;
        let x1 = invert(nu, t - offset, x0, knob.name(), &mut notes)?;
        knob.set(m, x1);
    }
    if let Some(e) = target(Property::E) {
        let rho = full.e / (phi0 * m.kn);
        m.kn = e / (r.phi_e.value_at(r.phi_lever.get(m))? * rho);
    }
    if let Some((p, t)) = r.strength.and_then(|p| Some((p, target(p)?))) {
        let (measured, factor) = if p == Property::Ucs {
            (full.ucs, ucs_factor)
        } else {
            (full.sigma_t, st_factor)
        };
        m.rn *= t / (measured * factor);
    }
    Ok(notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sweep of `f` over `xs`, three seeds with +-1 % noise.
    fn sweep(xs: &[f64], f: impl Fn(f64) -> f64) -> Sweep {
        Sweep {
            x: xs.to_vec(),
            per_seed: xs
                .iter()
                .map(|&x| [0.99, 1.0, 1.01].iter().map(|e| e * f(x)).collect())
                .collect(),
        }
    }

    /// A rock whose full tests differ from the sweeps' curves by offsets that do not depend on
    /// the levers (nu +0.02, E x 0.95, the ratio -0.01; UCS linear in R_n and falling with
    /// R_s / R_n as its sweep says): one pass lands on all four targets.
    #[test]
    fn one_pass_lands_on_targets_whose_misses_are_offsets() {
        let xs = [0.1, 0.4, 0.7, 1.0];
        // the elastic curves over k_s / k_n (linear: the Hermite fit is exact on them)
        let nu_el = |x: f64| 0.35 - 0.25 * x;
        let phi = |x: f64| 0.5 + 0.3 * x;
        // the ratio's curves over R_s / R_n
        let rs = [2.0, 3.0, 4.0, 5.0];
        let ratio = |x: f64| 0.16 - 0.015 * x;
        let ucs_shape = |x: f64| 1.0 + 0.1 * x;
        let full = |m: &Micro| FullTests {
            e: 0.95 * phi(m.ks_kn) * m.kn,
            nu: nu_el(m.ks_kn) + 0.02,
            ucs: 4.0 * m.rn * ucs_shape(m.rs_rn),
            sigma_t: (ratio(m.rs_rn) - 0.01) * 4.0 * m.rn * ucs_shape(m.rs_rn),
        };
        let (nu_s, phi_s) = (sweep(&xs, nu_el), sweep(&xs, phi));
        let (ratio_s, ucs_s) = (sweep(&rs, ratio), sweep(&rs, |x| 3.0e8 * ucs_shape(x)));
        let (te, tnu, tucs, tst) = (18e9, 0.18, 128e6, 12.3e6);
        let targets = move |p: Property| {
            Some(match p {
                Property::E => te,
                Property::Nu => tnu,
                Property::Ucs => tucs,
                Property::SigmaT => tst,
            })
        };
        let mut m = Micro {
            kn: 3e10,
            ks_kn: 0.3,
            rn: 2e7,
            rs_rn: 3.0,
            gap: 0.0,
            lambda: 1.0,
            elements: f64::NAN,
            unbonded: f64::NAN,
        };
        let measured = full(&m);
        let notes = refine_levers(
            &mut m,
            &measured,
            Refinement {
                targets: &targets,
                ratio: Some((Knob::RsRn, &ratio_s, &ucs_s)),
                nu: Some((Knob::KsKn, &nu_s)),
                phi_e: &phi_s,
                phi_lever: Knob::KsKn,
                strength: Some(Property::Ucs),
            },
        )
        .unwrap();
        assert!(notes.is_empty(), "{notes:?}");
        let f = full(&m);
        assert!((f.e / te - 1.0).abs() < 1e-12, "E {}", f.e);
        assert!((f.nu - tnu).abs() < 1e-12, "nu {}", f.nu);
        assert!((f.ucs / tucs - 1.0).abs() < 1e-12, "UCS {}", f.ucs);
        assert!(
            (f.sigma_t / tst - 1.0).abs() < 1e-12,
            "sigma_t {}",
            f.sigma_t
        );
        // and a target the shifted curve cannot reach keeps the lever, with a note
        let mut m2 = m;
        let m_before = m;
        let far = move |p: Property| (p == Property::Nu).then_some(0.6);
        let notes = refine_levers(
            &mut m2,
            &full(&m),
            Refinement {
                targets: &far,
                ratio: None,
                nu: Some((Knob::KsKn, &nu_s)),
                phi_e: &phi_s,
                phi_lever: Knob::KsKn,
                strength: None,
            },
        )
        .unwrap();
        assert_eq!(
            (m2.kn, m2.ks_kn, m2.rn, m2.rs_rn),
            (m_before.kn, m_before.ks_kn, m_before.rn, m_before.rs_rn)
        );
        assert_eq!(notes.len(), 1, "{notes:?}");
    }
}
