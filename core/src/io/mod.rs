//! Readers of the input formats, one module per format: IES LM-63 luminaires, RGL `.bsdf`,
//! MERL binary and tabulated-CSV BRDFs, and scene files. They return tables as the files give
//! them (a scene's materials are checked against the BRDF and phase-function parsers); the
//! quantities are built above them (`crate::quantity`), and the `.wvr` asset codec sits with
//! the quantities it encodes (`crate::quantity::asset`). Spectrum files are read beside the
//! spectrum types (`crate::spectrum::file`). Every reader reports errors that name the file,
//! the line and (where it applies) the column, and refuses inputs larger than [`Limits`]
//! before allocating for them.

pub mod brdf_csv;
pub mod ies;
pub mod merl;
pub mod rgl;
pub mod scene;

// The bounded reader and the atomic writer live in `crate::file`, below every module; the
// readers here and their callers name them through `io` as well.
pub(crate) use crate::file::read_text;
pub use crate::file::{Limits, write_atomic};
