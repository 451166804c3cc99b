//! Specimens (Sec. 6): dense random packings and the measures they are judged by.

pub mod front;
pub mod generate;
pub mod metrics;
pub mod placement;
