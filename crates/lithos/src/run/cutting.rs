//! The cutting measures (`[cutting]`): a tool's force history read in a steady window, the
//! mean cutting force two ways with a confidence interval from batch means, the chip
//! frequency from Welch spectra, the specific energy, and the peak force beside Evans' and
//! Nishimatsu's (docs/theory.md, "Cutting measures").

use crate::io::case::{or, CaseFile, CuttingSection};
use crate::math::{Dim, Vector};
use crate::world::World;
use serde_json::{json, Value};

/// Why the measures of a cut cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CuttingError {
    #[error("[cutting] tool = \"{0}\" names no [[tools]]")]
    NoSuchTool(String),
    #[error("[cutting] needs a [[tools]]")]
    NoTool,
    #[error("[cutting] width (m) is needed in 3D")]
    NoWidth,
    #[error("history has no column {0}")]
    NoColumn(String),
    #[error(
        "the steady window (tip from {a:.4e} to {b:.4e} m along the cutting direction) holds \
         {rows} history rows; at least 32 are needed: cut longer or give more [output] \
         history_rows"
    )]
    ShortWindow { a: f64, b: f64, rows: usize },
}

/// The tool `[cutting]` reads: the one it names, or the first.
pub fn tool_of<'a, D: Dim>(
    c: &CuttingSection,
    world: &'a World<D>,
) -> Result<&'a crate::dem::tool::Tool<D>, CuttingError> {
    match &c.tool {
        Some(n) => world
            .tools
            .iter()
            .find(|t| &t.name == n)
            .ok_or_else(|| CuttingError::NoSuchTool(n.clone())),
        None => world.tools.first().ok_or(CuttingError::NoTool),
    }
}

/// Two-sided 95 % quantile of Student's t with `df` degrees of freedom.
pub fn t95(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        d if d <= 30 => T[d - 1],
        d if d <= 60 => 2.042 - (2.042 - 2.000) * (d - 30) as f64 / 30.0,
        d if d <= 120 => 2.000 - (2.000 - 1.980) * (d - 60) as f64 / 60.0,
        _ => 1.96,
    }
}

/// Batch means of `x` (equal counts, the remainder dropped from the front), their mean's 95 %
/// half-interval and their lag-1 autocorrelation.
pub fn batch_means(x: &[f64], batches: usize) -> (Vec<f64>, f64, f64) {
    let size = x.len() / batches;
    let skip = x.len() - size * batches;
    let m: Vec<f64> = (0..batches)
        .map(|b| {
            x[skip + b * size..skip + (b + 1) * size]
                .iter()
                .sum::<f64>()
                / size as f64
        })
        .collect();
    let mean = m.iter().sum::<f64>() / batches as f64;
    let var = m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (batches - 1) as f64;
    let ci = t95(batches - 1) * (var / batches as f64).sqrt();
    let den: f64 = m.iter().map(|v| (v - mean).powi(2)).sum();
    let lag1 = if den > 0.0 {
        m.windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / den
    } else {
        0.0
    };
    (m, ci, lag1)
}

/// Welch's estimate of the power spectrum of `x` sampled every `dt`: `segments` Hann-windowed
/// segments overlapping by half, their periodograms averaged. Returns (frequencies, power),
/// the zero frequency left out.
pub fn welch(x: &[f64], dt: f64, segments: usize) -> (Vec<f64>, Vec<f64>) {
    // L + (segments - 1) L / 2 = N
    let l = (2 * x.len()) / (segments + 1);
    if l < 4 {
        return (vec![], vec![]);
    }
    let step = l / 2;
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let w: Vec<f64> = (0..l)
        .map(|n| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / l as f64).cos())
        .collect();
    let bins = l / 2;
    let mut p = vec![0.0; bins];
    let mut used = 0;
    for s in 0..segments {
        let a = s * step;
        if a + l > x.len() {
            break;
        }
        used += 1;
        for (j, pj) in p.iter_mut().enumerate() {
            let k = (j + 1) as f64;
            let (mut re, mut im) = (0.0, 0.0);
            for n in 0..l {
                let ph = 2.0 * std::f64::consts::PI * k * n as f64 / l as f64;
                let v = (x[a + n] - mean) * w[n];
                re += v * ph.cos();
                im -= v * ph.sin();
            }
            *pj += re * re + im * im;
        }
    }
    let f = (1..=bins).map(|k| k as f64 / (l as f64 * dt)).collect();
    (f, p.iter().map(|v| v / used.max(1) as f64).collect())
}

/// Evans' cutting force of a chisel pick (1962): `2 sigma_t d w sin(theta) / (1 - sin(theta))`,
/// theta = (pi/2 - rake)/2 the half angle of the wedge the rake leaves.
pub fn evans_chisel(sigma_t: f64, d: f64, w: f64, rake: f64) -> f64 {
    let th = 0.5 * (std::f64::consts::FRAC_PI_2 - rake);
    2.0 * sigma_t * d * w * th.sin() / (1.0 - th.sin())
}

/// Nishimatsu's cutting force of a chisel pick (1972):
/// `2 c d w cos(phi) cos(psi - rake) / ((n + 1)(1 - sin(phi - rake + psi)))`, c the cohesion
/// (`UCS (1 - sin phi) / (2 cos phi)`), psi the tool-rock friction angle, n = 11.3 - 0.18 rake
/// (degrees) the stress distribution factor.
pub fn nishimatsu(ucs: f64, phi: f64, d: f64, w: f64, rake: f64, psi: f64) -> f64 {
    let c = ucs * (1.0 - phi.sin()) / (2.0 * phi.cos());
    let n = 11.3 - 0.18 * rake.to_degrees();
    2.0 * c * d * w * phi.cos() * (psi - rake).cos()
        / ((n + 1.0) * (1.0 - (phi - rake + psi).sin()))
}

/// Evans' point-attack cutting force (1984): `16 pi sigma_t^2 d^2 / (cos^2(theta/2) UCS)`, theta
/// the cone's full tip angle.
pub fn evans_point_attack(sigma_t: f64, ucs: f64, d: f64, cone: f64) -> f64 {
    16.0 * std::f64::consts::PI * sigma_t * sigma_t * d * d / ((0.5 * cone).cos().powi(2) * ucs)
}

/// The value at fraction `q` of the sorted `v` (linear between ranks).
fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let (a, b) = (pos.floor() as usize, pos.ceil() as usize);
    v[a] + (v[b] - v[a]) * (pos - a as f64)
}

/// The cutting measures of the run's history (`header`, `rows`), or why not.
pub fn measures<D: Dim>(
    cf: &CaseFile,
    c: &CuttingSection,
    world: &World<D>,
    header: &[String],
    rows: &[Vec<f64>],
) -> Result<Value, CuttingError> {
    let tool = tool_of(c, world)?;
    let d = c.depth.get();
    let w = match (D::D, c.width) {
        (_, Some(w)) => w.get(),
        (2, None) => 1.0,
        _ => return Err(CuttingError::NoWidth),
    };
    let col = |name: &str| -> Result<usize, CuttingError> {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| CuttingError::NoColumn(name.to_string()))
    };
    let name = &tool.name;
    let comps = ["x", "y", "z"];
    let (ct, cfc, cfn, cw, ctr) = (
        col("time")?,
        col(&format!("tool_{name}_cutting_force"))?,
        col(&format!("tool_{name}_normal_force"))?,
        col(&format!("tool_{name}_work"))?,
        col(&format!("tool_{name}_travel"))?,
    );
    let tip: Vec<usize> = comps[..D::D]
        .iter()
        .map(|k| col(&format!("tool_{name}_tip_{k}")))
        .collect::<Result<_, _>>()?;
    // the block along the cutting direction: its particles' reference extent
    let p = &world.particles;
    let (mut front, mut end) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..p.len() {
        let s = p.x_ref[k].dot(tool.cutting);
        front = front.min(s - p.radius[k]);
        end = end.max(s + p.radius[k]);
    }
    let (a, b) = (
        front + or(c.start_depths, 2.0) * d,
        end - or(c.end_depths, 5.0) * d,
    );
    let along = |r: &Vec<f64>| -> f64 {
        let x: Vec<f64> = tip.iter().map(|&k| r[k]).collect();
        D::v_from(&x).dot(tool.cutting)
    };
    // rows k >= 1 whose interval ends in the window
    let idx: Vec<usize> = (1..rows.len())
        .filter(|&k| (a..=b).contains(&along(&rows[k])))
        .collect();
    if idx.len() < 32 {
        return Err(CuttingError::ShortWindow {
            a,
            b,
            rows: idx.len(),
        });
    }
    let dts: Vec<f64> = idx.iter().map(|&k| rows[k][ct] - rows[k - 1][ct]).collect();
    let fc: Vec<f64> = idx.iter().map(|&k| rows[k][cfc]).collect();
    let fnm: Vec<f64> = idx.iter().map(|&k| rows[k][cfn]).collect();
    let span: f64 = dts.iter().sum();
    let tmean = |x: &[f64]| x.iter().zip(&dts).map(|(v, t)| v * t).sum::<f64>() / span;
    let mean = tmean(&fc);
    let mean_n = tmean(&fnm);
    let std = (fc
        .iter()
        .zip(&dts)
        .map(|(v, t)| (v - mean).powi(2) * t)
        .sum::<f64>()
        / span)
        .sqrt();
    let (k0, k1) = (idx[0] - 1, *idx.last().unwrap());
    let travel = rows[k1][ctr] - rows[k0][ctr];
    let from_work = (rows[k1][cw] - rows[k0][cw]) / travel;
    // chips: the dominant frequency of the cutting force
    let dt = span / idx.len() as f64;
    let (freq, power) = welch(&fc, dt, 8);
    let (f_dom, resolution) = match power.iter().enumerate().max_by(|x, y| x.1.total_cmp(y.1)) {
        Some((j, _)) => (freq[j], freq[0]),
        None => (f64::NAN, f64::NAN),
    };
    let speed = travel / span;
    // batch means: the most batches (at least 8) whose means are nearly uncorrelated and
    // each longer than three chip cycles
    let mut chosen = None;
    for nb in (8..=idx.len() / 4).rev() {
        let (_, ci, lag1) = batch_means(&fc, nb);
        let long = (idx.len() / nb) as f64 * dt > 3.0 / f_dom;
        if lag1 < 0.3 && long {
            chosen = Some((nb, ci, lag1, true));
            break;
        }
    }
    let (nb, ci, lag1, valid) = chosen.unwrap_or_else(|| {
        let (_, ci, lag1) = batch_means(&fc, 8);
        (8, ci, lag1, false)
    });
    // the peak: the 95th percentile of the force averaged over 0.5 d of travel
    let mut blocks = vec![];
    let (mut acc, mut acc_t, mut start) = (0.0, 0.0, rows[k0][ctr]);
    for (j, &k) in idx.iter().enumerate() {
        acc += fc[j] * dts[j];
        acc_t += dts[j];
        if rows[k][ctr] - start >= 0.5 * d {
            blocks.push(acc / acc_t);
            (acc, acc_t, start) = (0.0, 0.0, rows[k][ctr]);
        }
    }
    let peak = if blocks.is_empty() {
        f64::NAN
    } else {
        percentile(&mut blocks, 0.95)
    };
    let unit = if D::D == 2 { "_n_per_m" } else { "_n" };
    let mut out = json!({
        "cutting_tool": name,
        "depth_of_cut_m": d,
        "width_of_cut_m": w,
        "steady_window_m": [a, b],
        "steady_window_rows": idx.len(),
        "steady_travel_m": travel,
        "cutting_speed_m_per_s": speed,
        "batches": nb,
        "batch_lag1_autocorrelation": lag1,
        "batches_valid": valid,
        "dominant_frequency_hz": f_dom,
        "frequency_resolution_hz": resolution,
        "chip_spacing_m": speed / f_dom,
        "specific_energy_pa": mean / (w * d),
    });
    let m = out.as_object_mut().expect("an object");
    m.insert(format!("mean_cutting_force{unit}"), json!(mean));
    m.insert(
        format!("mean_cutting_force_from_work{unit}"),
        json!(from_work),
    );
    m.insert(format!("mean_cutting_force_ci95{unit}"), json!(ci));
    m.insert(format!("mean_normal_force{unit}"), json!(mean_n));
    m.insert(format!("cutting_force_std{unit}"), json!(std));
    m.insert(format!("peak_cutting_force{unit}"), json!(peak));
    if let Some(r) = &c.rock {
        let (ucs, st, phi) = (
            r.ucs.get(),
            r.tensile_strength.get(),
            r.friction_angle.get().to_radians(),
        );
        let psi = tool.law.friction.atan();
        m.insert(
            "specific_energy_over_ucs".into(),
            json!(mean / (w * d) / ucs),
        );
        if D::D == 2 {
            let rake = c.rake_angle.map_or(0.0, |a| a.get()).to_radians();
            m.insert(
                format!("evans_peak_force{unit}"),
                json!(evans_chisel(st, d, w, rake)),
            );
            m.insert(
                format!("nishimatsu_peak_force{unit}"),
                json!(nishimatsu(ucs, phi, d, w, rake, psi)),
            );
        } else if let Some(cone) = c.cone_angle {
            m.insert(
                format!("evans_peak_force{unit}"),
                json!(evans_point_attack(st, ucs, d, cone.get().to_radians())),
            );
        }
    }
    if !valid {
        cf.note(format!(
            "[cutting]: no split of the steady window into 8 or more batches has batch means \
             nearly uncorrelated (lag-1 below 0.3) and each longer than 3 chip cycles; the \
             interval of 8 batches is reported (lag-1 {lag1:.2}): cut longer"
        ));
    }
    Ok(out)
}

/// `failure.png` (2D): the block at the end, each disc coloured by its displacement (mm), a
/// cross at each broken bond (the paper's Figs. 22-23). Only what lies within the block's
/// reference box, widened by a tenth of its size, is drawn: chips thrown far would shrink
/// the block to a corner of the picture.
pub fn failure_picture<D: Dim>(
    dir: &std::path::Path,
    world: &World<D>,
) -> Result<(), crate::io::plot::PlotError> {
    if D::D != 2 {
        return Ok(());
    }
    let p = &world.particles;
    let view = BlockView::of(world);
    let values: Vec<f64> = view
        .shown
        .iter()
        .map(|&k| 1e3 * (p.x[k] - p.x_ref[k]).norm())
        .collect();
    crate::io::plot::specimen_image(
        &dir.join("failure.png"),
        &format!(
            "displacement and {} broken bonds at t = {:.3} ms",
            world.breaks.len(),
            1e3 * world.time
        ),
        &view.centres,
        &view.radii,
        &values,
        "mm",
        &view.marks,
    )
}

/// What a picture of the block shows: the particles within its reference extent and a tenth
/// of its size around it (fragments thrown further are left out), and the broken bonds there.
struct BlockView {
    shown: Vec<usize>,
    centres: Vec<[f64; 2]>,
    radii: Vec<f64>,
    marks: Vec<[f64; 2]>,
}

impl BlockView {
    fn of<D: Dim>(world: &World<D>) -> Self {
        let p = &world.particles;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for x in &p.x_ref {
            let c = x.to3();
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let margin = 0.1 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let inside = |c: [f64; 3]| (0..2).all(|k| c[k] >= lo[k] - margin && c[k] <= hi[k] + margin);
        let shown: Vec<usize> = (0..p.len()).filter(|&k| inside(p.x[k].to3())).collect();
        Self {
            centres: shown
                .iter()
                .map(|&k| [p.x[k].to3()[0], p.x[k].to3()[1]])
                .collect(),
            radii: shown.iter().map(|&k| p.radius[k]).collect(),
            marks: world
                .breaks
                .iter()
                .map(|b| [b.position.to3()[0], b.position.to3()[1]])
                .filter(|m| inside([m[0], m[1], 0.0]))
                .collect(),
            shown,
        }
    }
}

/// The in-plane von Mises stress `sqrt(s_xx^2 - s_xx s_yy + s_yy^2 + 3 s_xy^2)`: what a 2D
/// particle model and a plane element share (a disc model has no `s_zz`).
pub fn in_plane_mises(sxx: f64, syy: f64, sxy: f64) -> f64 {
    (sxx * sxx - sxx * syy + syy * syy + 3.0 * sxy * sxy).sqrt()
}

/// `equivalent_stress.png` of a 2D coupled run (the paper's Fig. 24): the in-plane von Mises
/// stress over both subdomains on one scale, the elements (deformed; in an overlap those where
/// alpha >= 1/2) by the mean stress of their integration points, the particles by their stress of eq. (50) times the particles'
/// solid fraction (the continuum stress their material carries; eq. 50 is the stress in the
/// solid), unweighted in the overlap; broken bonds as crosses.
pub fn stress_picture<D: Dim>(
    dir: &std::path::Path,
    world: &World<D>,
) -> Result<(), crate::io::plot::PlotError> {
    let Some(fe) = world.fem.as_ref().filter(|_| D::D == 2) else {
        return Ok(());
    };
    let p = &world.particles;
    let (mut lo, mut hi, mut solid) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2], 0.0);
    for (x, &r) in p.x_ref.iter().zip(&p.radius) {
        let c = x.to3();
        for k in 0..2 {
            lo[k] = lo[k].min(c[k] - r);
            hi[k] = hi[k].max(c[k] + r);
        }
        solid += D::particle_volume(r);
    }
    let fraction = solid / ((hi[0] - lo[0]) * (hi[1] - lo[1]));
    let s = &fe.solid;
    let nel = s.mesh.elements();
    // in the overlap the particles stand for the material where alpha < 1/2: the elements
    // there, whose strain the particles' motion sets at a small weight, are left out
    let shown_element = |e: usize| {
        let corners = s.mesh.element_coords(e);
        let mut c = [0.0; 3];
        for x in &corners {
            for (ck, xk) in c.iter_mut().zip(x) {
                *ck += xk / corners.len() as f64;
            }
        }
        world
            .coupling
            .as_ref()
            .is_none_or(|cp| cp.alpha(fe, D::v_from(&c[..2])) >= 0.5)
    };
    let mut polygons: Vec<(Vec<[f64; 2]>, f64)> = (0..nel)
        .filter(|&e| shown_element(e))
        .map(|e| {
            let corners = s
                .mesh
                .element_nodes(e)
                .iter()
                .map(|&a| {
                    let (x, u) = (s.mesh.nodes[a as usize], s.u[a as usize].to3());
                    [x[0] + u[0], x[1] + u[1]]
                })
                .collect();
            let m = s.element_mean(&s.stress, e);
            (corners, 1e-6 * in_plane_mises(m[0], m[1], m[5]))
        })
        .collect();
    let stress = crate::averaging::particle_stresses(world);
    let view = BlockView::of(world);
    let mut values: Vec<f64> = view
        .shown
        .iter()
        .map(|&k| {
            let t = &stress[k];
            let sym = 0.5 * (t[0][1] + t[1][0]);
            1e-6 * fraction * in_plane_mises(t[0][0], t[1][1], sym)
        })
        .collect();
    // the scale ends at the 98th percentile of both subdomains' values: a few particles in
    // the crushed zone under the tip would otherwise leave the rest of the picture one colour
    let mut sorted: Vec<f64> = values
        .iter()
        .chain(polygons.iter().map(|(_, v)| v))
        .copied()
        .collect();
    sorted.sort_by(f64::total_cmp);
    let cap = sorted
        .get((sorted.len() * 98) / 100)
        .copied()
        .unwrap_or(f64::INFINITY);
    for v in values.iter_mut() {
        *v = v.min(cap);
    }
    for (_, v) in polygons.iter_mut() {
        *v = v.min(cap);
    }
    crate::io::plot::field_image(
        &dir.join("equivalent_stress.png"),
        &format!(
            "in-plane von Mises stress (scale to its 98th percentile), t = {:.3} ms",
            1e3 * world.time
        ),
        &polygons,
        &view.centres,
        &view.radii,
        &values,
        "MPa",
        &view.marks,
    )
}

/// `cutting_force.png`: the tool's cutting and normal force against the tip's travel (the
/// paper's Fig. 25).
pub fn plot<D: Dim>(
    dir: &std::path::Path,
    tool: &str,
    header: &[String],
    rows: &[Vec<f64>],
) -> Result<(), crate::io::plot::PlotError> {
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(tr), Some(fc), Some(fnm)) = (
        col(&format!("tool_{tool}_travel")),
        col(&format!("tool_{tool}_cutting_force")),
        col(&format!("tool_{tool}_normal_force")),
    ) else {
        return Ok(());
    };
    let unit = if D::D == 2 {
        "force (N/m)"
    } else {
        "force (N)"
    };
    let curve = |label, c: usize| crate::io::plot::Curve {
        label,
        points: rows.iter().skip(1).map(|r| (r[tr] * 1e3, r[c])).collect(),
    };
    crate::io::plot::line_plot(
        &dir.join("cutting_force.png"),
        &format!("tool {tool}"),
        "travel of the tip (mm)",
        unit,
        &[curve("cutting force", fc), curve("normal force", fnm)],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine sampled over 40 periods: Welch finds its frequency within the resolution; the
    /// batch means of white noise are uncorrelated, their interval covers the mean.
    #[test]
    fn welch_and_batches() {
        let (dt, f0) = (1e-4, 137.0);
        let x: Vec<f64> = (0..3000)
            .map(|n| (2.0 * std::f64::consts::PI * f0 * n as f64 * dt).sin())
            .collect();
        let (f, p) = welch(&x, dt, 8);
        let j = (0..p.len()).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
        assert!(
            (f[j] - f0).abs() <= f[0],
            "{} vs {f0} (resolution {})",
            f[j],
            f[0]
        );
        let mut s = 12345u64;
        let noise: Vec<f64> = (0..4000)
            .map(|_| {
                s = crate::math::splitmix64(s);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let (m, ci, lag1) = batch_means(&noise, 20);
        let mean = m.iter().sum::<f64>() / 20.0;
        assert!(lag1.abs() < 0.5, "{lag1}");
        assert!(mean.abs() < ci * 1.5 && ci < 0.05, "{mean} {ci}");
        assert!((t95(10) - 2.228).abs() < 1e-12 && t95(1000) == 1.96);
    }

    /// A history read back for `compare-cuts`: the start row skipped, travel in mm, the
    /// cutting force as written; a cell that is no number named by its line.
    #[test]
    fn cutting_history_reads_travel_and_force() {
        let dir = std::env::temp_dir().join(format!("lithos-history-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("history.csv");
        let head = "time,tool_p_cutting_force,tool_p_travel\n";
        std::fs::write(
            &path,
            format!("{head}0,9,0\n1e-3,250.5,1.1e-3\n2e-3,-3,2.2e-3\n"),
        )
        .unwrap();
        let got = cutting_history(&path, "p").unwrap();
        assert_eq!(got, vec![(1e3 * 1.1e-3, 250.5), (1e3 * 2.2e-3, -3.0)]);
        std::fs::write(&path, format!("{head}0,9,0\n1e-3,x,1e-3\n")).unwrap();
        match cutting_history(&path, "p") {
            Err(CompareError::Number { line: 3, value, .. }) => assert_eq!(value, "x"),
            other => panic!("{other:?}"),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The reference forces against values worked by hand: Evans at zero rake, theta = 45
    /// degrees, 2 sin / (1 - sin) = 2 + 2 sqrt(2); Nishimatsu at zero rake and friction with
    /// phi = 30 degrees, 2 c d cos(phi) = UCS d (1 - sin phi) = 30 kN/m over
    /// 12.3 (1 - sin phi) = 6.15; and pinned values at a rake of 10 degrees, mu = 0.4
    /// (n = 9.5), and for the 3D example's cone (80 degrees, d = 1.5 mm).
    #[test]
    fn reference_forces() {
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
        assert!(close(
            evans_chisel(1e6, 1e-3, 1.0, 0.0),
            1e3 * (2.0 + 2.0 * 2f64.sqrt())
        ));
        let phi = 30f64.to_radians();
        assert!(close(
            nishimatsu(60e6, phi, 1e-3, 1.0, 0.0, 0.0),
            30e3 / 6.15
        ));
        let (rake, psi) = (10f64.to_radians(), 0.4f64.atan());
        assert!(close(
            nishimatsu(60e6, phi, 1e-3, 1.0, rake, psi),
            8387.333567904188
        ));
        assert!(close(
            evans_point_attack(3.56e6, 10.8e6, 1.5e-3, 80f64.to_radians()),
            226.16254406372192
        ));
    }
}

/// Why two runs' force histories cannot be drawn together.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error(
        "{path}: no column {column} (is the tool named {tool:?}? its columns start tool_<name>_)"
    )]
    Column {
        path: String,
        column: String,
        tool: String,
    },
    #[error("{path}: line {line}: {value:?} is not a number")]
    Number {
        path: String,
        line: usize,
        value: String,
    },
    #[error(transparent)]
    Plot(#[from] crate::io::plot::PlotError),
}

/// The cutting force of tool `tool` against its tip's travel, from a run's `history.csv`.
fn cutting_history(path: &std::path::Path, tool: &str) -> Result<Vec<(f64, f64)>, CompareError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| CompareError::Read {
        path: name.clone(),
        source,
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |c: String| {
        header
            .iter()
            .position(|h| *h == c)
            .ok_or_else(|| CompareError::Column {
                path: name.clone(),
                column: c,
                tool: tool.to_string(),
            })
    };
    let (tr, fc) = (
        col(format!("tool_{tool}_travel"))?,
        col(format!("tool_{tool}_cutting_force"))?,
    );
    let mut out = vec![];
    // (the first row is the start: interval means begin with the second)
    for (k, line) in lines.enumerate().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |c: usize| {
            let v = cells.get(c).copied().unwrap_or("");
            v.trim().parse::<f64>().map_err(|_| CompareError::Number {
                path: name.clone(),
                line: k + 2,
                value: v.to_string(),
            })
        };
        out.push((1e3 * num(tr)?, num(fc)?));
    }
    Ok(out)
}

/// The paper's Fig. 25: the cutting force of the same tool in several runs (all-particle and
/// hybrid) against the tip's travel, one curve each, labelled with the run's label, into the
/// PNG `out`.
pub fn compare_plot(
    runs: &[(String, std::path::PathBuf)],
    tool: &str,
    unit: &str,
    out: &std::path::Path,
) -> Result<(), CompareError> {
    let histories = runs
        .iter()
        .map(|(_, dir)| cutting_history(&dir.join("history.csv"), tool))
        .collect::<Result<Vec<_>, _>>()?;
    let curves: Vec<crate::io::plot::Curve> = runs
        .iter()
        .zip(histories)
        .map(|((label, _), points)| crate::io::plot::Curve {
            label: label.as_str(),
            points,
        })
        .collect();
    Ok(crate::io::plot::line_plot(
        out,
        &format!("cutting force of tool {tool}"),
        "travel of the tip (mm)",
        unit,
        &curves,
    )?)
}
