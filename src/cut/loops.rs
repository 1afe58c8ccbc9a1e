//! Loop clips (issue 25): one file per loop that [`find_loops`](crate::analysis::loops::find_loops)
//! found, BVH for skeletons (any skeleton format, converted as `cut` converts FBX) and CSV for
//! marker captures (`mocap-seg positions`' columns, which every loader here reads back).
//!
//! By default a clip's frames are the take's own, `start..end`. Two options change them:
//! - **in place**: the root's horizontal travel over the loop is taken out at a constant rate
//!   (what is left is the sway within a cycle; its height and every rotation stay), so the
//!   clip ends where it began and an engine can loop it without root motion;
//! - **a seam blend over N frames**: the loop's last N frames are eased into the N frames
//!   that lead into its first one in the take (shifted by the loop's travel), so the step from
//!   the last frame to the first is one the take itself made. When the take has fewer than N
//!   frames before the loop, its first N frames are eased out of the frames after its end
//!   instead. Angles are eased along the shorter way round.

use super::CutError;
use crate::analysis::loops::Loop;
use crate::motion::bvh::{Bvh, Channel};
use crate::motion::skeleton::PosedSkeleton;
use crate::motion::{Clip, Document, LoadError, Motion, gaps};
use std::path::{Path, PathBuf};

/// How loop clips are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoopClipOptions {
    /// Take the root's horizontal travel out (in place).
    pub in_place: bool,
    /// Frames of the seam blend (0: off, the frames are the take's own).
    pub blend: usize,
}

/// How long a seam is eased in clips made to be played over and over (the plugin's loops,
/// `library export`), seconds: the pose does not jump where the loop starts again.
pub const PLAYBACK_BLEND_SECONDS: f64 = 0.1;

impl LoopClipOptions {
    /// The options of a loop of `frames` frames at `fps` eased over `blend_seconds` (at most
    /// half the loop).
    pub fn eased(in_place: bool, blend_seconds: f64, fps: f64, frames: usize) -> LoopClipOptions {
        let blend = (blend_seconds.max(0.0) * fps).round() as usize;
        LoopClipOptions { in_place, blend: blend.min(frames / 2) }
    }
}

/// What a value of a frame is, for moving and easing it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Value {
    /// An angle in degrees.
    Angle,
    /// A coordinate along `axis`; `travels` if it moves with the root (a root joint's
    /// position, any marker).
    Position { axis: usize, travels: bool },
}

/// A take ready to have its loops written.
pub enum LoopSource {
    /// A skeleton, as BVH channels.
    Skeleton(Bvh),
    /// A marker capture as read (gaps stay gaps), with its root's track (the centroid of
    /// the gap-filled markers) and its vertical axis.
    Markers {
        /// The markers.
        clip: Clip,
        /// The centroid of each frame.
        root: Vec<[f64; 3]>,
        /// Index of the vertical axis.
        up: usize,
    },
}

impl LoopSource {
    /// The source of a file read (its frames are the clip's the loops were found on).
    pub fn of(m: &Motion) -> Result<LoopSource, LoadError> {
        Ok(match &m.document {
            Document::Markers(c) => {
                let (filled, _) = gaps::filled(c);
                let up = crate::analysis::body_rig(&filled).up;
                let root = (0..filled.frames).map(|t| crate::analysis::loops::centroid(&filled, t)).collect();
                LoopSource::Markers { clip: c.clone(), root, up }
            }
            _ => LoopSource::Skeleton(m.to_bvh()?),
        })
    }

    /// Extension of the clips.
    pub fn extension(&self) -> &'static str {
        match self {
            LoopSource::Skeleton(_) => "bvh",
            LoopSource::Markers { .. } => "csv",
        }
    }

    /// Frames of the take.
    pub fn frames(&self) -> usize {
        match self {
            LoopSource::Skeleton(b) => b.frames,
            LoopSource::Markers { clip, .. } => clip.frames,
        }
    }

    /// What each value of a frame is (skeletons are Y-up, as the loaders give them).
    fn values(&self) -> Vec<Value> {
        match self {
            LoopSource::Skeleton(b) => b
                .joints
                .iter()
                .flat_map(|j| {
                    j.channels.iter().map(move |c| match c {
                        Channel::Xposition => Value::Position { axis: 0, travels: j.parent.is_none() },
                        Channel::Yposition => Value::Position { axis: 1, travels: j.parent.is_none() },
                        Channel::Zposition => Value::Position { axis: 2, travels: j.parent.is_none() },
                        _ => Value::Angle,
                    })
                })
                .collect(),
            LoopSource::Markers { clip, .. } => {
                (0..clip.dim()).map(|i| Value::Position { axis: i % 3, travels: true }).collect()
            }
        }
    }

    fn up(&self) -> usize {
        match self {
            LoopSource::Skeleton(_) => 1,
            LoopSource::Markers { up, .. } => *up,
        }
    }

    fn row(&self, t: usize) -> &[f64] {
        match self {
            LoopSource::Skeleton(b) => b.frame(t),
            LoopSource::Markers { clip, .. } => clip.frame(t),
        }
    }

    /// Where the root is at frame `t` (a skeleton's first root joint's position channels,
    /// zero where it has none).
    fn root(&self, t: usize) -> [f64; 3] {
        match self {
            LoopSource::Markers { root, .. } => root[t],
            LoopSource::Skeleton(b) => {
                let mut p = [0.0; 3];
                let mut k = 0;
                for j in &b.joints {
                    for c in &j.channels {
                        if j.parent.is_none() && k < b.channels() {
                            match c {
                                Channel::Xposition => p[0] = b.frame(t)[k],
                                Channel::Yposition => p[1] = b.frame(t)[k],
                                Channel::Zposition => p[2] = b.frame(t)[k],
                                _ => {}
                            }
                        }
                        k += 1;
                    }
                    if j.parent.is_none() {
                        break;
                    }
                }
                p
            }
        }
    }

    /// The frames of loop `start..end` as written, one row of values per frame.
    pub fn loop_frames(&self, start: usize, end: usize, opts: LoopClipOptions) -> Result<Vec<Vec<f64>>, CutError> {
        let frames = self.frames();
        if !(start < end && end <= frames) {
            return Err(CutError::Loop(format!("the loop {start}..{end} is not inside the take's {frames} frames")));
        }
        let len = end - start;
        let values = self.values();
        let up = self.up();
        // the loop's travel: where the take is one loop later (its last frame when the loop
        // ends the take)
        let (r0, r1) = (self.root(start), self.root(end.min(frames - 1)));
        let travel: [f64; 3] = std::array::from_fn(|i| r1[i] - r0[i]);
        let removed: [f64; 3] = std::array::from_fn(|i| if opts.in_place && i != up { travel[i] } else { 0.0 });
        let shift: [f64; 3] = std::array::from_fn(|i| travel[i] - removed[i]);
        // a frame of the take with the travel taken out (by the same rate outside the loop)
        let adjusted = |t: usize| -> Vec<f64> {
            let f = (t as f64 - start as f64) / len as f64;
            self.row(t)
                .iter()
                .zip(&values)
                .map(|(&v, kind)| match *kind {
                    Value::Position { axis, travels: true } => v - f * removed[axis],
                    _ => v,
                })
                .collect()
        };
        let mut out: Vec<Vec<f64>> = (start..end).map(adjusted).collect();
        let n = opts.blend;
        if n == 0 {
            return Ok(out);
        }
        if 2 * n > len {
            return Err(CutError::Loop(format!(
                "a seam blend of {n} frames is longer than half the loop ({len} frames, {start}..{end})"
            )));
        }
        // ease `row` towards `toward` (a frame of the take moved by `sign` loops) by `w`
        let ease = |row: &mut Vec<f64>, toward: &[f64], sign: f64, w: f64| {
            for ((v, &b), kind) in row.iter_mut().zip(toward).zip(&values) {
                let b = match *kind {
                    Value::Position { axis, travels: true } => b + sign * shift[axis],
                    _ => b,
                };
                if !(v.is_finite() && b.is_finite()) {
                    continue; // a gap stays the take's own
                }
                let d = match kind {
                    Value::Angle => (b - *v + 180.0).rem_euclid(360.0) - 180.0,
                    Value::Position { .. } => b - *v,
                };
                *v += w * d;
            }
        };
        let smooth = |x: f64| x * x * (3.0 - 2.0 * x);
        if start >= n {
            // the last frames become the ones before the first, one loop on
            for i in 0..n {
                let w = smooth((i + 1) as f64 / n as f64);
                ease(&mut out[len - n + i], &adjusted(start - n + i), 1.0, w);
            }
        } else if end + n <= frames {
            // the first frames come out of the ones after the last, one loop back
            for i in 0..n {
                let w = smooth(1.0 - i as f64 / n as f64);
                ease(&mut out[i], &adjusted(end + i), -1.0, w);
            }
        } else {
            return Err(CutError::Loop(format!(
                "a seam blend of {n} frames needs {n} frames before the loop ({start} there) or after it ({} there)",
                frames - end
            )));
        }
        Ok(out)
    }

    /// The poses of loop `start..end` for a player that repeats it: its frames, then its first
    /// again one frame time after its last, so the repeat wraps from a pose to the same pose.
    pub fn periodic_poses(&self, start: usize, end: usize, opts: LoopClipOptions) -> Result<PosedSkeleton, CutError> {
        let mut rows = self.loop_frames(start, end, opts)?;
        rows.push(rows[0].clone());
        Ok(match self {
            LoopSource::Skeleton(b) => Bvh { frames: rows.len(), motion: rows.concat(), ..b.clone() }.posed(false),
            LoopSource::Markers { clip, .. } => {
                let mut c = Clip { frames: rows.len(), positions: rows.concat(), ..clip.clone() };
                gaps::fill_clip_gaps(&mut c);
                PosedSkeleton::from_markers(&c)
            }
        })
    }

    /// The file of loop `start..end`.
    pub fn write(&self, start: usize, end: usize, opts: LoopClipOptions) -> Result<Vec<u8>, CutError> {
        let rows = self.loop_frames(start, end, opts)?;
        Ok(match self {
            LoopSource::Skeleton(b) => {
                let clip = Bvh { frames: rows.len(), motion: rows.concat(), ..b.clone() };
                clip.write(0..clip.frames).into_bytes()
            }
            LoopSource::Markers { clip, .. } => {
                let c = Clip { frames: rows.len(), positions: rows.concat(), ..clip.clone() };
                crate::export::positions_csv(&c).into_bytes()
            }
        })
    }
}

/// File name of a loop clip: `<stem>_<NN>_loop_<first>-<last>.<ext>`, `NN` the segment
/// number (as `cut` numbers its pieces) and the take's first and last frames (inclusive).
pub fn loop_name(stem: &str, l: &Loop, segments: usize, ext: &str) -> String {
    let width = segments.saturating_sub(1).to_string().len().max(2);
    format!("{stem}_{:0width$}_loop_{}-{}.{ext}", l.segment, l.start_frame, l.end_frame.saturating_sub(1))
}

/// Writes one clip per loop into `out` (created if missing), named by [`loop_name`].
/// Existing files are an error unless `force`, checked before anything is written.
pub fn write_loops(
    source: &LoopSource,
    loops: &[Loop],
    names: &[String],
    out: &Path,
    opts: LoopClipOptions,
    force: bool,
) -> Result<Vec<PathBuf>, CutError> {
    let targets: Vec<PathBuf> = names.iter().map(|n| out.join(n)).collect();
    // every clip is made before anything is written, so a bad option writes nothing
    let files: Vec<Vec<u8>> =
        loops.iter().map(|l| source.write(l.start_frame, l.end_frame, opts)).collect::<Result<_, _>>()?;
    super::prepare_folder(out, &targets, force)?;
    for (path, bytes) in targets.iter().zip(&files) {
        crate::export::write_file(path, bytes, force).map_err(|e| CutError::Write { path: path.clone(), error: e })?;
    }
    Ok(targets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Format;

    /// A marker walking +x at 1 unit a frame, bobbing up and down with period 4, Z up.
    fn walker(frames: usize) -> LoopSource {
        let mut positions = Vec::new();
        for t in 0..frames {
            let z = [0.0, 1.0, 0.0, -1.0][t % 4];
            positions.extend([t as f64, 0.0, 10.0 + z, t as f64, 0.0, 20.0 + z]);
        }
        let clip = Clip {
            names: vec!["a".into(), "b".into()],
            parents: vec![None, None],
            fps: 10.0,
            frames,
            positions,
            format: Format::Csv,
        };
        let root = (0..frames).map(|t| crate::analysis::loops::centroid(&clip, t)).collect();
        LoopSource::Markers { clip, root, up: 2 }
    }

    #[test]
    fn without_options_the_frames_are_the_takes_own() {
        let s = walker(20);
        let rows = s.loop_frames(4, 12, LoopClipOptions::default()).unwrap();
        assert_eq!(rows.len(), 8);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(&r[..], s.row(4 + i));
        }
    }

    #[test]
    fn in_place_takes_out_the_travel_and_keeps_the_bob() {
        let s = walker(20);
        let opts = LoopClipOptions { in_place: true, blend: 0 };
        let rows = s.loop_frames(4, 12, opts).unwrap();
        // the walker's x is 4 + i, its travel over the loop 8: it stays at x = 4
        for (i, r) in rows.iter().enumerate() {
            assert!((r[0] - 4.0).abs() < 1e-12 && (r[3] - 4.0).abs() < 1e-12, "frame {i}: {r:?}");
            assert_eq!(r[2], s.row(4 + i)[2], "the vertical bob is kept");
        }
    }

    #[test]
    fn a_blend_ends_on_the_frame_before_the_first() {
        let s = walker(20);
        let opts = LoopClipOptions { in_place: false, blend: 3 };
        let rows = s.loop_frames(6, 14, opts).unwrap();
        // untouched before the blend
        assert_eq!(&rows[4][..], s.row(10));
        // the last frame is frame 5 moved one loop on (travel 8): x = 13, z of frame 5
        assert!((rows[7][0] - 13.0).abs() < 1e-12);
        assert!((rows[7][2] - s.row(5)[2]).abs() < 1e-12);
        // no room before the loop: the first frames come from after it instead
        let rows = s.loop_frames(1, 9, LoopClipOptions { in_place: false, blend: 2 }).unwrap();
        assert!((rows[0][0] - 1.0).abs() < 1e-12, "frame 9 moved one loop back is x = 1");
        assert_eq!(&rows[2][..], s.row(3));
        // too long a blend is refused
        let e = s.loop_frames(6, 14, LoopClipOptions { in_place: false, blend: 5 }).unwrap_err();
        assert!(e.to_string().contains("longer than half the loop"), "{e}");
    }

    #[test]
    fn angles_are_eased_the_short_way_round() {
        let mut b = crate::motion::bvh::parse(
            "HIERARCHY\nROOT r\n{\n OFFSET 0 0 0\n CHANNELS 4 Xposition Yposition Zposition Yrotation\n \
             End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0\n",
        )
        .unwrap();
        // 12 frames turning from 170 to 190 degrees, written as -170 after 180
        b.frames = 12;
        b.motion = (0..12)
            .flat_map(|t| {
                let a = 170.0 + 2.0 * t as f64;
                [0.0, 0.0, 0.0, if a > 180.0 { a - 360.0 } else { a }]
            })
            .collect();
        let s = LoopSource::Skeleton(b);
        let rows = s.loop_frames(4, 10, LoopClipOptions { in_place: false, blend: 2 }).unwrap();
        // frame 8 (186 = -174) eased halfway to frame 2 (174): 180 or -180, never 0
        let a = rows[4][3];
        assert!((a.abs() - 180.0).abs() < 1e-9, "{a}");
    }
}
