//! The tests' controllers as the driver's jobs: the isotropic stage of a confined test and
//! the axial loading (with the side walls' servo), and the servo itself.

use super::observers::{
    axial_force, face_area, face_stress, platen_contact_width, platen_gap, record, Peak,
};
use super::report::{image, write_curve};
use super::{LabCheckpoint, LabLoop, LabTest};
use crate::io::case::CaseFile;
use crate::math::{Dim, Vector};
use crate::run::output::Output;
use crate::run::{Reporter, RunError};
use crate::specimen::metrics::Region;
use crate::world::World;

/// The isotropic stage of a confined test as the driver's hooks: every wall servo-controlled
/// to the confining stress (smoothly brought on over the ramp), until every face holds it
/// within 1 % for 100 steps ("held") or `max_steps` is reached ("max_steps"). Its
/// checkpoints hold the world and the count of steps held.
pub(super) struct IsotropicStage<'a> {
    pub(super) stress: f64,
    pub(super) ramp: f64,
    pub(super) r_min: f64,
    pub(super) max_steps: u64,
    pub(super) held: u32,
    pub(super) cf: &'a CaseFile,
    pub(super) checkpoints: &'a mut crate::run::checkpoint::Checkpoints,
}

impl<D: Dim> crate::driver::Job<D> for IsotropicStage<'_> {
    type Error = RunError;

    fn checkpoint_due(&self, w: &World<D>) -> bool {
        self.checkpoints.due(w.steps)
    }

    fn checkpoint(&mut self, world: &World<D>, _last: bool) -> Result<(), RunError> {
        let body = LabCheckpoint::Isotropic {
            world: world.state(),
            held: self.held,
            notes: self.cf.notes(),
        };
        self.checkpoints.write(world.steps, &body)
    }

    fn done(&mut self, w: &World<D>) -> Option<&'static str> {
        if self.held >= 100 {
            Some("held")
        } else {
            (w.steps >= self.max_steps).then_some("max_steps")
        }
    }

    fn reads_particles(&self, _w: &World<D>) -> bool {
        false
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
pub(super) struct AxialLoading<'a, D: Dim> {
    pub(super) cf: &'a CaseFile,
    pub(super) out_dir: std::path::PathBuf,
    pub(super) test: LabTest,
    pub(super) h0: f64,
    pub(super) centre: D::V,
    pub(super) rve_radius: f64,
    pub(super) window: f64,
    pub(super) body: Region,
    pub(super) snapshots: u64,
    pub(super) every: u64,
    pub(super) history_rows: u64,
    pub(super) ramp: f64,
    pub(super) stop_fraction: f64,
    pub(super) max_strain: f64,
    /// The confining stress, and whether an isotropic stage brought it on.
    pub(super) confining: Option<(f64, bool)>,
    pub(super) r_min: f64,
    pub(super) expected_steps: u64,
    pub(super) out: Output,
    pub(super) lab: LabLoop,
    pub(super) no_peak: Option<String>,
    pub(super) reporter: Reporter<'a>,
    pub(super) checkpoints: crate::run::checkpoint::Checkpoints,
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

    /// At frames and recorded rows (the peak's contact width reads the walls' contacts,
    /// which every rank lists for its own particles: `platen_contact_width`).
    fn reads_particles(&self, w: &World<D>) -> bool {
        (self.snapshots > 0 && w.steps.is_multiple_of(self.lab.snap_every))
            || w.steps.is_multiple_of(self.every)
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
        self.checkpoints.due(w.steps)
    }

    fn checkpoint(&mut self, world: &World<D>, _last: bool) -> Result<(), RunError> {
        let body = LabCheckpoint::Loading {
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

/// Holds `walls` (the side walls 2.. : two in 2D, four in 3D; in the isotropic stage the
/// platens too) at `stress` on their faces: each moves along its normal with
/// `v = 0.5 (F_target - F) / (k_n n_c dt)`, the speed that would close half its force error
/// in one step, the classical servo of PFC (n_c its contacts in overlap; one when none),
/// capped at 1e-4 of the particles' smallest radius a step.
pub(super) fn servo_walls<D: Dim>(
    w: &mut World<D>,
    walls: std::ops::Range<usize>,
    stress: f64,
    r_min: f64,
) {
    let dt = w.dt;
    let vmax = 1e-4 * r_min / dt;
    for k in walls {
        let target = stress * face_area(w, k);
        let wall = &w.walls[k];
        let pushed = wall.force_on_particles.dot(wall.normal);
        let n_c = w.wall_contacts_in_overlap(k).max(1);
        let kn = wall.law.bound_stiffness(0.0, r_min).0;
        let speed = (0.5 * (target - pushed) / (kn * n_c as f64 * dt)).clamp(-vmax, vmax);
        let n = wall.normal;
        w.walls[k].velocity = n * speed;
    }
}
