//! Discrete elements: particles, contact detection, contact and bond laws, walls, the
//! critical time step and the energy ledger (Sec. 2 of the paper).

pub mod contact;
pub mod energy;
pub mod grid;
pub mod lanes;
pub mod nonviscous;
pub mod orientation;
pub mod pairs;
pub mod particles;
pub mod species;
pub mod timestep;
pub mod tool;
pub mod walls;
