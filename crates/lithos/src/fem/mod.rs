//! Explicit finite elements (Sec. 3 of the paper): element types, materials, meshes, and the
//! finite element subdomain that advances with the particles' central-difference step.

pub mod element;
pub mod explicit;
pub mod material;
pub mod mesh;
pub mod solid;
