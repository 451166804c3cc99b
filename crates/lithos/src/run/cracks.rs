//! What the broken bonds of a laboratory test say about its failure: the tension/shear split,
//! the orientation of the micro-cracks and, in the Brazilian test, whether the disc split
//! along its loaded diameter.
//!
//! A broken bond is a micro-crack whose face is normal to the bond's branch line (the normal
//! logged with the break). Its orientation is measured against the loading axis: in 2D the
//! crack line's direction, 0-180 degrees from the axis (0: parallel to the load, the axial
//! splitting of a UCS specimen); in 3D the crack plane's inclination to the axis, 0-90
//! degrees. The dominant direction is that of the crack-normal fabric tensor
//! N = sum n (x) n: its principal axis is the dominant crack normal, and the dominant crack's
//! inclination to the axis is asin |n_dom . e_axis|.

use crate::dem::contact::PairEvent;
use crate::math::{principal_axis, Dim, Vector};
use crate::world::BreakEvent;

/// Width of a rose bin, degrees.
pub const ROSE_BIN_DEG: f64 = 10.0;

#[derive(Clone, Debug, Default)]
pub struct CrackFabric {
    pub tension: usize,
    pub shear: usize,
    /// (tension, shear) breaks per `ROSE_BIN_DEG` bin of the orientation (2D: 0-180 degrees
    /// of the crack line from the axis; 3D: 0-90 degrees of the crack plane's inclination).
    pub rose: Vec<[usize; 2]>,
    /// The dominant crack's inclination to the loading axis, degrees (0 = parallel).
    pub dominant_angle_deg: f64,
    /// (lambda_1 - lambda_d) / sum lambda of N: 0 for cracks of every orientation alike.
    pub anisotropy: f64,
}

/// The crack statistics of `breaks` about the loading axis `axis` (a coordinate index).
pub fn crack_fabric<D: Dim>(breaks: &[BreakEvent<D>], axis: usize) -> CrackFabric {
    let d = D::D;
    let bins = if d == 2 { 180.0 } else { 90.0 } / ROSE_BIN_DEG;
    let mut c = CrackFabric {
        rose: vec![[0, 0]; bins as usize],
        ..Default::default()
    };
    let mut fabric = [[0.0; 3]; 3];
    for b in breaks {
        let n = b.normal.to3();
        let shear = b.mode == PairEvent::BrokeShear;
        if shear {
            c.shear += 1;
        } else {
            c.tension += 1;
        }
        for (i, row) in fabric.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += n[i] * n[j];
            }
        }
        let angle = orientation_deg(n, axis, d);
        let bin = ((angle / ROSE_BIN_DEG) as usize).min(c.rose.len() - 1);
        c.rose[bin][shear as usize] += 1;
    }
    if breaks.is_empty() {
        c.dominant_angle_deg = f64::NAN;
        return c;
    }
    let n_dom = principal_axis(&fabric, d);
    c.dominant_angle_deg = n_dom[axis].abs().min(1.0).asin().to_degrees();
    let e = crate::math::symmetric_eigenvalues(&fabric, d);
    let trace: f64 = e.iter().take(d).sum();
    c.anisotropy = (e[0] - e[d - 1]) / trace;
    c
}

/// The rose angle of a crack of face normal `n`: 2D, the crack line's direction measured from
/// the axis, 0-180 degrees (counter-clockwise from +axis toward -x for a y axis); 3D, the
/// crack plane's inclination to the axis, 0-90 degrees.
fn orientation_deg(n: [f64; 3], axis: usize, d: usize) -> f64 {
    if d == 2 {
        // the crack line t = (-n_y, n_x); its angle from the axis e_a
        let t = [-n[1], n[0]];
        let other = 1 - axis;
        let a = f64::atan2(-t[other], t[axis]).to_degrees();
        a.rem_euclid(180.0)
    } else {
        n[axis].abs().min(1.0).asin().to_degrees()
    }
}

/// Where a Brazilian disc broke, against the splitting pattern of rock.
#[derive(Clone, Debug, Default)]
pub struct SplittingPattern {
    /// Breaks counted: those up to the post-peak point (all, where it was not reached).
    pub breaks: usize,
    /// The first 5 % of them (at least one).
    pub first_breaks: usize,
    /// Fraction of the first breaks in the central third of the loaded diameter (within D/6
    /// of the centre along the load).
    pub first_in_central_third: f64,
    /// Fraction of the counted breaks within D/10 of the loaded diameter (plane in 3D).
    pub near_diameter: f64,
    /// Mean distance of the counted breaks from the loaded diameter, over the radius.
    /// Breaks spread uniformly over the disc give `MEAN_OFFSET_UNIFORM` = 4 / (3 pi) = 0.424
    /// (the same for a cylinder's circular section); a split disc far less.
    pub mean_offset: f64,
}

/// `SplittingPattern::mean_offset` of breaks spread uniformly over a disc: the mean of |x|/R
/// over the unit disc, `(2/pi) int_-1^1 |x| sqrt(1 - x^2) dx = 4 / (3 pi)`.
pub const MEAN_OFFSET_UNIFORM: f64 = 4.0 / (3.0 * std::f64::consts::PI);

/// The splitting pattern of `breaks` up to `until` (s) of a disc of diameter `diameter`
/// centred at `centre`, loaded along `axis`, with its loaded diameter running along `axis`
/// through the centre (the lateral distance measured along x).
pub fn splitting_pattern<D: Dim>(
    breaks: &[BreakEvent<D>],
    centre: [f64; 3],
    axis: usize,
    diameter: f64,
    until: f64,
) -> SplittingPattern {
    let counted: Vec<[f64; 3]> = breaks
        .iter()
        .filter(|b| b.time <= until)
        .map(|b| b.position.to3())
        .collect();
    if counted.is_empty() {
        return SplittingPattern::default();
    }
    let first = ((0.05 * counted.len() as f64).ceil() as usize).max(1);
    let central = counted[..first]
        .iter()
        .filter(|x| (x[axis] - centre[axis]).abs() <= diameter / 6.0)
        .count();
    let near = counted
        .iter()
        .filter(|x| (x[0] - centre[0]).abs() <= diameter / 10.0)
        .count();
    let offset: f64 = counted
        .iter()
        .map(|x| (x[0] - centre[0]).abs() / (0.5 * diameter))
        .sum();
    SplittingPattern {
        breaks: counted.len(),
        first_breaks: first,
        first_in_central_third: central as f64 / first as f64,
        near_diameter: near as f64 / counted.len() as f64,
        mean_offset: offset / counted.len() as f64,
    }
}

/// `crack_rose.csv`: one row per bin.
pub fn rose_csv(c: &CrackFabric) -> String {
    let mut s = String::from("angle_from_deg,angle_to_deg,tension,shear\n");
    for (k, [t, sh]) in c.rose.iter().enumerate() {
        let a = k as f64 * ROSE_BIN_DEG;
        s.push_str(&format!("{a},{},{t},{sh}\n", a + ROSE_BIN_DEG));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};

    fn event<D: Dim>(n: &[f64], x: &[f64], time: f64, mode: PairEvent) -> BreakEvent<D> {
        BreakEvent {
            time,
            step: 0,
            gid_i: 0,
            gid_j: 1,
            position: D::v_from(x),
            normal: D::v_from(n),
            mode,
            fn_tension: 0.0,
            ft: 0.0,
            released: 0.0,
            slots: (0, 1),
        }
    }

    /// Bonds broken across horizontal branch lines are cracks along the (vertical) loading
    /// axis: angle 0 in 2D and 3D, rose bin 0; a 45-degree normal in 2D is a crack at
    /// 45 or 135 degrees by its sense; the dominant direction follows the majority.
    #[test]
    fn crack_orientations_against_the_loading_axis() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let mut b: Vec<BreakEvent<D2>> = (0..6)
            .map(|_| event(&[1.0, 0.0], &[0.0, 0.0], 0.0, PairEvent::BrokeTension))
            .collect();
        b.push(event(&[s, s], &[0.0, 0.0], 0.0, PairEvent::BrokeShear));
        b.push(event(&[s, -s], &[0.0, 0.0], 0.0, PairEvent::BrokeShear));
        let c = crack_fabric(&b, 1);
        assert_eq!((c.tension, c.shear), (6, 2));
        assert_eq!(c.rose[0], [6, 0]);
        // n = (s, s): the crack line (-s, s) leans 45 degrees from +y toward -x
        assert_eq!(c.rose[4], [0, 1]);
        assert_eq!(c.rose[13], [0, 1]);
        assert!(
            c.dominant_angle_deg.abs() < 1e-9,
            "{}",
            c.dominant_angle_deg
        );
        // 6 along x, one each at +-45: N = diag(7, 1)
        assert!((c.anisotropy - 6.0 / 8.0).abs() < 1e-12);
        let b3: Vec<BreakEvent<D3>> = vec![
            event(&[0.0, 1.0, 0.0], &[0.0; 3], 0.0, PairEvent::BrokeTension),
            event(&[0.6, 0.0, 0.8], &[0.0; 3], 0.0, PairEvent::BrokeTension),
            event(&[0.0, 0.6, 0.8], &[0.0; 3], 0.0, PairEvent::BrokeTension),
        ];
        let c = crack_fabric(&b3, 2);
        assert_eq!(c.rose[0][0], 1);
        // asin 0.8 = 53.13 degrees
        assert_eq!(c.rose[5][0], 2);
    }

    /// The first 5 % of the breaks up to the cut-off and the fraction near the diameter.
    #[test]
    fn uniform_breaks_give_the_uniform_mean_offset() {
        // 20 000 points spread uniformly over a disc of radius 1 (rejection from the square,
        // a fixed generator): the mean offset is 4 / (3 pi) to its sampling error
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut b: Vec<BreakEvent<D2>> = vec![];
        while b.len() < 20_000 {
            let (x, y) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if x * x + y * y <= 1.0 {
                b.push(event(&[1.0, 0.0], &[x, y], 0.0, PairEvent::BrokeTension));
            }
        }
        let p = splitting_pattern(&b, [0.0, 0.0, 0.0], 1, 2.0, 1.0);
        // sampling error of the mean: 0.263 / sqrt(20000) = 0.0019
        assert!(
            (p.mean_offset - MEAN_OFFSET_UNIFORM).abs() < 0.006,
            "{}",
            p.mean_offset
        );
        assert!((MEAN_OFFSET_UNIFORM - 0.4244).abs() < 1e-4);
        // within D/10 of the diameter: the strip |x| <= 0.2 holds 25.3 % of the disc
        assert!(
            (p.near_diameter - 0.2530).abs() < 0.01,
            "{}",
            p.near_diameter
        );
    }

    #[test]
    fn splitting_pattern_counts() {
        let mut b: Vec<BreakEvent<D2>> = vec![];
        for k in 0..40 {
            // 30 on the diameter x = 0.01 (the first two near the centre), 10 off it
            let (x, y) = if k < 30 {
                (0.01, 0.01 + 0.0002 * k as f64)
            } else {
                (0.016, 0.01)
            };
            b.push(event(
                &[1.0, 0.0],
                &[x, y],
                k as f64,
                PairEvent::BrokeTension,
            ));
        }
        let p = splitting_pattern(&b, [0.01, 0.01, 0.0], 1, 0.02, 39.0);
        assert_eq!((p.breaks, p.first_breaks), (40, 2));
        assert_eq!(p.first_in_central_third, 1.0);
        assert!((p.near_diameter - 0.75).abs() < 1e-12);
        let p = splitting_pattern(&b, [0.01, 0.01, 0.0], 1, 0.02, 19.5);
        assert_eq!((p.breaks, p.first_breaks), (20, 1));
        assert_eq!(p.near_diameter, 1.0);
    }
}
