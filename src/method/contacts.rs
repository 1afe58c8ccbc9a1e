//! Foot contacts (issue 25): when each foot is on the ground, from its points' speed and
//! height, and the Foot Strike and Foot Off events gait labs annotate.
//!
//! A foot is the points named like one (`LHEE`, `LTOE`, `LANK`, `LeftToeBase`, `lfoot`,
//! `foot_l`, ...) or chosen by the caller. At each frame its speed is that of its slowest
//! point (central differences; points in a gap skipped) and its height that of its lowest
//! point above that point's own lowest position in the take. It is on the ground while it is
//! both slow and low. Both thresholds are fractions of the body's height per second and of
//! the body's height, so they do not depend on units or frame rate; runs shorter than
//! [`FootOptions::min_seconds`] are dropped (a contact) or bridged (a lift). A contact that
//! starts with the take or ends with it has no strike or no off: the foot was already down,
//! or still is.

use super::body::valid;
use serde::{Deserialize, Serialize};

/// Thresholds of the contact test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootOptions {
    /// Fastest a foot on the ground moves, body heights per second (0.7: about 1.2 m/s for
    /// a person of 1.75 m; a foot in swing moves at about twice the walking speed).
    pub speed: f64,
    /// Highest a foot on the ground is above its lowest position, body heights (0.15).
    pub height: f64,
    /// Shortest contact or lift kept, seconds (0.05).
    pub min_seconds: f64,
}

impl Default for FootOptions {
    fn default() -> Self {
        FootOptions { speed: 0.7, height: 0.15, min_seconds: 0.05 }
    }
}

/// Which foot.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

impl Side {
    /// The gait labs' context name (`Left`, `Right`).
    pub fn context(self) -> &'static str {
        match self {
            Side::Left => "Left",
            Side::Right => "Right",
        }
    }
}

/// One foot: its side and the points that make it.
#[derive(Clone, Debug, PartialEq)]
pub struct Foot {
    /// Its side.
    pub side: Side,
    /// Indices of its points.
    pub points: Vec<usize>,
}

/// The name parts that make a point a foot's (after its side is taken off).
const FOOT_PARTS: [&str; 11] = ["hee", "heel", "toe", "toes", "toebase", "ank", "ankle", "foot", "mt1", "mt2", "mt5"];

/// The side and foot part of a point name, if it names a foot's point: a subject prefix
/// (`A22:`) is ignored, the side is a prefix (`L`, `Left`, `l_`) or a suffix (`_l`, `.L`,
/// `-L`).
pub fn foot_part(name: &str) -> Option<Side> {
    let base = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
    let sides = [(Side::Left, "left"), (Side::Right, "right"), (Side::Left, "l"), (Side::Right, "r")];
    for (side, s) in sides {
        let rest = base.strip_prefix(s).map(|r| r.trim_start_matches(['_', '.', '-', ' ']));
        if rest.is_some_and(|r| FOOT_PARTS.contains(&r)) {
            return Some(side);
        }
    }
    for (side, s) in [(Side::Left, "l"), (Side::Right, "r"), (Side::Left, "left"), (Side::Right, "right")] {
        for sep in ['_', '.', '-', ' '] {
            if let Some(rest) = base.strip_suffix(s).and_then(|r| r.strip_suffix(sep))
                && FOOT_PARTS.contains(&rest)
            {
                return Some(side);
            }
        }
    }
    None
}

/// The feet of a set of point names (those of [`foot_part`]), left first; a side with no
/// point is left out.
pub fn find_feet(names: &[String]) -> Vec<Foot> {
    group((0..names.len()).filter_map(|i| foot_part(&names[i]).map(|s| (i, s))))
}

/// The feet among the points `chosen` (each on the side its name gives, `L...`, `Right...`,
/// `..._l`; points of no side are left out).
pub fn feet_of(names: &[String], chosen: impl IntoIterator<Item = usize>) -> Vec<Foot> {
    group(chosen.into_iter().filter_map(|i| foot_part(&names[i]).or_else(|| side_of(&names[i])).map(|s| (i, s))))
}

/// Points with their sides as feet, left first.
fn group(sided: impl Iterator<Item = (usize, Side)>) -> Vec<Foot> {
    let mut feet = [Foot { side: Side::Left, points: Vec::new() }, Foot { side: Side::Right, points: Vec::new() }];
    for (i, side) in sided {
        feet[usize::from(side == Side::Right)].points.push(i);
    }
    feet.into_iter().filter(|f| !f.points.is_empty()).collect()
}

/// The side a name begins or ends with (`L...`, `Left...`, `..._r`), for chosen points.
fn side_of(name: &str) -> Option<Side> {
    let base = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
    if base.starts_with("left") || base.ends_with("_l") || base.ends_with(".l") || base.starts_with('l') {
        Some(Side::Left)
    } else if base.starts_with("right") || base.ends_with("_r") || base.ends_with(".r") || base.starts_with('r') {
        Some(Side::Right)
    } else {
        None
    }
}

/// One foot on the ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Which foot.
    pub side: Side,
    /// First frame on the ground.
    pub start_frame: usize,
    /// First frame off it again (the take's frame count if it never lifts).
    pub end_frame: usize,
    /// `start_frame / fps`, seconds.
    pub start_time: f64,
    /// `end_frame / fps`, seconds.
    pub end_time: f64,
}

/// What a gait lab marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FootEventKind {
    /// The foot comes down (a contact's first frame).
    #[serde(rename = "Foot Strike")]
    Strike,
    /// The foot leaves the ground (the first frame after a contact).
    #[serde(rename = "Foot Off")]
    Off,
}

impl FootEventKind {
    /// The gait labs' label (`Foot Strike`, `Foot Off`).
    pub fn label(self) -> &'static str {
        match self {
            FootEventKind::Strike => "Foot Strike",
            FootEventKind::Off => "Foot Off",
        }
    }
}

/// A Foot Strike or Foot Off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootEvent {
    /// Which foot.
    pub side: Side,
    /// Strike or off.
    pub kind: FootEventKind,
    /// Its frame.
    pub frame: usize,
    /// `frame / fps`, seconds.
    pub time: f64,
}

/// The body's height: the median over frames of the spread of the valid points along `up`.
pub fn body_height(positions: &[f64], points: usize, up: usize) -> f64 {
    let dim = 3 * points;
    let mut spans: Vec<f64> = positions
        .chunks_exact(dim.max(1))
        .filter_map(|f| {
            let ys = (0..points).filter(|&p| valid(&f[3 * p..3 * p + 3])).map(|p| f[3 * p + up]);
            let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| (lo.min(y), hi.max(y)));
            (hi > lo).then_some(hi - lo)
        })
        .collect();
    if spans.is_empty() {
        return 0.0;
    }
    let mid = spans.len() / 2;
    *spans.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The contacts of each foot in `positions` (`frames * points * 3`) at `fps`, `up` the
/// vertical axis, in order of start frame (left before right on a tie).
pub fn contacts(
    positions: &[f64],
    points: usize,
    fps: f64,
    up: usize,
    feet: &[Foot],
    opts: &FootOptions,
) -> Vec<Contact> {
    let dim = 3 * points;
    let frames = positions.len() / dim.max(1);
    let size = body_height(positions, points, up);
    if frames < 3 || size <= 0.0 || !(fps > 0.0) {
        return Vec::new();
    }
    let at = |t: usize, p: usize| &positions[t * dim + 3 * p..t * dim + 3 * p + 3];
    let min_run = (opts.min_seconds * fps).round().max(1.0) as usize;
    let mut out = Vec::new();
    for foot in feet {
        // each point's lowest position in the take: its floor
        let floor: Vec<f64> = foot
            .points
            .iter()
            .map(|&p| (0..frames).filter(|&t| valid(at(t, p))).map(|t| at(t, p)[up]).fold(f64::INFINITY, f64::min))
            .collect();
        let down: Vec<bool> = (0..frames)
            .map(|t| {
                let (a, b) = (t.saturating_sub(1), (t + 1).min(frames - 1));
                let dt = (b - a) as f64 / fps;
                let mut speed = f64::INFINITY;
                let mut height = f64::INFINITY;
                for (&p, &fl) in foot.points.iter().zip(&floor) {
                    let (pa, pb, pt) = (at(a, p), at(b, p), at(t, p));
                    if valid(pt) {
                        height = height.min(pt[up] - fl);
                    }
                    if valid(pa) && valid(pb) {
                        let d = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2) + (pb[2] - pa[2]).powi(2)).sqrt();
                        speed = speed.min(d / dt);
                    }
                }
                speed < opts.speed * size && height < opts.height * size
            })
            .collect();
        for (start, end) in runs(&down, min_run) {
            out.push(Contact {
                side: foot.side,
                start_frame: start,
                end_frame: end,
                start_time: start as f64 / fps,
                end_time: end as f64 / fps,
            });
        }
    }
    out.sort_by_key(|c| (c.start_frame, c.side == Side::Right));
    out
}

/// The runs of `true` in `down` (start, end exclusive): runs shorter than `min` dropped,
/// then lifts shorter than `min` between two runs bridged.
fn runs(down: &[bool], min: usize) -> Vec<(usize, usize)> {
    let mut raw = Vec::new();
    let mut start = None;
    for (t, &d) in down.iter().chain(std::iter::once(&false)).enumerate() {
        match (d, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                raw.push((s, t));
                start = None;
            }
            _ => {}
        }
    }
    let mut out: Vec<(usize, usize)> = Vec::new();
    for (s, e) in raw.into_iter().filter(|(s, e)| e - s >= min) {
        match out.last_mut() {
            Some(last) if s - last.1 < min => last.1 = e,
            _ => out.push((s, e)),
        }
    }
    out
}

/// The Foot Strike and Foot Off of `contacts` in a take of `frames` frames at `fps`, in
/// order of frame: a contact from the take's first frame has no strike, one to its last
/// frame no off.
pub fn foot_events(contacts: &[Contact], frames: usize, fps: f64) -> Vec<FootEvent> {
    let mut out = Vec::new();
    for c in contacts {
        if c.start_frame > 0 {
            let frame = c.start_frame;
            out.push(FootEvent { side: c.side, kind: FootEventKind::Strike, frame, time: frame as f64 / fps });
        }
        if c.end_frame < frames {
            let frame = c.end_frame;
            out.push(FootEvent { side: c.side, kind: FootEventKind::Off, frame, time: frame as f64 / fps });
        }
    }
    out.sort_by_key(|e| (e.frame, e.side == Side::Right));
    out
}

/// Each frame's gait phase for one foot: 0 at a Foot Strike, rising evenly to 1 at the
/// same foot's next strike; `None` before its first strike and from its last one on.
pub fn gait_phase(events: &[FootEvent], side: Side, frames: usize) -> Vec<Option<f64>> {
    let strikes: Vec<usize> =
        events.iter().filter(|e| e.side == side && e.kind == FootEventKind::Strike).map(|e| e.frame).collect();
    let mut phase = vec![None; frames];
    for w in strikes.windows(2) {
        let (a, b) = (w[0], w[1].min(frames));
        for (t, p) in phase.iter_mut().enumerate().take(b).skip(a) {
            *p = Some((t - a) as f64 / (w[1] - a) as f64);
        }
    }
    phase
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foot_points_are_found_by_their_names() {
        let names: Vec<String> = [
            "A22:LHEE",
            "A22:RTOE",
            "LKNE",
            "LeftToeBase",
            "mixamorig:RightFoot",
            "lfoot",
            "foot_r",
            "LFootProgressAngles",
            "RTIB",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let feet = find_feet(&names);
        assert_eq!(
            feet,
            vec![Foot { side: Side::Left, points: vec![0, 3, 5] }, Foot { side: Side::Right, points: vec![1, 4, 6] }]
        );
    }

    /// One foot point walking by hand: down for 10 frames, 5 frames up and forward, down
    /// again, and so on; a head point 1.7 above keeps the body's height.
    #[test]
    fn contacts_and_events_by_hand() {
        let fps = 100.0;
        let mut positions = Vec::new();
        let mut x = 0.0;
        for t in 0..45 {
            let swing = (10..15).contains(&t) || (30..35).contains(&t);
            if swing {
                x += 0.2; // 20 body heights a second
            }
            let y = if swing { 0.1 } else { 0.0 };
            positions.extend_from_slice(&[x, y + 1e-3, 0.0, x, 1.7, 0.0]);
        }
        let feet = [Foot { side: Side::Left, points: vec![0] }];
        let c = contacts(&positions, 2, fps, 1, &feet, &FootOptions::default());
        // central differences: the frame before a swing (its next frame moved) and the one
        // after it (its previous frame was up) move too
        let spans: Vec<(usize, usize)> = c.iter().map(|c| (c.start_frame, c.end_frame)).collect();
        assert_eq!(spans, vec![(0, 9), (16, 29), (36, 45)]);
        let e = foot_events(&c, 45, fps);
        let got: Vec<(FootEventKind, usize)> = e.iter().map(|e| (e.kind, e.frame)).collect();
        use FootEventKind::*;
        assert_eq!(got, vec![(Off, 9), (Strike, 16), (Off, 29), (Strike, 36)]);
        assert!((e[1].time - 0.16).abs() < 1e-12);
        // strikes at 16 and 36: the phase runs 0 .. 1 between them, nothing outside
        let phase = gait_phase(&e, Side::Left, 45);
        assert_eq!((phase[15], phase[16], phase[26], phase[36]), (None, Some(0.0), Some(0.5), None));
        assert!((phase[35].unwrap() - 0.95).abs() < 1e-12);
        assert!(gait_phase(&e, Side::Right, 45).iter().all(Option::is_none));
    }

    #[test]
    fn short_runs_are_dropped_and_short_lifts_bridged() {
        let d = |s: &str| s.chars().map(|c| c == '#').collect::<Vec<bool>>();
        assert_eq!(runs(&d("##.###..#...####"), 2), vec![(0, 6), (12, 16)]);
        assert_eq!(runs(&d("#"), 1), vec![(0, 1)]);
        assert!(runs(&d("...."), 1).is_empty());
    }
}
