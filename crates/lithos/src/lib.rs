//! lithos: multiscale simulation of rock with bonded discrete elements, explicit finite
//! elements and their coupling (Rojek & Onate). Equation numbers in comments refer to that
//! paper; docs/theory.md gives the equations as implemented.

pub mod averaging;
pub mod bench;
pub mod calibration;
pub mod chunks;
pub mod coupling;
pub mod dem;
pub mod distributed;
pub mod driver;
pub mod fem;
pub mod io;
pub mod math;
pub mod reduce;
pub mod run;
pub mod simd;
pub mod specimen;
pub mod state;
pub mod step;
pub mod world;

pub use math::{Dim, Vector, D2, D3};
pub use world::{Damping, SimError, TimeStepChoice, World};
