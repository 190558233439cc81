//! The algorithms. Each implements [`crate::Optimizer`].
