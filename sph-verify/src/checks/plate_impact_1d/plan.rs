//! The study plan of `plate_impact_1d`: resolutions per case and the method variants of each
//! tier.

use sph_core::solver::Viscosity;
use sph_core::SmoothingModel;

use super::{Case, Plan, Variant, HEADLINE};
use crate::check::Tier;

pub(super) fn plan(tier: Tier, cases: &[Case]) -> Plan {
    let b = Variant::BASELINE;
    let variants = vec![
        Variant {
            smoothing: SmoothingModel::Tensor,
            ..b
        },
        Variant {
            viscosity: Some(Viscosity {
                linear: 0.5,
                quadratic: 1.0,
            }),
            ..b
        },
        Variant {
            viscosity: Some(Viscosity {
                linear: 0.0,
                quadratic: 1.0,
            }),
            ..b
        },
        Variant { viscosity: None, ..b },
        Variant {
            hourglass: Some(0.1),
            ..b
        },
    ];
    // The headline case has the narrowest HEL plateau (5 % of the plate at t2), so it gets
    // one resolution more than the others in the Full tier.
    let per_case = |base: &[usize], extra: &[usize]| -> Vec<Vec<usize>> {
        cases
            .iter()
            .map(|c| {
                let mut v = base.to_vec();
                if *c == HEADLINE {
                    v.extend_from_slice(extra);
                }
                v
            })
            .collect()
    };
    match tier {
        Tier::Quick => Plan {
            resolutions: per_case(&[200, 400], &[]),
            variant_n: 400,
            variants: vec![],
        },
        Tier::Standard => Plan {
            resolutions: per_case(&[200, 400, 800, 1600], &[]),
            variant_n: 800,
            variants,
        },
        Tier::Full => Plan {
            resolutions: per_case(&[200, 400, 800, 1600, 3200], &[6400]),
            variant_n: 1600,
            variants,
        },
    }
}
