//! dgmn-io (being built).
