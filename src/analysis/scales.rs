//! Boundaries that carry their scale: the picks of several granularities joined into one set
//! whose levels nest.
//!
//! Each scale (an automatic window's octave around one central window, fine to coarse) picks
//! its own boundaries, and one of them, the **anchor** (the central scale, the default
//! granularity), is the reference the others are read against. Going from each scale to the
//! next finer one, every boundary is joined to the nearest unjoined boundary of the finer
//! scale within half its own minimum segment. Above the anchor, a boundary that finds no match
//! does not persist and is no boundary of its scale; below it, a boundary that finds none is
//! still one of the finer scale (which missed it). So a coarse boundary is always a fine one,
//! moving from coarse to fine only adds boundaries, and the anchor's boundaries are exactly its
//! own picks (what a live stream at that granularity finds). A boundary's **scale** is the
//! coarsest scale it reaches; it is placed where the anchor put it, or, below the anchor,
//! where the scale nearest the anchor that picked it put it.

/// One boundary as a scale picked it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pick {
    /// Analysis frame.
    pub frame: usize,
    /// The scale's averaged novelty there.
    pub novelty: f64,
    /// Its strength on that scale (prominence over height).
    pub strength: f64,
}

/// A boundary of the joined set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nested {
    /// Where it is placed, and its novelty and strength there.
    pub at: Pick,
    /// The coarsest scale (index, fine to coarse) it reaches.
    pub scale: usize,
    /// Its strength at that scale.
    pub scale_strength: f64,
}

/// Joins `picks` (one list per scale, fine to coarse, each in ascending frames) into one set
/// in ascending frames. `tolerance[j]` is how far (frames) a boundary of scale `j + 1` looks
/// for its match among those of scale `j`; `anchor` is the reference scale.
pub fn nest(picks: &[Vec<Pick>], tolerance: &[usize], anchor: usize) -> Vec<Nested> {
    // each chain: the pick of every scale that picked it (None where it was carried down)
    let mut chains: Vec<Vec<Option<Pick>>> = Vec::new();
    let scales = picks.len();
    // from the coarsest down: the chains reaching the current scale, by their frame there
    let mut current: Vec<(usize, usize)> = Vec::new(); // (frame at this scale, chain)
    for j in (0..scales).rev() {
        let mine = &picks[j];
        let mut taken = vec![false; mine.len()];
        let mut next: Vec<(usize, usize)> = Vec::with_capacity(mine.len() + current.len());
        if j + 1 < scales {
            let tol = tolerance.get(j).copied().unwrap_or(0);
            // the closest pairs first, so each coarser boundary gets its nearest free match
            let mut pairs: Vec<(usize, usize, usize)> = Vec::new();
            for (ci, &(f, _)) in current.iter().enumerate() {
                for (pi, p) in mine.iter().enumerate() {
                    let d = f.abs_diff(p.frame);
                    if d <= tol {
                        pairs.push((d, ci, pi));
                    }
                }
            }
            pairs.sort_unstable();
            let mut joined = vec![false; current.len()];
            for (_, ci, pi) in pairs {
                if !joined[ci] && !taken[pi] {
                    joined[ci] = true;
                    taken[pi] = true;
                    let chain = current[ci].1;
                    chains[chain][j] = Some(mine[pi]);
                    next.push((mine[pi].frame, chain));
                }
            }
            // below the anchor, carried down where this scale has no match; at or above it,
            // a boundary without one does not persist
            for (ci, &(f, chain)) in current.iter().enumerate() {
                if !joined[ci] {
                    if j < anchor {
                        next.push((f, chain));
                    } else {
                        chains[chain].iter_mut().for_each(|c| *c = None);
                    }
                }
            }
        }
        for (pi, p) in mine.iter().enumerate() {
            if !taken[pi] {
                let mut chain = vec![None; scales];
                chain[j] = Some(*p);
                chains.push(chain);
                next.push((p.frame, chains.len() - 1));
            }
        }
        next.sort_unstable();
        current = next;
    }
    let mut out: Vec<Nested> = chains
        .iter()
        .filter(|chain| chain.iter().any(Option::is_some))
        .map(|chain| {
            let scale = chain.iter().rposition(Option::is_some).unwrap_or(0);
            let top = chain[scale].expect("a chain starts with its own pick");
            // the anchor's pick, or the nearest scale's
            let at = (0..scales)
                .flat_map(|d| [anchor.checked_sub(d), Some(anchor + d)])
                .flatten()
                .filter(|&s| s < scales)
                .find_map(|s| chain[s])
                .unwrap_or(top);
            Nested { at, scale, scale_strength: top.strength }
        })
        .collect();
    out.sort_by_key(|n| n.at.frame);
    // two chains placed on one frame (a carried boundary on a finer one's frame) are one
    out.dedup_by(|later, first| {
        if later.at.frame == first.at.frame {
            if later.scale > first.scale {
                first.scale = later.scale;
                first.scale_strength = later.scale_strength;
            }
            true
        } else {
            false
        }
    });
    out
}

/// The boundaries of `nested` at scale `scale` or coarser.
pub fn at_scale(nested: &[Nested], scale: usize) -> Vec<Nested> {
    nested.iter().filter(|n| n.scale >= scale).copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picks(frames: &[usize], strength: f64) -> Vec<Pick> {
        frames.iter().map(|&frame| Pick { frame, novelty: frame as f64, strength }).collect()
    }

    #[test]
    fn scales_are_joined_nearest_first_carried_below_the_anchor_and_dropped_above() {
        // fine 10, 50, 52, 90; medium (the anchor) 51, 120; coarse 49, 200
        let p = [picks(&[10, 50, 52, 90], 0.1), picks(&[51, 120], 0.5), picks(&[49, 200], 0.9)];
        let n = nest(&p, &[5, 5], 1);
        let got: Vec<(usize, usize)> = n.iter().map(|n| (n.at.frame, n.scale)).collect();
        // 49 (coarse) joins 51 (medium), which joins 50 or 52: both 1 away, the first pair in
        // frame order (50) wins; 200 has no medium match: not a coarse boundary; 120 is
        // medium only, carried down to the fine scale; 10, 52 and 90 are fine only
        assert_eq!(got, vec![(10, 0), (51, 2), (52, 0), (90, 0), (120, 1)]);
        // placed by the anchor where it picked them, with its strength; the scale strength is
        // the coarsest pick's
        let b = n.iter().find(|b| b.at.frame == 51).unwrap();
        assert_eq!((b.at.strength, b.scale_strength), (0.5, 0.9));
        // the anchor's set is its own picks; every coarse boundary is a medium one, every
        // medium one a fine one
        assert_eq!(at_scale(&n, 1).iter().map(|b| b.at.frame).collect::<Vec<_>>(), vec![51, 120]);
        for s in 1..3 {
            let coarse: Vec<usize> = at_scale(&n, s).iter().map(|b| b.at.frame).collect();
            let finer: Vec<usize> = at_scale(&n, s - 1).iter().map(|b| b.at.frame).collect();
            assert!(coarse.iter().all(|f| finer.contains(f)), "{coarse:?} {finer:?}");
        }
        assert_eq!(at_scale(&n, 2).len(), 1);
    }

    #[test]
    fn below_the_anchor_a_boundary_is_placed_by_the_scale_nearest_it() {
        // four scales, anchor 2: picked at scales 0 (30) and 1 (31), not above
        let p = [picks(&[30], 0.2), picks(&[31], 0.4), vec![], vec![]];
        let n = nest(&p, &[5, 5, 5], 2);
        assert_eq!(n.len(), 1);
        assert_eq!((n[0].at.frame, n[0].scale, n[0].at.strength, n[0].scale_strength), (31, 1, 0.4, 0.4));
        // one scale: every pick is its own boundary at scale 0
        let n = nest(&[picks(&[5, 9], 0.3)], &[], 0);
        assert_eq!(n.iter().map(|b| (b.at.frame, b.scale)).collect::<Vec<_>>(), vec![(5, 0), (9, 0)]);
        assert!(nest(&[vec![], vec![]], &[3], 0).is_empty());
    }
}
