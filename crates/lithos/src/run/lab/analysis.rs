//! What the curve gives: the moduli, Poisson's ratio and the checks of the run's quality.

use super::Row;

/// What the curve gives.
#[derive(Debug, Default)]
pub(super) struct Fit {
    pub(super) e_tangent: f64,
    pub(super) e_secant: f64,
    pub(super) e_internal: f64,
    pub(super) nu: f64,
    pub(super) rve_deviation: f64,
    pub(super) rve_paper_deviation: f64,
    pub(super) kinetic_ratio: f64,
    pub(super) kinetic_loading: f64,
    pub(super) virial_deviation: f64,
}

/// E tangent at 50 % of the peak (least squares over 40-60 % before the peak), secant 0-50 %,
/// E and nu from the internal strain at 50 %; mean |RVE - platen| / platen stress over
/// 20-80 % of the peak; the largest and the median kinetic/elastic energy ratio over 20-90 %.
pub(super) fn analyse(rows: &[Row], peak_row: usize) -> Fit {
    let Some(peak) = rows.get(peak_row).map(|r| r.stress) else {
        return Fit::default();
    };
    let pre = &rows[..=peak_row];
    let band = |a: f64, b: f64| {
        pre.iter()
            .filter(move |r| r.stress >= a * peak && r.stress <= b * peak)
    };
    let slope = |xs: &[(f64, f64)]| {
        let n = xs.len() as f64;
        if n < 2.0 {
            return f64::NAN;
        }
        let (mx, my) = (
            xs.iter().map(|p| p.0).sum::<f64>() / n,
            xs.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = xs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = xs.iter().map(|p| (p.0 - mx).powi(2)).sum();
        sxy / sxx
    };
    let platen: Vec<(f64, f64)> = band(0.4, 0.6).map(|r| (r.strain, r.stress)).collect();
    let internal: Vec<(f64, f64)> = band(0.4, 0.6)
        .map(|r| (r.strain_internal_axial, r.stress))
        .collect();
    let half = pre
        .iter()
        .find(|r| r.stress >= 0.5 * peak)
        .copied()
        .unwrap_or_default();
    let nu = if half.strain_internal_axial != 0.0 {
        half.strain_internal_lateral / half.strain_internal_axial
    } else {
        f64::NAN
    };
    let deviation = |f: &dyn Fn(&Row) -> f64| {
        let dev: Vec<f64> = band(0.2, 0.8)
            .map(|r| (f(r) - r.stress).abs() / r.stress)
            .collect();
        dev.iter().sum::<f64>() / dev.len().max(1) as f64
    };
    let mut ratios: Vec<f64> = band(0.2, 0.9)
        .map(|r| r.kinetic / r.elastic.max(f64::MIN_POSITIVE))
        .collect();
    ratios.sort_by(|a, b| a.total_cmp(b));
    let kinetic_ratio = ratios.last().copied().unwrap_or(f64::NAN);
    let kinetic_loading = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    Fit {
        e_tangent: slope(&platen),
        e_secant: if half.strain > 0.0 {
            half.stress / half.strain
        } else {
            f64::NAN
        },
        e_internal: slope(&internal),
        nu,
        rve_deviation: deviation(&|r| r.stress_rve),
        rve_paper_deviation: deviation(&|r| r.stress_rve_paper),
        kinetic_ratio,
        kinetic_loading,
        virial_deviation: half.virial_deviation,
    }
}
