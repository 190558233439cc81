//! The algorithms. Each implements [`crate::Optimizer`].

pub mod cmaes;
pub mod lshade;
