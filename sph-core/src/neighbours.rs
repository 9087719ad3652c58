//! Neighbour search with per-particle ellipsoidal supports (DESIGN §2).
//!
//! The *gather* list of particle `i` holds every `j` with `|G_i (x_j - x_i)| < 2`, `i` itself
//! included, in increasing order of `j`. The *transposed* lists (for each `n`, every `i` whose
//! support holds `n`) are what the adjoint force (`operator::apply_transpose`) sums over.
//!
//! A cell-linked list (counting sort into cells, O(N) build) serves the queries; the cell size
//! is a high quantile of the search radii, and a particle with a longer support visits more
//! cells, so a few very anisotropic kernels do not coarsen the grid for all. Work is split into
//! fixed-size chunks of particles, so the result is independent of the number of threads.

use rayon::prelude::*;

use crate::domain::Domain;
use crate::linalg::{Mat, Vect};

/// Particles per parallel work item (fixed: results never depend on the thread count).
const CHUNK: usize = 512;

/// Gather lists and their transpose, in compressed-row form.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    /// `offsets[i]..offsets[i+1]` indexes the pairs of particle `i`.
    pub offsets: Vec<usize>,
    /// Neighbour index `j` of each pair (sorted within each particle).
    pub j: Vec<u32>,
    /// `t_offsets[n]..t_offsets[n+1]` indexes `t_pair` for particle `n`.
    pub t_offsets: Vec<usize>,
    /// Pair index `p` (into `j` and the operator's pair arrays) with `j[p] == n`, ordered by
    /// the owner `i`.
    pub t_pair: Vec<u32>,
    /// The owner `i` of each transposed entry.
    pub t_owner: Vec<u32>,
}

impl NeighbourList {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of (gather) pairs, self pairs included.
    pub fn pairs(&self) -> usize {
        self.j.len()
    }

    /// The gather list of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.j[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Number of neighbours of `i`, itself included.
    #[inline]
    pub fn count(&self, i: usize) -> usize {
        self.offsets[i + 1] - self.offsets[i]
    }

    /// Build the gather lists for positions `x` and metrics `metric[i] = G_i^T G_i`, with
    /// `radius[i] = 2 / sigma_min(G_i)` the longest semi-axis of each support.
    pub fn build<const D: usize>(
        x: &[Vect<D>],
        metric: &[Mat<D>],
        radius: &[f64],
        domain: &Domain<D>,
    ) -> Self {
        let mut nl = NeighbourList::default();
        nl.rebuild(x, metric, radius, domain);
        nl
    }

    /// Rebuild in place, reusing allocations.
    pub fn rebuild<const D: usize>(
        &mut self,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        radius: &[f64],
        domain: &Domain<D>,
    ) {
        let n = x.len();
        assert_eq!(metric.len(), n);
        assert_eq!(radius.len(), n);
        self.offsets.clear();
        self.j.clear();
        if n == 0 {
            self.offsets.push(0);
            self.t_offsets.clear();
            self.t_offsets.push(0);
            self.t_pair.clear();
            self.t_owner.clear();
            return;
        }
        let grid = CellGrid::new(x, radius, domain);
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let lo = c * CHUNK;
                let hi = (lo + CHUNK).min(n);
                let mut counts = Vec::with_capacity(hi - lo);
                let mut js = Vec::with_capacity((hi - lo) * 32);
                for i in lo..hi {
                    let start = js.len();
                    grid.query(i, x, &metric[i], radius[i], domain, &mut js);
                    js[start..].sort_unstable();
                    counts.push((js.len() - start) as u32);
                }
                (counts, js)
            })
            .collect();
        self.offsets.reserve(n + 1);
        self.offsets.push(0);
        let total: usize = chunks.iter().map(|c| c.1.len()).sum();
        self.j.reserve(total);
        for (counts, js) in &chunks {
            for &c in counts {
                let last = *self.offsets.last().unwrap();
                self.offsets.push(last + c as usize);
            }
            self.j.extend_from_slice(js);
        }
        self.build_transpose();
    }

    /// Rebuild the transposed lists from `offsets` and `j` (after editing the gather lists,
    /// e.g. filtering them by body).
    pub fn rebuild_transpose(&mut self) {
        self.build_transpose();
    }

    /// Counting sort of the pairs by neighbour index: within each `n`, owners ascend.
    fn build_transpose(&mut self) {
        let n = self.len();
        let np = self.j.len();
        self.t_offsets.clear();
        self.t_offsets.resize(n + 1, 0);
        for &j in &self.j {
            self.t_offsets[j as usize + 1] += 1;
        }
        for k in 0..n {
            self.t_offsets[k + 1] += self.t_offsets[k];
        }
        self.t_pair.clear();
        self.t_pair.resize(np, 0);
        self.t_owner.clear();
        self.t_owner.resize(np, 0);
        let mut fill: Vec<usize> = self.t_offsets[..n].to_vec();
        for i in 0..n {
            for p in self.offsets[i]..self.offsets[i + 1] {
                let j = self.j[p] as usize;
                let slot = fill[j];
                fill[j] += 1;
                self.t_pair[slot] = p as u32;
                self.t_owner[slot] = i as u32;
            }
        }
    }

    /// The reference gather lists by brute force, O(N^2): for tests and checks only.
    pub fn brute_force<const D: usize>(
        x: &[Vect<D>],
        metric: &[Mat<D>],
        domain: &Domain<D>,
    ) -> Vec<Vec<u32>> {
        (0..x.len())
            .map(|i| {
                (0..x.len())
                    .filter(|&j| in_support(&domain.delta(&x[i], &x[j]), &metric[i]))
                    .map(|j| j as u32)
                    .collect()
            })
            .collect()
    }
}

/// The support predicate `|G r|^2 = r^T G^T G r < 4`, shared by the grid and brute force.
#[inline(always)]
pub fn in_support<const D: usize>(d: &Vect<D>, metric: &Mat<D>) -> bool {
    d.dot(&(metric * d)) < 4.0
}

/// A uniform grid of cells over the bounding box (or the periodic interval) of the particles.
struct CellGrid<const D: usize> {
    lo: [f64; D],
    inv_cell: [f64; D],
    cell: [f64; D],
    dims: [usize; D],
    periodic: [bool; D],
    /// `start[c]..start[c+1]` indexes `sorted` for cell `c`.
    start: Vec<u32>,
    /// Particle indices grouped by cell.
    sorted: Vec<u32>,
}

impl<const D: usize> CellGrid<D> {
    fn new(x: &[Vect<D>], radius: &[f64], domain: &Domain<D>) -> Self {
        let n = x.len();
        // Cell size: the 90th percentile of the radii (at least the median of a
        // near-uniform set), so a few long supports do not coarsen the grid.
        let mut r: Vec<f64> = radius
            .iter()
            .cloned()
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        let mut cell = if r.is_empty() {
            1.0
        } else {
            let k = (r.len() * 9 / 10).min(r.len() - 1);
            *r.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
        };
        let mut lo = [0.0; D];
        let mut hi = [0.0; D];
        for k in 0..D {
            lo[k] = f64::INFINITY;
            hi[k] = f64::NEG_INFINITY;
        }
        for p in x {
            for k in 0..D {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut periodic = [false; D];
        for k in 0..D {
            if let Some((a, b)) = domain.periodic[k] {
                periodic[k] = true;
                lo[k] = a;
                hi[k] = b;
            }
        }
        // Keep the number of cells O(N): coarsen if a sparse set would need too many.
        let max_cells = (4 * n).max(64) as f64;
        loop {
            let total: f64 = (0..D).map(|k| ((hi[k] - lo[k]) / cell).floor() + 1.0).product();
            if total <= max_cells {
                break;
            }
            cell *= 1.26;
        }
        let mut dims = [1usize; D];
        let mut cellv = [cell; D];
        let mut inv = [0.0; D];
        for k in 0..D {
            let ext = hi[k] - lo[k];
            if periodic[k] {
                // Whole cells tile the period exactly.
                dims[k] = ((ext / cell).floor() as usize).max(1);
                cellv[k] = ext / dims[k] as f64;
            } else {
                dims[k] = ((ext / cell).floor() as usize) + 1;
            }
            inv[k] = 1.0 / cellv[k];
        }
        let mut grid = Self {
            lo,
            inv_cell: inv,
            cell: cellv,
            dims,
            periodic,
            start: Vec::new(),
            sorted: Vec::new(),
        };
        let ncell: usize = dims.iter().product();
        let cells: Vec<u32> = x.iter().map(|p| grid.flat(&grid.coords(p)) as u32).collect();
        let mut start = vec![0u32; ncell + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start[..ncell].to_vec();
        let mut sorted = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        grid.start = start;
        grid.sorted = sorted;
        grid
    }

    #[inline]
    fn coords(&self, p: &Vect<D>) -> [usize; D] {
        let mut c = [0usize; D];
        for k in 0..D {
            let f = ((p[k] - self.lo[k]) * self.inv_cell[k]).floor();
            let f = if f.is_finite() { f as i64 } else { 0 };
            c[k] = f.clamp(0, self.dims[k] as i64 - 1) as usize;
        }
        c
    }

    #[inline]
    fn flat(&self, c: &[usize; D]) -> usize {
        let mut idx = 0;
        for k in (0..D).rev() {
            idx = idx * self.dims[k] + c[k];
        }
        idx
    }

    /// Append to `out` every `j` in the support of particle `i`.
    fn query(
        &self,
        i: usize,
        x: &[Vect<D>],
        metric: &Mat<D>,
        radius: f64,
        domain: &Domain<D>,
        out: &mut Vec<u32>,
    ) {
        let xi = &x[i];
        let c = self.coords(xi);
        // Cell ranges per axis. One extra cell of margin on open axes covers particles
        // clamped into the edge cells and rounding at cell faces.
        let mut lo = [0i64; D];
        let mut hi = [0i64; D];
        for k in 0..D {
            let reach = (radius * self.inv_cell[k]).ceil() as i64 + 1;
            let reach = if radius.is_finite() {
                reach
            } else {
                self.dims[k] as i64
            };
            if self.periodic[k] && 2 * reach + 1 >= self.dims[k] as i64 {
                lo[k] = 0;
                hi[k] = self.dims[k] as i64 - 1;
            } else if self.periodic[k] {
                lo[k] = c[k] as i64 - reach;
                hi[k] = c[k] as i64 + reach;
            } else {
                lo[k] = (c[k] as i64 - reach).max(0);
                hi[k] = (c[k] as i64 + reach).min(self.dims[k] as i64 - 1);
            }
        }
        let _ = self.cell;
        let mut cur = lo;
        loop {
            let mut cc = [0usize; D];
            for k in 0..D {
                cc[k] = cur[k].rem_euclid(self.dims[k] as i64) as usize;
            }
            let f = self.flat(&cc);
            for &j in &self.sorted[self.start[f] as usize..self.start[f + 1] as usize] {
                let d = domain.delta(xi, &x[j as usize]);
                if in_support(&d, metric) {
                    out.push(j);
                }
            }
            // Odometer increment over the D-dimensional cell range.
            let mut k = 0;
            loop {
                if k == D {
                    return;
                }
                cur[k] += 1;
                if cur[k] <= hi[k] {
                    break;
                }
                cur[k] = lo[k];
                k += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{CubicSpline, TensorKernel};
    use crate::smoothing::search_radius;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_set<const D: usize>(
        rng: &mut ChaCha8Rng,
        n: usize,
        aniso: bool,
    ) -> (Vec<Vect<D>>, Vec<Mat<D>>) {
        let x: Vec<Vect<D>> = (0..n)
            .map(|_| Vect::<D>::from_fn(|_, _| rng.random_range(0.0..10.0)))
            .collect();
        let g: Vec<Mat<D>> = (0..n)
            .map(|_| {
                if aniso {
                    let a = Mat::<D>::from_fn(|_, _| rng.random_range(-0.6..0.6));
                    (a + Mat::<D>::identity()) * rng.random_range(0.4..1.5)
                } else {
                    Mat::<D>::identity() * rng.random_range(0.5..1.2)
                }
            })
            .collect();
        (x, g)
    }

    fn check_against_brute_force<const D: usize>(x: &[Vect<D>], g: &[Mat<D>], domain: &Domain<D>) {
        let k = CubicSpline;
        let metric: Vec<Mat<D>> = g.iter().map(|g| TensorKernel::new(&k, g).metric).collect();
        let radius: Vec<f64> = g.iter().map(search_radius).collect();
        let nl = NeighbourList::build(x, &metric, &radius, domain);
        let bf = NeighbourList::brute_force(x, &metric, domain);
        for i in 0..x.len() {
            assert_eq!(nl.of(i), &bf[i][..], "D={D} particle {i}");
            assert!(nl.of(i).contains(&(i as u32)), "self pair missing");
        }
        // Transpose holds exactly the pairs, grouped by neighbour, owners ascending.
        for n in 0..x.len() {
            let mut prev = None;
            for t in nl.t_offsets[n]..nl.t_offsets[n + 1] {
                let p = nl.t_pair[t] as usize;
                let i = nl.t_owner[t] as usize;
                assert_eq!(nl.j[p] as usize, n);
                assert!(p >= nl.offsets[i] && p < nl.offsets[i + 1]);
                assert!(prev.is_none_or(|q| q < i));
                prev = Some(i);
            }
        }
        assert_eq!(nl.t_pair.len(), nl.pairs());
    }

    #[test]
    fn cell_search_matches_brute_force_on_random_anisotropic_sets() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for aniso in [false, true] {
            let (x, g) = random_set::<1>(&mut rng, 300, aniso);
            check_against_brute_force(&x, &g, &Domain::open());
            let (x, g) = random_set::<2>(&mut rng, 600, aniso);
            check_against_brute_force(&x, &g, &Domain::open());
            let (x, g) = random_set::<3>(&mut rng, 900, aniso);
            check_against_brute_force(&x, &g, &Domain::open());
        }
    }

    #[test]
    fn cell_search_matches_brute_force_with_periodic_axes() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let (x, g) = random_set::<2>(&mut rng, 500, true);
        let d = Domain {
            periodic: [Some((0.0, 10.0)), None],
        };
        check_against_brute_force(&x, &g, &d);
        let (x, g) = random_set::<3>(&mut rng, 700, false);
        let d = Domain {
            periodic: [Some((0.0, 10.0)), Some((0.0, 10.0)), Some((0.0, 10.0))],
        };
        check_against_brute_force(&x, &g, &d);
    }

    #[test]
    fn particles_exactly_on_the_support_boundary_are_excluded_like_brute_force() {
        // A lattice of spacing 1 with h = 0.5: neighbours at distance exactly 2h = 1 lie on
        // the boundary (q = 2 exactly) and are excluded by both searches.
        let mut x = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                x.push(Vect::<2>::new(i as f64, j as f64));
            }
        }
        let g = vec![Mat::<2>::identity() / 0.5; x.len()];
        check_against_brute_force(&x, &g, &Domain::open());
        let k = CubicSpline;
        let metric: Vec<Mat<2>> = g.iter().map(|g| TensorKernel::new(&k, g).metric).collect();
        let radius: Vec<f64> = g.iter().map(search_radius).collect();
        let nl = NeighbourList::build(&x, &metric, &radius, &Domain::open());
        assert_eq!(nl.count(13), 1, "only itself: neighbours sit on q = 2");
        // Slightly larger h admits the four axis neighbours.
        let g2 = vec![Mat::<2>::identity() / 0.5000001; x.len()];
        check_against_brute_force(&x, &g2, &Domain::open());
    }

    #[test]
    fn result_is_independent_of_thread_count() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let (x, g) = random_set::<3>(&mut rng, 3000, true);
        let k = CubicSpline;
        let metric: Vec<Mat<3>> = g.iter().map(|g| TensorKernel::new(&k, g).metric).collect();
        let radius: Vec<f64> = g.iter().map(search_radius).collect();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| NeighbourList::build(&x, &metric, &radius, &Domain::open()));
        let b = two.install(|| NeighbourList::build(&x, &metric, &radius, &Domain::open()));
        assert_eq!(a.offsets, b.offsets);
        assert_eq!(a.j, b.j);
        assert_eq!(a.t_pair, b.t_pair);
    }
}
