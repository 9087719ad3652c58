//! The simulation domain: open, or periodic along chosen axes (minimum-image convention).

use crate::linalg::Vect;

/// The domain of a scene. Each axis is open (`None`) or periodic on `[lo, hi)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain<const D: usize> {
    /// Periodic interval of each axis, if any.
    pub periodic: [Option<(f64, f64)>; D],
}

impl<const D: usize> Default for Domain<D> {
    fn default() -> Self {
        Self::open()
    }
}

impl<const D: usize> Domain<D> {
    /// An unbounded domain with no periodic axis.
    pub fn open() -> Self {
        Self { periodic: [None; D] }
    }

    /// True if no axis is periodic.
    pub fn is_open(&self) -> bool {
        self.periodic.iter().all(|p| p.is_none())
    }

    /// `x_j - x_i`, using the nearest periodic image along periodic axes.
    #[inline(always)]
    pub fn delta(&self, xi: &Vect<D>, xj: &Vect<D>) -> Vect<D> {
        let mut d = xj - xi;
        for (k, p) in self.periodic.iter().enumerate() {
            if let Some((lo, hi)) = p {
                let l = hi - lo;
                d[k] -= l * (d[k] / l).round();
            }
        }
        d
    }

    /// Map a position back into the periodic intervals.
    #[inline]
    pub fn wrap(&self, x: &mut Vect<D>) {
        for (k, p) in self.periodic.iter().enumerate() {
            if let Some((lo, hi)) = p {
                let l = hi - lo;
                x[k] = lo + (x[k] - lo).rem_euclid(l);
                if x[k] >= *hi {
                    x[k] = *lo;
                }
            }
        }
    }
}
