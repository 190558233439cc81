//! dgmn-optics (being built).
