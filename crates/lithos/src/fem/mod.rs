//! Explicit finite elements (Sec. 3 of the paper): element types, materials, meshes, and the
//! finite element subdomain that advances with the particles' central-difference step.

pub mod element;
pub mod explicit;
pub mod material;
pub mod mesh;
pub mod solid;

use crate::math::Dim;

/// A finite element subdomain as the world holds it: the solid, its explicit driver and
/// its probes (named nodes whose displacement and velocity are recorded).
pub struct FeBody<D: Dim> {
    pub solid: solid::Solid<D, material::LinearElastic>,
    pub driver: explicit::Explicit<D>,
    pub probes: Vec<(String, u32)>,
    /// Named groups of constraints (`set_component`) and their range in the driver's list,
    /// whose reactions are reported summed.
    pub reaction_groups: Vec<(String, std::ops::Range<usize>)>,
    /// Safety factor on the stable step (at most 0.9).
    pub safety: f64,
    /// Whether gravity has been added to the external forces (done once, at start-up).
    pub body_force_applied: bool,
}

impl<D: Dim> FeBody<D> {
    /// The subdomain's stable time step times its safety factor.
    pub fn time_step_limit(&self) -> f64 {
        self.safety * self.solid.stable_time_step()
    }

    /// Summed reaction force of each constraint group at the last step.
    pub fn reactions(&self) -> Vec<(String, f64)> {
        self.reaction_groups
            .iter()
            .map(|(name, r)| (name.clone(), self.driver.reactions[r.clone()].iter().sum()))
            .collect()
    }
}
