//! A world built from a case and stepped by the user's own program (the Python module, a Rust
//! script) instead of `lithos run`'s loop.
//!
//! The world is set up exactly as job = "simulation" sets it up (`build`), so that a script
//! that steps it reaches the same bits as the command line's run of the same case: the CLI's
//! hooks only read the world. A script's checkpoint holds the world alone (a script keeps its
//! own outputs); `resume` also reads the world out of a checkpoint that `lithos run` wrote.

use super::{initialize, RunError};
use crate::io::case::{CaseFile, Job};
use crate::io::checkpoint;
use crate::math::Dim;
use crate::state::WorldState;
use crate::world::World;
use std::path::{Path, PathBuf};

/// The job name in the header of a script's checkpoint.
pub const SCRIPT_JOB: &str = "script";

/// The world of a job = "simulation" case, initialised (time step chosen, forces at x^0):
/// ready for its first step.
pub fn build<D: Dim>(cf: &CaseFile) -> Result<World<D>, RunError> {
    if cf.case.job != Job::Simulation {
        return Err(cf
            .err(
                "job",
                format!(
                    "is \"{}\"; a world stepped by a script is a job = \"simulation\" case (run \
                     the laboratory tests, the specimen generator and the calibration whole)",
                    cf.case.job
                ),
            )
            .into());
    }
    let (mut world, choice) = super::build::build_world::<D>(cf)?;
    initialize(cf, &mut world, choice)?;
    Ok(world)
}

/// A script's checkpoint: the world's state. `lithos run`'s particle checkpoint starts with
/// the same field, so that a script reads the world out of either (postcard reads the fields
/// in order and leaves the rest of the bytes).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct WorldCheckpoint<D: Dim> {
    world: WorldState<D>,
}

/// Writes the world's checkpoint into `dir` (`checkpoint_<step>.lck`, the newest two kept);
/// returns its path and size in bytes.
pub fn save<D: Dim>(w: &World<D>, dir: &Path) -> Result<(PathBuf, usize), RunError> {
    let header = checkpoint::header(D::D, SCRIPT_JOB, w.steps);
    let body = WorldCheckpoint { world: w.state() };
    Ok(checkpoint::write(dir, &header, &body)?)
}

/// The case's world at the newest checkpoint in `dir`: a script's own (`save`), or one that
/// `lithos run` wrote for the same case (`dir` its output folder or the `checkpoints` folder
/// in it). The model is built from the case, as a resumed run builds it.
pub fn resume<D: Dim>(cf: &CaseFile, dir: &Path) -> Result<World<D>, RunError> {
    let mut world = build::<D>(cf)?;
    let run_dir = checkpoint::dir_of(dir);
    let dir = if checkpoint::newest_step(&run_dir).is_some() {
        run_dir
    } else {
        dir.to_path_buf()
    };
    let (d, job) = (D::D as u32, cf.case.job.name());
    let saved: WorldCheckpoint<D> = match checkpoint::read_newest(&dir, d, SCRIPT_JOB) {
        Err(checkpoint::CheckpointError::Job { found, .. }) if found == job => {
            checkpoint::read_newest(&dir, d, job)?.1
        }
        r => r?.1,
    };
    world.restore(saved.world)?;
    Ok(world)
}

/// A script's outputs in `dir`, as `lithos run` writes them for the same case (`[output]`
/// bonds and vtu): the folder is prepared as a run prepares it (refused if it holds another
/// program's files; a lithos run's earlier files removed).
pub fn open_output<D: Dim>(
    cf: &CaseFile,
    w: &World<D>,
    dir: &Path,
) -> Result<super::output::Output, RunError> {
    super::prepare_dir(dir)?;
    let o = &cf.case.output;
    Ok(super::output::Output::new(dir, w, o.bonds, o.vtu)?)
}

/// One snapshot of the world into a script's outputs: a history row, the VTU frames with
/// their PVD series, history.csv, bond_breaks.csv and energy.png, each written whole (the
/// files a run writes at its snapshots, by the same writers).
pub fn write_snapshot<D: Dim>(
    out: &mut super::output::Output,
    w: &World<D>,
) -> Result<(), RunError> {
    out.record_history(w);
    out.snapshot(w)?;
    out.write_history()?;
    out.write_breaks(w)?;
    // a picture that cannot be drawn (no rows yet) is not a failure of the outputs
    let _ = out.plot_energy();
    Ok(())
}
