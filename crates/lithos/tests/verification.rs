//! Verification tests: numbers asserted against analytical solutions, conservation laws and
//! independent computations. One binary, one module per topic.

mod verification {
    mod architecture;
    mod averaging;
    mod bond_models;
    mod cantilever;
    pub mod common;
    mod coupling;
    mod damping;
    mod distributed;
    mod energy;
    mod fem_dynamics;
    pub mod fem_elements;
    mod friction;
    mod gmsh;
    mod hertz;
    mod lattice;
    mod neighbours;
    mod pair_dynamics;
    mod species;
    mod specimen;
    mod tools;
}
