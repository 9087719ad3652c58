//! Neighbour search with per-particle ellipsoidal supports (METHOD.md §4).
//!
//! The *gather* list of particle `i` holds every `j` with `|G_i (x_j - x_i)| < 2`, `i` itself
//! included, in increasing order of `j`. The *transposed* lists (for each `n`, every `i` whose
//! support holds `n`) are what the adjoint force (`operator::apply_transpose`) sums over.
//!
//! A cell-linked list (counting sort into cells, O(N) build) serves the queries. Cells are
//! numbered with axis 0 fastest, so each row of cells along axis 0 is one contiguous run of
//! particles (positions copied into that order, by axis). A query walks the rows crossing
//! the bounding box of its support ellipsoid, trims each row to the ellipsoid's chord
//! (a conservative bound from the ellipsoid's Schur complement), and tests the candidates of
//! each row in one vectorisable pass. Cell edges are fixed fractions of a high quantile of
//! the search radii (short along axis 0, where a row costs nothing extra, long across), so a
//! few very anisotropic kernels do not coarsen the grid for all. Work is split into fixed-size
//! chunks of particles and the transpose into fixed owner bands, so the result is independent
//! of the number of threads.

use rayon::prelude::*;

use crate::domain::Domain;
use crate::linalg::{Mat, Vect};

/// Particles per parallel work item (fixed: results never depend on the thread count).
const CHUNK: usize = 512;

/// Gather lists and their transpose, in compressed-row form (serialisable: the hourglass
/// control's reference lists go into checkpoints).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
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
    /// Scratch of the transpose (per-band counts).
    #[serde(skip)]
    t_fill: Vec<Vec<u32>>,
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
        self.rebuild_gather(x, metric, radius, domain);
        self.build_transpose();
    }

    /// The gather lists only (`offsets`, `j`); the transposed lists are left empty.
    fn rebuild_gather<const D: usize>(
        &mut self,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        radius: &[f64],
        domain: &Domain<D>,
    ) {
        let n = x.len();
        assert_eq!(metric.len(), n);
        assert_eq!(radius.len(), n);
        self.t_offsets.clear();
        self.t_pair.clear();
        self.t_owner.clear();
        if n == 0 {
            self.offsets.clear();
            self.j.clear();
            self.offsets.push(0);
            return;
        }
        let grid = CellGrid::new(x, radius, domain);
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| grid.query_chunk_dispatch(c * CHUNK, ((c + 1) * CHUNK).min(n), x, metric, domain))
            .collect();
        self.assemble(&chunks);
    }

    /// Gather lists from per-chunk `(counts, neighbours)` (chunks of `CHUNK` particles in
    /// order).
    fn assemble(&mut self, chunks: &[(Vec<u32>, Vec<u32>)]) {
        let n: usize = chunks.iter().map(|c| c.0.len()).sum();
        self.offsets.clear();
        self.offsets.reserve(n + 1);
        self.offsets.push(0);
        let mut total = 0;
        for (counts, _) in chunks {
            for &c in counts {
                total += c as usize;
                self.offsets.push(total);
            }
        }
        assert!(total <= u32::MAX as usize, "more than 2^32 neighbour pairs");
        // Copy the chunks into place in parallel (disjoint slices).
        resize_for_overwrite(&mut self.j, total);
        let mut rest: &mut [u32] = &mut self.j;
        let mut parts = Vec::with_capacity(chunks.len());
        for (_, js) in chunks {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(js.len());
            parts.push((head, js));
            rest = tail;
        }
        parts
            .into_par_iter()
            .for_each(|(dst, src)| dst.copy_from_slice(src));
    }

    /// Rebuild the transposed lists from `offsets` and `j` (after editing the gather lists,
    /// e.g. filtering them by body).
    pub fn rebuild_transpose(&mut self) {
        self.build_transpose();
    }

    /// Counting sort of the pairs by neighbour index: within each `n`, owners ascend.
    ///
    /// Parallel and deterministic: the owners are split into `BANDS` fixed bands; each band
    /// counts its pairs per neighbour, the counts give every band its own run of slots inside
    /// each neighbour's segment (bands in owner order), and the bands then fill their slots
    /// concurrently. The result is exactly the sequential counting sort's.
    fn build_transpose(&mut self) {
        let n = self.len();
        let np = self.j.len();
        assert!(np <= u32::MAX as usize, "more than 2^32 neighbour pairs");
        self.t_offsets.clear();
        self.t_offsets.resize(n + 1, 0);
        resize_for_overwrite(&mut self.t_pair, np);
        resize_for_overwrite(&mut self.t_owner, np);
        if n == 0 {
            return;
        }
        let bands = BANDS.min(n);
        let band = |b: usize| (b * n / bands, (b + 1) * n / bands);
        let offsets = &self.offsets;
        let js = &self.j;
        // Per-band counts of each neighbour index (buffers kept between builds: fresh ones
        // would fault in their pages every time).
        let mut fill = std::mem::take(&mut self.t_fill);
        fill.resize_with(bands, Vec::new);
        fill.truncate(bands);
        fill.par_iter_mut().enumerate().for_each(|(b, h)| {
            let (lo, hi) = band(b);
            h.clear();
            h.resize(n, 0);
            for &j in &js[offsets[lo]..offsets[hi]] {
                h[j as usize] += 1;
            }
        });
        // Exclusive prefix over (neighbour, band): segment starts, and each band's first slot.
        let mut acc = 0u32;
        for j in 0..n {
            self.t_offsets[j] = acc as usize;
            for f in fill.iter_mut() {
                let c = f[j];
                f[j] = acc;
                acc += c;
            }
        }
        self.t_offsets[n] = acc as usize;
        debug_assert_eq!(acc as usize, np);
        let t_pair = SharedOut::new(&mut self.t_pair);
        let t_owner = SharedOut::new(&mut self.t_owner);
        fill.par_iter_mut().enumerate().for_each(|(b, f)| {
            let (lo, hi) = band(b);
            for i in lo..hi {
                for (p, &j) in (offsets[i]..offsets[i + 1]).zip(&js[offsets[i]..offsets[i + 1]]) {
                    let slot = &mut f[j as usize];
                    // SAFETY: `*slot` runs over this band's own slots of neighbour `j`
                    // (`hist` of them, from the exclusive prefix above), disjoint from every
                    // other band's and below `np`; each slot is written exactly once.
                    unsafe {
                        t_pair.write(*slot as usize, p as u32);
                        t_owner.write(*slot as usize, i as u32);
                    }
                    *slot += 1;
                }
            }
        });
        self.t_fill = fill;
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

/// Candidate lists kept over several steps (a Verlet "skin"), so that the cell search does
/// not run every step.
///
/// A search with every support enlarged by `1 + skin` (`|G_i r| < 2 (1 + skin)`) gives each
/// particle a candidate list; at later steps the gather lists are the candidates filtered
/// with the current positions and metrics by the same predicate as `brute_force`, in the
/// same (increasing) order, so they are exactly the lists a fresh search would give. The
/// candidates stay valid while, for every particle `i`,
///
/// `2 sqrt(Lambda_i) + sigma_max(G0_i) (|d_i - c| + max_k |d_k - c|) < 2 (1 + skin)`,
///
/// with `Lambda_i >= lambda_max(M_i^{-1} M0_i)` (a Gershgorin bound; `M = G^T G` now, `M0`
/// at the search), `d` the displacements since the search and `c` the centre of their
/// bounding box: then `|G_i r| < 2` implies `|G0_i r0| <= sqrt(Lambda_i) |G_i r| +
/// sigma_max(G0_i) |r - r0| < 2 (1 + skin)`, so every current neighbour is a candidate.
/// When the bound fails (or after the particles are reordered) the search runs again.
#[derive(Clone, Debug, Default)]
pub struct VerletLists<const D: usize> {
    /// Relative enlargement of the supports for the candidate search (0: search every
    /// update).
    pub skin: f64,
    cand: NeighbourList,
    x0: Vec<Vect<D>>,
    metric0: Vec<Mat<D>>,
    /// `sigma_max(G0_i) = sqrt(lambda_max(M0_i))` at the search.
    smax0: Vec<f64>,
    scaled_metric: Vec<Mat<D>>,
    scaled_radius: Vec<f64>,
    /// Scratch of the validity bound: displacements since the search and `|d_i - c|`.
    disp: Vec<Vect<D>>,
    dist: Vec<f64>,
    /// Filter output (see `filter`) and the offsets it gives.
    buf: Vec<u32>,
    cnt: Vec<u32>,
    offsets: Vec<usize>,
    valid: bool,
    /// Candidate searches run.
    pub searches: u64,
    /// Updates served from stored candidates.
    pub reuses: u64,
    /// Updates whose filtered lists equalled the previous ones (transpose kept).
    pub unchanged: u64,
}

/// Safety factor on the validity bound (round-off in the scaled metric and in `q^2`).
const SKIN_SAFETY: f64 = 1.0 - 1e-9;

impl<const D: usize> VerletLists<D> {
    /// Lists with the given skin (`skin >= 0`).
    pub fn new(skin: f64) -> Self {
        Self {
            skin: skin.max(0.0),
            ..Default::default()
        }
    }

    /// Forget the candidates (call after reordering the particles).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Gather lists at positions `x`, metrics `metric` and search radii `radius` into `out`
    /// (the transpose too if `transpose`), from the stored candidates if they are still
    /// valid, else after a new candidate search. Returns true if a search ran.
    pub fn update(
        &mut self,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        radius: &[f64],
        domain: &Domain<D>,
        out: &mut NeighbourList,
        transpose: bool,
    ) -> bool {
        if self.skin <= 0.0 {
            if transpose {
                out.rebuild(x, metric, radius, domain);
            } else {
                out.rebuild_gather(x, metric, radius, domain);
            }
            self.searches += 1;
            return true;
        }
        let searched = !self.covers(x, metric, radius, domain);
        if searched {
            self.search(x, metric, radius, domain);
        } else {
            self.reuses += 1;
        }
        let n = x.len();
        if domain.is_open() {
            self.filter(x, metric, |a, b| b - a);
        } else {
            self.filter(x, metric, |a, b| domain.delta(a, b));
        }
        // New offsets from the per-particle counts.
        let cand = &self.cand;
        self.offsets.clear();
        self.offsets.push(0);
        let mut acc = 0usize;
        for &c in &self.cnt {
            acc += c as usize;
            self.offsets.push(acc);
        }
        let same_offsets = !searched && out.offsets == self.offsets;
        let chunks = n.div_ceil(CHUNK);
        let (buf, offs) = (&self.buf, &self.offsets);
        // Chunk `c`'s pairs sit at `cand.offsets[lo]..` in `buf` and go to `offs[lo]..offs[hi]`.
        let region = |c: usize| {
            let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            let len = offs[hi] - offs[lo];
            (offs[lo], &buf[cand.offsets[lo]..cand.offsets[lo] + len])
        };
        if same_offsets
            && (!transpose || out.t_pair.len() == out.pairs())
            && (0..chunks).into_par_iter().all(|c| {
                let (start, src) = region(c);
                out.j[start..start + src.len()] == *src
            })
        {
            self.unchanged += 1;
            return searched;
        }
        let total = offs[n];
        assert!(total <= u32::MAX as usize, "more than 2^32 neighbour pairs");
        out.offsets.clone_from(offs);
        resize_for_overwrite(&mut out.j, total);
        let mut rest: &mut [u32] = &mut out.j;
        let mut parts = Vec::with_capacity(chunks);
        for c in 0..chunks {
            let (_, src) = region(c);
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(src.len());
            parts.push((head, src));
            rest = tail;
        }
        parts
            .into_par_iter()
            .for_each(|(dst, src)| dst.copy_from_slice(src));
        if transpose {
            out.build_transpose();
        } else {
            out.t_offsets.clear();
            out.t_pair.clear();
            out.t_owner.clear();
        }
        searched
    }

    /// Filter the candidates with the current positions and metrics into `buf` and `cnt`:
    /// the neighbours of chunk `c`'s particles, in order, fill `buf` from `cand.offsets[lo]`
    /// on (`lo` the chunk's first particle; each write lands at or before the candidate
    /// being read, so chunks stay disjoint), `cnt[i]` of them for particle `i`. `delta(x_i,
    /// x_j)` is the separation, as `Domain::delta` computes it.
    fn filter(
        &mut self,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        delta: impl Fn(&Vect<D>, &Vect<D>) -> Vect<D> + Sync,
    ) {
        let n = x.len();
        let cand = &self.cand;
        self.cnt.resize(n, 0);
        resize_for_overwrite(&mut self.buf, cand.pairs());
        // Split `buf` at chunk boundaries (disjoint slices, one per chunk).
        let mut rest: &mut [u32] = &mut self.buf;
        let mut parts = Vec::with_capacity(n.div_ceil(CHUNK));
        for (c, cnt) in self.cnt.chunks_mut(CHUNK).enumerate() {
            let (lo, hi) = (c * CHUNK, (c * CHUNK + cnt.len()));
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(cand.offsets[hi] - cand.offsets[lo]);
            parts.push((lo, cnt, head));
            rest = tail;
        }
        parts
            .into_par_iter()
            .for_each(|(lo, cnt, dst)| filter_chunk_dispatch(cand, x, metric, &delta, lo, cnt, dst));
    }

    /// A candidate search with the supports enlarged by `1 + skin`.
    fn search(&mut self, x: &[Vect<D>], metric: &[Mat<D>], radius: &[f64], domain: &Domain<D>) {
        let f = 1.0 + self.skin;
        self.scaled_metric.clear();
        self.scaled_metric.extend(metric.iter().map(|m| m / (f * f)));
        self.scaled_radius.clear();
        self.scaled_radius.extend(radius.iter().map(|r| r * f));
        self.cand
            .rebuild_gather(x, &self.scaled_metric, &self.scaled_radius, domain);
        self.x0.clear();
        self.x0.extend_from_slice(x);
        self.metric0.clear();
        self.metric0.extend_from_slice(metric);
        self.smax0.clear();
        self.smax0.par_extend(
            metric
                .par_iter()
                .map(|m| crate::linalg::sym_eigenvalues(m)[D - 1].sqrt()),
        );
        self.valid = true;
        self.searches += 1;
    }

    /// The validity bound of the stored candidates (see the type's documentation).
    fn covers(&mut self, x: &[Vect<D>], metric: &[Mat<D>], radius: &[f64], domain: &Domain<D>) -> bool {
        let n = x.len();
        if !self.valid || self.x0.len() != n || n == 0 {
            return false;
        }
        // Displacements since the search, once per particle (kept for the passes below).
        let x0 = &self.x0;
        self.disp.clear();
        self.disp
            .par_extend((0..n).into_par_iter().map(|i| domain.delta(&x0[i], &x[i])));
        let inf = Vect::<D>::repeat(f64::INFINITY);
        let (lo, hi) = self
            .disp
            .par_iter()
            .map(|d| (*d, *d))
            .reduce(|| (inf, -inf), |a, b| (a.0.inf(&b.0), a.1.sup(&b.1)));
        if !lo.iter().chain(hi.iter()).all(|v| v.is_finite()) {
            return false;
        }
        let c = (lo + hi) * 0.5;
        // `|d_i - c|`, used for `dmax` and again in the per-particle bound.
        self.dist.clear();
        self.dist.par_extend(self.disp.par_iter().map(|d| (d - c).norm()));
        let dmax = self.dist.par_iter().copied().reduce(|| 0.0, f64::max);
        let rmax = radius.par_iter().copied().reduce(|| 0.0, f64::max);
        for (lo, hi) in domain.periodic.iter().flatten() {
            // Keeps the nearest images of the current and stored separations consistent.
            if (rmax + 2.0 * dmax).partial_cmp(&(0.5 * (hi - lo))) != Some(std::cmp::Ordering::Less) {
                return false;
            }
        }
        let limit = 2.0 * (1.0 + self.skin) * SKIN_SAFETY;
        let (m0, smax0, dist) = (&self.metric0, &self.smax0, &self.dist);
        (0..n).into_par_iter().all(|i| {
            let Some(lam) = lambda_max_bound(&m0[i], &metric[i]) else {
                return false;
            };
            2.0 * lam.sqrt() + smax0[i] * (dist[i] + dmax) < limit
        })
    }
}

/// One chunk of `VerletLists::filter`, on the AVX2 code path where the CPU has it (the same
/// IEEE operations in the same order, so the same lists).
fn filter_chunk_dispatch<const D: usize, F: Fn(&Vect<D>, &Vect<D>) -> Vect<D>>(
    cand: &NeighbourList,
    x: &[Vect<D>],
    metric: &[Mat<D>],
    delta: &F,
    lo: usize,
    cnt: &mut [u32],
    dst: &mut [u32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { filter_chunk_avx2(cand, x, metric, delta, lo, cnt, dst) };
            return;
        }
    }
    filter_chunk(cand, x, metric, delta, lo, cnt, dst);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn filter_chunk_avx2<const D: usize, F: Fn(&Vect<D>, &Vect<D>) -> Vect<D>>(
    cand: &NeighbourList,
    x: &[Vect<D>],
    metric: &[Mat<D>],
    delta: &F,
    lo: usize,
    cnt: &mut [u32],
    dst: &mut [u32],
) {
    filter_chunk(cand, x, metric, delta, lo, cnt, dst);
}

/// Candidates per block of the filter: separations gathered by axis, then `q^2` of the block
/// in one loop over lanes (vectorised), then the branch-free compaction.
const FILTER_LANES: usize = 4;

#[inline(always)]
fn filter_chunk<const D: usize, F: Fn(&Vect<D>, &Vect<D>) -> Vect<D>>(
    cand: &NeighbourList,
    x: &[Vect<D>],
    metric: &[Mat<D>],
    delta: &F,
    lo: usize,
    cnt: &mut [u32],
    dst: &mut [u32],
) {
    let mut k = 0;
    for (ii, c) in cnt.iter_mut().enumerate() {
        let i = lo + ii;
        let (xi, mi) = (&x[i], &metric[i]);
        let start = k;
        let cands = cand.of(i);
        let mut blocks = cands.chunks_exact(FILTER_LANES);
        for blk in &mut blocks {
            let mut d = [[0.0; FILTER_LANES]; D];
            for (l, &j) in blk.iter().enumerate() {
                let r = delta(xi, &x[j as usize]);
                for a in 0..D {
                    d[a][l] = r[a];
                }
            }
            let q: [f64; FILTER_LANES] =
                std::array::from_fn(|l| q2_of(&std::array::from_fn(|a| d[a][l]), mi));
            for (l, &j) in blk.iter().enumerate() {
                // Branch-free compaction: always write, advance only on a hit.
                dst[k] = j;
                k += (q[l] < 4.0) as usize;
            }
        }
        for &j in blocks.remainder() {
            dst[k] = j;
            k += in_support(&delta(xi, &x[j as usize]), mi) as usize;
        }
        *c = (k - start) as u32;
    }
}

/// Upper bound (Gershgorin) of the largest eigenvalue of `M^{-1} M0`, from the symmetric
/// `C = L^{-1} M0 L^{-T}` with the Cholesky factor `M = L L^T`; `None` if `M` is not
/// positive definite or the bound is not finite.
fn lambda_max_bound<const D: usize>(m0: &Mat<D>, m: &Mat<D>) -> Option<f64> {
    let mut l = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..=i {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // Y = L^{-1} M0, then C = L^{-1} Y^T (= Y L^{-T}, since C is symmetric).
    let mut y = [[0.0; D]; D];
    for c in 0..D {
        for i in 0..D {
            let mut s = m0[(i, c)];
            for k in 0..i {
                s -= l[i][k] * y[k][c];
            }
            y[i][c] = s / l[i][i];
        }
    }
    let mut cm = [[0.0; D]; D];
    for c in 0..D {
        for i in 0..D {
            let mut s = y[c][i];
            for k in 0..i {
                s -= l[i][k] * cm[k][c];
            }
            cm[i][c] = s / l[i][i];
        }
    }
    let mut b = 0.0f64;
    for i in 0..D {
        let mut r = cm[i][i];
        for j in 0..D {
            if j != i {
                r += cm[i][j].abs();
            }
        }
        b = b.max(r);
    }
    b.is_finite().then_some(b)
}

/// Resize `v` to `len` where every element is about to be overwritten: a fresh zeroed
/// allocation (lazily mapped pages) when it must grow, else a truncation or a zeroed tail.
fn resize_for_overwrite(v: &mut Vec<u32>, len: usize) {
    if v.capacity() < len {
        *v = vec![0; len];
    } else {
        v.resize(len, 0);
    }
}

/// Owner bands of the parallel transpose (fixed: the result never depends on the thread
/// count).
const BANDS: usize = 8;

/// A `u32` output slice written at disjoint indices from several threads.
#[derive(Clone, Copy)]
struct SharedOut {
    ptr: *mut u32,
    len: usize,
}

// SAFETY: used only for writes to disjoint indices (see `build_transpose`).
unsafe impl Send for SharedOut {}
// SAFETY: as for `Send`: threads sharing it write only to disjoint indices.
unsafe impl Sync for SharedOut {}

impl SharedOut {
    fn new(v: &mut [u32]) -> Self {
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// # Safety
    /// No other thread reads or writes index `k` while the slice is shared.
    #[inline(always)]
    unsafe fn write(&self, k: usize, value: u32) {
        assert!(k < self.len);
        // SAFETY: in bounds (checked); exclusive per the caller's contract.
        unsafe { *self.ptr.add(k) = value };
    }
}

/// The support predicate `|G r|^2 = r^T G^T G r < 4`, shared by the grid and brute force.
#[inline(always)]
pub fn in_support<const D: usize>(d: &Vect<D>, metric: &Mat<D>) -> bool {
    q2_of(&std::array::from_fn(|k| d[k]), metric) < 4.0
}

/// `d^T M d` with nalgebra's association (`(M d)_a = (M_a0 d_0 + M_a1 d_1) + M_a2 d_2`,
/// `d . y = (d_0 y_0 + d_1 y_1) + d_2 y_2`), so that it agrees bit for bit with
/// `TensorKernel::q2`; written out so the candidate loops compile to straight-line code.
#[inline(always)]
fn q2_of<const D: usize>(d: &[f64; D], m: &Mat<D>) -> f64 {
    match D {
        1 => d[0] * (m[(0, 0)] * d[0]),
        2 => {
            let y0 = m[(0, 0)] * d[0] + m[(0, 1)] * d[1];
            let y1 = m[(1, 0)] * d[0] + m[(1, 1)] * d[1];
            d[0] * y0 + d[1] * y1
        }
        3 => {
            let y0 = m[(0, 0)] * d[0] + m[(0, 1)] * d[1] + m[(0, 2)] * d[2];
            let y1 = m[(1, 0)] * d[0] + m[(1, 1)] * d[1] + m[(1, 2)] * d[2];
            let y2 = m[(2, 0)] * d[0] + m[(2, 1)] * d[1] + m[(2, 2)] * d[2];
            d[0] * y0 + d[1] * y1 + d[2] * y2
        }
        _ => {
            let v = Vect::<D>::from_fn(|k, _| d[k]);
            v.dot(&(m * v))
        }
    }
}

/// `q[k] = d_k^T M d_k` for the candidates `d_k = (pos[a][k] - xi[a])_a` (structure of
/// arrays: `pos` holds axis `a` at `a * stride..`), in a loop the compiler vectorises.
#[inline(always)]
fn q2_batch<const D: usize>(
    pos: &[f64],
    stride: usize,
    from: usize,
    xi: &[f64; D],
    m: &Mat<D>,
    q: &mut [f64],
) {
    let len = q.len();
    let axis = |a: usize| &pos[a * stride + from..a * stride + from + len];
    match D {
        2 => {
            for ((q, &x), &y) in q.iter_mut().zip(axis(0)).zip(axis(1)) {
                *q = q2_of(&std::array::from_fn(|a| [x, y][a] - xi[a]), m);
            }
        }
        3 => {
            for (((q, &x), &y), &z) in q.iter_mut().zip(axis(0)).zip(axis(1)).zip(axis(2)) {
                *q = q2_of(&std::array::from_fn(|a| [x, y, z][a] - xi[a]), m);
            }
        }
        _ => {
            for (k, q) in q.iter_mut().enumerate() {
                *q = q2_of(&std::array::from_fn(|a| pos[a * stride + from + k] - xi[a]), m);
            }
        }
    }
}

/// Cell edge along axis 0 (the contiguous axis of a row of cells), in units of the reference
/// search radius.
const AXIAL_CELL: f64 = 0.15;
/// Cell edge along the other axes, in units of the reference search radius.
const TRANSVERSE_CELL: f64 = 1.0;
/// Relative safety margin of the cell bounds (round-off of the support predicate).
const MARGIN: f64 = 1e-8;

/// A uniform grid of cells over the bounding box (or the periodic interval) of the particles.
///
/// Cells are numbered with axis 0 fastest, so a row of cells along axis 0 is one contiguous
/// run of `sorted`: a query visits, per row of cells crossing the support ellipsoid, a
/// single slice, trimmed to the ellipsoid's extent on that row. Positions are copied into
/// cell order so the candidate loop streams through memory.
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
    /// `x[sorted[k]]` by axis (structure of arrays): axis `a` at `a * n..(a + 1) * n`.
    pos: Vec<f64>,
}

/// What a query needs of one particle's support ellipsoid `{d : d^T M d < 4}`.
struct Support<const D: usize> {
    /// Half-extent of the bounding box along each axis, `2 sqrt((M^-1)_kk)` (with margin).
    ext: [f64; D],
    /// `M_00`, and `M_0k` for the centre of each row's chord.
    m0: [f64; D],
    /// Smallest eigenvalue of the Schur complement `M_00 M_tt - m m^T` on the transverse
    /// axes (zero disables the per-row trimming).
    lam: f64,
}

impl<const D: usize> Support<D> {
    /// `None` if the support is not a bounded ellipsoid (degenerate or non-finite metric).
    fn new(m: &Mat<D>) -> Option<Self> {
        let inv = crate::linalg::inverse(m)?;
        let mut ext = [0.0; D];
        let mut m0 = [0.0; D];
        for k in 0..D {
            let v = inv[(k, k)];
            if !(v > 0.0 && v.is_finite()) {
                return None;
            }
            ext[k] = 2.0 * v.sqrt() * (1.0 + MARGIN);
            m0[k] = m[(0, k)];
        }
        let m00 = m[(0, 0)];
        if !(m00 > 0.0 && m00.is_finite()) {
            return None;
        }
        let lam = match D {
            1 => 0.0,
            2 => m00 * m[(1, 1)] - m[(0, 1)] * m[(0, 1)],
            _ => {
                let s11 = m00 * m[(1, 1)] - m[(0, 1)] * m[(0, 1)];
                let s22 = m00 * m[(2, 2)] - m[(0, 2)] * m[(0, 2)];
                let s12 = m00 * m[(1, 2)] - m[(0, 1)] * m[(0, 2)];
                let h = 0.5 * (s11 - s22);
                0.5 * (s11 + s22) - (h * h + s12 * s12).sqrt()
            }
        };
        // A lower bound with margin; an indefinite or non-finite value disables trimming.
        let lam = lam * (1.0 - 1e-6);
        let lam = if lam > 0.0 && lam.is_finite() { lam } else { 0.0 };
        Some(Self { ext, m0, lam })
    }
}

impl<const D: usize> CellGrid<D> {
    fn new(x: &[Vect<D>], radius: &[f64], domain: &Domain<D>) -> Self {
        let n = x.len();
        // Reference length: the 90th percentile of the radii (at least the median of a
        // near-uniform set), so a few long supports do not coarsen the grid.
        let mut r: Vec<f64> = radius
            .iter()
            .cloned()
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        let reference = if r.is_empty() {
            1.0
        } else {
            let k = (r.len() * 9 / 10).min(r.len() - 1);
            *r.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
        };
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for p in x {
            if p.iter().all(|v| v.is_finite()) {
                for k in 0..D {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let mut periodic = [false; D];
        for k in 0..D {
            if lo[k] > hi[k] {
                (lo[k], hi[k]) = (0.0, 0.0);
            }
            if let Some((a, b)) = domain.periodic[k] {
                periodic[k] = true;
                lo[k] = a;
                hi[k] = b;
            }
        }
        let mut cell = [reference * TRANSVERSE_CELL; D];
        cell[0] = reference * AXIAL_CELL;
        // Keep the number of cells O(N): coarsen if a sparse set would need too many.
        let max_cells = (4 * n).max(64) as f64;
        loop {
            let total: f64 = (0..D)
                .map(|k| ((hi[k] - lo[k]) / cell[k]).floor() + 1.0)
                .product();
            if total <= max_cells {
                break;
            }
            for c in cell.iter_mut() {
                *c *= 1.26;
            }
        }
        let mut dims = [1usize; D];
        let mut inv = [0.0; D];
        for k in 0..D {
            let ext = hi[k] - lo[k];
            if periodic[k] {
                // Whole cells tile the period exactly.
                dims[k] = ((ext / cell[k]).floor() as usize).max(1);
                cell[k] = ext / dims[k] as f64;
            } else {
                dims[k] = ((ext / cell[k]).floor() as usize) + 1;
            }
            inv[k] = 1.0 / cell[k];
        }
        let mut grid = Self {
            lo,
            inv_cell: inv,
            cell,
            dims,
            periodic,
            start: Vec::new(),
            sorted: Vec::new(),
            pos: Vec::new(),
        };
        let ncell: usize = dims.iter().product();
        let cells: Vec<u32> = x.par_iter().map(|p| grid.flat(&grid.coords(p)) as u32).collect();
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
        let mut pos = vec![0.0; D * n];
        pos.par_chunks_mut(n.max(1)).enumerate().for_each(|(a, p)| {
            for (p, &i) in p.iter_mut().zip(&sorted) {
                *p = x[i as usize][a];
            }
        });
        grid.pos = pos;
        grid.start = start;
        grid.sorted = sorted;
        grid
    }

    /// Cell coordinates of a position (periodic axes wrapped, open axes clamped).
    #[inline]
    fn coords(&self, p: &Vect<D>) -> [usize; D] {
        let mut c = [0usize; D];
        for k in 0..D {
            let f = (p[k] - self.lo[k]) * self.inv_cell[k];
            let f = if !f.is_finite() {
                0
            } else if self.periodic[k] {
                f.rem_euclid(self.dims[k] as f64) as i64
            } else {
                floor_i64(f)
            };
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

    /// Position of `p` relative to the grid origin along axis `k`, wrapped into the period
    /// on periodic axes.
    #[inline]
    fn local(&self, p: f64, k: usize) -> f64 {
        let r = p - self.lo[k];
        if self.periodic[k] {
            r.rem_euclid(self.dims[k] as f64 * self.cell[k])
        } else {
            r
        }
    }

    /// Cell range `[a, b]` (unwrapped on periodic axes) covering `[u - e, u + e]` on axis `k`
    /// (`u` a local coordinate, `e` finite), and whether it covers the whole periodic axis.
    #[inline]
    fn range(&self, u: f64, e: f64, k: usize) -> (i64, i64, bool) {
        let a = floor_i64((u - e) * self.inv_cell[k]);
        let b = floor_i64((u + e) * self.inv_cell[k]);
        let dims = self.dims[k] as i64;
        if self.periodic[k] {
            if b.saturating_sub(a) >= dims - 1 {
                return (0, dims - 1, true);
            }
            (a, b, false)
        } else {
            (a.clamp(0, dims), b.min(dims - 1), false)
        }
    }

    /// The sorted gather lists of particles `lo..hi`: their counts and concatenation. Uses
    /// the AVX2 code path where the CPU has it (the same IEEE operations, so the same lists).
    fn query_chunk_dispatch(
        &self,
        lo: usize,
        hi: usize,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        domain: &Domain<D>,
    ) -> (Vec<u32>, Vec<u32>) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { self.query_chunk_avx2(lo, hi, x, metric, domain) };
            }
        }
        self.query_chunk(lo, hi, x, metric, domain)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn query_chunk_avx2(
        &self,
        lo: usize,
        hi: usize,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        domain: &Domain<D>,
    ) -> (Vec<u32>, Vec<u32>) {
        self.query_chunk(lo, hi, x, metric, domain)
    }

    #[inline(always)]
    fn query_chunk(
        &self,
        lo: usize,
        hi: usize,
        x: &[Vect<D>],
        metric: &[Mat<D>],
        domain: &Domain<D>,
    ) -> (Vec<u32>, Vec<u32>) {
        let mut counts = Vec::with_capacity(hi - lo);
        let mut js = Vec::with_capacity((hi - lo) * 32);
        let mut sc = Scratch::default();
        for i in lo..hi {
            let len = self.query(i, x, &metric[i], domain, &mut sc);
            let found = &mut sc.out[..len];
            found.sort_unstable();
            js.extend_from_slice(found);
            counts.push(len as u32);
        }
        (counts, js)
    }

    /// Write into `sc.out[..len]` every `j` in the support of particle `i` (unsorted) and
    /// return `len`.
    #[inline(always)]
    fn query(&self, i: usize, x: &[Vect<D>], metric: &Mat<D>, domain: &Domain<D>, sc: &mut Scratch) -> usize {
        let xi = x[i];
        // A non-finite position has no neighbour (not even itself) in the brute-force
        // predicate either.
        if !xi.iter().all(|v| v.is_finite()) {
            return 0;
        }
        let mut u = [0.0; D];
        for k in 0..D {
            u[k] = self.local(xi[k], k);
        }
        let sup = Support::new(metric);
        // Per-axis cell ranges of the bounding box (the whole axis for an unbounded support).
        let mut lo = [0i64; D];
        let mut hi = [0i64; D];
        let mut trim = sup.as_ref().is_some_and(|s| s.lam > 0.0);
        for k in 0..D {
            let (a, b, full) = match &sup {
                Some(s) => self.range(u[k], s.ext[k], k),
                None => (0, self.dims[k] as i64 - 1, true),
            };
            lo[k] = a;
            hi[k] = b;
            if full {
                trim = false;
            }
            if a > b {
                return 0;
            }
        }
        // Row trimming data: per transverse axis and cell of its range, over the cell's
        // interval `[a, b]` of displacements: the squared distance from 0, and the least
        // and greatest `M_0k d_k`.
        let mut base = [0usize; D];
        let (mut inv_m00, mut t0, mut lam, mut e0) = (0.0, 0.0, 0.0, 0.0);
        if let (true, Some(s)) = (trim, &sup) {
            sc.rows.clear();
            for k in 1..D {
                base[k] = sc.rows.len();
                let slack = MARGIN * self.cell[k];
                for c in lo[k]..=hi[k] {
                    let a = c as f64 * self.cell[k] - u[k] - slack;
                    let b = (c + 1) as f64 * self.cell[k] - u[k] + slack;
                    let dk = if a > 0.0 {
                        a
                    } else if b < 0.0 {
                        -b
                    } else {
                        0.0
                    };
                    let (p, q) = (s.m0[k] * a, s.m0[k] * b);
                    sc.rows.push([dk * dk, p.min(q), p.max(q)]);
                }
            }
            inv_m00 = 1.0 / s.m0[0];
            t0 = 4.0 * s.m0[0] * (1.0 + MARGIN);
            lam = s.lam;
            e0 = s.ext[0];
        }
        let slack0 = MARGIN * self.cell[0];
        let d0 = self.dims[0] as i64;
        // First the candidate slices of every row (no data-dependent branch waits on the
        // cell table), then one pass over them.
        sc.segs.clear();
        let mut total = 0;
        // Odometer over the transverse axes 1..D; one row (a slice along axis 0) per step.
        let mut cur = lo;
        'rows: loop {
            // The axis-0 cell range of this row: over the row's transverse box, the distance
            // from the centre bounds the Schur form (the chord's half-width), the linear
            // terms bound the chord's centre.
            let (mut a0, mut b0) = (lo[0], hi[0]);
            if trim {
                let (mut dist2, mut cmin, mut cmax) = (0.0, 0.0, 0.0);
                for k in 1..D {
                    let e = sc.rows[base[k] + (cur[k] - lo[k]) as usize];
                    dist2 += e[0];
                    cmin += e[1];
                    cmax += e[2];
                }
                let t = t0 - lam * dist2;
                // (t <= 0: no chord; the NaN from the square root empties the range.)
                let hw = t.sqrt() * inv_m00;
                let left = (-cmax * inv_m00 - hw).max(-e0);
                let right = (-cmin * inv_m00 + hw).min(e0);
                a0 = a0.max(floor_i64((u[0] + left - slack0) * self.inv_cell[0]));
                b0 = b0.min(floor_i64((u[0] + right + slack0) * self.inv_cell[0]));
                if t <= 0.0 {
                    b0 = a0 - 1;
                }
            }
            if a0 <= b0 {
                let mut row_base = 0usize;
                for k in (1..D).rev() {
                    // Wrap (periodic axes only; a range never spans more than one period).
                    let dk = self.dims[k] as i64;
                    let w = if cur[k] < 0 {
                        cur[k] + dk
                    } else if cur[k] >= dk {
                        cur[k] - dk
                    } else {
                        cur[k]
                    };
                    row_base = row_base * self.dims[k] + w as usize;
                }
                row_base *= self.dims[0];
                // Up to two contiguous segments (a periodic axis 0 may wrap).
                let segs = if a0 < 0 {
                    [(a0 + d0, d0 - 1), (0, b0)]
                } else if b0 >= d0 {
                    [(a0, d0 - 1), (0, b0 - d0)]
                } else {
                    [(a0, b0), (1, 0)]
                };
                for (s0, s1) in segs {
                    if s0 <= s1 {
                        let from = self.start[row_base + s0 as usize];
                        let to = self.start[row_base + s1 as usize + 1];
                        total += (to - from) as usize;
                        sc.segs.push((from, to));
                    }
                }
            }
            // Odometer increment over the transverse cell ranges.
            let mut k = 1;
            loop {
                if k >= D {
                    break 'rows;
                }
                cur[k] += 1;
                if cur[k] <= hi[k] {
                    break;
                }
                cur[k] = lo[k];
                k += 1;
            }
        }
        if sc.out.len() < total {
            sc.out.resize(total, 0);
        }
        let out = &mut sc.out[..total];
        let mut len = 0;
        let n = self.sorted.len();
        let xi_a: [f64; D] = std::array::from_fn(|k| xi[k]);
        for &(from, to) in &sc.segs {
            let (from, to) = (from as usize, to as usize);
            if domain.is_open() {
                if sc.q.len() < to - from {
                    sc.q.resize(to - from, 0.0);
                }
                let q = &mut sc.q[..to - from];
                q2_batch(&self.pos, n, from, &xi_a, metric, q);
                for (&q, &j) in q.iter().zip(&self.sorted[from..to]) {
                    out[len] = j;
                    len += (q < 4.0) as usize;
                }
            } else {
                for &j in &self.sorted[from..to] {
                    out[len] = j;
                    len += in_support(&domain.delta(&xi, &x[j as usize]), metric) as usize;
                }
            }
        }
        len
    }
}

/// Scratch space of one worker's queries.
#[derive(Default)]
struct Scratch {
    /// Candidates found by the last query.
    out: Vec<u32>,
    /// Row trimming data of the last query.
    rows: Vec<[f64; 3]>,
    /// Candidate slices `sorted[from..to]` of the last query.
    segs: Vec<(u32, u32)>,
    /// `q^2` of the candidates of one slice.
    q: Vec<f64>,
}

/// `floor(v)` as an integer without a libm call (saturating; NaN gives 0).
#[inline(always)]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t - ((t as f64) > v) as i64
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

    /// Random motion and metric changes, step by step: the lists served by `VerletLists`
    /// are those of a fresh search (and of brute force) every time, candidates are reused
    /// and the validity bound does trigger new searches.
    fn verlet_run<const D: usize>(seed: u64, n: usize, aniso: bool, domain: &Domain<D>) -> (u64, u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut x, mut g) = random_set::<D>(&mut rng, n, aniso);
        let k = CubicSpline;
        let mut vl = VerletLists::<D>::new(0.15);
        let mut out = NeighbourList::default();
        // A smooth velocity field (shear plus rotation plus a few random kicks) and a slowly
        // stretching metric.
        let vel: Vec<Vect<D>> = x
            .iter()
            .map(|p| Vect::<D>::from_fn(|a, _| 0.001 * p[(a + 1) % D] + rng.random_range(-0.001..0.001)))
            .collect();
        for step in 0..40 {
            let metric: Vec<Mat<D>> = g.iter().map(|g| TensorKernel::new(&k, g).metric).collect();
            let radius: Vec<f64> = g.iter().map(search_radius).collect();
            vl.update(&x, &metric, &radius, domain, &mut out, true);
            let fresh = NeighbourList::build(&x, &metric, &radius, domain);
            assert_eq!(out.offsets, fresh.offsets, "D={D} step {step}");
            assert_eq!(out.j, fresh.j, "D={D} step {step}");
            assert_eq!(out.t_pair, fresh.t_pair, "D={D} step {step}");
            assert_eq!(out.t_owner, fresh.t_owner, "D={D} step {step}");
            if step % 10 == 0 {
                let bf = NeighbourList::brute_force(&x, &metric, domain);
                for i in 0..n {
                    assert_eq!(out.of(i), &bf[i][..], "D={D} step {step} particle {i}");
                }
            }
            for (p, v) in x.iter_mut().zip(&vel) {
                *p += v;
                domain.wrap(p);
            }
            let stretch = Mat::<D>::identity() + Mat::<D>::from_fn(|a, b| if a == b { 0.002 } else { 0.0 });
            for gi in g.iter_mut() {
                *gi *= stretch;
            }
        }
        (vl.searches, vl.reuses)
    }

    #[test]
    fn verlet_lists_equal_a_fresh_search_under_motion() {
        let (s2, r2) = verlet_run::<2>(21, 700, true, &Domain::open());
        let (s3, r3) = verlet_run::<3>(22, 900, true, &Domain::open());
        let per = Domain {
            periodic: [Some((0.0, 10.0)), None, Some((0.0, 10.0))],
        };
        let (sp, rp) = verlet_run::<3>(23, 900, false, &per);
        for (s, r) in [(s2, r2), (s3, r3), (sp, rp)] {
            assert!(r > 20, "candidates reused ({s} searches, {r} reuses)");
            assert!(
                s > 1,
                "the validity bound triggers new searches ({s} searches, {r} reuses)"
            );
        }
    }

    #[test]
    fn lambda_max_bound_is_an_upper_bound_and_tight_near_identity() {
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        for _ in 0..200 {
            let a = Mat::<3>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let m = a * a.transpose() + Mat::<3>::identity() * 0.1;
            let b = Mat::<3>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let m0 = b * b.transpose() + Mat::<3>::identity() * 0.1;
            let li = m.cholesky().unwrap().l().try_inverse().unwrap();
            let exact = crate::linalg::sym_eigen(&(li * m0 * li.transpose())).0.max();
            let bound = lambda_max_bound(&m0, &m).unwrap();
            assert!(bound >= exact * (1.0 - 1e-10), "{bound} < {exact}");
        }
        let m = Mat::<3>::new(2.0, 0.3, 0.1, 0.3, 1.0, 0.2, 0.1, 0.2, 1.5);
        let bound = lambda_max_bound(&(m * 1.01), &m).unwrap();
        assert!((bound - 1.01).abs() < 1e-12, "{bound}");
        assert!(lambda_max_bound(&m, &(-m)).is_none());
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
