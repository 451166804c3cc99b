//! Calibration of the particle parameters from a rock's macroscopic properties (Sec. 4.4,
//! 6.1): the dimensionless relationships of eqs. (57)-(59) measured by sweeps of virtual
//! tests, fitted by monotone curves (`fit`) and inverted.

pub mod fit;
