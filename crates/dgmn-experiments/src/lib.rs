//! dgmn-experiments (being built).
