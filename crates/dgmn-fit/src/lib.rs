//! dgmn-fit (being built).
