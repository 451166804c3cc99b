//! Specimens (Sec. 6): the measures a packing is judged by. Generation comes next.

pub mod metrics;
