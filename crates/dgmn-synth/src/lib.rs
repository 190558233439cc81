//! dgmn-synth (being built).
