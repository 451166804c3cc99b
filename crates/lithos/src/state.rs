//! The evolving state of a world, apart from its model and its scratch.
//!
//! A world holds three kinds of data. The **model** is what the case file says (contact and
//! bond laws, the domain, damping, the mesh and material, the coupling's geometry): it is
//! built again from the case. The **scratch** (the cell list, rebuild buffers, force slots,
//! chunk sums, timers) is rebuilt from the state. The **state** is everything that evolves
//! and cannot be recomputed: it is what a checkpoint holds, and restoring it into a world
//! built from the same case continues the run to the same bits as if it had never stopped.

use crate::coupling::CouplingState;
use crate::dem::contact::Bonds;
use crate::dem::energy::{Energy, EnergyLedger};
use crate::dem::pairs::Pairs;
use crate::dem::particles::Particles;
use crate::dem::walls::Wall;
use crate::fem::FeState;
use crate::math::Dim;
use crate::world::{BreakEvent, World};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Everything of a world that evolves (see the module's doc).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct WorldState<D: Dim> {
    pub particles: Particles<D>,
    pub pairs: Pairs<D>,
    pub bonds: Bonds<D>,
    pub walls: Vec<Wall<D>>,
    pub tools: Vec<crate::dem::tool::ToolState<D>>,
    pub fem: Option<FeState<D>>,
    pub coupling: Option<CouplingState<D>>,
    pub time: f64,
    pub steps: u64,
    pub dt: f64,
    pub critical_time_step: f64,
    pub critical_time_step_min: f64,
    pub uncoupled_critical_time_step: f64,
    pub track_orientation: bool,
    pub energy: EnergyLedger,
    pub running: Energy,
    pub breaks: Vec<BreakEvent<D>>,
    /// The neighbour list's reference: positions and wall displacements at its build, and the
    /// radius growth since (the next rebuild happens at the same step as without a stop).
    pub x_at_build: Vec<D::V>,
    pub wall_disp_at_build: Vec<D::V>,
    pub radius_growth_since_build: f64,
    pub rebuilds: u64,
}

/// A state that does not fit the world it is restored into (built from another case).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StateError {
    #[error("the saved state holds {saved} {what}, the case builds {built}")]
    Count {
        what: &'static str,
        saved: usize,
        built: usize,
    },
    #[error("the saved state {saved} a finite element body, the case {built}")]
    Subdomain {
        saved: &'static str,
        built: &'static str,
    },
}

fn has(b: bool) -> &'static str {
    if b {
        "has"
    } else {
        "has no"
    }
}

impl<D: Dim> World<D> {
    /// A copy of the evolving state.
    pub fn state(&self) -> WorldState<D> {
        WorldState {
            particles: self.particles.clone(),
            pairs: self.pairs.clone(),
            bonds: self.bonds.clone(),
            walls: self.walls.clone(),
            tools: self.tools.iter().map(|t| t.state.clone()).collect(),
            fem: self.fem.as_ref().map(|fe| fe.state()),
            coupling: self.coupling.as_ref().map(|c| c.state()),
            time: self.time,
            steps: self.steps,
            dt: self.dt,
            critical_time_step: self.critical_time_step,
            critical_time_step_min: self.critical_time_step_min,
            uncoupled_critical_time_step: self.uncoupled_critical_time_step,
            track_orientation: self.model.track_orientation,
            energy: self.energy,
            running: self.running,
            breaks: self.breaks.clone(),
            x_at_build: self.x_at_build.clone(),
            wall_disp_at_build: self.wall_disp_at_build.clone(),
            radius_growth_since_build: self.radius_growth_since_build,
            rebuilds: self.timers.rebuilds,
        }
    }

    /// Puts a saved state into this world, built (and initialised) from the same case; the
    /// scratch is sized for it. The model stays as built.
    pub fn restore(&mut self, s: WorldState<D>) -> Result<(), StateError> {
        let count = |what, saved: usize, built: usize| {
            if saved == built {
                Ok(())
            } else {
                Err(StateError::Count { what, saved, built })
            }
        };
        count("particles", s.particles.len(), self.particles.len())?;
        count("walls", s.walls.len(), self.walls.len())?;
        count("tools", s.tools.len(), self.tools.len())?;
        if s.fem.is_some() != self.fem.is_some() || s.coupling.is_some() != self.coupling.is_some()
        {
            return Err(StateError::Subdomain {
                saved: has(s.fem.is_some()),
                built: has(self.fem.is_some()),
            });
        }
        // the subdomains report a mismatch as (saved, built) counts
        let mismatch = |what| move |(saved, built)| StateError::Count { what, saved, built };
        let mut s = s;
        if let (Some(fs), Some(fe)) = (s.fem.take(), self.fem.as_mut()) {
            fe.restore(fs).map_err(mismatch("nodes"))?;
        }
        if let (Some(cs), Some(c)) = (s.coupling.take(), self.coupling.as_mut()) {
            c.restore(cs).map_err(mismatch("coupled particles"))?;
        }
        self.set_state(s);
        Ok(())
    }

    /// Puts the state of everything but the subdomains in (`restore` puts theirs), without
    /// checking counts, the scratch sized for it: also a split world made whole.
    pub(crate) fn set_state(&mut self, s: WorldState<D>) {
        self.particles = s.particles;
        self.pairs = s.pairs;
        self.pairs.ensure_scratch();
        self.bonds = s.bonds;
        self.walls = s.walls;
        for (t, ts) in self.tools.iter_mut().zip(s.tools) {
            t.state = ts;
        }
        self.time = s.time;
        self.steps = s.steps;
        self.dt = s.dt;
        self.critical_time_step = s.critical_time_step;
        self.critical_time_step_min = s.critical_time_step_min;
        self.uncoupled_critical_time_step = s.uncoupled_critical_time_step;
        self.model.track_orientation = s.track_orientation;
        self.energy = s.energy;
        self.running = s.running;
        self.breaks = s.breaks;
        self.x_at_build = s.x_at_build;
        self.wall_disp_at_build = s.wall_disp_at_build;
        self.radius_growth_since_build = s.radius_growth_since_build;
        self.timers.rebuilds = s.rebuilds;
        self.cut_particle_chunks();
    }
}
