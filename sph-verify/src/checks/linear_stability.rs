//! Check `linear_stability`: eigenvalues of the linearised elastic SPH system on small periodic,
//! pre-stressed lattices (METHOD.md §10.1, §15.4): spurious zero-energy modes, negative
//! eigenvalues (tensile instability) per variant and pre-stress, and the discrete dispersion
//! relation against the continuum. The study is [`crate::linear_stability::run`]; this check reports it on its own
//! (the coming `stability` check assembles it with other parts).

use crate::check::{Check, CheckContext, CheckError, CheckReport};

/// The check.
pub struct LinearStability;

impl Check for LinearStability {
    fn name(&self) -> &'static str {
        "linear_stability"
    }

    fn description(&self) -> &'static str {
        "linear stability of the discrete operator: zero modes, tensile instability, dispersion (faer)"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let r = crate::linear_stability::run(ctx.tier, ctx.progress).map_err(CheckError::Other)?;
        let mut rep = CheckReport::new(self.name(), ctx.tier);
        rep.verdict(r.pass, r.verdict.clone());
        r.append_to(&mut rep);
        Ok(rep)
    }
}
