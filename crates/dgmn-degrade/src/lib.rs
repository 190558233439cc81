//! dgmn-degrade (being built).
