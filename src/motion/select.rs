//! Choosing points by name or glob pattern (`--points 'Left*,Right*,Hips'`).

use super::Clip;
use globset::{Glob, GlobMatcher};

/// Why a list of points selects nothing usable.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SelectError {
    /// The list names no point.
    #[error("the point list is empty")]
    Empty,
    /// A pattern is not a glob.
    #[error("bad point pattern '{pattern}': {reason}")]
    Pattern {
        /// The pattern.
        pattern: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A name or pattern matches no point.
    #[error("no point matches '{pattern}' (points are: {points})")]
    NoMatch {
        /// The name or pattern.
        pattern: String,
        /// The clip's first point names.
        points: String,
    },
}

/// Indices of the points matched by a comma-separated list of names or glob patterns
/// (`*`, `?`, `[...]`), in the clip's order. Every pattern must match at least one point.
pub fn select_indices(names: &[String], list: &str) -> Result<Vec<usize>, SelectError> {
    let patterns: Vec<&str> = list.split(',').map(str::trim).filter(|p| !p.is_empty()).collect();
    if patterns.is_empty() {
        return Err(SelectError::Empty);
    }
    let mut keep = vec![false; names.len()];
    for p in patterns {
        // an exact name wins, so names holding glob characters need no escaping
        let exact: Vec<usize> = (0..names.len()).filter(|&i| names[i] == p).collect();
        let hits: Vec<usize> = if exact.is_empty() {
            let matcher: GlobMatcher = Glob::new(p)
                .map_err(|e| SelectError::Pattern { pattern: p.to_string(), reason: e.to_string() })?
                .compile_matcher();
            (0..names.len()).filter(|&i| matcher.is_match(&names[i])).collect()
        } else {
            exact
        };
        if hits.is_empty() {
            let shown: Vec<&str> = names.iter().take(12).map(String::as_str).collect();
            let points = format!("{}{}", shown.join(", "), if names.len() > 12 { ", ..." } else { "" });
            return Err(SelectError::NoMatch { pattern: p.to_string(), points });
        }
        hits.into_iter().for_each(|i| keep[i] = true);
    }
    Ok((0..names.len()).filter(|&i| keep[i]).collect())
}

/// Parents of the points at `indices` (ascending, into `parents`), as indices into
/// `indices`: each point's nearest selected ancestor.
pub fn selected_parents(parents: &[Option<usize>], indices: &[usize]) -> Vec<Option<usize>> {
    let mut new_index = vec![None; parents.len()];
    for (k, &i) in indices.iter().enumerate() {
        new_index[i] = Some(k);
    }
    indices
        .iter()
        .map(|&i| {
            let mut p = parents[i];
            // a chain is at most as long as the list (a cycle in bad input ends there)
            for _ in 0..parents.len() {
                match p {
                    Some(q) if new_index[q].is_none() => p = parents[q],
                    _ => break,
                }
            }
            p.and_then(|q| new_index[q])
        })
        .collect()
}

impl Clip {
    /// A clip with only the points at `indices` (ascending). Parents are remapped to the
    /// nearest selected ancestor.
    pub fn with_points(&self, indices: &[usize]) -> Clip {
        let parents = selected_parents(&self.parents, indices);
        let mut positions = Vec::with_capacity(self.frames * indices.len() * 3);
        for f in 0..self.frames {
            let frame = self.frame(f);
            for &i in indices {
                positions.extend_from_slice(&frame[i * 3..i * 3 + 3]);
            }
        }
        Clip {
            names: indices.iter().map(|&i| self.names[i].clone()).collect(),
            parents,
            fps: self.fps,
            frames: self.frames,
            positions,
            format: self.format,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn globs_and_names() {
        let n = names(&["Hips", "LeftArm", "LeftHand", "RightArm", "mixamorig:Head"]);
        assert_eq!(select_indices(&n, "Left*,Hips").unwrap(), vec![0, 1, 2]);
        assert_eq!(select_indices(&n, "mixamorig:Head").unwrap(), vec![4]);
        assert_eq!(select_indices(&n, "*Arm").unwrap(), vec![1, 3]);
        let e = select_indices(&n, "Foot").unwrap_err();
        assert!(matches!(&e, SelectError::NoMatch { pattern, .. } if pattern == "Foot"));
        assert!(e.to_string().contains("'Foot'") && e.to_string().contains("Hips"), "{e}");
        assert_eq!(select_indices(&n, " , "), Err(SelectError::Empty));
    }

    #[test]
    fn parents_skip_unselected_joints() {
        let clip = Clip {
            names: names(&["root", "spine", "head"]),
            parents: vec![None, Some(0), Some(1)],
            fps: 30.0,
            frames: 1,
            positions: (0..9).map(f64::from).collect(),
            format: super::super::Format::Bvh,
        };
        let c = clip.with_points(&[0, 2]);
        assert_eq!(c.parents, vec![None, Some(0)]);
        assert_eq!(c.positions, vec![0.0, 1.0, 2.0, 6.0, 7.0, 8.0]);
    }
}
