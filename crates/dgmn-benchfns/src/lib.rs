//! dgmn-benchfns (being built).
