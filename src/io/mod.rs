//! Output and input formats. Every writer goes through [`write_atomic`]: the file appears
//! complete under its name or not at all.

mod outputs;
pub mod vdb;

pub use crate::file::{remove_stale_temporaries, temporary_folder, write_atomic};
pub use outputs::{OutputError, Outputs};
