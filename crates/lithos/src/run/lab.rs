//! Virtual laboratory tests (Sec. 6 of the paper): a bonded specimen between two rigid
//! platens that close at a set speed after a smooth start.
//!
//! - `ucs`: sides free; stress = platen force / current width of the specimen (2D, per unit
//!   thickness) or / the area of the current diameter (3D).
//! - `brazilian`: a disc between flat platens; tensile strength 2P / (pi D L), eq. (90),
//!   L = 1 in 2D.
//! - `biaxial` (2D): as ucs, with two side walls held at the confining stress by a servo.
//! - `triaxial` (3D): a box specimen between the platens and four side walls held at the
//!   confining stress by the same servo; stress = platen force / the current cross-section
//!   (the side walls' spacings).
//!
//! The axial direction is the last coordinate (y in 2D, z in 3D). The peak is looked for at
//! every step (platen force over the last recorded width); `RECORDS` rows of
//! `lab_curve.csv` are recorded over the expected run: platen strain and stress, the centre
//! RVE's axial stress (eq. 51), the internal strain of a central window (eq. 54, 2D), and the
//! energies. The run stops by itself once the stress has fallen below `stop_fraction` of its
//! peak.

use super::cracks::{crack_fabric, rose_csv, splitting_pattern, ROSE_BIN_DEG};
use super::output::Output;
use super::{build, write_summary, Reporter, RunError, RunOptions};
use crate::averaging::{particle_moments, rve_strain_2d, rve_stress};
use crate::dem::contact::ContactLaw;
use crate::dem::walls::{Jaw, Wall};
use crate::io::case::CaseFile;
use crate::io::plot::{line_plot, rose_plot, specimen_image, Curve};
use crate::math::{Dim, Vector};
use crate::specimen::metrics::Region;
use crate::world::World;
use serde_json::{json, Value};
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabTest {
    Ucs,
    Brazilian,
    Biaxial,
    Triaxial,
}

impl LabTest {
    pub fn name(self) -> &'static str {
        match self {
            LabTest::Ucs => "ucs",
            LabTest::Brazilian => "brazilian",
            LabTest::Biaxial => "biaxial",
            LabTest::Triaxial => "triaxial",
        }
    }

    /// Side walls held at a confining stress.
    pub fn confined(self) -> bool {
        matches!(self, LabTest::Biaxial | LabTest::Triaxial)
    }
}

/// Rows of the curve over the expected run (to 2 % strain; more rows if it runs longer).
/// A row costs about a force pass (the particle moments for the RVE stress and the virial);
/// 500 keep that below a quarter of the shortest examples' time. The UCS example peaks at
/// a third of the expected strain: 172 rows before the peak, 30 of them in the 40-60 % band
/// that E is fitted over.
const RECORDS: u64 = 500;

/// One recorded state.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct Row {
    time: f64,
    strain: f64,
    stress: f64,
    force: f64,
    stress_rve: f64,
    /// The same at the paper's RVE radius, 2.5 r_max.
    stress_rve_paper: f64,
    strain_internal_axial: f64,
    strain_internal_lateral: f64,
    lateral_stress: f64,
    /// The stressed width (2D) or area (3D) the stress is over.
    area: f64,
    kinetic: f64,
    elastic: f64,
    /// |sum_p V_p sigma_p,aa + F gap| / (F gap): the static virial identity along the axis
    /// (the platens' contacts are the only external ones; sides free).
    virial_deviation: f64,
}

/// What the axial loading carries from step to step besides the world and its outputs.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct LabLoop {
    /// When the axial loading started, and the platens' gap then.
    t_load: f64,
    gap0: f64,
    /// The Voigt bound and bond coordination of the network the loading started from.
    e_voigt: f64,
    z_bond: f64,
    rows: Vec<Row>,
    peak: Peak,
    peak_row: usize,
    peak_image_done: bool,
    area: f64,
    hist_every: u64,
    snap_every: u64,
    keep_frames: Vec<f64>,
}

/// A laboratory test's checkpoint, written during the axial loading.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct LabCheckpoint<D: Dim> {
    world: crate::state::WorldState<D>,
    output: super::output::OutputState,
    lab: LabLoop,
    notes: Vec<String>,
}

/// The isotropic stage of a confined test as the driver's hooks: every wall servo-controlled
/// to the confining stress (smoothly brought on over the ramp), until every face holds it
/// within 1 % for 100 steps ("held") or `max_steps` is reached ("max_steps").
struct IsotropicStage {
    stress: f64,
    ramp: f64,
    r_min: f64,
    max_steps: u64,
    held: u32,
}

impl<D: Dim> crate::driver::Job<D> for IsotropicStage {
    type Error = RunError;

    fn done(&mut self, w: &World<D>) -> Option<&'static str> {
        if self.held >= 100 {
            Some("held")
        } else {
            (w.steps >= self.max_steps).then_some("max_steps")
        }
    }

    fn before_forces(&mut self, w: &mut World<D>) {
        let f = crate::dem::particles::ramp_factor(w.time, self.ramp);
        servo_walls(w, 0..w.walls.len(), self.stress * f, self.r_min);
    }

    fn end_of_step(&mut self, w: &World<D>) -> Result<crate::driver::Control, RunError> {
        let s3 = self.stress;
        let within = (0..w.walls.len()).all(|k| (face_stress(w, k) - s3).abs() <= 0.01 * s3);
        self.held = if w.time > self.ramp && within {
            self.held + 1
        } else {
            0
        };
        Ok(crate::driver::Control::Continue)
    }
}

/// The axial loading of a laboratory test as the driver's hooks: the side walls' servo
/// (confined tests) before the forces; after each step the peak, the history and frames
/// at their intervals, the recorded rows with their picture past the peak, and the stop
/// tests (past the peak by the stop fraction, or the largest strain).
struct AxialLoading<'a, D: Dim> {
    cf: &'a CaseFile,
    out_dir: std::path::PathBuf,
    test: LabTest,
    h0: f64,
    centre: D::V,
    rve_radius: f64,
    window: f64,
    body: Region,
    snapshots: u64,
    every: u64,
    history_rows: u64,
    ramp: f64,
    stop_fraction: f64,
    max_strain: f64,
    /// The confining stress, and whether an isotropic stage brought it on.
    confining: Option<(f64, bool)>,
    r_min: f64,
    expected_steps: u64,
    out: Output,
    lab: LabLoop,
    no_peak: Option<String>,
    reporter: Reporter<'a>,
    checkpoints: super::checkpoint::Checkpoints,
    checkpoint_ok: bool,
}

impl<D: Dim> crate::driver::Job<D> for AxialLoading<'_, D> {
    type Error = RunError;

    fn before_forces(&mut self, world: &mut World<D>) {
        if let Some((s, isotropic)) = self.confining {
            // isotropic: held from the stage before; ramped: it comes on with the platens'
            // smooth start
            let f = if isotropic {
                1.0
            } else {
                crate::dem::particles::ramp_factor(world.time, self.ramp)
            };
            let sides = 2..world.walls.len();
            servo_walls(world, sides, s * f, self.r_min);
        }
    }

    fn end_of_step(&mut self, world: &World<D>) -> Result<crate::driver::Control, RunError> {
        use crate::driver::Control;
        let (l, out, h0) = (&mut self.lab, &mut self.out, self.h0);
        if self.snapshots > 0 && world.steps.is_multiple_of(l.snap_every) {
            // the tables too, so that a run stopped from outside keeps what it had
            out.snapshot(world)?;
            if out.frames() as u64 > 2 * self.snapshots {
                out.thin_snapshots(&l.keep_frames)?;
                l.snap_every *= 2;
            }
            out.write_history()?;
            out.write_breaks(world)?;
            write_curve(&self.out_dir, &l.rows)?;
        }
        let force = axial_force(world);
        if force / l.area > l.peak.stress {
            l.peak = Peak {
                stress: force / l.area,
                strain: (l.gap0 - platen_gap(world)) / h0,
                force,
                contact_width: platen_contact_width(world, 1),
            };
        }
        // history.csv: `[output] history_rows` spread over the run as it goes (its length is
        // not known beforehand): the interval doubles, and the rows written so far are
        // thinned, whenever they reach twice the number asked for
        if world.steps.is_multiple_of(l.hist_every) {
            out.record_history(world);
            if out.history.len() as u64 >= 2 * self.history_rows {
                out.thin_history();
                l.hist_every *= 2;
            }
        }
        if !world.steps.is_multiple_of(self.every) {
            return Ok(Control::Continue);
        }
        let row = record(
            world,
            self.test,
            h0,
            l.gap0,
            self.centre,
            self.rve_radius,
            self.window,
            &self.body,
        );
        l.rows.push(row);
        l.area = row.area;
        if row.stress > l.rows[l.peak_row].stress {
            l.peak_row = l.rows.len() - 1;
            l.peak_image_done = false;
        }
        // just past a peak: the picture of the specimen at its strength
        if !l.peak_image_done && l.peak.stress > 0.0 && row.stress < 0.97 * l.peak.stress {
            l.peak_image_done = true;
            // and a frame of the VTU series there, whatever the snapshot spacing
            out.snapshot(world)?;
            l.keep_frames.push(world.time);
            image(
                self.cf,
                world,
                &self.out_dir.join("specimen_peak.png"),
                self.rve_radius,
                &self.body,
                "after the peak",
            )?;
        }
        // (not during the start: a confined specimen's first platen force is the confinement's)
        let rows_after_peak = l.rows.len() - 1 - l.peak_row;
        let past_peak = row.time - l.t_load > 2.0 * self.ramp
            && rows_after_peak >= 5
            && row.stress < self.stop_fraction * l.peak.stress;
        if past_peak || row.strain >= self.max_strain {
            return Ok(Control::Stop(if past_peak {
                "completed"
            } else if row.stress >= 0.98 * l.peak.stress {
                // still loading at the end: the specimen never failed
                self.no_peak = Some(format!(
                    "the platen strain reached max_strain = {} with the stress still \
                     at its peak ({:.4e} Pa): the specimen did not fail. Check the bond \
                     strengths' units ([bonds] strength_normal, strength_tangential: N/m in \
                     2D, N in 3D) against the stiffnesses, or raise [test] max_strain",
                    self.max_strain, l.peak.stress
                ));
                "no_peak"
            } else {
                "stopped"
            }));
        }
        Ok(Control::Continue)
    }

    fn checkpoint_due(&self, w: &World<D>) -> bool {
        self.checkpoint_ok && self.checkpoints.due(w.steps)
    }

    fn checkpoint(&mut self, world: &World<D>, _last: bool) -> Result<(), RunError> {
        if !self.checkpoint_ok {
            return Ok(());
        }
        let body = LabCheckpoint {
            world: world.state(),
            output: self.out.state(),
            lab: self.lab.clone(),
            notes: self.cf.notes(),
        };
        self.checkpoints.write(world.steps, &body)
    }

    /// The progress bar's end: 2 % strain until the peak; past it, the fall of the stress
    /// since the peak extrapolated to the stop fraction.
    fn progress(&mut self, world: &World<D>) {
        let l = &self.lab;
        let Some(row) = l.rows.last() else { return };
        if !world.steps.is_multiple_of(self.every) {
            return;
        }
        let rows_after_peak = l.rows.len() - 1 - l.peak_row;
        let since_peak = rows_after_peak as u64 * self.every;
        let fall = (l.peak.stress - row.stress) / since_peak.max(1) as f64;
        let (total, estimated) = if rows_after_peak >= 5 && fall > 0.0 {
            let left = ((row.stress - self.stop_fraction * l.peak.stress) / fall).max(0.0) as u64;
            (world.steps + left, false)
        } else {
            // before the peak the length is unknown: the display counts steps instead
            (self.expected_steps, true)
        };
        self.reporter
            .tick_as(world.steps, total, world.time, estimated);
    }
}

/// The quasi-static default closing speed: 5 % of the long-wave speed times the bonds'
/// breaking strain, `v0 = 0.05 c eps_b`, `c = sqrt(k_n / (rho (2 r)^(d-2)))`,
/// `eps_b = R_n / (k_n 2 r)` (r the mean radius). For a bar compressed at v the ratio of
/// kinetic to elastic energy is about (v / (c eps))^2 / 3, 2e-2 at eps = 0.2 eps_b by this
/// estimate; measured on the paper's parameters it is lower (median 1.5e-4 over 20-90 % of
/// the peak, `kinetic_to_elastic_loading`), and half the speed changes E by 2e-4 and the
/// peak by 0.8 %. The largest ratio (`kinetic_to_elastic_max`, about 3e-3) comes from the
/// bursts of bonds breaking before the peak and falls far more slowly than v^2.
pub fn default_platen_velocity<D: Dim>(w: &World<D>) -> f64 {
    let p = &w.particles;
    let r = p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
    let (kn, strength) = match w.bonds.first() {
        Some(b) => (b.law.kn, b.law.strength_normal),
        None => {
            let kn = w.contact_law.bound_stiffness(0.0, 0.5 * r).0;
            (kn, 1e-3 * kn * 2.0 * r)
        }
    };
    let eps_b = (strength / (kn * 2.0 * r)).max(1e-6);
    0.05 * long_wave_speed(w, r) * eps_b
}

/// The estimate `c = sqrt(k_n / (rho (2 r)^(d-2)))` of the specimen's long-wave speed for
/// particles of radius r (k_n of the bonds, else of the contacts; rho of the first particle,
/// mass scaling included).
fn long_wave_speed<D: Dim>(w: &World<D>, r: f64) -> f64 {
    let p = &w.particles;
    let rho = p.mass[0] / D::particle_volume(p.radius[0]);
    let kn = w
        .bonds
        .first()
        .map_or(w.contact_law.bound_stiffness(0.0, 0.5 * r).0, |b| b.law.kn);
    (kn / (rho * (2.0 * r).powi(D::D as i32 - 2))).sqrt()
}

/// Mean force of the two platens on the specimen, compression positive.
fn axial_force<D: Dim>(w: &World<D>) -> f64 {
    0.5 * (w.walls[0].force_on_particles.dot(w.walls[0].normal)
        + w.walls[1].force_on_particles.dot(w.walls[1].normal))
}

/// The strongest state of the run, looked for at every step (the rows are sparser).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct Peak {
    stress: f64,
    strain: f64,
    force: f64,
    /// Lateral extent of the particles on the top platen (the Brazilian contact width).
    contact_width: f64,
}

/// Distance between the platens (walls 0 and 1).
fn platen_gap<D: Dim>(w: &World<D>) -> f64 {
    (w.walls[1].point - w.walls[0].point).dot(w.walls[0].normal)
}

pub fn run_lab_test<D: Dim>(
    cf: &CaseFile,
    opts: &RunOptions,
    test: LabTest,
) -> Result<Value, RunError> {
    let wall_clock = Instant::now();
    let d = D::D;
    let ax = d - 1;
    if test == LabTest::Biaxial && d != 2 {
        return Err(cf
            .err(
                "job",
                "\"biaxial\" is a 2D test; in 3D use job = \"triaxial\"",
            )
            .into());
    }
    if test == LabTest::Triaxial && d != 3 {
        return Err(cf
            .err(
                "job",
                "\"triaxial\" is a 3D test; in 2D use job = \"biaxial\"",
            )
            .into());
    }
    if !cf.case.walls.is_empty() {
        return Err(cf
            .err(
                "walls",
                "a laboratory test makes its own platens: remove [[walls]]",
            )
            .into());
    }
    let ts = cf.case.test.clone().unwrap_or_default();
    let (mut world, choice) = build::build_world::<D>(cf)?;
    if world.particles.len() < 10 {
        return Err(cf
            .err(
                "particles",
                "a laboratory test needs a specimen of at least 10 particles",
            )
            .into());
    }
    let mass_scaling = cf.positive("test.mass_scaling", ts.mass_scaling.unwrap_or(1.0), false)?;
    let p = &mut world.particles;
    for k in 0..p.len() {
        p.mass[k] *= mass_scaling;
        p.inertia[k] *= mass_scaling;
        p.inv_mass[k] = 1.0 / p.mass[k];
        p.inv_inertia[k] = 1.0 / p.inertia[k];
    }
    // the specimen's extent
    let (lo, hi) = extent(&world);
    let h0 = hi[ax] - lo[ax];
    let w0 = hi[0] - lo[0];
    let mut centre = [0.0; 3];
    for k in 0..d {
        centre[k] = 0.5 * (lo[k] + hi[k]);
    }
    let v = match ts.platen_velocity {
        Some(v) => cf.positive("test.platen_velocity", v, false)?,
        None => default_platen_velocity(&world),
    };
    let rmax = world.particles.max_radius();
    let ramp = cf.positive(
        "test.ramp_time",
        ts.ramp_time
            .unwrap_or(10.0 * h0 / long_wave_speed(&world, rmax)),
        true,
    )?;
    let stop_fraction = ts.stop_fraction.unwrap_or(0.7);
    if !(stop_fraction > 0.0 && stop_fraction < 1.0) {
        return Err(cf
            .err(
                "test.stop_fraction",
                format!("is {stop_fraction}; allowed is 0 < value < 1"),
            )
            .into());
    }
    let max_strain = cf.positive("test.max_strain", ts.max_strain.unwrap_or(0.05), false)?;
    let law = ContactLaw {
        friction: cf.positive(
            "test.platen_friction",
            ts.platen_friction.unwrap_or(world.contact_law.friction),
            true,
        )?,
        ..world.contact_law
    };
    let axis = |s: f64| {
        let mut e = [0.0; 3];
        e[ax] = s;
        D::v_from(&e[..d])
    };
    let at = |k: usize, x: f64| {
        let mut e = centre;
        e[k] = x;
        D::v_from(&e[..d])
    };
    let mut bottom = Wall::new("bottom", at(ax, lo[ax]), axis(1.0), law);
    bottom.velocity = axis(0.5 * v);
    bottom.ramp = ramp;
    let mut top = Wall::new("top", at(ax, hi[ax]), axis(-1.0), law);
    top.velocity = axis(-0.5 * v);
    top.ramp = ramp;
    if let Some(jr) = ts.jaw_radius {
        let jr = cf.positive("test.jaw_radius", jr, false)?;
        if test != LabTest::Brazilian || jr <= 0.5 * w0 {
            return Err(cf
                .err(
                    "test.jaw_radius",
                    format!(
                        "is {jr}; allowed in a Brazilian test only, above the disc's radius {:.4e} m",
                        0.5 * w0
                    ),
                )
                .into());
        }
        // the jaws hold the disc over 30 degrees either side of the loaded diameter, seen
        // from their centres (wider than any contact arc before the peak)
        let jaw = Jaw {
            radius: jr,
            half_angle: 30f64.to_radians(),
            axis: (d == 3).then_some(1),
        };
        bottom.jaw = Some(jaw);
        top.jaw = Some(jaw);
        // a curved jaw touches the (rough) disc where it stands out most, not necessarily at
        // the apex: move each back along its normal until no particle overlaps it
        for wall in [&mut bottom, &mut top] {
            let p = &world.particles;
            let clearance = (0..p.len())
                .map(|k| wall.distance(p.x[k]) - p.radius[k])
                .fold(f64::INFINITY, f64::min);
            if clearance < 0.0 {
                wall.point += wall.normal * clearance;
            }
        }
    }
    world.walls.push(bottom);
    world.walls.push(top);
    let confining = if test.confined() {
        let s = ts.confining_stress.ok_or_else(|| {
            cf.err(
                "test.confining_stress",
                format!("is required for job = \"{}\" (Pa)", test.name()),
            )
        })?;
        let s = cf.positive("test.confining_stress", s, false)?;
        // side walls 2, 3 (x) and, in 3D, 4, 5 (y), touching the specimen's extremes
        for k in 0..ax {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let n = D::v_from(&e[..d]);
            let names = [["left", "right"], ["front", "back"]][k];
            world.walls.push(Wall::new(names[0], at(k, lo[k]), n, law));
            world
                .walls
                .push(Wall::new(names[1], at(k, hi[k]), n * -1.0, law));
        }
        Some(s)
    } else {
        None
    };
    let isotropic = match ts.confinement.as_deref() {
        None | Some("isotropic") => true,
        Some("ramped") => false,
        Some(other) => {
            return Err(cf
                .err(
                    "test.confinement",
                    format!("is \"{other}\"; allowed are \"isotropic\", \"ramped\""),
                )
                .into())
        }
    };
    if ts.confinement.is_some() && confining.is_none() {
        cf.note("[test] confinement is ignored: the test has no confining stress");
    }
    super::initialize(cf, &mut world, choice)?;
    let checkpoints = super::checkpoint::Checkpoints::new(cf, opts, d)?;
    // a resumed test continues its axial loading: the isotropic stage is behind it
    let mut saved: Option<LabCheckpoint<D>> = match opts.resume {
        true => Some(checkpoints.resume()?),
        false => None,
    };
    let r_min = world.particles.min_radius();
    // The isotropic stage: every wall, platens included, servo-controlled to the confining
    // stress (brought on smoothly over the ramp time), until every face holds it within 1 %
    // for 100 steps; the axial loading starts from that state.
    let mut t_load = 0.0;
    let mut stage_failure = None;
    if let (Some(s3), true, false) = (confining, isotropic, saved.is_some()) {
        for k in 0..2 {
            world.walls[k].velocity = D::V::zero();
            world.walls[k].ramp = 0.0;
        }
        let mut stage = IsotropicStage {
            stress: s3,
            ramp,
            r_min,
            max_steps: world.steps + (20.0 * ramp / world.dt).ceil() as u64 + 1000,
            held: 0,
        };
        let o = crate::driver::drive(&mut world, &mut stage, &opts.stop)?;
        stage_failure = o.failure;
        if o.status == "max_steps" {
            cf.note(format!(
                "the isotropic stage did not hold {s3:.4e} Pa on every face within 1 % after \
                 {} steps; the axial loading starts from where it was",
                world.steps
            ));
        }
        t_load = world.time;
        // the platens close along their normals, each at half the speed, as in an
        // unconfined test
        for k in 0..2 {
            let n = world.walls[k].normal;
            world.walls[k].velocity = n * (0.5 * v);
            world.walls[k].ramp = ramp;
            world.walls[k].ramp_start = t_load;
        }
    }
    // strains from the platens' gap at the start of the axial loading (the height, unless
    // curved jaws were set back or an isotropic stage compressed the specimen)
    let gap0 = platen_gap(&world);
    let rve_radius = cf.positive(
        "test.rve_radius",
        ts.rve_radius.unwrap_or(2.5 * rmax),
        false,
    )?;
    // the expected length of the run, for records, snapshots and progress
    let expected_steps = ((ramp + max_strain.min(0.02) * h0 / v) / world.dt).ceil() as u64;
    let snapshots = cf.case.output.snapshots;
    super::prepare_out_dir(opts)?;
    let mut out = Output::new(&opts.out_dir, &world, cf.case.output.bonds)?;
    if saved.is_none() {
        out.snapshot(&world)?;
    }
    let bonds_initial = world.bonds.len();
    // the affine (Voigt) upper bound of the specimen's own bond network, along the load
    let volume = match (d, test) {
        (2, _) => w0 * h0,
        (_, LabTest::Triaxial) => w0 * (hi[1] - lo[1]) * h0,
        (_, LabTest::Brazilian) => std::f64::consts::PI * 0.25 * w0 * w0 * (hi[1] - lo[1]),
        _ => std::f64::consts::PI * 0.25 * w0 * w0 * h0,
    };
    let (e_voigt, z_bond) = crate::averaging::voigt_modulus(&world, volume, ax);
    let mut lab = LabLoop {
        t_load,
        gap0,
        e_voigt,
        z_bond,
        rows: vec![],
        peak: Peak::default(),
        peak_row: 0,
        peak_image_done: false,
        area: if d == 2 {
            w0
        } else if test == LabTest::Triaxial {
            w0 * (hi[1] - lo[1])
        } else {
            std::f64::consts::PI * 0.25 * w0 * w0
        },
        hist_every: 1,
        // frames, like the history rows, spread over the run as it goes: a fine interval at
        // first (an eighth of the spacing the expected length would give), doubled with
        // every other frame dropped whenever they reach twice the number asked for; the
        // frame just past the peak is kept
        snap_every: (expected_steps / (8 * snapshots.max(1))).max(1),
        keep_frames: vec![],
    };
    if let Some(s) = saved.take() {
        world.restore(s.world)?;
        out.restore(s.output);
        cf.set_notes(s.notes);
        lab = s.lab;
    }
    let mut job = AxialLoading {
        cf,
        out_dir: opts.out_dir.clone(),
        test,
        h0,
        centre: D::v_from(&centre[..d]),
        rve_radius,
        window: 0.25 * w0.min(h0),
        // the specimen's initial shape cuts the RVEs at its surface (eq. 36 over the material)
        body: specimen_body(test, d, &lo, &hi),
        snapshots,
        every: (expected_steps / RECORDS).max(1),
        history_rows: cf.case.output.history_rows.max(1),
        ramp,
        stop_fraction,
        max_strain,
        confining: confining.map(|s| (s, isotropic)),
        r_min,
        expected_steps,
        out,
        lab,
        no_peak: None,
        reporter: Reporter::new(opts),
        checkpoints,
        // a stop during the isotropic stage leaves a state no uninterrupted run passes
        // through: no checkpoint of it
        checkpoint_ok: opts.stop.status().is_none(),
    };
    let loop_start = Instant::now();
    let (status, failure) = match stage_failure {
        Some(e) => ("unstable", Some(e)),
        None => {
            let o = crate::driver::drive(&mut world, &mut job, &opts.stop)?;
            (o.status, o.failure)
        }
    };
    let AxialLoading {
        mut out,
        lab,
        no_peak,
        checkpoints,
        rve_radius,
        body,
        ..
    } = job;
    // (a resumed test's loading began in the run it continues)
    let LabLoop {
        rows,
        peak,
        peak_row,
        e_voigt,
        z_bond,
        t_load,
        ..
    } = lab;
    let loop_time = loop_start.elapsed().as_secs_f64();
    if failure.is_none() {
        out.snapshot(&world)?;
    }
    out.write_history()?;
    out.write_breaks(&world)?;
    image(
        cf,
        &world,
        &opts.out_dir.join("specimen_final.png"),
        rve_radius,
        &body,
        "at the end",
    )?;
    write_curve(&opts.out_dir, &rows)?;
    plot_curves(cf, &opts.out_dir, test, &rows, h0, d);
    let fit = analyse(&rows, peak_row);
    let mut s = json!({
        "title": cf.case.title.clone().unwrap_or_default(),
        "job": test.name(),
        "status": status,
        "message": failure.as_ref().map(|f| f.to_string()).or(no_peak).unwrap_or_default(),
        "dimension": d,
        "particles": world.particles.len(),
        "steps": world.steps,
        "simulated_time_s": world.time,
        "time_step_s": world.dt,
        "critical_time_step_s": world.critical_time_step_min,
        "bonds_initial": bonds_initial,
        "bonds_broken": world.breaks.len(),
        "specimen_height_m": h0,
        "specimen_width_m": w0,
        "platen_velocity_m_per_s": v,
        "platen_velocity_default": ts.platen_velocity.is_none(),
        "ramp_time_s": ramp,
        "strain_rate_per_s": v / h0,
        "mass_scaling": mass_scaling,
        "rve_radius_m": rve_radius,
        "peak_stress_pa": peak.stress,
        "strain_at_peak": peak.strain,
        "peak_force": peak.force,
        "youngs_modulus_pa": fit.e_tangent,
        "youngs_modulus_secant_pa": fit.e_secant,
        "youngs_modulus_internal_pa": fit.e_internal,
        "poisson_ratio": fit.nu,
        "rve_to_platen_stress_deviation": fit.rve_deviation,
        "kinetic_to_elastic_max": fit.kinetic_ratio,
        "kinetic_to_elastic_loading": fit.kinetic_loading,
        // the identity holds with the platens as the only external contacts
        "virial_deviation_at_half_peak": if confining.is_none() { json!(fit.virial_deviation) } else { Value::Null },
        "energy_balance_error": world.energy.balance_error(),
        "wall_time_s": wall_clock.elapsed().as_secs_f64(),
        "loop_time_s": loop_time,
        "particle_steps_per_s": world.particles.len() as f64 * world.steps as f64 / loop_time.max(1e-9),
        "threads": rayon::current_num_threads(),
        "neighbour_rebuilds": world.timers.rebuilds,
        "stage_time_s": {
            "neighbours": world.timers.neighbours.as_secs_f64(),
            "forces": world.timers.forces.as_secs_f64(),
            "integrate": world.timers.integrate.as_secs_f64(),
        },
    });
    s["rve_paper_to_platen_stress_deviation"] = json!(fit.rve_paper_deviation);
    s["energy_balance_residual_j"] = json!(world.energy.residual());
    s["energy_j"] = super::energy_json(&world.energy.level);
    s["youngs_modulus_voigt_pa"] = json!(e_voigt);
    s["z_bond"] = json!(z_bond);
    if let Some(c) = confining {
        s["confining_stress_pa"] = json!(c);
        s["confinement"] = json!(if isotropic { "isotropic" } else { "ramped" });
        s["isotropic_stage_s"] = json!(t_load);
        // the side walls' mean stress over 20-90 % of the peak, against the target
        let held: Vec<f64> = rows[..=peak_row.min(rows.len().saturating_sub(1))]
            .iter()
            .filter(|r| r.time - t_load > ramp)
            .map(|r| r.lateral_stress)
            .collect();
        s["confining_stress_held_pa"] = json!(held.iter().sum::<f64>() / held.len().max(1) as f64);
        let lateral = rows.get(peak_row).map_or(0.0, |r| r.lateral_stress);
        s["peak_deviatoric_stress_pa"] = json!(peak.stress - lateral);
    }
    if test == LabTest::Brazilian {
        let p = peak.force;
        let (diameter, length) = if d == 2 {
            (w0, 1.0)
        } else {
            (w0, hi[1] - lo[1])
        };
        s[if d == 2 {
            "peak_force_n_per_m"
        } else {
            "peak_force_n"
        }] = json!(p);
        s["tensile_strength_pa"] = json!(2.0 * p / (std::f64::consts::PI * diameter * length));
        s["contact_width_at_peak_m"] = json!(peak.contact_width);
        // a disc under diametral load has no uniaxial stress or strain: these would mean
        // nothing (the platen force over the width, moduli from its slope)
        if let Some(m) = s.as_object_mut() {
            for k in [
                "peak_stress_pa",
                "youngs_modulus_pa",
                "youngs_modulus_secant_pa",
                "youngs_modulus_internal_pa",
                "poisson_ratio",
                "rve_to_platen_stress_deviation",
                "rve_paper_to_platen_stress_deviation",
            ] {
                m.remove(k);
            }
        }
    }
    // the failure, from the broken bonds (run/cracks.rs)
    let cracks = crack_fabric(&world.breaks, ax);
    s["breaks_tension"] = json!(cracks.tension);
    s["breaks_shear"] = json!(cracks.shear);
    s["tension_to_shear_break_ratio"] = if cracks.shear > 0 {
        json!(cracks.tension as f64 / cracks.shear as f64)
    } else {
        Value::Null
    };
    s["crack_angle_to_axis_deg"] = json!(cracks.dominant_angle_deg);
    s["crack_fabric_anisotropy"] = json!(cracks.anisotropy);
    if !world.breaks.is_empty() {
        crate::io::atomic_write(
            &opts.out_dir.join("crack_rose.csv"),
            rose_csv(&cracks).as_bytes(),
        )?;
        let counts: Vec<f64> = cracks.rose.iter().map(|c| (c[0] + c[1]) as f64).collect();
        let what = if d == 2 {
            "crack directions"
        } else {
            "crack-plane inclinations"
        };
        let title = format!(
            "{what} ({} tension, {} shear); dominant {:.0} deg from the axis",
            cracks.tension, cracks.shear, cracks.dominant_angle_deg
        );
        if let Err(e) = rose_plot(
            &opts.out_dir.join("crack_rose.png"),
            &title,
            &counts,
            ROSE_BIN_DEG,
            d == 3,
        ) {
            cf.note(format!("crack_rose.png not written: {e}"));
        }
    }
    if test == LabTest::Brazilian {
        // the breaks up to the point after the peak where the force is down to 0.8 of it
        let post = rows
            .iter()
            .skip(peak_row)
            .find(|r| r.force < 0.8 * peak.force)
            .map(|r| r.time);
        let pattern =
            splitting_pattern(&world.breaks, centre, ax, w0, post.unwrap_or(f64::INFINITY));
        s["post_peak_time_s"] = json!(post);
        s["first_breaks_in_central_third_fraction"] = json!(pattern.first_in_central_third);
        s["breaks_near_loaded_diameter_fraction"] = json!(pattern.near_diameter);
        s["breaks_mean_offset_from_diameter"] = json!(pattern.mean_offset);
        s["breaks_mean_offset_uniform"] = json!(crate::run::cracks::MEAN_OFFSET_UNIFORM);
        s["breaks_to_post_peak"] = json!(pattern.breaks);
    }
    super::checkpoint_summary(&checkpoints, &mut s);
    write_summary(cf, &opts.out_dir, &mut s)?;
    match failure {
        Some(e) => Err(RunError::Sim(e)),
        None => Ok(s),
    }
}

/// Lower and upper corners of the particles' bounding box (radii included).
fn extent<D: Dim>(w: &World<D>) -> ([f64; 3], [f64; 3]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (x, r) in w.particles.x.iter().zip(&w.particles.radius) {
        let x = x.to3();
        for k in 0..D::D {
            lo[k] = lo[k].min(x[k] - r);
            hi[k] = hi[k].max(x[k] + r);
        }
    }
    (lo, hi)
}

/// Spacing of the side walls `k`, `k + 1` (their normals face each other).
fn wall_spacing<D: Dim>(w: &World<D>, k: usize) -> f64 {
    (w.walls[k + 1].point - w.walls[k].point).dot(w.walls[k].normal)
}

/// The face a side wall `k` (2, 3, and in 3D 4, 5) confines: the platen gap (2D, per unit
/// thickness), times the spacing of the other pair of side walls (3D).
fn side_face<D: Dim>(w: &World<D>, k: usize) -> f64 {
    let gap = platen_gap(w);
    match (D::D, k) {
        (2, _) => gap,
        (_, 2 | 3) => gap * wall_spacing(w, 4),
        _ => gap * wall_spacing(w, 2),
    }
}

/// Holds the side walls (walls 2.. : two in 2D, four in 3D) at the confining stress: each
/// moves with `v = 0.5 (F - F_target) / (k_n n_c dt)` toward the specimen where it pushes too
/// little, the classical servo of PFC (n_c its contacts in overlap; one contact when none),
/// its speed capped at 1e-4 of the particles' smallest radius a step.
/// The face a wall `k` loads: the platens' (0, 1) the specimen's cross-section between the
/// side walls, the side walls' their own (`side_face`).
fn face_area<D: Dim>(w: &World<D>, k: usize) -> f64 {
    match (D::D, k) {
        (2, 0 | 1) => wall_spacing(w, 2),
        (_, 0 | 1) => wall_spacing(w, 2) * wall_spacing(w, 4),
        _ => side_face(w, k),
    }
}

/// The stress wall `k` exerts on the specimen, compression positive.
fn face_stress<D: Dim>(w: &World<D>, k: usize) -> f64 {
    w.walls[k].force_on_particles.dot(w.walls[k].normal) / face_area(w, k)
}

/// Servo control of `walls` toward `stress` on their faces: each moves along its normal at
/// the speed that would close half its force error in one step through its contacts' normal
/// stiffness, at most 1e-4 r_min per step.
fn servo_walls<D: Dim>(w: &mut World<D>, walls: std::ops::Range<usize>, stress: f64, r_min: f64) {
    let dt = w.dt;
    let vmax = 1e-4 * r_min / dt;
    for k in walls {
        let target = stress * face_area(w, k);
        let wall = &w.walls[k];
        let pushed = wall.force_on_particles.dot(wall.normal);
        let n_c = wall
            .contacts
            .iter()
            .filter(|&&c| {
                let c = c as usize;
                w.particles.radius[c] > wall.distance(w.particles.x[c])
            })
            .count()
            .max(1);
        let kn = wall.law.bound_stiffness(0.0, r_min).0;
        let speed = (0.5 * (target - pushed) / (kn * n_c as f64 * dt)).clamp(-vmax, vmax);
        let n = wall.normal;
        w.walls[k].velocity = n * speed;
    }
}
fn side_stress<D: Dim>(w: &World<D>) -> f64 {
    let sides = 2..w.walls.len();
    let n = sides.len();
    if n == 0 {
        return 0.0;
    }
    sides.map(|k| face_stress(w, k)).sum::<f64>() / n as f64
}

/// The specimen's shape from its initial extent: a rectangle or box (UCS in 2D, biaxial,
/// triaxial), a circle (2D Brazilian), a cylinder along z (3D UCS) or along y (3D Brazilian).
fn specimen_body(test: LabTest, d: usize, lo: &[f64; 3], hi: &[f64; 3]) -> Region {
    let radius = 0.5 * (hi[0] - lo[0]);
    let mid = |k: usize| 0.5 * (lo[k] + hi[k]);
    match (d, test) {
        (2, LabTest::Brazilian) => Region::Circle {
            centre: [mid(0), mid(1)],
            radius,
        },
        (3, LabTest::Brazilian) => Region::Cylinder {
            centre: [mid(0), mid(2)],
            radius,
            z: [lo[1], hi[1]],
            axis: 1,
        },
        (3, LabTest::Ucs) => Region::Cylinder {
            centre: [mid(0), mid(1)],
            radius,
            z: [lo[2], hi[2]],
            axis: 2,
        },
        _ => Region::Box {
            lo: lo[..d].to_vec(),
            hi: hi[..d].to_vec(),
        },
    }
}

#[allow(clippy::too_many_arguments)]
fn record<D: Dim>(
    w: &World<D>,
    test: LabTest,
    h0: f64,
    gap0: f64,
    centre: D::V,
    rve_radius: f64,
    window: f64,
    body: &Region,
) -> Row {
    let d = D::D;
    let ax = d - 1;
    let gap = platen_gap(w);
    let f_axial = axial_force(w);
    let (lo, hi) = extent(w);
    let width = hi[0] - lo[0];
    let area = match (d, test) {
        (2, _) => width,
        // the box between the side walls
        (_, LabTest::Triaxial) => wall_spacing(w, 2) * wall_spacing(w, 4),
        _ => std::f64::consts::PI * 0.25 * width * width,
    };
    let moments = particle_moments(w);
    let rve = rve_stress(w, &moments, centre, rve_radius, Some(body));
    let rve_paper = rve_stress(
        w,
        &moments,
        centre,
        2.5 * w.particles.max_radius(),
        Some(body),
    );
    let virial: f64 = moments.iter().map(|m| m[ax][ax]).sum();
    let virial_deviation = ((virial + f_axial * gap) / (f_axial * gap)).abs();
    let (mut ea, mut el) = (0.0, 0.0);
    if d == 2 {
        if let Some(e) = rve_strain_2d(w, centre, window) {
            ea = -e[1][1];
            el = e[0][0];
        }
    } else if let Some(e) = crate::averaging::window_strain(w, centre, window) {
        // 3D: the least-squares affine fit over the central sphere; lateral = mean of x, y
        ea = -e[2][2];
        el = 0.5 * (e[0][0] + e[1][1]);
    }
    let lateral_stress = side_stress(w);
    let e = &w.energy.level;
    Row {
        time: w.time,
        strain: (gap0 - gap) / h0,
        stress: f_axial / area,
        force: f_axial,
        // compression positive; the RVE stress is the continuum stress (eq. 51)
        stress_rve: -rve[ax][ax],
        stress_rve_paper: -rve_paper[ax][ax],
        strain_internal_axial: ea,
        strain_internal_lateral: el,
        lateral_stress,
        area,
        kinetic: e.kinetic(),
        elastic: e.elastic(),
        virial_deviation,
    }
}

/// The lateral extent of the particles touching wall `k` (the contact width of a disc).
fn platen_contact_width<D: Dim>(w: &World<D>, k: usize) -> f64 {
    let wall = &w.walls[k];
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    for &c in &wall.contacts {
        let c = c as usize;
        if w.particles.radius[c] > wall.distance(w.particles.x[c]) {
            let x = w.particles.x[c].to3()[0];
            a = a.min(x);
            b = b.max(x);
        }
    }
    if b >= a {
        b - a
    } else {
        0.0
    }
}

/// Particles coloured by the averaged axial stress (eq. 51 at each particle), broken bonds
/// as marks where they broke (2D; a 3D specimen is drawn in its x-z projection).
fn image<D: Dim>(
    cf: &CaseFile,
    w: &World<D>,
    path: &std::path::Path,
    rve_radius: f64,
    body: &Region,
    when: &str,
) -> Result<(), RunError> {
    let d = D::D;
    let ax = d - 1;
    let moments = particle_moments(w);
    let p = &w.particles;
    // MPa, compression positive
    let values: Vec<f64> = (0..p.len())
        .map(|k| -1e-6 * rve_stress(w, &moments, p.x[k], rve_radius, Some(body))[ax][ax])
        .collect();
    let centres: Vec<[f64; 2]> =
        p.x.iter()
            .map(|x| {
                let x = x.to3();
                [x[0], x[ax]]
            })
            .collect();
    let breaks: Vec<[f64; 2]> = w
        .breaks
        .iter()
        .map(|b| {
            let x = b.position.to3();
            [x[0], x[ax]]
        })
        .collect();
    let title = format!(
        "{}: axial stress (compression +) {when}, t = {:.3} ms; x = broken bond",
        case_title(cf),
        1e3 * w.time
    );
    if let Err(e) = specimen_image(path, &title, &centres, &p.radius, &values, "MPa", &breaks) {
        cf.note(format!("{} not written: {e}", path.display()));
    }
    Ok(())
}

fn write_curve(dir: &std::path::Path, rows: &[Row]) -> std::io::Result<()> {
    let mut s = String::from(
        "time_s,strain,stress_pa,force,stress_rve_centre_pa,strain_internal_axial,strain_internal_lateral,lateral_stress_pa,kinetic_j,elastic_j\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}\n",
            r.time,
            r.strain,
            r.stress,
            r.force,
            r.stress_rve,
            r.strain_internal_axial,
            r.strain_internal_lateral,
            r.lateral_stress,
            r.kinetic,
            r.elastic
        ));
    }
    crate::io::atomic_write(&dir.join("lab_curve.csv"), s.as_bytes())
}

/// The case's title for pictures (its file name when it has none).
fn case_title(cf: &CaseFile) -> String {
    cf.case.title.clone().unwrap_or_else(|| {
        std::path::Path::new(&cf.path)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    })
}

fn plot_curves(
    cf: &CaseFile,
    dir: &std::path::Path,
    test: LabTest,
    rows: &[Row],
    h0: f64,
    dims: usize,
) {
    let pts = |f: &dyn Fn(&Row) -> (f64, f64)| rows.iter().map(f).collect::<Vec<_>>();
    let title = case_title(cf);
    let result = if test == LabTest::Brazilian {
        // the platens' closing, mm, from the strain of the first gap `h0`
        let force_unit = if dims == 2 { "kN/m" } else { "kN" };
        line_plot(
            &dir.join("force_displacement.png"),
            &format!("{title}: force-displacement"),
            "platen displacement (mm)",
            &format!("platen force ({force_unit})"),
            &[Curve {
                label: "platen force",
                points: pts(&|r| (1e3 * r.strain * h0, 1e-3 * r.force)),
            }],
        )
    } else {
        line_plot(
            &dir.join("stress_strain.png"),
            &format!("{title}: stress-strain"),
            "axial strain (%)",
            "axial stress (MPa)",
            &[
                Curve {
                    label: "platens (force / current width)",
                    points: pts(&|r| (100.0 * r.strain, 1e-6 * r.stress)),
                },
                Curve {
                    label: "centre RVE, eq. (51)",
                    points: pts(&|r| (100.0 * r.strain, 1e-6 * r.stress_rve)),
                },
            ],
        )
    };
    if let Err(e) = result {
        cf.note(format!("curve plot not written: {e}"));
    }
}

/// What the curve gives.
#[derive(Debug, Default)]
struct Fit {
    e_tangent: f64,
    e_secant: f64,
    e_internal: f64,
    nu: f64,
    rve_deviation: f64,
    rve_paper_deviation: f64,
    kinetic_ratio: f64,
    kinetic_loading: f64,
    virial_deviation: f64,
}

/// E tangent at 50 % of the peak (least squares over 40-60 % before the peak), secant 0-50 %,
/// E and nu from the internal strain at 50 %; mean |RVE - platen| / platen stress over
/// 20-80 % of the peak; the largest and the median kinetic/elastic energy ratio over 20-90 %.
fn analyse(rows: &[Row], peak_row: usize) -> Fit {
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
