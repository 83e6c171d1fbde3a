//! Wavelets: filter banks, the 1D transform, thresholding and best-basis search.

pub mod basis;
pub mod blocks;
pub mod compress;
pub mod dwt;
pub mod index;
pub mod lifting;
pub mod line;
pub mod nested;
pub mod octa;
pub mod packet;
pub mod space;
pub mod sphere;

pub use basis::{Basis, Family, all_bases, basis};
pub use compress::{BasisChoice, Compressed1d, Target, best_basis, compress};
pub use dwt::{Layout, Mode, Plan, PlanError, Planner};
