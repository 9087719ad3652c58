//! Space-filling-curve ordering (Morton / Z-order) so that particles close in space are close
//! in memory: the neighbour lists, pair arrays and their transpose then touch nearby memory.

use crate::linalg::Vect;

/// Spread the low 21 bits of `v` so that there are two zero bits between each (3D Morton).
#[inline]
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

/// Spread the low 32 bits of `v` with one zero bit between each (2D Morton).
#[inline]
fn spread2(v: u64) -> u64 {
    let mut x = v & 0xffff_ffff;
    x = (x | (x << 16)) & 0x0000ffff0000ffff;
    x = (x | (x << 8)) & 0x00ff00ff00ff00ff;
    x = (x | (x << 4)) & 0x0f0f0f0f0f0f0f0f;
    x = (x | (x << 2)) & 0x3333333333333333;
    x = (x | (x << 1)) & 0x5555555555555555;
    x
}

/// Morton key of every position, quantised on the bounding box.
pub fn morton_keys<const D: usize>(x: &[Vect<D>]) -> Vec<u64> {
    if x.is_empty() {
        return Vec::new();
    }
    let mut lo = x[0];
    let mut hi = x[0];
    for p in x {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    morton_keys_in(x, &lo, &hi)
}

/// Morton key of every position, quantised on the box `lo..hi` (positions outside it are
/// clamped to its faces): a decomposed run quantises every rank's particles on one box.
pub fn morton_keys_in<const D: usize>(x: &[Vect<D>], lo: &Vect<D>, hi: &Vect<D>) -> Vec<u64> {
    let bits: u32 = match D {
        1 => 63,
        2 => 31,
        _ => 21,
    };
    let cells = ((1u64 << bits) - 1) as f64;
    let ext = (hi - lo).map(|e| if e > 0.0 { e } else { 1.0 });
    x.iter()
        .map(|p| {
            let q = |k: usize| (((p[k] - lo[k]) / ext[k]) * cells).clamp(0.0, cells) as u64;
            match D {
                1 => q(0),
                2 => spread2(q(0)) | (spread2(q(1)) << 1),
                _ => spread3(q(0)) | (spread3(q(1)) << 1) | (spread3(q(2)) << 2),
            }
        })
        .collect()
}

/// The permutation that sorts positions along the Morton curve (ties by index, so the order
/// is deterministic). `perm[k]` is the old index of the particle placed at `k`.
pub fn morton_order<const D: usize>(x: &[Vect<D>]) -> Vec<usize> {
    order_of(&morton_keys(x))
}

/// [`morton_order`] with keys quantised on the box `lo..hi` ([`morton_keys_in`]).
pub fn morton_order_in<const D: usize>(x: &[Vect<D>], lo: &Vect<D>, hi: &Vect<D>) -> Vec<usize> {
    if x.is_empty() {
        return Vec::new();
    }
    order_of(&morton_keys_in(x, lo, hi))
}

/// The permutation sorting `keys`, ties by index.
fn order_of(keys: &[u64]) -> Vec<usize> {
    let mut perm: Vec<usize> = (0..keys.len()).collect();
    perm.sort_by_key(|&i| (keys[i], i));
    perm
}

/// Reorder `v` so that `v_new[k] = v_old[perm[k]]`.
pub fn apply_permutation<T: Clone>(v: &mut Vec<T>, perm: &[usize]) {
    debug_assert_eq!(v.len(), perm.len());
    let new: Vec<T> = perm.iter().map(|&i| v[i].clone()).collect();
    *v = new;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_order_is_a_permutation_and_groups_quadrants() {
        let mut x = Vec::new();
        for i in 0..8 {
            for j in 0..8 {
                x.push(Vect::<2>::new(i as f64, j as f64));
            }
        }
        let perm = morton_order(&x);
        let mut seen = perm.clone();
        seen.sort();
        assert_eq!(seen, (0..64).collect::<Vec<_>>());
        // The first 16 along the curve fill one 4x4 quadrant.
        for &k in &perm[..16] {
            assert!(x[k][0] < 4.0 && x[k][1] < 4.0);
        }
    }
}
