//! Wave measurements of a run: arrival lags between probes (wave speeds) and displacement
//! profiles along x at chosen times.

use crate::io::plot::{line_plot, Curve};
use crate::math::{Dim, Vector};
use crate::world::World;
use std::path::Path;

/// Lag of `b` behind `a`, in samples: the maximum of their cross-correlation, refined by a
/// parabola through its three highest samples.
pub fn arrival_lag(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 4 {
        return None;
    }
    let corr = |k: usize| (0..n - k).map(|i| a[i] * b[i + k]).sum::<f64>();
    let c: Vec<f64> = (0..n - 1).map(corr).collect();
    let k = (1..c.len() - 1).max_by(|&x, &y| c[x].total_cmp(&c[y]))?;
    let (l, m, r) = (c[k - 1], c[k], c[k + 1]);
    let den = l - 2.0 * m + r;
    let frac = if den != 0.0 { 0.5 * (l - r) / den } else { 0.0 };
    (m > 0.0).then_some(k as f64 + frac)
}

/// Where a probe reads: a particle or a node.
#[derive(Clone, Copy, Debug)]
pub enum ProbeAt {
    Particle(usize),
    Node(usize),
}

/// Two probes recording one velocity component every step.
pub struct ProbePair {
    pub at: [ProbeAt; 2],
    /// Their distance along the line between them.
    pub distance: f64,
    pub component: usize,
    pub samples: [Vec<f64>; 2],
    /// Stop recording after this time.
    pub until: f64,
}

impl ProbePair {
    pub fn record<D: Dim>(&mut self, w: &World<D>) {
        if w.time > self.until {
            return;
        }
        for (s, at) in self.samples.iter_mut().zip(self.at) {
            let v = match at {
                ProbeAt::Particle(k) => w.particles.v[k],
                ProbeAt::Node(a) => w.fem.as_ref().map_or(D::V::zero(), |fe| fe.solid.v[a]),
            };
            s.push(v.to3()[self.component]);
        }
    }

    /// Speed = distance / (lag dt); `None` without a clear correlation peak.
    pub fn speed(&self, dt: f64) -> Option<f64> {
        let lag = arrival_lag(&self.samples[0], &self.samples[1])?;
        (lag > 0.0).then(|| self.distance / (lag * dt))
    }
}

/// The particle (by reference position) nearest to `x`.
pub fn nearest_particle<D: Dim>(w: &World<D>, x: D::V) -> Option<usize> {
    (0..w.particles.len()).min_by(|&a, &b| {
        (w.particles.x_ref[a] - x)
            .norm2()
            .total_cmp(&(w.particles.x_ref[b] - x).norm2())
    })
}

/// The node nearest to `x`.
pub fn nearest_node<D: Dim>(w: &World<D>, x: D::V) -> Option<usize> {
    let fe = w.fem.as_ref()?;
    let p = x.to3();
    let d2 = |n: &[f64; 3]| (0..3).map(|k| (n[k] - p[k]).powi(2)).sum::<f64>();
    (0..fe.solid.mesh.nodes.len())
        .min_by(|&a, &b| d2(&fe.solid.mesh.nodes[a]).total_cmp(&d2(&fe.solid.mesh.nodes[b])))
}

/// Displacement profiles: rows `time, subdomain (0 particles, 1 nodes), x, y, [z], ux, uy,
/// [uz]` of every particle (free or coupled) and every node.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Profiles {
    pub rows: Vec<Vec<f64>>,
    pub times: Vec<f64>,
}

impl Profiles {
    pub fn take<D: Dim>(&mut self, w: &World<D>) {
        let d = D::D;
        let p = &w.particles;
        for k in 0..p.len() {
            let mut row = vec![w.time, 0.0];
            row.extend_from_slice(&p.x_ref[k].to3()[..d]);
            row.extend_from_slice(&(p.x[k] - p.x_ref[k]).to3()[..d]);
            self.rows.push(row);
        }
        if let Some(fe) = &w.fem {
            for (x, u) in fe.solid.mesh.nodes.iter().zip(&fe.solid.u) {
                let mut row = vec![w.time, 1.0];
                row.extend_from_slice(&x[..d]);
                row.extend_from_slice(&u.to3()[..d]);
                self.rows.push(row);
            }
        }
        self.times.push(w.time);
    }

    /// `displacement_profiles.csv` and `displacement_profiles.png` (u_x against x, averaged
    /// over the points at the same x, per time and subdomain).
    pub fn write(&self, dir: &Path, d: usize) -> Result<(), crate::io::plot::PlotError> {
        let mut header: Vec<String> = ["time", "subdomain", "x", "y", "z"][..2 + d]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend(["ux", "uy", "uz"][..d].iter().map(|s| s.to_string()));
        crate::io::write_csv(&dir.join("displacement_profiles.csv"), &header, &self.rows)?;
        let mut labels = vec![];
        let mut curves_pts = vec![];
        for &t in &self.times {
            for (sub, name) in [(0.0, "particles"), (1.0, "elements")] {
                // mean u_x per x (x rounded to a nanometre)
                let mut by_x: std::collections::BTreeMap<i64, (f64, f64, usize)> =
                    Default::default();
                for r in self.rows.iter().filter(|r| r[0] == t && r[1] == sub) {
                    let e = by_x
                        .entry((r[2] * 1e9).round() as i64)
                        .or_insert((r[2], 0.0, 0));
                    e.1 += r[2 + d];
                    e.2 += 1;
                }
                if by_x.is_empty() {
                    continue;
                }
                labels.push(format!("{name}, t = {:.1} us", t * 1e6));
                curves_pts.push(
                    by_x.values()
                        .map(|(x, s, n)| (x * 1e3, s / *n as f64 * 1e3))
                        .collect::<Vec<_>>(),
                );
            }
        }
        let curves: Vec<Curve> = labels
            .iter()
            .zip(curves_pts)
            .map(|(l, p)| Curve {
                label: l,
                points: p,
            })
            .collect();
        line_plot(
            &dir.join("displacement_profiles.png"),
            "axial displacement",
            "x (mm)",
            "u_x (mm)",
            &curves,
        )
    }
}

/// What of the wave measurements evolves: the profile times still ahead, the profiles and
/// probe samples taken, the reference world, the reflection once measured.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct WaveState<D: Dim> {
    profile_times: Vec<f64>,
    profiles: Profiles,
    samples: [Option<[Vec<f64>; 2]>; 2],
    reference: Option<crate::state::WorldState<D>>,
    reflection: Option<(f64, f64)>,
}

/// The wave measurements a case asks for: profiles at `[output] profile_times`, wave speeds
/// between `[wave_speed]` probes, and the reflection against the all-particle reference of
/// `[coupling.reference]` (stepped beside the run with the same step).
pub struct WaveMeasurements<D: Dim> {
    profile_times: Vec<f64>,
    profiles: Profiles,
    pub particle_probes: Option<ProbePair>,
    pub mesh_probes: Option<ProbePair>,
    reference: Option<(World<D>, crate::io::case::ReferenceSection)>,
    /// (time, difference energy / initial stored energy of the reference)
    pub reflection: Option<(f64, f64)>,
}

impl<D: Dim> WaveMeasurements<D> {
    pub fn new(
        cf: &crate::io::case::CaseFile,
        world: &World<D>,
    ) -> Result<Self, crate::io::case::CaseError> {
        let c = &cf.case;
        let mut profile_times: Vec<f64> = c.output.profile_times.iter().map(|t| t.get()).collect();
        profile_times.sort_by(f64::total_cmp);
        let (mut particle_probes, mut mesh_probes) = (None, None);
        if let Some(ws) = &c.wave_speed {
            let component = ws.component.index();
            if component >= D::D {
                return Err(cf.err(
                    "wave_speed.component",
                    format!("is \"{}\"; a 2D case allows \"x\", \"y\"", ws.component),
                ));
            }
            let until = crate::io::case::or(ws.until, f64::INFINITY);
            if let Some(pts) = &ws.particles {
                let (a, b) = (D::v_from(&pts[0]), D::v_from(&pts[1]));
                let (Some(i), Some(j)) = (nearest_particle(world, a), nearest_particle(world, b))
                else {
                    return Err(cf.err("wave_speed.particles", "the case has no particles"));
                };
                particle_probes = Some(ProbePair {
                    at: [ProbeAt::Particle(i), ProbeAt::Particle(j)],
                    distance: (world.particles.x_ref[j] - world.particles.x_ref[i]).norm(),
                    component,
                    samples: [vec![], vec![]],
                    until,
                });
            }
            if let Some(pts) = &ws.mesh {
                let (a, b) = (D::v_from(&pts[0]), D::v_from(&pts[1]));
                let (Some(i), Some(j)) = (nearest_node(world, a), nearest_node(world, b)) else {
                    return Err(cf.err("wave_speed.mesh", "the case has no [fem] mesh"));
                };
                let nodes = &world.fem.as_ref().map(|f| &f.solid.mesh.nodes).unwrap();
                let dist = (0..3)
                    .map(|k| (nodes[j][k] - nodes[i][k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                mesh_probes = Some(ProbePair {
                    at: [ProbeAt::Node(i), ProbeAt::Node(j)],
                    distance: dist,
                    component,
                    samples: [vec![], vec![]],
                    until,
                });
            }
        }
        let reference = match c.coupling.as_ref().and_then(|cs| cs.reference.as_ref()) {
            Some(r) => {
                let (mut rw, _) = super::build::build_world_as::<D>(cf, true)?;
                rw.initialize(crate::world::TimeStepChoice::Fixed(world.dt))
                    .map_err(|e| {
                        cf.err(
                            "coupling.reference",
                            format!("the all-particle reference run: {e}"),
                        )
                    })?;
                Some((rw, r.clone()))
            }
            None => None,
        };
        Ok(Self {
            profile_times,
            profiles: Profiles::default(),
            particle_probes,
            mesh_probes,
            reference,
            reflection: None,
        })
    }

    /// A copy of the evolving part.
    pub fn state(&self) -> WaveState<D> {
        let samples = |p: &Option<ProbePair>| p.as_ref().map(|p| p.samples.clone());
        WaveState {
            profile_times: self.profile_times.clone(),
            profiles: self.profiles.clone(),
            samples: [samples(&self.particle_probes), samples(&self.mesh_probes)],
            reference: self.reference.as_ref().map(|(rw, _)| rw.state()),
            reflection: self.reflection,
        }
    }

    /// Puts a saved state into measurements built from the same case.
    pub fn restore(&mut self, s: WaveState<D>) -> Result<(), crate::state::StateError> {
        self.profile_times = s.profile_times;
        self.profiles = s.profiles;
        for (p, saved) in [self.particle_probes.as_mut(), self.mesh_probes.as_mut()]
            .into_iter()
            .zip(s.samples)
        {
            if let (Some(p), Some(saved)) = (p, saved) {
                p.samples = saved;
            }
        }
        if let (Some((rw, _)), Some(rs)) = (self.reference.as_mut(), s.reference) {
            rw.restore(rs)?;
        }
        self.reflection = s.reflection;
        Ok(())
    }

    /// After each step of the run (and once before the first).
    /// Whether `after_step` reads the particles (profiles to take, probes, a reference).
    pub fn reads_particles(&self) -> bool {
        !self.profile_times.is_empty()
            || self.particle_probes.is_some()
            || self.mesh_probes.is_some()
            || self.reference.is_some()
    }

    pub fn after_step(&mut self, w: &World<D>) -> Result<(), crate::world::SimError> {
        let half = 0.5 * w.dt;
        while self
            .profile_times
            .first()
            .is_some_and(|&t| w.time + half >= t)
        {
            self.profile_times.remove(0);
            self.profiles.take(w);
        }
        for p in [self.particle_probes.as_mut(), self.mesh_probes.as_mut()]
            .into_iter()
            .flatten()
        {
            p.record(w);
        }
        if let Some((rw, spec)) = self.reference.as_mut() {
            if self.reflection.is_none() {
                if rw.steps < w.steps {
                    rw.step()?;
                }
                if w.time + half >= spec.time.get() {
                    let e0 = rw.energy.stored_initial.unwrap_or(0.0);
                    let e = super::super::coupling::reflection::difference_energy(
                        w, rw, &spec.min, &spec.max,
                    );
                    self.reflection = Some((w.time, if e0 > 0.0 { e / e0 } else { f64::NAN }));
                }
            }
        }
        Ok(())
    }

    /// Writes the profiles (if any were asked for).
    pub fn write(&self, dir: &Path) -> Result<(), crate::io::plot::PlotError> {
        if self.profiles.times.is_empty() {
            return Ok(());
        }
        self.profiles.write(dir, D::D)
    }

    /// The summary keys of the measurements.
    pub fn summary(&self, w: &World<D>, s: &mut serde_json::Value) {
        use serde_json::json;
        let speed = |p: &Option<ProbePair>| p.as_ref().and_then(|p| p.speed(w.dt));
        if self.particle_probes.is_some() {
            s["wave_speed_dem_m_per_s"] = json!(speed(&self.particle_probes));
        }
        if self.mesh_probes.is_some() {
            s["wave_speed_fem_m_per_s"] = json!(speed(&self.mesh_probes));
        }
        if self.reference.is_some() {
            s["reflected_energy_fraction"] = json!(self.reflection.map(|r| r.1));
            s["reflection_time_s"] = json!(self.reflection.map(|r| r.0));
        }
    }
}
