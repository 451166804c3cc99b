//! job = "calibrate": the bonded particles' micro parameters from a rock's E, nu, UCS and
//! sigma_t, by the dimensionless relationships of eqs. (57)-(59) (docs/theory.md,
//! "Calibration").
//!
//! The stages, each a set of virtual tests run in parallel (every test a case file this job
//! writes under `OUT/runs/`, run as `lithos run` would; each gives the same bits on any
//! number of threads, so the calibration does too):
//!
//! 1. **specimens**: one UCS specimen and one Brazilian disc per seed, generated once and
//!    reused by every run of that seed;
//! 2. **ratio** (when R_s/R_n or the bonding gap is calibrated and sigma_t is asked): the
//!    reach of sigma_t / UCS over each free lever, and the lever that gives the target's;
//! 3. **elastic**: elastic-only UCS runs (bonds unbreakable, to a small strain) over k_s/k_n
//!    at a reference k_n: `Phi_E = E / k_n` and `Phi_nu` (eqs. 57, 58); nu's target gives
//!    k_s/k_n, then E's gives k_n;
//! 4. **strength**: a probe at the reference R_n, then two points about the value eq. (59)'s
//!    proportionality predicts; UCS's target (or sigma_t's) gives R_n;
//! 5. **refine** (`refine = N`): the full tests at the parameters found on the sweep seeds,
//!    and each matched lever moved by their miss (`refine`);
//! 6. **verification**: UCS and Brazilian tests of the parameters found, on fresh seeds.
//!
//! What it writes: the curves (`curve_*.csv`, `curve_*.png`), `runs.csv`,
//! `calibration_report.md` / `.json`, `calibrated_ucs.toml` / `calibrated_brazilian.toml`
//! (ready to run) and summary.json.

mod refine;
mod report;
mod runs;
mod specimens;

use super::{prepare_out_dir, run_case, write_summary, Progress, RunError, RunOptions};
use crate::calibration::{plane_strain_modulus, plane_strain_poisson, Answer, Spread, Sweep};
use crate::io::case::{
    or, CalibrationSection, CalibrationSpecimen, CaseError, CaseFile, Lever, PoissonReading,
    Property,
};
use crate::math::Dim;
use rayon::prelude::*;
use refine::{refine_levers, FullTests, Refinement};
use report::{lever_report, LeverReport};
use serde_json::{json, Value};
use specimens::{specimen_sections, specimen_source};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The elastic runs' largest platen strain when the targets do not give UCS / E (the strain
/// at which a linear specimen of the target E reaches the target UCS: its 40-60 % band, where
/// E is fitted, then lies where the full test's does).
const ELASTIC_STRAIN: f64 = 3e-3;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Test {
    Ucs,
    Brazilian,
}

impl Test {
    fn job(self) -> &'static str {
        match self {
            Test::Ucs => "ucs",
            Test::Brazilian => "brazilian",
        }
    }
}

/// The micro parameters of one run: the bonds' (and the contacts', the paper's one k_n, k_s
/// for both) stiffnesses and strengths, the bonding gap, and a cemented bond's shape: its
/// radius multiplier (1 for the paper's bond) and a flat joint's elements and unbonded
/// fraction when the calibration moves them (NaN: the case's held value).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Micro {
    kn: f64,
    ks_kn: f64,
    rn: f64,
    rs_rn: f64,
    gap: f64,
    lambda: f64,
    elements: f64,
    unbonded: f64,
}

/// A micro parameter a sweep moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Knob {
    KsKn,
    RsRn,
    Gap,
    Rn,
    /// A cemented bond's radius multiplier, at a fixed section stiffness `k_n = E_c lambda`.
    Lambda,
    /// A flat joint's elements (an integer: set rounded).
    Elements,
    Unbonded,
}

impl Knob {
    /// Its name in the case file, the report and the curves' files.
    fn name(self) -> &'static str {
        match self {
            Knob::KsKn => "ks_kn",
            Knob::RsRn => "rs_rn",
            Knob::Gap => "bond_gap",
            Knob::Rn => "rn",
            Knob::Lambda => "radius_multiplier",
            Knob::Elements => "elements",
            Knob::Unbonded => "unbonded_fraction",
        }
    }

    fn set(self, m: &mut Micro, x: f64) {
        match self {
            Knob::KsKn => m.ks_kn = x,
            Knob::RsRn => m.rs_rn = x,
            Knob::Gap => m.gap = x,
            Knob::Rn => m.rn = x,
            Knob::Lambda => m.lambda = x,
            Knob::Elements => m.elements = x.round(),
            Knob::Unbonded => m.unbonded = x,
        }
    }

    fn get(self, m: &Micro) -> f64 {
        match self {
            Knob::KsKn => m.ks_kn,
            Knob::RsRn => m.rs_rn,
            Knob::Gap => m.gap,
            Knob::Rn => m.rn,
            Knob::Lambda => m.lambda,
            Knob::Elements => m.elements,
            Knob::Unbonded => m.unbonded,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Loading {
    /// Bonds unbreakable, to `max_strain`, at a fixed platen speed: E and nu.
    Elastic { max_strain: f64, velocity: f64 },
    /// The full test at its default quasi-static speed.
    Full,
}

struct Point {
    name: String,
    test: Test,
    micro: Micro,
    seed: u64,
    loading: Loading,
}

/// What a run measured (the lab test's summary keys).
#[derive(Clone, Copy, Debug, Default)]
struct Measured {
    e: f64,
    nu2: f64,
    ucs: f64,
    sigma_t: f64,
}

/// The model around the levers, from the case's sections.
struct Base {
    friction: f64,
    shear_friction: Option<f64>,
    weibull_modulus: Option<f64>,
    alpha_t: f64,
    alpha_r: f64,
    /// `[test]` keys passed on to every run, as TOML lines.
    test_lines: Vec<String>,
    sphere_inertia_2d: bool,
    /// A cemented bond (parallel bond or flat joint); none for the paper's bond.
    cemented: Option<Cemented>,
}

/// A cemented bond model and the levers the calibration holds. With one the levers map onto
/// the cement: `kn` is the section's normal stiffness on two equal particles of the
/// specimen's mean radius r (and the contacts' k_n): in 2D `E_c lambda` (Pa, per unit
/// thickness, whatever r), in 3D `E_c pi lambda^2 r / 2` (N/m; `Calibration::cement_modulus`
/// inverts both); `ks_kn` is the cement's shear ratio, `rn` its tensile strength (Pa) and
/// `rs_rn` its cohesion over it (for a flat joint, each element's). The macro properties are
/// linear in the cement's modulus and strengths as in the paper's bond's k_n and R_n.
#[derive(Clone, Debug)]
struct Cemented {
    model: crate::io::case::BondModelName,
    /// `[bonds] radius_multiplier`: the reference point's.
    lambda_ref: f64,
    /// A flat joint's held keys and values as the case gave them (elements, joint
    /// friction, unbonded fraction, installation gap; the elements and the unbonded fraction
    /// yield to `Micro`'s where the calibration moves them).
    held: Vec<(&'static str, f64)>,
}

impl Cemented {
    /// A held key's value in a run of `m`: the calibration's where it moves the key.
    fn value(&self, key: &str, held: f64, m: &Micro) -> f64 {
        let moved = match key {
            "elements" => m.elements,
            "unbonded_fraction" => m.unbonded,
            _ => f64::NAN,
        };
        if moved.is_finite() {
            moved
        } else {
            held
        }
    }
}

/// A cemented bond's shape levers: the radius multiplier (held at `[bonds]`'s by default),
/// a flat joint's elements and unbonded fraction (none: the case's `[bonds]` value).
#[derive(Clone, Copy, Debug)]
struct Shape {
    lambda: Lever,
    elements: Option<Lever>,
    unbonded: Option<Lever>,
}

/// Why the job's stages end early: an error, or a stop from outside (Ctrl-C, SIGTERM) that
/// ended the runs of a stage, whose numbers are then not used.
enum Halt {
    Run(RunError),
    Stopped(&'static str),
}

impl<E: Into<RunError>> From<E> for Halt {
    fn from(e: E) -> Self {
        Halt::Run(e.into())
    }
}

/// A specimen: the test it is for and its seed.
type SpecimenKey = (Test, u64);

/// A specimen made: its key, its particle file and density.
type Made = (SpecimenKey, PathBuf, f64);

struct Calibration<'a> {
    cf: &'a CaseFile,
    c: &'a CalibrationSection,
    d: usize,
    out: PathBuf,
    base: Base,
    /// The particle file (absolute) and density of each test's specimen, per seed.
    specimens: Mutex<std::collections::BTreeMap<SpecimenKey, (PathBuf, f64)>>,
    opts: &'a RunOptions<'a>,
    start: Instant,
    done: AtomicU64,
    total: AtomicU64,
    stage: Mutex<&'static str>,
    /// Every run, in the order of its stage's list.
    runs: Mutex<Vec<(String, Micro, u64, Measured)>>,
    /// The mean radius of the first sweep seed's UCS specimen (3D cemented bonds' mapping).
    mean_radius: std::sync::OnceLock<f64>,
}

pub(super) fn run_calibration<D: Dim>(cf: &CaseFile, opts: &RunOptions) -> Result<Value, RunError> {
    let start = Instant::now();
    let c = cf.case.calibration.as_ref().ok_or_else(|| {
        cf.err(
            "calibration",
            "is missing: job = \"calibrate\" needs a [calibration] section",
        )
    })?;
    let d = D::D;
    let bonds = cf.case.bonds.as_ref().ok_or_else(|| {
        cf.err(
            "bonds",
            "is missing: the calibration starts from its kn and strength_normal (the reference \
             point) and keeps its shear_friction and weibull_modulus",
        )
    })?;
    let cemented = bonds.model != crate::io::case::BondModelName::Paper;
    let lambda_ref = bonds.radius_multiplier.map_or(1.0, |v| v.get());
    // the reference point of the sweeps: the stiffness and tensile strength of the bond law
    let required = |key: &str, v: Option<f64>| -> Result<f64, RunError> {
        v.ok_or_else(|| {
            cf.err(
                &format!("bonds.{key}"),
                "required: the calibration's reference point",
            )
            .into()
        })
    };
    // (a cemented bond's reference: its modulus E_c, which `run` maps onto the section's
    // stiffness once the specimens are made, `Cemented`)
    let (kn, rn) = if cemented {
        (
            required("cement_modulus", bonds.cement_modulus.map(|v| v.get()))?,
            required("tensile_strength", bonds.tensile_strength.map(|v| v.get()))?,
        )
    } else {
        (
            required("kn", bonds.kn.map(|v| v.get()))?,
            required("strength_normal", bonds.strength_normal.map(|v| v.get()))?,
        )
    };
    if bonds.file.is_some() {
        return Err(cf
            .err(
                "bonds.file",
                "a calibration bonds each specimen by the bonding gap: remove `file`",
            )
            .into());
    }
    let friction = cf.case.contact.as_ref().map_or(0.0, |k| k.friction.get());
    if let Some(k) = &cf.case.contact {
        if k.model != crate::io::case::ContactModelName::default() || !k.species.is_empty() {
            return Err(cf
                .err(
                    "contact",
                    "a calibration uses the linear contact law of one species (its friction \
                     only; k_n and k_s are the bonds')",
                )
                .into());
        }
    }
    let targets = [
        (Property::E, c.youngs_modulus.map(|v| v.get())),
        (Property::Nu, c.poisson_ratio.map(|v| v.get())),
        (Property::Ucs, c.peak_stress.map(|v| v.get())),
        (Property::SigmaT, c.tensile_strength.map(|v| v.get())),
    ];
    if targets.iter().all(|t| t.1.is_none()) {
        return Err(cf
            .err(
                "calibration",
                "gives no target: give any of youngs_modulus, poisson_ratio, peak_stress (Pa), \
                 tensile_strength (Pa)",
            )
            .into());
    }
    let target = |p: Property| targets.iter().find(|t| t.0 == p).and_then(|t| t.1);
    if let Some(list) = &c.priority {
        for (i, p) in list.iter().enumerate() {
            if target(*p).is_none() {
                return Err(cf
                    .err(
                        &format!("calibration.priority[{i}]"),
                        format!("is \"{p}\", a property the case gives no target for"),
                    )
                    .into());
            }
        }
    }
    if c.tensile_strength.is_some() && c.brazilian_specimen.is_none() {
        return Err(cf
            .err(
                "calibration.brazilian_specimen",
                "is required with tensile_strength (the disc the Brazilian test splits)",
            )
            .into());
    }
    let points = c.points.unwrap_or(5);
    if points < 2 {
        return Err(cf
            .err(
                "calibration.points",
                format!("is {points}; it must be at least 2"),
            )
            .into());
    }
    if c.seeds == Some(0) {
        return Err(cf
            .err("calibration.seeds", "is 0; it must be at least 1")
            .into());
    }
    let ks_kn = c.ks_kn.unwrap_or(Lever::Free { lo: 0.1, hi: 1.0 });
    // a cemented bond's shape levers (radius multiplier; a flat joint's elements and unbonded
    // fraction), refused where the model has no such key
    let model = bonds.model;
    for (key, given, allowed) in [
        ("radius_multiplier", c.radius_multiplier.is_some(), cemented),
        (
            "elements",
            c.elements.is_some(),
            model == crate::io::case::BondModelName::FlatJoint,
        ),
        (
            "unbonded_fraction",
            c.unbonded_fraction.is_some(),
            model == crate::io::case::BondModelName::FlatJoint,
        ),
    ] {
        if given && !allowed {
            return Err(cf
                .err(
                    &format!("calibration.{key}"),
                    format!(
                        "is a lever of {} bonds; [bonds] model is \"{}\"",
                        if key == "radius_multiplier" {
                            "cemented (\"parallel\", \"flat_joint\")"
                        } else {
                            "flat-joint (\"flat_joint\")"
                        },
                        model.name()
                    ),
                )
                .into());
        }
    }
    let refuse =
        |key: &str, why: String| -> RunError { cf.err(&format!("calibration.{key}"), why).into() };
    if let Some((lo, _)) = c.radius_multiplier.map(Lever::bounds) {
        if lo <= 0.0 {
            let why = format!("starts at {lo}; a radius multiplier must be > 0");
            return Err(refuse("radius_multiplier", why));
        }
    }
    if let Some((_, hi)) = c.unbonded_fraction.map(Lever::bounds) {
        if hi >= 1.0 {
            let why = format!("reaches {hi}; the unbonded fraction must be < 1");
            return Err(refuse("unbonded_fraction", why));
        }
    }
    if let Some(l) = c.elements {
        let (lo, hi) = l.bounds();
        if lo.round() < 1.0 || hi.round() > 64.0 || (l.is_free() && hi.round() <= lo.round()) {
            let why = format!(
                "is [{lo}, {hi}]; a flat joint has 1 to 64 elements, and a range must span at \
                 least two whole numbers"
            );
            return Err(refuse("elements", why));
        }
    }
    let lambda = c.radius_multiplier.unwrap_or(Lever::Fixed(lambda_ref));
    let rs_rn = c.rs_rn.unwrap_or(Lever::Fixed(1.0));
    let gap = c.bond_gap.unwrap_or(Lever::Fixed(or(bonds.gap, 0.0)));
    if bonds.gap_absolute.is_some() {
        return Err(cf
            .err(
                "bonds.gap_absolute",
                "a calibration's bonding gap is relative: use [bonds] gap or [calibration] bond_gap",
            )
            .into());
    }
    let ts = cf.case.test.clone().unwrap_or_default();
    if ts.platen_velocity.is_some()
        || ts.max_strain.is_some()
        || ts.confining_stress.is_some()
        || ts.jaw_radius.is_some()
    {
        return Err(cf
            .err(
                "test",
                "a calibration sets the platens' speed and the elastic runs' strain itself and \
                 loads both tests between flat platens, unconfined: remove platen_velocity, \
                 max_strain, confining_stress and jaw_radius",
            )
            .into());
    }
    let mut test_lines = vec![];
    if let Some(v) = ts.platen_friction {
        test_lines.push(format!("platen_friction = {:?}", v.get()));
    }
    if let Some(v) = ts.stop_fraction {
        test_lines.push(format!("stop_fraction = {:?}", v.get()));
    }
    if let Some(v) = ts.ramp_time {
        test_lines.push(format!("ramp_time = {:?}", v.get()));
    }
    if let Some(v) = ts.mass_scaling {
        test_lines.push(format!("mass_scaling = {:?}", v.get()));
    }
    if let Some(v) = ts.rve_radius {
        test_lines.push(format!("rve_radius = {:?}", v.get()));
    }
    let base = Base {
        friction,
        shear_friction: bonds.shear_friction.map(|v| v.get()),
        weibull_modulus: bonds.weibull_modulus.map(|v| v.get()),
        alpha_t: cf.case.damping.alpha_t.get(),
        alpha_r: cf.case.damping.alpha_r.get(),
        test_lines,
        sphere_inertia_2d: cf.case.sphere_inertia_2d,
        cemented: cemented.then(|| Cemented {
            model: bonds.model,
            lambda_ref,
            held: [
                (
                    "elements",
                    bonds
                        .elements
                        .map(f64::from)
                        .or(c.elements.map(|l| l.middle().round())),
                ),
                ("joint_friction", bonds.joint_friction.map(|v| v.get())),
                (
                    "unbonded_fraction",
                    bonds
                        .unbonded_fraction
                        .map(|v| v.get())
                        .or(c.unbonded_fraction.map(|l| l.middle())),
                ),
                ("installation_gap", bonds.installation_gap.map(|v| v.get())),
            ]
            .into_iter()
            .filter_map(|(k, v)| v.map(|v| (k, v)))
            .collect(),
        }),
    };
    // check the specimens' sections before any run
    for (key, s) in specimen_sections(c) {
        specimen_source::<D>(cf, key, s)?;
    }
    prepare_out_dir(opts)?;
    let out = std::path::absolute(&opts.out_dir)?;
    let cal = Calibration {
        cf,
        c,
        d,
        out,
        base,
        specimens: Default::default(),
        opts,
        start,
        done: AtomicU64::new(0),
        total: AtomicU64::new(0),
        stage: Mutex::new("specimens"),
        runs: Mutex::new(vec![]),
        mean_radius: Default::default(),
    };
    let shape = Shape {
        lambda,
        elements: c.elements,
        unbonded: c.unbonded_fraction,
    };
    let result = cal.run::<D>(targets, ks_kn, rs_rn, gap, shape, kn, rn);
    match result {
        Ok(s) => Ok(s),
        Err(Halt::Run(e)) => Err(e),
        // the runs finished so far are kept: `--resume` takes them as they are
        Err(Halt::Stopped(status)) => cal.finish_stopped(status),
    }
}

impl Calibration<'_> {
    fn seeds(&self) -> u64 {
        self.c.seeds.unwrap_or(3) as u64
    }

    fn verification_seeds(&self) -> u64 {
        self.c.verification_seeds.unwrap_or(8) as u64
    }

    /// The sweep seeds (`seed + 1 ..`) and the verification's fresh ones after them.
    fn sweep_seeds(&self) -> Vec<u64> {
        (1..=self.seeds()).map(|k| self.cf.case.seed + k).collect()
    }

    fn fresh_seeds(&self) -> Vec<u64> {
        let n = self.seeds();
        (1..=self.verification_seeds())
            .map(|k| self.cf.case.seed + n + k)
            .collect()
    }

    /// A cemented bond's section stiffness k_n for modulus `e_c` and radius multiplier
    /// `lambda` (`Cemented`: in 2D `E_c lambda`, in 3D `E_c pi lambda^2 r / 2`, r the mean
    /// radius); `cement_modulus` inverts it.
    fn section_stiffness(&self, e_c: f64, lambda: f64) -> f64 {
        e_c * lambda * self.section_factor(lambda)
    }

    /// A cemented bond's modulus E_c in a run of `m`: `k_n / (lambda f)`, the inverse of
    /// `section_stiffness`.
    fn cement_modulus(&self, m: &Micro) -> f64 {
        m.kn / (m.lambda * self.section_factor(m.lambda))
    }

    /// The section's stiffness over `E_c lambda`: 1 in 2D, `pi lambda r / 2` in 3D.
    fn section_factor(&self, lambda: f64) -> f64 {
        if self.d == 2 {
            1.0
        } else {
            let r = self.mean_radius.get().copied().unwrap_or(f64::NAN);
            std::f64::consts::PI * lambda * r / 2.0
        }
    }

    fn tests(&self) -> Vec<Test> {
        let mut t = vec![Test::Ucs];
        if self.c.brazilian_specimen.is_some() {
            t.push(Test::Brazilian);
        }
        t
    }

    fn set_stage(&self, stage: &'static str) {
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = stage;
        self.tick();
    }

    fn tick(&self) {
        let Some(cb) = self.opts.progress else { return };
        let done = self.done.load(Ordering::Relaxed);
        let total = self.total.load(Ordering::Relaxed).max(done + 1);
        let t = self.start.elapsed().as_secs_f64();
        let rate = done as f64 / t.max(1e-9);
        cb(&Progress {
            step: done,
            total_steps: total,
            estimated: false,
            time: t,
            steps_per_s: rate,
            eta_s: if done > 0 {
                (total - done) as f64 / rate
            } else {
                0.0
            },
            unit: "runs",
            stage: *self.stage.lock().unwrap_or_else(|e| e.into_inner()),
        });
    }

    fn stopped(&self) -> Option<&'static str> {
        self.opts.stop.status()
    }

    /// The Poisson's ratio in the reading matched (2D: plane strain unless the case says
    /// in-plane; 3D: as measured).
    fn nu_reading(&self, nu2: f64) -> f64 {
        if self.d == 2 && self.c.poisson_reading != Some(PoissonReading::InPlane) {
            plane_strain_poisson(nu2)
        } else {
            nu2
        }
    }

    fn reading_name(&self) -> &'static str {
        match (self.d, self.c.poisson_reading) {
            (3, _) => "3D",
            (_, Some(PoissonReading::InPlane)) => "in_plane",
            _ => "plane_strain",
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run<D: Dim>(
        &self,
        targets: [(Property, Option<f64>); 4],
        ks_kn: Lever,
        rs_rn: Lever,
        gap: Lever,
        shape: Shape,
        kn_ref: f64,
        rn_ref: f64,
    ) -> Result<Value, Halt> {
        let target = |p: Property| targets.iter().find(|t| t.0 == p).and_then(|t| t.1);
        let seeds = self.sweep_seeds();
        let fresh = self.fresh_seeds();
        let ntests = self.tests().len() as u64;
        let mut times = serde_json::Map::new();
        let mut notes: Vec<String> = vec![];
        let mut levers: Vec<LeverReport> = vec![];
        let mut curves: Vec<(String, &'static str, &'static str, Sweep)> = vec![];

        // the runs planned, for the progress display: specimens, the ratio's sweeps, the
        // elastic sweep, the strength probe and pair, the verification
        let free_shape: Vec<(Knob, Lever)> = [
            (Knob::RsRn, Some(rs_rn)),
            (Knob::Gap, Some(gap)),
            (Knob::Lambda, Some(shape.lambda)),
            (Knob::Elements, shape.elements),
            (Knob::Unbonded, shape.unbonded),
        ]
        .into_iter()
        .filter_map(|(k, l)| l.filter(|l| l.is_free()).map(|l| (k, l)))
        .collect();
        let ratio_target = match (target(Property::SigmaT), target(Property::Ucs)) {
            (Some(t), Some(u)) => Some(t / u),
            _ => None,
        };
        let ns = seeds.len() as u64;
        let p = points_of(self.c) as u64;
        let ratio_runs = if ratio_target.is_some() {
            2 * p * ns * free_shape.len() as u64
        } else {
            0
        };
        let elastic_runs = if ks_kn.is_free() || gap.is_free() {
            p * ns
        } else {
            ns
        };
        let strength_runs = ntests * ns
            + if target(Property::Ucs).is_some() || target(Property::SigmaT).is_some() {
                2 * ns
            } else {
                0
            };
        let refine_runs = ntests * ns * self.c.refine.unwrap_or(0) as u64;
        self.total.store(
            ntests * (ns + fresh.len() as u64)
                + ratio_runs
                + elastic_runs
                + strength_runs
                + refine_runs
                + ntests * fresh.len() as u64,
            Ordering::Relaxed,
        );

        // 1. specimens
        let t0 = Instant::now();
        self.set_stage("specimens");
        self.make_specimens::<D>(&seeds)?;
        self.make_specimens::<D>(&fresh)?;
        // a cemented bond's reference k_n: the section's stiffness of its E_c (`Cemented`)
        let kn_ref = match &self.base.cemented {
            Some(c) => {
                if self.d == 3 {
                    let (path, _) = self
                        .specimen(Test::Ucs, seeds[0])
                        .ok_or_else(|| RunError::Output("no UCS specimen".into()))?;
                    let _ = self.mean_radius.set(specimens::mean_radius(&path)?);
                }
                self.section_stiffness(kn_ref, c.lambda_ref)
            }
            None => kn_ref,
        };
        if self.c.ucs_specimen.file.is_some() && seeds.len() + fresh.len() > 1 {
            notes.push(
                "the UCS specimen is one file: every seed runs the same packing (the seeds \
                 vary the Weibull scatter only), and the verification's seeds are not fresh \
                 packings"
                    .into(),
            );
        }
        times.insert("specimens".into(), json!(t0.elapsed().as_secs_f64()));

        let mut micro = Micro {
            kn: kn_ref,
            ks_kn: ks_kn.middle(),
            rn: rn_ref,
            rs_rn: rs_rn.middle(),
            gap: gap.middle(),
            lambda: shape.lambda.middle(),
            elements: shape.elements.map_or(f64::NAN, |l| l.middle().round()),
            unbonded: shape.unbonded.map_or(f64::NAN, |l| l.middle()),
        };
        let mut priority: Vec<Property> = self.c.priority.clone().unwrap_or_else(|| {
            targets
                .iter()
                .filter(|t| t.1.is_some())
                .map(|t| t.0)
                .collect()
        });
        let explicit = self.c.priority.is_some();
        let t_sweeps = Instant::now();

        // 2. the reach of sigma_t / UCS over the free strength levers (each in turn, the
        // others at their middle), and the lever that gives the target's ratio
        let mut ratio_reach: Option<(f64, f64)> = None;
        // the lever the ratio set, its sweep of the ratio and of UCS (for the refinement)
        let mut ratio_fit: Option<(Knob, Sweep, Sweep)> = None;
        if ratio_target.is_some() && !free_shape.is_empty() {
            self.set_stage("ratio");
            let mut found = false;
            // the sweep point nearest the target's ratio: where a lever is held when none
            // reaches it (sigma_t then as near as this bond law comes)
            let mut nearest: Option<(f64, Knob, f64)> = None;
            for &(knob, lever) in &free_shape {
                let name = knob.name();
                let mut xs = grid(lever, points_of(self.c));
                if knob == Knob::Elements {
                    // whole numbers of elements, each once
                    xs.iter_mut().for_each(|x| *x = x.round());
                    xs.dedup();
                }
                let tests = [Test::Ucs, Test::Brazilian];
                let pts = self.sweep_points(
                    knob,
                    &xs,
                    &seeds,
                    &tests,
                    micro,
                    Loading::Full,
                    |i, t, s| format!("ratio_{name}{i}_{}_seed{s}", t.job()),
                );
                let ms = self.run_points(&pts)?;
                // (each point's runs seed by seed, a UCS and a Brazilian test each)
                let of = |f: &dyn Fn(&[Measured]) -> f64| Sweep {
                    x: xs.clone(),
                    per_seed: ms
                        .chunks(2 * seeds.len())
                        .map(|c| c.chunks(2).map(f).collect())
                        .collect(),
                };
                let ucs_sweep = of(&|p| p[0].ucs);
                let sweep = of(&|p| p[1].sigma_t / p[0].ucs);
                let (a, b) = sweep.reach();
                ratio_reach = Some(match ratio_reach {
                    Some((lo, hi)) => (lo.min(a), hi.max(b)),
                    None => (a, b),
                });
                let q = ratio_target.unwrap_or(f64::NAN);
                for (x, sp) in sweep.x.iter().zip(sweep.spreads()) {
                    let d = (sp.mean - q).abs();
                    if nearest.is_none_or(|n| d < n.0) {
                        nearest = Some((d, knob, *x));
                    }
                }
                let ans = sweep.answer(q)?;
                let rep = lever_report(name, "sigma_t/UCS", &ans, &sweep);
                if let (false, Answer::Value { x, .. }) = (found, &ans) {
                    knob.set(&mut micro, *x);
                    found = true;
                    ratio_fit = Some((knob, sweep.clone(), ucs_sweep));
                } else if let (false, Answer::NotIdentifiable { lo, hi }) = (found, &ans) {
                    // held at the middle of what gives the target; said so in the report
                    knob.set(&mut micro, 0.5 * (lo + hi));
                    notes.push(format!(
                        "{name} is not identifiable from sigma_t/UCS to better than \
                         [{lo:.3}, {hi:.3}]: held at {:.3}",
                        0.5 * (lo + hi)
                    ));
                    found = true;
                    ratio_fit = Some((knob, sweep.clone(), ucs_sweep));
                }
                levers.push(rep);
                curves.push((format!("ratio_{name}"), name, "sigma_t/UCS", sweep));
            }
            if !found {
                let (lo, hi) = ratio_reach.unwrap_or_default();
                self.out_of_reach_ratio(&mut priority, explicit, lo, hi, &mut notes)?;
                if let Some((_, knob, x)) = nearest {
                    knob.set(&mut micro, x);
                    notes.push(format!(
                        "{} held at {x:.4}, the sweep point nearest the target's sigma_t/UCS",
                        knob.name()
                    ));
                }
            }
        }

        // 3. elastic: Phi_E and Phi_nu over the lever nu is matched with
        let nu_lever: Option<(Knob, Lever)> = if ks_kn.is_free() {
            Some((Knob::KsKn, ks_kn))
        } else if gap.is_free()
            && !free_shape
                .iter()
                .any(|l| l.0 == Knob::Gap && ratio_target.is_some())
        {
            Some((Knob::Gap, gap))
        } else {
            None
        };
        let xs = match nu_lever {
            Some((_, l)) => grid(l, points_of(self.c)),
            None => vec![micro.ks_kn],
        };
        let knob = nu_lever.map_or(Knob::KsKn, |l| l.0);
        let lever_name = knob.name();
        let strain = self.c.elastic_strain.map(|v| v.get()).unwrap_or(
            match (target(Property::Ucs), target(Property::E)) {
                (Some(u), Some(e)) => u / e,
                _ => ELASTIC_STRAIN,
            },
        );
        // The elastic runs' one platen speed: twice the quasi-static default of the reference
        // point (`lab::default_platen_velocity`). That default is set by the bursts of
        // breaking bonds; with none, twice it changes E by 0.02 % (2D, the paper's size) and
        // 0.4 % (3D, 429 spheres) against the full test (docs/verification.md,
        // "Calibration").
        let reference = self.reference_world::<D>(micro)?;
        let velocity = 2.0 * crate::run::lab::default_platen_velocity(&reference);
        self.set_stage("elastic");
        let elastic = Loading::Elastic {
            max_strain: strain,
            velocity,
        };
        let pts = self.sweep_points(
            knob,
            &xs,
            &seeds,
            &[Test::Ucs],
            micro,
            elastic,
            |i, _, s| format!("elastic_{lever_name}{i}_seed{s}"),
        );
        let ms = self.run_points(&pts)?;
        let chunk = |f: &dyn Fn(&Measured) -> f64| -> Vec<Vec<f64>> {
            ms.chunks(seeds.len())
                .map(|c| c.iter().map(f).collect())
                .collect()
        };
        let phi_e = Sweep {
            x: xs.clone(),
            per_seed: chunk(&|m| m.e / micro.kn),
        };
        let nu = Sweep {
            x: xs.clone(),
            per_seed: chunk(&|m| self.nu_reading(m.nu2)),
        };
        let nu_in_plane = Sweep {
            x: xs.clone(),
            per_seed: chunk(&|m| m.nu2),
        };
        let nu_reach = nu.reach();
        let mut x_nu = knob.get(&micro);
        if let (Some(t), true) = (target(Property::Nu), priority.contains(&Property::Nu)) {
            if let Some((k, _)) = nu_lever {
                let name = k.name();
                let ans = nu.answer(t)?;
                levers.push(lever_report(name, "nu", &ans, &nu));
                match ans {
                    Answer::Value { x, .. } => x_nu = x,
                    Answer::NotIdentifiable { lo, hi } => {
                        x_nu = 0.5 * (lo + hi);
                        notes.push(format!(
                            "{name} is not identifiable from nu to better than [{lo:.3}, {hi:.3}]: held at {x_nu:.3}"
                        ));
                    }
                    Answer::OutOfReach { min, max } => {
                        let why = format!(
                            "the target nu = {t} ({} reading) is out of reach on this packing: \
                             {lever_name} over [{:.3}, {:.3}] gives {min:.4} to {max:.4} (means \
                             +- seed spread); widen the lever's range, calibrate the bonding \
                             gap, or use another packing",
                            self.reading_name(),
                            xs[0],
                            xs[xs.len() - 1]
                        );
                        self.write_report(
                            &json!({"status": "out_of_reach", "message": why}),
                            &levers,
                            &curves,
                        )?;
                        return Err(RunError::OutOfReach(why).into());
                    }
                }
            } else {
                notes.push(format!(
                    "nu is not matched: no lever is free for it (k_s/k_n and the bonding gap are held); the packing gives {:.4}",
                    nu.spreads()[0].mean
                ));
            }
        }
        knob.set(&mut micro, x_nu);
        if let (Some(e), true) = (target(Property::E), priority.contains(&Property::E)) {
            micro.kn = e / phi_e.value_at(x_nu)?;
        }
        let (phi_e_curve, nu_curve) = (phi_e.clone(), nu.clone());
        curves.push(("phi_e".into(), lever_name, "Phi_E = E / k_n", phi_e));
        curves.push(("nu".into(), lever_name, "nu", nu));
        if self.d == 2 {
            curves.push((
                "nu_in_plane".into(),
                lever_name,
                "nu, in-plane",
                nu_in_plane,
            ));
        }

        // 4. strength: a probe at the reference R_n, then R_n from eq. (59)'s proportionality
        self.set_stage("strength");
        let probe = self.run_points(&self.full_tests("probe", &seeds, micro))?;
        let nt = self.tests().len();
        let probe_ucs: Vec<f64> = probe.chunks(nt).map(|c| c[0].ucs).collect();
        let probe_ratio: Vec<f64> = if nt == 2 {
            probe.chunks(2).map(|c| c[1].sigma_t / c[0].ucs).collect()
        } else {
            vec![]
        };
        if ratio_reach.is_none() && !probe_ratio.is_empty() {
            let s = Spread::of(&probe_ratio);
            ratio_reach = Some((s.mean - s.sd, s.mean + s.sd));
            if let Some(q) = ratio_target {
                if !(s.mean - 2.0 * s.sd..=s.mean + 2.0 * s.sd).contains(&q) {
                    self.out_of_reach_ratio(
                        &mut priority,
                        explicit,
                        s.mean - s.sd,
                        s.mean + s.sd,
                        &mut notes,
                    )?;
                }
            }
        }
        // (after the probe: an unreachable sigma_t has left the priority)
        let strength = [Property::Ucs, Property::SigmaT]
            .into_iter()
            .find(|p| target(*p).is_some() && priority.contains(p));
        if let Some(p) = strength {
            let t = target(p).unwrap_or(f64::NAN);
            let (test, probe_mean) = match p {
                Property::Ucs => (Test::Ucs, Spread::of(&probe_ucs).mean),
                _ => (
                    Test::Brazilian,
                    Spread::of(&probe.chunks(nt).map(|c| c[1].sigma_t).collect::<Vec<_>>()).mean,
                ),
            };
            let guess = micro.rn * t / probe_mean;
            let xs_rn = [0.9 * guess, 1.1 * guess];
            self.set_stage("strength");
            let pts = self.sweep_points(
                Knob::Rn,
                &xs_rn,
                &seeds,
                &[test],
                micro,
                Loading::Full,
                |i, t, s| format!("strength_rn{i}_{}_seed{s}", t.job()),
            );
            let ms = self.run_points(&pts)?;
            let value = |m: &Measured| if test == Test::Ucs { m.ucs } else { m.sigma_t };
            let mut rows: Vec<(f64, Vec<f64>)> = vec![(
                micro.rn,
                probe
                    .chunks(nt)
                    .map(|c| value(&c[if test == Test::Ucs { 0 } else { 1 }]))
                    .collect(),
            )];
            for (i, &rn) in xs_rn.iter().enumerate() {
                rows.push((
                    rn,
                    ms[i * seeds.len()..(i + 1) * seeds.len()]
                        .iter()
                        .map(value)
                        .collect(),
                ));
            }
            rows.sort_by(|a, b| a.0.total_cmp(&b.0));
            rows.dedup_by(|a, b| a.0 == b.0);
            let sweep = Sweep {
                x: rows.iter().map(|r| r.0).collect(),
                per_seed: rows.into_iter().map(|r| r.1).collect(),
            };
            let ans = sweep.answer(t)?;
            levers.push(lever_report(Knob::Rn.name(), p.name(), &ans, &sweep));
            match ans {
                Answer::Value { x, .. } => micro.rn = x,
                Answer::NotIdentifiable { lo, hi } => micro.rn = 0.5 * (lo + hi),
                Answer::OutOfReach { .. } => {
                    // UCS grows with R_n without bound: the sweep's ends missed it; take
                    // eq. (59)'s proportionality from the nearer end
                    let c = sweep.fit()?;
                    let (x0, x1) = (sweep.x[0], sweep.x[sweep.x.len() - 1]);
                    let near = if (c.eval(x0) - t).abs() < (c.eval(x1) - t).abs() {
                        x0
                    } else {
                        x1
                    };
                    micro.rn = near * t / c.eval(near);
                    notes.push(format!(
                        "R_n from proportionality outside the strength sweep ({x0:.4e} to {x1:.4e} N/m)"
                    ));
                }
            }
            // the same points in the dimensionless form of eq. (59), the paper's Fig. 12:
            // Phi_c = sigma r^(d-1) / R_n against k_n r / R_n (increasing: R_n falling)
            let radii = &reference.particles.radius;
            let r = radii.iter().sum::<f64>() / radii.len() as f64;
            let rd = r.powi(self.d as i32 - 1);
            let n = sweep.x.len();
            let phi_c = Sweep {
                x: (0..n).rev().map(|i| micro.kn * r / sweep.x[i]).collect(),
                per_seed: (0..n)
                    .rev()
                    .map(|i| {
                        sweep.per_seed[i]
                            .iter()
                            .map(|v| v * rd / sweep.x[i])
                            .collect()
                    })
                    .collect(),
            };
            curves.push(("strength".into(), Knob::Rn.name(), p.name(), sweep));
            curves.push((
                "phi_c".into(),
                "kn r / Rn",
                if p == Property::Ucs {
                    "Phi_c = UCS r^(d-1) / R_n"
                } else {
                    "sigma_t r^(d-1) / R_n"
                },
                phi_c,
            ));
        }
        times.insert("sweeps".into(), json!(t_sweeps.elapsed().as_secs_f64()));

        // 4b. refinement: the full tests at the parameters found, and each matched lever
        // moved by the miss they show
        let t_refine = Instant::now();
        let mut refinement: Vec<Value> = vec![];
        for pass in 1..=self.c.refine.unwrap_or(0) {
            self.set_stage("refine");
            let ms = self.run_points(&self.full_tests(&format!("refine{pass}"), &seeds, micro))?;
            let full = FullTests::of(&ms, nt, |nu2| self.nu_reading(nu2));
            let before = micro;
            let moved_notes = refine_levers(
                &mut micro,
                &full,
                Refinement {
                    targets: &|p| target(p).filter(|_| priority.contains(&p)),
                    ratio: ratio_fit.as_ref().map(|(k, r, u)| (*k, r, u)),
                    nu: nu_lever.map(|(k, _)| (k, &nu_curve)),
                    phi_e: &phi_e_curve,
                    phi_lever: knob,
                    strength,
                },
            )?;
            for n in moved_notes {
                notes.push(format!("refinement {pass}: {n}"));
            }
            refinement.push(json!({
                "pass": pass,
                "measured": full.json(),
                "kn_pa": before.kn, "ks_kn": before.ks_kn, "rn": before.rn, "rs_rn": before.rs_rn,
            }));
        }
        if !refinement.is_empty() {
            times.insert("refine".into(), json!(t_refine.elapsed().as_secs_f64()));
        }
        // Phi_E at the lever found (after the refinement, where it moved it)
        let (phi, phi_sd) = (
            phi_e_curve.value_at(knob.get(&micro))?,
            phi_e_curve.spread_at(knob.get(&micro)),
        );

        // 5. verification on fresh seeds, with the case files written for the user
        let t_ver = Instant::now();
        let mut achieved = serde_json::Map::new();
        let mut spreads = serde_json::Map::new();
        if !fresh.is_empty() {
            self.set_stage("verification");
            let ms = self.run_points(&self.full_tests("verify", &fresh, micro))?;
            let nt = self.tests().len();
            let col = |f: &dyn Fn(&Measured) -> f64, k: usize| column(&ms, nt, k, f);
            let e = col(&|m| m.e, 0);
            let nu_r = col(&|m| self.nu_reading(m.nu2), 0);
            let nu2 = col(&|m| m.nu2, 0);
            let ucs = col(&|m| m.ucs, 0);
            achieved.insert("youngs_modulus_pa".into(), json!(e.mean));
            achieved.insert("poisson_ratio".into(), json!(nu_r.mean));
            achieved.insert("peak_stress_pa".into(), json!(ucs.mean));
            spreads.insert("youngs_modulus_pa".into(), json!(e.sd));
            spreads.insert("poisson_ratio".into(), json!(nu_r.sd));
            spreads.insert("peak_stress_pa".into(), json!(ucs.sd));
            if self.d == 2 {
                spreads.insert("poisson_ratio_in_plane".into(), json!(nu2.sd));
                achieved.insert("poisson_ratio_in_plane".into(), json!(nu2.mean));
                let eps = col(&|m| plane_strain_modulus(m.e, m.nu2), 0);
                achieved.insert("youngs_modulus_plane_strain_pa".into(), json!(eps.mean));
            }
            if nt == 2 {
                let st = col(&|m| m.sigma_t, 1);
                achieved.insert("tensile_strength_pa".into(), json!(st.mean));
                spreads.insert("tensile_strength_pa".into(), json!(st.sd));
            }
        }
        times.insert("verification".into(), json!(t_ver.elapsed().as_secs_f64()));
        self.write_cases(
            &micro,
            fresh.first().or(seeds.first()).copied().unwrap_or(1),
        )?;

        // the summary and the report
        let mut tgt = serde_json::Map::new();
        for (p, v) in targets {
            if let Some(v) = v {
                tgt.insert(key_of(p).into(), json!(v));
            }
        }
        let deviation: serde_json::Map<String, Value> = tgt
            .iter()
            .filter_map(|(k, t)| {
                let a = achieved.get(k)?.as_f64()?;
                let t = t.as_f64()?;
                Some((
                    k.clone(),
                    json!(if k == "poisson_ratio" {
                        a - t
                    } else {
                        a / t - 1.0
                    }),
                ))
            })
            .collect();
        times.insert("total".into(), json!(self.start.elapsed().as_secs_f64()));
        let mut s = json!({
            "title": self.cf.case.title.clone().unwrap_or_default(),
            "job": "calibrate",
            "status": "completed",
            "dimension": self.d,
            "kn_pa": micro.kn,
            "ks_pa": micro.ks_kn * micro.kn,
            "ks_kn": micro.ks_kn,
            "rn_n_per_m": if self.base.cemented.is_some() { Value::Null } else { json!(micro.rn) },
            "rs_n_per_m": if self.base.cemented.is_some() { Value::Null } else { json!(micro.rs_rn * micro.rn) },
            "rs_rn": micro.rs_rn,
            "bond_model": self.base.cemented.as_ref().map_or("paper", |c| c.model.name()),
            "mu": self.base.friction,
            "bond_gap": micro.gap,
            "poisson_reading": self.reading_name(),
            "priority": priority.iter().map(|p| p.name()).collect::<Vec<_>>(),
            "target": tgt,
            "achieved": achieved,
            "achieved_spread": spreads,
            "deviation": deviation,
            "phi_e": phi,
            "phi_e_spread": phi_sd,
            "nu_reach": [nu_reach.0, nu_reach.1],
            "tensile_to_ucs_reach": ratio_reach.map(|r| json!([r.0, r.1])).unwrap_or(Value::Null),
            "tensile_to_ucs_target": ratio_target,
            "levers": levers,
            "refinement": refinement,
            "seeds": seeds,
            "verification_seeds": fresh,
            "runs": self.runs.lock().unwrap_or_else(|e| e.into_inner()).len(),
            "stage_wall_time_s": times,
            "wall_time_s": self.start.elapsed().as_secs_f64(),
            "threads": rayon::current_num_threads(),
        });
        if let Some(c) = &self.base.cemented {
            // the levers in the cement's terms (`Cemented`)
            for &(k, v) in &c.held {
                s[k] = json!(c.value(k, v, &micro));
            }
            s["cement_modulus_pa"] = json!(self.cement_modulus(&micro));
            s["cement_shear_ratio"] = json!(micro.ks_kn);
            s["radius_multiplier"] = json!(micro.lambda);
            s["tensile_strength_pa"] = json!(micro.rn);
            s["cohesion_pa"] = json!(micro.rs_rn * micro.rn);
        }
        for n in notes {
            self.cf.note(n);
        }
        self.write_report(&s, &levers, &curves)?;
        write_summary(self.cf, &self.out, &mut s)?;
        Ok(s)
    }

    /// sigma_t / UCS cannot be reached: an error when the case asks for sigma_t by name,
    /// else sigma_t is left to the report.
    fn out_of_reach_ratio(
        &self,
        priority: &mut Vec<Property>,
        explicit: bool,
        lo: f64,
        hi: f64,
        notes: &mut Vec<String>,
    ) -> Result<(), RunError> {
        let q = match (self.c.tensile_strength, self.c.peak_stress) {
            (Some(t), Some(u)) => t.get() / u.get(),
            _ => return Ok(()),
        };
        let why = format!(
            "the target sigma_t / UCS = {q:.4} is out of reach on this packing: the free levers \
             give {lo:.4} to {hi:.4} (means +- seed spread); it needs a bond law whose tensile \
             and compressive strengths are set apart (docs/theory.md, \"Calibration\")"
        );
        if explicit && priority.contains(&Property::SigmaT) {
            return Err(RunError::OutOfReach(why));
        }
        priority.retain(|p| *p != Property::SigmaT);
        notes.push(format!("{why}; sigma_t is reported, not matched"));
        Ok(())
    }

    fn finish_stopped(&self, status: &'static str) -> Result<Value, RunError> {
        let mut s = json!({
            "title": self.cf.case.title.clone().unwrap_or_default(),
            "job": "calibrate",
            "status": status,
            "dimension": self.d,
            "stage": *self.stage.lock().unwrap_or_else(|e| e.into_inner()),
            "runs_done": self.done.load(Ordering::Relaxed),
            "wall_time_s": self.start.elapsed().as_secs_f64(),
        });
        write_summary(self.cf, &self.out, &mut s)?;
        Ok(s)
    }
}

/// The spread over seeds of `f` of test `k` of runs `ms` listed seed by seed, `nt` tests each
/// (UCS, then the Brazilian).
fn column(ms: &[Measured], nt: usize, k: usize, f: impl Fn(&Measured) -> f64) -> Spread {
    Spread::of(&ms.chunks(nt).map(|c| f(&c[k])).collect::<Vec<_>>())
}

fn points_of(c: &CalibrationSection) -> usize {
    c.points.unwrap_or(5) as usize
}

/// `n` lever values evenly over a free lever's range; the value of a held one.
fn grid(l: Lever, n: usize) -> Vec<f64> {
    match l {
        Lever::Fixed(v) => vec![v],
        Lever::Free { lo, hi } => (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1).max(1) as f64)
            .collect(),
    }
}

fn key_of(p: Property) -> &'static str {
    match p {
        Property::E => "youngs_modulus_pa",
        Property::Nu => "poisson_ratio",
        Property::Ucs => "peak_stress_pa",
        Property::SigmaT => "tensile_strength_pa",
    }
}
