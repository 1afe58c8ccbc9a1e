//! Left/right mirrors (issue 26): a take reflected through its sagittal plane, its left and
//! right points swapped by name (`LeftFoot`/`RightFoot`, `LHEE`/`RHEE`, `lfemur`/`rfemur`,
//! `hand_l`/`hand_r`; a point without a counterpart, such as the spine, stays).
//!
//! Two segments are each other's mirror when the mirror image of one is nearer the other than
//! the library's kind threshold while the two are of different kinds: a kick with the left leg
//! and one with the right, not two walks (a walk's mirror is a walk of the same kind).

use super::Library;
use crate::analysis::{AnalysisOptions, body_rig, feature_frames, prepare};
use crate::kinds::{descriptor, distance};
use crate::motion::Clip;
use crate::motion::skeleton::PosedSkeleton;
use glam::{DQuat, DVec3};

/// Pairs of side words, each written as names use them.
const SIDES: [(&str, &str); 5] = [("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"), ("L", "R"), ("l", "r")];

/// Names `name` could have on the other side (a side word swapped at the start, after a
/// namespace such as `mixamorig:`, or at the end after `_`, `.` or `-`).
fn other_side(name: &str) -> Vec<String> {
    let (ns, base) = match name.rfind(':') {
        Some(i) => name.split_at(i + 1),
        None => ("", name),
    };
    let mut out = Vec::new();
    for (a, b) in SIDES {
        for (from, to) in [(a, b), (b, a)] {
            if let Some(rest) = base.strip_prefix(from) {
                out.push(format!("{ns}{to}{rest}"));
            }
            for sep in ["_", ".", "-"] {
                if let Some(rest) = base.strip_suffix(&format!("{sep}{from}")) {
                    out.push(format!("{ns}{rest}{sep}{to}"));
                }
            }
        }
    }
    out
}

/// For each point, the point on the other side (itself when it has none): a permutation,
/// counterparts found both ways only.
pub fn counterparts(names: &[String]) -> Vec<usize> {
    let find = |i: usize| other_side(&names[i]).into_iter().find_map(|n| names.iter().position(|m| *m == n));
    (0..names.len()).map(|i| find(i).filter(|&j| j != i && find(j) == Some(i)).unwrap_or(i)).collect()
}

/// The horizontal axis a mirror reflects: `x`, or `y` for an X-up take.
fn reflected_axis(up: usize) -> usize {
    if up == 0 { 1 } else { 0 }
}

/// The clip reflected across its sagittal plane (`x` negated, `y` for an X-up take) with its
/// sides swapped: point `i` of the mirror is point `counterparts[i]` reflected.
pub fn mirror_clip(clip: &Clip, up: usize) -> Clip {
    let swap = counterparts(&clip.names);
    let axis = reflected_axis(up);
    let n = clip.points();
    let mut positions = Vec::with_capacity(clip.positions.len());
    for f in 0..clip.frames {
        for &j in &swap {
            let mut p = clip.point(f, j);
            p[axis] = -p[axis];
            positions.extend(p);
        }
    }
    debug_assert_eq!(positions.len(), clip.frames * n * 3);
    Clip { positions, ..clip.clone() }
}

/// A posed skeleton (Y-up) mirrored as [`mirror_clip`] mirrors its points, rotations too
/// (`M R M` with `M` the reflection of `x`), so its joints' local transforms are a mirrored
/// performance an engine can play on the same skeleton.
pub fn mirror_posed(s: &PosedSkeleton) -> PosedSkeleton {
    let swap = counterparts(&s.names);
    let n = s.points();
    let mut rotations = Vec::with_capacity(s.rotations.len());
    let mut positions = Vec::with_capacity(s.positions.len());
    for f in 0..s.frames {
        for &j in &swap {
            let p = s.positions[f * n + j];
            positions.push(DVec3::new(-p.x, p.y, p.z));
            let q = s.rotations[f * n + j];
            rotations.push(DQuat::from_xyzw(q.x, -q.y, -q.z, q.w));
        }
    }
    PosedSkeleton { rotations, positions, ..s.clone() }
}

/// For each segment of `lib` (in [`Library::items`] order), the segment that is its mirror
/// (see the module's rule). `Err` says why mirrors cannot be searched: the library has no
/// kinds, or was made with settings other than the defaults (its descriptors could not be
/// made again for the mirror images).
pub fn find_mirrors(lib: &Library) -> Result<Vec<Option<usize>>, String> {
    let opts = AnalysisOptions::default();
    let Some(kinds) = lib.kinds.as_ref() else { return Err("the library has no kinds".into()) };
    if lib.settings != format!("{opts:?}") {
        return Err("the library was made with other settings than the defaults".into());
    }
    let ours: Vec<Option<&[f32]>> =
        lib.takes.iter().flat_map(|t| t.described.descriptors.iter().map(|d| d.as_deref())).collect();
    let mut mirrored: Vec<Option<Vec<f32>>> = Vec::with_capacity(ours.len());
    for take in &lib.takes {
        let path = lib.root.join(&take.file);
        let clip = crate::motion::load(&path, &Default::default()).map_err(|e| e.to_string())?;
        let up = body_rig(&clip).up;
        let p = prepare(&mirror_clip(&clip, up), opts.points.as_deref(), opts.fps)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let (features, dim) = feature_frames(&p.clip, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
        let frame = |t: f64| (t * opts.fps).round() as usize;
        for e in &take.segments {
            mirrored.push(descriptor(&features, dim, frame(e.start_time), frame(e.end_time), opts.kinds.trim));
        }
    }
    Ok(mirrored
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let m = m.as_deref()?;
            let (j, d) = ours
                .iter()
                .enumerate()
                .filter_map(|(j, o)| o.filter(|o| o.len() == m.len()).map(|o| (j, distance(m, o))))
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            (j != i && d < kinds.threshold && kinds.kind[j] != kinds.kind[i]).then_some(j)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Format;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn sides_are_swapped_by_name_in_every_convention() {
        let n = names(&[
            "Hips",
            "LeftFoot",
            "RightFoot",
            "mixamorig:LeftHand",
            "mixamorig:RightHand",
            "LHEE",
            "RHEE",
            "lfemur",
            "rfemur",
            "hand_l",
            "hand_r",
            "lowerback",
            "Lonely",
        ]);
        assert_eq!(counterparts(&n), [0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 11, 12]);
    }

    #[test]
    fn a_mirror_reflects_and_swaps_and_twice_is_the_take() {
        let clip = Clip {
            names: names(&["LHand", "RHand", "Head"]),
            parents: vec![None; 3],
            fps: 30.0,
            frames: 2,
            positions: vec![1.0, 1.0, 0.0, -0.5, 1.0, 0.2, 0.0, 1.7, 0.0, 1.1, 1.0, 0.0, -0.4, 1.0, 0.3, 0.1, 1.7, 0.0],
            format: Format::Csv,
        };
        let m = mirror_clip(&clip, 1);
        // the mirror's left hand is the right hand reflected
        assert_eq!(m.point(0, 0), [0.5, 1.0, 0.2]);
        assert_eq!(m.point(1, 2), [-0.1, 1.7, 0.0]);
        assert_eq!(mirror_clip(&m, 1), clip);
        // a posed skeleton: a child a metre along +x of its root, the root turned 90 degrees
        // about y; mirrored, the rotation turns the other way and local transforms agree
        let r = DQuat::from_rotation_y(0.5);
        let s = PosedSkeleton {
            names: names(&["Hips", "LeftUpLeg"]),
            parents: vec![None, Some(0)],
            fps: 30.0,
            frames: 1,
            rotations: vec![r, r],
            positions: vec![DVec3::ZERO, r * DVec3::X],
            format: Format::Bvh,
        };
        let m = mirror_posed(&s);
        assert!(m.rotations[0].abs_diff_eq(DQuat::from_rotation_y(-0.5), 1e-12));
        let p = m.positions[1];
        assert!((p - DVec3::new(-(r * DVec3::X).x, 0.0, (r * DVec3::X).z)).length() < 1e-12);
        let (t, _) = m.local(0, 1);
        assert!((m.rotations[0] * t - p).length() < 1e-12, "the local translation poses the child where it is");
    }
}
