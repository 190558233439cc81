//! dgmn-iqa (being built).
