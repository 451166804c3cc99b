//! The split of a parallel pass into pieces of unequal length.
//!
//! lithos's passes work in chunks whose bounds are data (`World`'s chunks of particles,
//! `Pairs`' chunks of pairs and the runs made of them), not multiples of a fixed length, so
//! rayon's `par_chunks_mut` cannot cut their arrays. `split_join` halves the range of pieces
//! and the arrays with it (`split`) and runs the halves with `rayon::join`, down to pieces of
//! at most `grain` items, which `leaf` takes in order: no allocation, and each item is
//! visited once, by one thread.

use std::ops::Range;

/// Calls `leaf(range, work)` for consecutive sub-ranges of `items` of at most `grain` items
/// each (at least one), in parallel; `split(work, lo, mid)` cuts the work of `lo..` at item
/// `mid` into that of `lo..mid` and `mid..`.
pub fn split_join<W, S, L>(items: Range<usize>, grain: usize, work: W, split: &S, leaf: &L)
where
    W: Send,
    S: Fn(W, usize, usize) -> (W, W) + Sync,
    L: Fn(Range<usize>, W) + Sync,
{
    if items.len() <= grain.max(1) {
        if !items.is_empty() {
            leaf(items, work);
        }
        return;
    }
    let mid = items.start + items.len() / 2;
    let (a, b) = split(work, items.start, mid);
    rayon::join(
        || split_join(items.start..mid, grain, a, split, leaf),
        || split_join(mid..items.end, grain, b, split, leaf),
    );
}

/// The bounds of consecutive chunks of `keys` (non-decreasing in each chunk's sense): a new
/// chunk where `chunk_of` changes and after every `max_len` items of one; `bounds[c]..
/// bounds[c + 1]` is chunk c.
pub fn cut(n: usize, max_len: usize, chunk_of: impl Fn(usize) -> usize, bounds: &mut Vec<u32>) {
    bounds.clear();
    let mut start = 0usize;
    let mut prev = usize::MAX;
    for k in 0..n {
        let c = chunk_of(k);
        if k == 0 || c != prev || k - start == max_len {
            bounds.push(k as u32);
            start = k;
        }
        prev = c;
    }
    bounds.push(n as u32);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Every item once, in leaves of at most `grain`, the work cut where the items are.
    #[test]
    fn every_item_once_in_small_leaves() {
        let bounds: Vec<usize> = [0, 3, 3, 10, 11, 40, 41, 42, 60].to_vec();
        let mut data = vec![0usize; 60];
        let leaves = AtomicUsize::new(0);
        for grain in [1, 2, 3, 100] {
            data.fill(0);
            leaves.store(0, Ordering::Relaxed);
            let n = bounds.len() - 1;
            split_join(
                0..n,
                grain,
                (&mut data[..], 0usize),
                &|(d, off): (&mut [usize], usize), lo, mid| {
                    let (a, b) = d.split_at_mut(bounds[mid] - bounds[lo]);
                    ((a, off), (b, off + bounds[mid] - bounds[lo]))
                },
                &|r: Range<usize>, (d, off): (&mut [usize], usize)| {
                    assert!(r.len() <= grain);
                    leaves.fetch_add(1, Ordering::Relaxed);
                    assert_eq!(off, bounds[r.start]);
                    for c in r {
                        for x in &mut d[bounds[c] - off..bounds[c + 1] - off] {
                            *x += c + 1;
                        }
                    }
                },
            );
            for c in 0..n {
                let piece = &data[bounds[c]..bounds[c + 1]];
                assert!(
                    piece.iter().all(|&x| x == c + 1),
                    "grain {grain}, chunk {c}"
                );
            }
            let l = leaves.load(Ordering::Relaxed);
            assert!(
                l >= n.div_ceil(grain) && l <= n,
                "grain {grain}: {l} leaves"
            );
        }
    }

    #[test]
    fn cut_at_changes_and_lengths() {
        let keys = [0, 0, 0, 0, 0, 1, 1, 3, 3, 3];
        let mut b = vec![];
        cut(keys.len(), 2, |k| keys[k], &mut b);
        assert_eq!(b, vec![0, 2, 4, 5, 7, 9, 10]);
        cut(keys.len(), 256, |k| keys[k], &mut b);
        assert_eq!(b, vec![0, 5, 7, 10]);
        cut(0, 256, |k| keys[k], &mut b);
        assert_eq!(b, vec![0]);
    }
}
