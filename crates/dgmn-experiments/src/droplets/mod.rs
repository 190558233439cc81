//! The droplet studies of the paper (Section 4.2–4.3: Table 4, Figure 8,
//! Tables 5 and 6, Figure 9) and the parameter-recovery study, on the
//! synthetic fixtures `fixtures/droplets/` or on the real photographs
//! `../shared/droplets/`, and the camera study of `dgmn fit`'s defaults. The studies call the
//! product (`dgmn_fit`), never the reverse.
//!
//! * [`inputs`]: reading image pairs, ranges, preparing a paper-protocol problem;
//! * [`camera`]: the realism of `dgmn fit`'s camera-adaptive defaults against the paper's
//!   naive guess, and the ablations that chose them;
//! * [`camera_pairs`]: whether a camera model's training pairs can be told from the camera's
//!   photographs, leaving sources out;
//! * [`plot`]: image panels and convergence charts (embedded font);
//! * [`study`]: protocol, image sets, run records in a shared raw store;
//! * [`tables`]: Table 4 (+ Figure 8), Table 5, Table 6, Figure 9;
//! * [`recovery`]: how well each metric and algorithm recovers hidden parameters;
//! * [`fixtures`]: the generator of the synthetic fixtures X1–X9.

pub mod camera;
pub mod camera_pairs;
pub mod fixtures;
pub mod inputs;
pub mod plot;
pub mod recovery;
pub mod study;
pub mod tables;
