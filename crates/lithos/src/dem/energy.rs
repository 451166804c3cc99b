//! Energy bookkeeping of the particle system.
//!
//! Kinetic energy is taken at the time-centred level `1/2 v^(n-1/2) . M v^(n+1/2)`, works as
//! trapezoidal sums `1/2 (f^n + f^(n+1)) . (x^(n+1) - x^n)`. With these two choices the
//! balance of a linear elastic system is exact for central difference, not blurred by its
//! O(dt^2) energy fluctuation (docs/theory.md, "Energy").

use serde::Serialize;

#[derive(Clone, Copy, Debug, Default, Serialize, serde::Deserialize)]
pub struct Energy {
    pub kinetic_translational: f64,
    pub kinetic_rotational: f64,
    pub bond_elastic: f64,
    /// Elastic energy of unbonded contacts, particle-particle and particle-wall.
    pub contact_elastic: f64,
    /// Work of gravity and other body forces on free particles.
    pub work_body_forces: f64,
    pub work_walls: f64,
    /// Work of the rigid tools on the particles.
    pub work_tools: f64,
    /// Work of particles with prescribed motion on the rest of the system.
    pub work_prescribed: f64,
    pub dissipated_damping: f64,
    pub dissipated_friction: f64,
    pub released_breakage: f64,
    /// Finite elements: time-centred kinetic energy, strain energy, work of external and
    /// constraint forces, energy taken by their damping.
    pub fe_kinetic: f64,
    pub fe_strain: f64,
    pub fe_work: f64,
    pub fe_dissipated_damping: f64,
    /// Elastic energy of the coupling's penalty springs.
    pub coupling_elastic: f64,
}

impl Energy {
    pub fn kinetic(&self) -> f64 {
        self.kinetic_translational + self.kinetic_rotational + self.fe_kinetic
    }
    pub fn elastic(&self) -> f64 {
        self.bond_elastic + self.contact_elastic + self.fe_strain + self.coupling_elastic
    }
    pub fn stored(&self) -> f64 {
        self.kinetic() + self.elastic()
    }
    pub fn external_work(&self) -> f64 {
        self.work_body_forces
            + self.work_walls
            + self.work_tools
            + self.work_prescribed
            + self.fe_work
    }
    pub fn dissipated(&self) -> f64 {
        self.dissipated_damping
            + self.dissipated_friction
            + self.released_breakage
            + self.fe_dissipated_damping
    }
}

/// The ledger over a run: the energies at the current level and the scales for the error.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    /// Energies at the last completed level n.
    pub level: Energy,
    /// Stored energy at the first level.
    pub stored_initial: Option<f64>,
    /// Largest |external work|, largest stored and largest kinetic energy seen.
    pub max_input: f64,
    pub max_stored: f64,
    pub max_kinetic: f64,
    /// The smallest scale the error is measured against (J, 2D J/m): energies below it are
    /// round-off, not physics (`World::initialize` sets it, see `balance_scale`).
    pub floor: f64,
    block_max: f64,
    previous_block_max: f64,
    block_steps: u32,
    growing_blocks: u32,
}

/// Steps per block, and blocks of growth in a row, that make a run diverging.
const GROWTH_BLOCK: u32 = 32;
const GROWTH_BLOCKS: u32 = 3;

impl EnergyLedger {
    /// Records the energies of a new level.
    pub fn record(&mut self, e: Energy) {
        self.level = e;
        if self.stored_initial.is_none() {
            self.stored_initial = Some(e.stored());
        }
        self.max_input = self.max_input.max(e.external_work().abs());
        self.max_stored = self.max_stored.max(e.stored().abs());
        self.max_kinetic = self.max_kinetic.max(e.kinetic().abs());
        self.track_growth(e.elastic());
    }
    /// Central difference past its stability limit keeps its time-centred energy invariant
    /// (the kinetic term turns negative) while the elastic energy grows geometrically. Below
    /// the limit the elastic energy stays bounded, though not by the energy put in: at a
    /// step `f` times the limit of a mode it swings up to `1 / (1 - f^2)` times the invariant
    /// (100 at f = 0.995). So divergence is judged by growth: the largest elastic energy of
    /// each block of `GROWTH_BLOCK` steps, once above ten times the energy budget (the energy
    /// the run started with plus the largest work put in), growing by half at least for
    /// `GROWTH_BLOCKS` blocks in a row; or an elastic energy past 1e12 times the budget; or a
    /// stored energy that is no longer finite. Below 1e-9 J nothing is judged: the energies
    /// of a lattice at rest are round-off there.
    pub fn diverging(&self) -> bool {
        let e = &self.level;
        let budget = self.budget();
        let elastic = e.elastic();
        self.growing_blocks >= GROWTH_BLOCKS
            || (elastic > 1e12 * budget && elastic > 1e-9)
            || !e.stored().is_finite()
    }

    /// The energy a stable run can draw on: what it started with plus the largest work put in.
    pub fn budget(&self) -> f64 {
        self.stored_initial.unwrap_or(0.0).abs() + self.max_input
    }

    /// Counts the blocks of steps over which the elastic energy grew (see `diverging`).
    fn track_growth(&mut self, elastic: f64) {
        self.block_max = self.block_max.max(elastic);
        self.block_steps += 1;
        if self.block_steps < GROWTH_BLOCK {
            return;
        }
        let high = self.block_max > 10.0 * self.budget() && self.block_max > 1e-9;
        if high && self.block_max > 1.5 * self.previous_block_max {
            self.growing_blocks += 1;
        } else {
            self.growing_blocks = 0;
        }
        self.previous_block_max = self.block_max;
        self.block_max = 0.0;
        self.block_steps = 0;
    }

    /// change of stored energy - external work + dissipated (J; 2D: J/m).
    pub fn residual(&self) -> f64 {
        let e = &self.level;
        e.stored() - self.stored_initial.unwrap_or(0.0) - e.external_work() + e.dissipated()
    }
    /// What the residual is measured against: the largest of the work put in, the stored
    /// energy and the kinetic energy so far, and the round-off floor.
    pub fn balance_scale(&self) -> f64 {
        self.max_input
            .max(self.max_stored)
            .max(self.max_kinetic)
            .max(self.floor)
    }
    /// `energy_balance_error` = |residual| / `balance_scale` (0 while every scale is 0).
    pub fn balance_error(&self) -> f64 {
        let scale = self.balance_scale();
        if scale > 0.0 {
            self.residual().abs() / scale
        } else {
            0.0
        }
    }
}
