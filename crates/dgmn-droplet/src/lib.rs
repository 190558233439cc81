//! dgmn-droplet (being built).
