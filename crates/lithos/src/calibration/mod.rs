//! Calibration of the particle parameters from a rock's macroscopic properties (Sec. 4.4,
//! 6.1): the dimensionless relationships of eqs. (57)-(59) measured by sweeps of virtual
//! tests, fitted by monotone curves (`fit`) and inverted. The job that runs the sweeps is
//! `run::calibrate`; this folder holds what does not depend on how a test is run.

pub mod fit;

use fit::{Inversion, MonotoneCurve};

/// The mean and the sample standard deviation of a property over seeds (sd 0 for one seed).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Spread {
    pub mean: f64,
    pub sd: f64,
}

impl Spread {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self {
                mean: f64::NAN,
                sd: f64::NAN,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Self { mean, sd }
    }

    /// The spread relative to the mean.
    pub fn relative(self) -> f64 {
        self.sd / self.mean.abs()
    }
}

/// The plane-strain reading of a 2D (in-plane) Poisson's ratio: a plane-strain solid of
/// ratio nu shows `nu2 = nu / (1 - nu)` in its plane, so `nu = nu2 / (1 + nu2)`.
pub fn plane_strain_poisson(nu2: f64) -> f64 {
    nu2 / (1.0 + nu2)
}

/// The plane-strain reading of a 2D Young's modulus: `E = E2 (1 - nu^2)`, nu the plane-strain
/// ratio.
pub fn plane_strain_modulus(e2: f64, nu2: f64) -> f64 {
    let nu = plane_strain_poisson(nu2);
    e2 * (1.0 - nu * nu)
}

/// A sweep of one lever: the lever's values and, at each, the property over the seeds.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Sweep {
    pub x: Vec<f64>,
    pub per_seed: Vec<Vec<f64>>,
}

/// What a sweep says of a target.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    /// The lever value, and the lever values whose seed band (curve +- spread) holds the
    /// target: its uncertainty from the seeds.
    Value { x: f64, lo: f64, hi: f64 },
    /// The property does not pin the lever: every value in `[lo, hi]` gives the target within
    /// the seeds' spread (a plateau, or a curve that is not monotone beyond its noise).
    NotIdentifiable { lo: f64, hi: f64 },
    /// The sweep's reach, means and mean +- spread, and the target is outside it.
    OutOfReach { min: f64, max: f64 },
}

impl Sweep {
    /// The means and spreads at the sweep's points.
    pub fn spreads(&self) -> Vec<Spread> {
        self.per_seed.iter().map(|v| Spread::of(v)).collect()
    }

    /// The monotone fit of the means (`fit::MonotoneCurve`); a zero spread (one seed) counts
    /// as 1e-12 of the mean so that the weights stay finite.
    pub fn fit(&self) -> Result<MonotoneCurve, fit::FitError> {
        let s = self.spreads();
        let mean: Vec<f64> = s.iter().map(|s| s.mean).collect();
        let sd: Vec<f64> = s
            .iter()
            .map(|s| s.sd.max(1e-12 * s.mean.abs()).max(f64::MIN_POSITIVE))
            .collect();
        MonotoneCurve::fit(&self.x, &mean, &sd)
    }

    /// The property at `x`: the fit, or the mean of a sweep of one point (a held lever).
    pub fn value_at(&self, x: f64) -> Result<f64, fit::FitError> {
        if self.x.len() == 1 {
            return Ok(self.spreads()[0].mean);
        }
        Ok(self.fit()?.eval(x))
    }

    /// The spread at `x`, interpolated linearly between the points.
    pub fn spread_at(&self, x: f64) -> f64 {
        let s = self.spreads();
        let n = self.x.len();
        if n == 1 || x <= self.x[0] {
            return s[0].sd;
        }
        if x >= self.x[n - 1] {
            return s[n - 1].sd;
        }
        let k = self.x.partition_point(|v| *v <= x) - 1;
        let t = (x - self.x[k]) / (self.x[k + 1] - self.x[k]);
        (1.0 - t) * s[k].sd + t * s[k + 1].sd
    }

    /// The reach of the property over the sweep: the smallest and largest of mean - sd and
    /// mean + sd.
    pub fn reach(&self) -> (f64, f64) {
        self.spreads()
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s.mean - s.sd), b.max(s.mean + s.sd))
            })
    }

    /// The lever value that gives `target`, with its uncertainty. The fit's inversion gives
    /// the value; the band is the set of lever values, on a grid of 1000 over the sweep, where
    /// the curve lies within the spread of the target. A band wider than half the sweep, or a
    /// fit that had to move a point by more than its spread (the property is not monotone in
    /// the lever), makes the lever not identifiable from this property.
    pub fn answer(&self, target: f64) -> Result<Answer, fit::FitError> {
        let curve = self.fit()?;
        let (min, max) = curve.range();
        let (rmin, rmax) = self.reach();
        let n = self.x.len();
        let (x0, x1) = (self.x[0], self.x[n - 1]);
        let band: Vec<f64> = (0..=1000)
            .map(|i| x0 + (x1 - x0) * i as f64 / 1000.0)
            .filter(|&x| (curve.eval(x) - target).abs() <= self.spread_at(x))
            .collect();
        let (lo, hi) = match (band.first(), band.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (f64::NAN, f64::NAN),
        };
        let monotone = curve
            .residual
            .iter()
            .zip(self.spreads())
            .all(|(r, s)| *r <= s.sd.max(1e-12 * s.mean.abs()));
        if !(min..=max).contains(&target) {
            if band.is_empty() {
                return Ok(Answer::OutOfReach {
                    min: rmin,
                    max: rmax,
                });
            }
            // outside the means but within the seeds' band of an end
            return Ok(Answer::Value {
                x: if (target - curve.eval(x0)).abs() < (target - curve.eval(x1)).abs() {
                    x0
                } else {
                    x1
                },
                lo,
                hi,
            });
        }
        if !monotone || (n > 2 && hi - lo > 0.5 * (x1 - x0)) {
            return Ok(Answer::NotIdentifiable { lo, hi });
        }
        match curve.invert(target) {
            Inversion::Value(x) => Ok(Answer::Value {
                x,
                lo: lo.min(x),
                hi: hi.max(x),
            }),
            Inversion::Plateau { lo, hi } => Ok(Answer::NotIdentifiable { lo, hi }),
            Inversion::OutOfReach { .. } => Ok(Answer::OutOfReach {
                min: rmin,
                max: rmax,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_strain_readings_invert_the_plane_strain_relations() {
        // a plane-strain solid of E = 10, nu = 0.25: in plane E2 = E / (1 - nu^2),
        // nu2 = nu / (1 - nu)
        let (e, nu) = (10.0, 0.25);
        let (e2, nu2) = (e / (1.0 - nu * nu), nu / (1.0 - nu));
        assert!((plane_strain_poisson(nu2) - nu).abs() < 1e-15);
        assert!((plane_strain_modulus(e2, nu2) - e).abs() < 1e-14);
    }

    #[test]
    fn spread_is_the_sample_standard_deviation() {
        let s = Spread::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.mean, 2.5);
        assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(Spread::of(&[7.0]).sd, 0.0);
    }

    /// A falling relation with seed noise: the target inside is answered with the lever that
    /// gives it and a band that holds the true lever; a target beyond mean + sd is out of
    /// reach with the reach stated; a flat relation is not identifiable.
    #[test]
    fn answers_value_band_reach_and_plateau() {
        let x: Vec<f64> = (0..5).map(|i| 0.1 + 0.2 * i as f64).collect();
        let truth = |x: f64| 0.35 - 0.2 * x;
        let noise = [0.004, -0.004, 0.002];
        let sweep = Sweep {
            x: x.clone(),
            per_seed: x
                .iter()
                .map(|&x| noise.iter().map(|e| truth(x) + e).collect())
                .collect(),
        };
        match sweep.answer(truth(0.42)).unwrap() {
            Answer::Value { x, lo, hi } => {
                assert!((x - 0.42).abs() < 0.01, "{x}");
                assert!(lo < 0.42 && 0.42 < hi && hi - lo < 0.1, "{lo} {hi}");
            }
            a => panic!("{a:?}"),
        }
        match sweep.answer(0.5).unwrap() {
            Answer::OutOfReach { min, max } => {
                // the largest mean (at the sweep's start) plus its spread
                let s0 = sweep.spreads()[0];
                assert!((max - (s0.mean + s0.sd)).abs() < 1e-12, "{max}");
                assert!(min < truth(0.9));
            }
            a => panic!("{a:?}"),
        }
        let flat = Sweep {
            x,
            per_seed: vec![vec![0.15, 0.16, 0.14]; 5],
        };
        assert!(matches!(
            flat.answer(0.15).unwrap(),
            Answer::NotIdentifiable { .. }
        ));
    }
}
