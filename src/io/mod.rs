//! Output files: VTU/PVD snapshots, the run writer (history, snapshots, summary) and
//! the case JSON that the FEM reference reads.

pub mod case_json;
pub mod run;
pub mod vtu;
