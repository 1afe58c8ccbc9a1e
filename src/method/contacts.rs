//! Foot contacts (issues 25, 38): when each foot is on the ground, and the Foot Strike and
//! Foot Off events gait labs annotate.
//!
//! A foot is the points named like one (`LHEE`, `LTOE`, `LANK`, `LP1MT`, `LeftToeBase`,
//! `lfoot`, `foot_l`, ...) or chosen by the caller; its heel is its heel points (or, without
//! any, its ankle or foot joint), its toe its toe and metatarsal points (or the heel). The
//! events come from [`super::gait`] (Zeni's extremes relative to the pelvis, placed by the
//! foot's velocity and acceleration); a contact runs from a strike to the same foot's next
//! off. A foot already down when the take starts has a contact with no strike, one still
//! down at its end one with no off.

use super::body::valid;
use super::gait::{Take, Tracks, step_events};
use serde::{Deserialize, Serialize};

/// The detector's two constants (both dimensionless; see [`super::gait`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootOptions {
    /// The low-pass cutoff in multiples of the take's stride frequency (10: about 9 Hz for a
    /// walk at 1.1 s a stride, the band gait labs filter markers for events with, and 22 Hz
    /// for a sprint at 0.45 s).
    pub harmonics: f64,
    /// Smallest swing of a foot relative to the pelvis, peak to trough along the progression,
    /// that makes a step, in body heights (0.05: a shuffle of 9 cm for a person of 1.75 m; a
    /// walk's is 0.3-0.5).
    pub min_step: f64,
}

impl Default for FootOptions {
    fn default() -> Self {
        FootOptions { harmonics: 10.0, min_step: 0.05 }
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

/// What a foot point is, by its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootRole {
    /// The back of the foot (`HEE`, `HEEL`, `CALC`).
    Heel,
    /// The ankle (`ANK`, `LMAL`, a skeleton's `Foot` joint).
    Ankle,
    /// The front of the foot (`TOE`, `P1MT`, `DMT23`, `ToeBase`).
    Toe,
}

/// The role of a foot point (once its side is taken off), if it has one.
pub fn role(part: &str) -> Option<FootRole> {
    match part {
        "hee" | "heel" | "calc" | "cal" => Some(FootRole::Heel),
        "ank" | "ankle" | "foot" | "mal" | "lmal" | "mmal" | "lma" | "mma" => Some(FootRole::Ankle),
        "toe" | "toes" | "toebase" | "mt1" | "mt2" | "mt5" | "1mt" | "2mt" | "5mt" | "p1mt" | "p5mt" | "dmt23"
        | "mth1" | "mth5" | "fm1" | "fm2" | "fm5" | "hlx" | "hallux" | "ball" => Some(FootRole::Toe),
        _ => None,
    }
}

impl Foot {
    /// Its heel points (its ankle points where it has no heel, all its points where neither)
    /// and its toe points (its heel where it has none), by their names.
    pub fn heel_and_toe(&self, names: &[String]) -> (Vec<usize>, Vec<usize>) {
        let of = |r: FootRole| -> Vec<usize> {
            self.points.iter().copied().filter(|&i| part_of(&names[i]).and_then(|p| role(&p)) == Some(r)).collect()
        };
        let (heel, ankle, toe) = (of(FootRole::Heel), of(FootRole::Ankle), of(FootRole::Toe));
        let back = [heel, ankle, self.points.clone()].into_iter().find(|v| !v.is_empty()).unwrap_or_default();
        let front = if toe.is_empty() { back.clone() } else { toe };
        (back, front)
    }
}

/// The foot part of a point name with its side taken off (`LHEE` -> `hee`,
/// `mixamorig:RightToeBase` -> `toebase`, `foot_l` -> `foot`), if it names a foot's point.
fn part_of(name: &str) -> Option<String> {
    side_and_part(name).map(|(_, p)| p)
}

/// The side and foot part of a point name: a subject prefix (`A22:`) is ignored, the side is
/// a prefix (`L`, `Left`, `l_`) or a suffix (`_l`, `.L`, `-L`).
fn side_and_part(name: &str) -> Option<(Side, String)> {
    let base = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
    let sides = [(Side::Left, "left"), (Side::Right, "right"), (Side::Left, "l"), (Side::Right, "r")];
    for (side, s) in sides {
        let rest = base.strip_prefix(s).map(|r| r.trim_start_matches(['_', '.', '-', ' ']));
        if let Some(r) = rest.filter(|r| role(r).is_some()) {
            return Some((side, r.to_string()));
        }
    }
    for (side, s) in [(Side::Left, "l"), (Side::Right, "r"), (Side::Left, "left"), (Side::Right, "right")] {
        for sep in ['_', '.', '-', ' '] {
            if let Some(rest) = base.strip_suffix(s).and_then(|r| r.strip_suffix(sep))
                && role(rest).is_some()
            {
                return Some((side, rest.to_string()));
            }
        }
    }
    None
}

/// The side of a point name if it names a foot's point: a subject prefix (`A22:`) is
/// ignored, the side is a prefix (`L`, `Left`, `l_`) or a suffix (`_l`, `.L`, `-L`), the rest a
/// foot part ([`role`]).
pub fn foot_part(name: &str) -> Option<Side> {
    side_and_part(name).map(|(s, _)| s)
}

/// The point names that make a pelvis (lower case, separators taken out): the iliac spines
/// and sacrum of gait marker sets (`LASI`, `R_ASIS`, `L.PSIS`, `RIAS`, `SACR`, `V_Sacral`), a
/// skeleton's pelvis, hips or root joint.
const PELVIS: [&str; 18] = [
    "lasi", "rasi", "lpsi", "rpsi", "lasis", "rasis", "lpsis", "rpsis", "lias", "rias", "lips", "rips", "sacr",
    "sacrum", "vsacral", "pelvis", "hips", "root",
];

/// The pelvis points among `names` (a subject prefix ignored).
pub fn find_pelvis(names: &[String]) -> Vec<usize> {
    let key = |n: &str| -> String {
        n.rsplit(':')
            .next()
            .unwrap_or(n)
            .chars()
            .filter(|c| !"_-. ".contains(*c))
            .collect::<String>()
            .to_ascii_lowercase()
    };
    (0..names.len()).filter(|&i| PELVIS.contains(&key(&names[i]).as_str())).collect()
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
pub(crate) fn side_of(name: &str) -> Option<Side> {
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

/// The contacts of each foot of `tracks` (of `take`), in order of start frame (left before
/// right on a tie). A foot with no steps has one contact over the whole take if it stays low
/// (its heel rises less than a step), none otherwise.
pub fn contacts(take: &Take, tracks: &Tracks, opts: &FootOptions) -> Vec<Contact> {
    let frames = take.frames();
    let height = tracks.height;
    if frames < 5 || !(height > 0.0) || !(take.fps > 0.0) || take.up > 2 {
        return Vec::new();
    }
    let events = step_events(&tracks.feet, &tracks.pelvis, &tracks.pelvis_seen, take.up, take.fps, height, opts);
    let mut out = Vec::new();
    let contact = |side, start: usize, end: usize| Contact {
        side,
        start_frame: start,
        end_frame: end,
        start_time: start as f64 / take.fps,
        end_time: end as f64 / take.fps,
    };
    for ((side, steps), track) in tracks.sides.iter().zip(&events).zip(&tracks.feet) {
        if steps.is_empty() {
            let z: Vec<f64> = track.heel.iter().map(|p| p[take.up]).collect();
            let (lo, hi) = z.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
            if hi - lo < opts.min_step * height {
                out.push(contact(*side, 0, frames));
            }
            continue;
        }
        let mut start = (!steps[0].strike).then_some(0);
        for e in steps {
            match (e.strike, start) {
                (true, _) => start = Some(e.frame),
                (false, Some(s)) if e.frame > s => {
                    out.push(contact(*side, s, e.frame));
                    start = None;
                }
                _ => start = None,
            }
        }
        if let Some(s) = start {
            out.push(contact(*side, s, frames));
        }
    }
    out.sort_by_key(|c| (c.start_frame, c.side == Side::Right));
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

    #[test]
    fn heel_and_toe_by_role() {
        let names: Vec<String> = ["LHEE", "LTOE", "LANK", "RANK", "RLMAL", "RP1MT", "RP5MT", "lfoot", "ltoes"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let feet = find_feet(&names);
        assert_eq!(feet[0].heel_and_toe(&names), (vec![0], vec![1, 8]));
        // no heel: the ankle points; toe from the metatarsals
        assert_eq!(feet[1].heel_and_toe(&names), (vec![3, 4], vec![5, 6]));
        // a skeleton: the foot joint and the toes
        let skel: Vec<String> = ["lfoot", "ltoes", "rfoot"].iter().map(|s| s.to_string()).collect();
        let f = find_feet(&skel);
        assert_eq!(f[0].heel_and_toe(&skel), (vec![0], vec![1]));
        assert_eq!(f[1].heel_and_toe(&skel), (vec![2], vec![2]));
        let pel: Vec<String> =
            ["A:LASI", "RASI", "SACR", "mixamorig:Hips", "LHIP", "R_ASIS", "L.PSIS", "V_Sacral", "joint_Root"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        assert_eq!(find_pelvis(&pel), vec![0, 1, 2, 3, 5, 6, 7]);
        // other labs' foot names
        let other: Vec<String> =
            ["R_HEEL", "RHeel", "L5MT", "LHLX", "R.MT1", "LLMA", "LCAL"].iter().map(|s| s.to_string()).collect();
        let sides: Vec<Option<Side>> = other.iter().map(|n| foot_part(n)).collect();
        use Side::*;
        assert_eq!(sides, vec![Some(Right), Some(Right), Some(Left), Some(Left), Some(Right), Some(Left), Some(Left)]);
    }

    #[test]
    fn events_and_phase_by_hand() {
        let c = [
            Contact { side: Side::Left, start_frame: 0, end_frame: 9, start_time: 0.0, end_time: 0.09 },
            Contact { side: Side::Left, start_frame: 16, end_frame: 29, start_time: 0.16, end_time: 0.29 },
            Contact { side: Side::Left, start_frame: 36, end_frame: 45, start_time: 0.36, end_time: 0.45 },
        ];
        let e = foot_events(&c, 45, 100.0);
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
}
