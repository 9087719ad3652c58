//! The study plan of `wave_speed`: the runs of each tier.

use sph_core::operator::Correction;

use super::{Geometry, Job, Smooth, Solid};
use crate::check::Tier;

pub(super) fn plan(tier: Tier) -> Vec<Job> {
    use Correction::{Fpm, GradientOnly, None as Plain};
    use Geometry::*;
    use Smooth::*;
    use Solid::*;
    const Q1: &[usize] = &[16, 32, 64];
    const S1: &[usize] = &[16, 32, 64, 128, 256];
    const F1: &[usize] = &[16, 32, 64, 128, 256, 512, 1024];
    // (geometry, material, correction, smoothing, resolutions at quick / standard / full).
    type Row = (Geometry, Solid, Correction, Smooth, [&'static [usize]; 3]);
    let rows: [Row; 21] = [
        (Line, PaperSteel, Fpm, Tensor, [Q1, S1, F1]),
        (Line, PaperSteel, Fpm, ConstantScalar, [Q1, S1, F1]),
        (Line, PaperSteel, Fpm, DensityScaled, [Q1, S1, F1]),
        (Line, PaperSteel, GradientOnly, Tensor, [Q1, S1, F1]),
        (Line, PaperSteel, GradientOnly, ConstantScalar, [Q1, S1, F1]),
        (Line, PaperSteel, Plain, Tensor, [Q1, S1, F1]),
        (Line, PaperSteel, Plain, ConstantScalar, [Q1, S1, F1]),
        (Line, Copper, Fpm, Tensor, [Q1, S1, F1]),
        (
            Strip2,
            PaperSteel,
            Fpm,
            Tensor,
            [Q1, &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip2,
            PaperSteel,
            Fpm,
            ConstantScalar,
            [Q1, &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip2,
            PaperSteel,
            GradientOnly,
            Tensor,
            [&[], &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip2,
            PaperSteel,
            Plain,
            Tensor,
            [&[], &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip3,
            PaperSteel,
            Fpm,
            Tensor,
            [&[], &[16, 32, 64], &[16, 32, 64, 128]],
        ),
        (
            Strip3,
            PaperSteel,
            Fpm,
            ConstantScalar,
            [&[], &[16, 32], &[16, 32, 64]],
        ),
        (
            Strip3,
            PaperSteel,
            GradientOnly,
            Tensor,
            [&[], &[16, 32], &[16, 32, 64]],
        ),
        (Strip3, PaperSteel, Plain, Tensor, [&[], &[16, 32], &[16, 32, 64]]),
        (Bar, PaperSteel, Fpm, Tensor, [&[], &[4, 6], &[4, 6, 8, 12]]),
        (Bar, PaperSteel, Fpm, ConstantScalar, [&[], &[4], &[4, 6, 8]]),
        (Bar, PaperSteel, GradientOnly, Tensor, [&[], &[4, 6], &[4, 6, 8]]),
        (Bar, PaperSteel, Plain, Tensor, [&[], &[4], &[4, 6, 8]]),
        (Bar, Copper, Fpm, Tensor, [&[], &[4, 6], &[4, 6, 8]]),
    ];
    let t = match tier {
        Tier::Quick => 0,
        Tier::Standard => 1,
        Tier::Full => 2,
    };
    let mut jobs = Vec::new();
    for (geom, solid, corr, smooth, res) in rows {
        for &r in res[t] {
            jobs.push(Job {
                geom,
                solid,
                corr,
                smooth,
                res: r,
            });
        }
    }
    jobs
}
