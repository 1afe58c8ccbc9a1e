//! Average-linkage clustering cut at a distance, for a take's segments and for libraries of
//! a hundred thousand.
//!
//! - Up to `max_exact` segments: exact average linkage by the nearest-neighbour chain
//!   (`n^2 / 2` distances kept as `f32`, `O(n^2)` steps). Average linkage never merges
//!   below an earlier merge, so the merges at most the threshold are exactly the groups the
//!   greedy "merge the nearest two while within the threshold" would form.
//! - Beyond: an evenly spread sample of `max_exact` segments is clustered exactly; every
//!   other segment joins the kind whose centre is nearest when its average distance to
//!   (up to [`PROBES`] of) that kind's members is within the threshold, as average linkage
//!   would have joined it; the segments that fit no kind are clustered the same way, until
//!   none is left.

use super::distance;

/// Members of a kind a segment is compared with before joining it (sampled path).
pub const PROBES: usize = 32;

/// Group of each descriptor (arbitrary numbers; `None` descriptors alone in their group).
pub fn cluster(desc: &[Option<&[f32]>], threshold: f64, max_exact: usize) -> Vec<usize> {
    let n = desc.len();
    let mut label = vec![usize::MAX; n];
    let mut next = 0;
    let mut pending: Vec<usize> = (0..n).filter(|&i| desc[i].is_some()).collect();
    for i in (0..n).filter(|&i| desc[i].is_none()) {
        label[i] = next;
        next += 1;
    }
    let max_exact = max_exact.max(2);
    while !pending.is_empty() {
        if pending.len() <= max_exact {
            let local = exact(&pending.iter().map(|&i| desc[i].unwrap_or(&[])).collect::<Vec<_>>(), threshold);
            pending.iter().zip(&local).for_each(|(&i, &l)| label[i] = next + l);
            break;
        }
        let stride = pending.len().div_ceil(max_exact);
        let sample: Vec<usize> = pending.iter().copied().step_by(stride).collect();
        let rows: Vec<&[f32]> = sample.iter().map(|&i| desc[i].unwrap_or(&[])).collect();
        let local = exact(&rows, threshold);
        let groups = local.iter().max().map_or(0, |m| m + 1);
        let (centres, probes) = summaries(&rows, &local, groups);
        sample.iter().zip(&local).for_each(|(&i, &l)| label[i] = next + l);
        let mut rest = Vec::new();
        for &i in &pending {
            if label[i] != usize::MAX {
                continue;
            }
            let x = desc[i].unwrap_or(&[]);
            let near = centres.iter().map(|c| distance(x, c)).enumerate().min_by(|a, b| a.1.total_cmp(&b.1));
            let fits = near.map(|(g, _)| g).filter(|&g| {
                let p = &probes[g];
                p.iter().map(|&r| distance(x, rows[r])).sum::<f64>() / p.len() as f64 <= threshold
            });
            match fits {
                Some(g) => label[i] = next + g,
                None => rest.push(i),
            }
        }
        next += groups;
        pending = rest;
    }
    label
}

/// Each group's centre (mean descriptor) and up to [`PROBES`] of its members (rows).
fn summaries(rows: &[&[f32]], local: &[usize], groups: usize) -> (Vec<Vec<f32>>, Vec<Vec<usize>>) {
    let width = rows.first().map_or(0, |r| r.len());
    let mut sums = vec![vec![0f64; width]; groups];
    let mut count = vec![0usize; groups];
    let mut probes = vec![Vec::new(); groups];
    for (r, &g) in local.iter().enumerate() {
        sums[g].iter_mut().zip(rows[r]).for_each(|(s, &v)| *s += v as f64);
        count[g] += 1;
        probes[g].push(r);
    }
    // probes spread over the group rather than its first members
    for p in &mut probes {
        let step = p.len().div_ceil(PROBES);
        *p = p.iter().copied().step_by(step.max(1)).collect();
    }
    let centres = sums.iter().zip(&count).map(|(s, &c)| s.iter().map(|v| (v / c as f64) as f32).collect()).collect();
    (centres, probes)
}

/// Exact average linkage of `rows`, cut at `threshold`: group of each row, numbered by first
/// occurrence. Nearest-neighbour chain over the condensed distance matrix, updated at each
/// merge by Lance-Williams (the distance to a union is the size-weighted mean).
pub fn exact(rows: &[&[f32]], threshold: f64) -> Vec<usize> {
    let n = rows.len();
    if n < 2 {
        return vec![0; n];
    }
    let at = |i: usize, j: usize| -> usize {
        let (i, j) = if i < j { (i, j) } else { (j, i) };
        i * (2 * n - i - 1) / 2 + (j - i - 1)
    };
    let mut d = vec![0f32; n * (n - 1) / 2];
    for i in 0..n {
        for j in i + 1..n {
            d[at(i, j)] = distance(rows[i], rows[j]) as f32;
        }
    }
    let mut size = vec![1f32; n];
    let mut active: Vec<usize> = (0..n).collect();
    let mut chain: Vec<usize> = Vec::new();
    let mut parent: Vec<usize> = (0..n).collect();
    while active.len() > 1 {
        if chain.is_empty() {
            chain.push(active[0]);
        }
        let x = *chain.last().expect("chain has an element");
        let prev = chain.len().checked_sub(2).map(|k| chain[k]);
        // nearest active to x, preferring the previous link on a tie (keeps the chain finite)
        let mut best = prev.map(|p| (d[at(x, p)], p));
        for &y in &active {
            if y != x && best.is_none_or(|(v, _)| d[at(x, y)] < v) {
                best = Some((d[at(x, y)], y));
            }
        }
        let (v, y) = best.expect("two active groups");
        if Some(y) != prev {
            chain.push(y);
            continue;
        }
        chain.truncate(chain.len() - 2);
        if (v as f64) <= threshold {
            let (rx, ry) = (root(&mut parent, x), root(&mut parent, y));
            parent[ry] = rx;
        }
        // y joins x
        let (sx, sy) = (size[x], size[y]);
        active.retain(|&k| k != y);
        for &k in active.iter().filter(|&&k| k != x) {
            let nv = (sx * d[at(k, x)] + sy * d[at(k, y)]) / (sx + sy);
            d[at(k, x)] = nv;
        }
        size[x] = sx + sy;
    }
    let mut number = vec![usize::MAX; n];
    let mut next = 0;
    (0..n)
        .map(|i| {
            let r = root(&mut parent, i);
            if number[r] == usize::MAX {
                number[r] = next;
                next += 1;
            }
            number[r]
        })
        .collect()
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinds::adjusted_rand_index;

    /// The textbook algorithm, as a reference: merge the nearest two groups while they are
    /// within the threshold, distances by Lance-Williams in a full matrix.
    fn greedy(rows: &[&[f32]], threshold: f64) -> Vec<usize> {
        let n = rows.len();
        let mut d: Vec<f64> = (0..n * n).map(|k| distance(rows[k / n], rows[k % n])).collect();
        let mut size = vec![1.0; n];
        let mut alive = vec![true; n];
        let mut owner: Vec<usize> = (0..n).collect();
        loop {
            let mut best: Option<(f64, usize, usize)> = None;
            for i in (0..n).filter(|&i| alive[i]) {
                for j in (i + 1..n).filter(|&j| alive[j]) {
                    if d[i * n + j] <= threshold && best.is_none_or(|(v, _, _)| d[i * n + j] < v) {
                        best = Some((d[i * n + j], i, j));
                    }
                }
            }
            let Some((_, i, j)) = best else { break };
            for k in (0..n).filter(|&k| alive[k] && k != i && k != j) {
                let v = (size[i] * d[k * n + i] + size[j] * d[k * n + j]) / (size[i] + size[j]);
                d[k * n + i] = v;
                d[i * n + k] = v;
            }
            size[i] += size[j];
            alive[j] = false;
            owner.iter_mut().filter(|o| **o == j).for_each(|o| *o = i);
        }
        let mut number = vec![usize::MAX; n];
        let mut next = 0;
        owner
            .iter()
            .map(|&o| {
                if number[o] == usize::MAX {
                    number[o] = next;
                    next += 1;
                }
                number[o]
            })
            .collect()
    }

    /// Points around `centres` (a small deterministic generator: no ties in the distances).
    fn blobs(centres: usize, per: usize, spread: f32, seed: u64) -> Vec<Vec<f32>> {
        let mut s = seed;
        let mut rand = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f32 / (1u64 << 53) as f32 - 0.5
        };
        let c: Vec<Vec<f32>> = (0..centres).map(|_| (0..6).map(|_| 10.0 * rand()).collect()).collect();
        (0..centres * per).map(|k| c[k % centres].iter().map(|v| v + spread * rand()).collect()).collect()
    }

    #[test]
    fn the_chain_forms_the_groups_the_greedy_merging_forms() {
        for (seed, spread) in [(1, 0.5), (2, 2.0), (3, 6.0)] {
            let pts = blobs(5, 12, spread, seed);
            let rows: Vec<&[f32]> = pts.iter().map(Vec::as_slice).collect();
            for t in [0.1, 0.5, 1.0, 2.0, 4.0] {
                assert_eq!(exact(&rows, t), greedy(&rows, t), "seed {seed} threshold {t}");
            }
        }
    }

    #[test]
    fn the_sampled_path_agrees_with_the_exact_one() {
        let pts = blobs(12, 50, 0.4, 7);
        let desc: Vec<Option<&[f32]>> = pts.iter().map(|p| Some(p.as_slice())).collect();
        let whole = cluster(&desc, 1.0, usize::MAX);
        assert_eq!(whole.iter().max(), Some(&11), "twelve well separated blobs, twelve groups");
        let sampled = cluster(&desc, 1.0, 60);
        assert!(adjusted_rand_index(&whole, &sampled) > 0.99);
    }

    #[test]
    fn segments_without_a_descriptor_are_alone() {
        let desc = [Some(&[0.0f32][..]), None, Some(&[0.1][..]), None];
        let l = cluster(&desc, 1.0, 100);
        assert_eq!(l[0], l[2]);
        assert!(l[1] != l[3] && l[1] != l[0] && l[3] != l[0]);
    }
}
