//! The registry of verification checks: every check is registered here.
//!
//! To add a check: put it in `src/checks/<name>.rs` (a type implementing
//! [`crate::check::Check`]), add its `pub mod <name>;` line below and ONE line
//! `Box::new(<name>::TheCheck),` to the vector in [`registry`]. Keep it one line per check
//! so that concurrent additions merge cleanly. The order here is the order of
//! `sph-verify list`, `sph-verify run` and the index.

use crate::check::Check;

// One `pub mod <name>;` line per check module.
pub mod bending;
pub mod consistency;
pub mod energy;
pub mod impact;
pub mod impact_rz;
pub mod linear_stability;
pub mod plate_impact_1d;
pub mod stability;
pub mod taylor_anvil;
pub mod taylor_rz;
pub mod wave_speed;
pub mod work_precision;

/// All checks, in run order.
pub fn registry() -> Vec<Box<dyn Check>> {
    vec![
        // One `Box::new(<name>::TheCheck),` line per check.
        Box::new(consistency::Consistency),
        Box::new(wave_speed::WaveSpeed),
        Box::new(energy::Energy),
        Box::new(linear_stability::LinearStability),
        Box::new(plate_impact_1d::PlateImpact1d),
        Box::new(impact::Impact),
        Box::new(impact::width::ImpactWidth),
        Box::new(impact_rz::ImpactRz),
        Box::new(taylor_anvil::TaylorAnvil),
        Box::new(taylor_rz::TaylorRz),
        Box::new(bending::Bending),
        Box::new(stability::Stability),
        Box::new(work_precision::WorkPrecision),
    ]
}
