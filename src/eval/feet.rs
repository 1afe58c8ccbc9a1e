//! Foot events against a gait lab's annotation (issues 25, 38): each annotated Foot Strike
//! and Foot Off takes the nearest free detection of the same side and kind within a
//! tolerance in frames at the capture rate (one to one); detections left over count as extra
//! only inside the annotated span of their side (its first event - 0.2 s to its last + 0.2 s),
//! since a lab annotates only the steps it captured fully.

use crate::method::contacts::{FootEvent, FootEventKind, Side};
use crate::motion::c3d::C3d;
use crate::motion::c3d::events::{event_frame, read_events};
use serde::Serialize;

/// One annotated event, at a (fractional) stored frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Annotated {
    /// Which foot.
    pub side: Side,
    /// Strike or off.
    pub kind: FootEventKind,
    /// Its stored frame (0-based, not rounded: force-plate events fall between frames).
    pub frame: f64,
}

/// The side and kind of an annotation's context and label: `Left`/`Right` with `Foot
/// Strike`/`Foot Off` (and numbered `Foot Strike1`), or labels that carry both (`LHS`, `RTO`,
/// `LFS`, `RFO`, `LFC`); `None` for any other event.
pub fn classify(context: &str, label: &str) -> Option<(Side, FootEventKind)> {
    let label = label.trim().trim_end_matches(|c: char| c.is_ascii_digit()).trim().to_ascii_lowercase();
    let context = context.trim().to_ascii_lowercase();
    let kind = match label.as_str() {
        "foot strike" | "heel strike" | "foot contact" | "initial contact" => Some(FootEventKind::Strike),
        "foot off" | "toe off" => Some(FootEventKind::Off),
        _ => None,
    };
    let side_of = |s: &str| match s {
        "left" | "l" => Some(Side::Left),
        "right" | "r" => Some(Side::Right),
        _ => None,
    };
    if let Some(kind) = kind {
        return side_of(&context).map(|s| (s, kind));
    }
    // a side letter and an event code in one label
    let (side, code) = label.split_at_checked(1)?;
    let kind = match code {
        "hs" | "fs" | "fc" | "ic" => FootEventKind::Strike,
        "to" | "fo" => FootEventKind::Off,
        _ => return None,
    };
    side_of(side).map(|s| (s, kind))
}

/// The foot events a C3D file's `EVENT` group annotates, at their stored frames.
pub fn annotated(c3d: &C3d) -> Vec<Annotated> {
    read_events(c3d)
        .iter()
        .filter_map(|e| {
            classify(&e.context, &e.label).map(|(side, kind)| Annotated { side, kind, frame: event_frame(c3d, e.time) })
        })
        .collect()
}

/// How detections compare with an annotation at one tolerance.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FootScore {
    /// Annotated events.
    pub annotated: usize,
    /// Of them, matched by a detection.
    pub matched: usize,
    /// Detections inside the annotated spans that match nothing.
    pub extra: usize,
    /// Detections inside the annotated spans.
    pub found: usize,
    /// Detected minus annotated frame of each match.
    pub offsets: Vec<f64>,
}

impl FootScore {
    /// Adds another trial's counts.
    pub fn add(&mut self, o: &FootScore) {
        self.annotated += o.annotated;
        self.matched += o.matched;
        self.extra += o.extra;
        self.found += o.found;
        self.offsets.extend_from_slice(&o.offsets);
    }

    /// `matched / annotated` (1 when nothing is annotated).
    pub fn recall(&self) -> f64 {
        if self.annotated == 0 { 1.0 } else { self.matched as f64 / self.annotated as f64 }
    }

    /// `extra / found` (0 when nothing is found).
    pub fn extra_rate(&self) -> f64 {
        if self.found == 0 { 0.0 } else { self.extra as f64 / self.found as f64 }
    }
}

/// Scores `found` against `truth` with `tolerance` frames, at `fps` (for the spans' 0.2 s).
pub fn score(truth: &[Annotated], found: &[FootEvent], tolerance: f64, fps: f64) -> FootScore {
    let mut out = FootScore::default();
    for side in [Side::Left, Side::Right] {
        let mine: Vec<&Annotated> = truth.iter().filter(|e| e.side == side).collect();
        if mine.is_empty() {
            continue;
        }
        let lo = mine.iter().map(|e| e.frame).fold(f64::INFINITY, f64::min) - 0.2 * fps;
        let hi = mine.iter().map(|e| e.frame).fold(f64::NEG_INFINITY, f64::max) + 0.2 * fps;
        for kind in [FootEventKind::Strike, FootEventKind::Off] {
            let want: Vec<f64> = mine.iter().filter(|e| e.kind == kind).map(|e| e.frame).collect();
            let got: Vec<f64> =
                found.iter().filter(|e| e.side == side && e.kind == kind).map(|e| e.frame as f64).collect();
            let mut used = vec![false; got.len()];
            // C3D event times are f32 seconds: an event on a frame reads back a few millionths
            // of a frame off it, which must not move it out of the tolerance
            let within = tolerance + 1e-3;
            for w in &want {
                let best = (0..got.len())
                    .filter(|&j| !used[j] && (got[j] - w).abs() <= within)
                    .min_by(|&a, &b| (got[a] - w).abs().total_cmp(&(got[b] - w).abs()));
                if let Some(j) = best {
                    used[j] = true;
                    out.matched += 1;
                    out.offsets.push(got[j] - w);
                }
            }
            let inside = |j: usize| got[j] >= lo && got[j] <= hi;
            out.found += (0..got.len()).filter(|&j| inside(j) && used[j]).count();
            let extra = (0..got.len()).filter(|&j| !used[j] && inside(j)).count();
            out.extra += extra;
            out.found += extra;
            out.annotated += want.len();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_of_every_convention() {
        use FootEventKind::*;
        assert_eq!(classify("Left", "Foot Strike"), Some((Side::Left, Strike)));
        assert_eq!(classify("Right", "Foot Off2"), Some((Side::Right, Off)));
        assert_eq!(classify("General", "LHS"), Some((Side::Left, Strike)));
        assert_eq!(classify("", "RTO"), Some((Side::Right, Off)));
        assert_eq!(classify("Left", "Event"), None);
        assert_eq!(classify("General", "Start"), None);
    }

    #[test]
    fn one_to_one_within_the_tolerance_and_extras_inside_the_span() {
        use FootEventKind::*;
        let a = |side, kind, frame| Annotated { side, kind, frame };
        let truth = [a(Side::Left, Strike, 100.0), a(Side::Left, Off, 160.0), a(Side::Left, Strike, 210.4)];
        let e = |kind, frame: usize| FootEvent { side: Side::Left, kind, frame, time: frame as f64 / 100.0 };
        // 99 and 101 are as near to 100: the first takes it, 101 is extra;
        // 163 is 3 frames off; 212 matches 210.4; 400 is outside the span (210.4 + 20)
        let found = [e(Strike, 99), e(Strike, 101), e(Off, 163), e(Strike, 212), e(Strike, 400)];
        let s = score(&truth, &found, 2.0, 100.0);
        assert_eq!((s.annotated, s.matched, s.extra, s.found), (3, 2, 2, 4));
        assert!((s.offsets[1] - 1.6).abs() < 1e-9, "{:?}", s.offsets);
        let s3 = score(&truth, &found, 3.0, 100.0);
        assert_eq!((s3.matched, s3.extra), (3, 1));
    }
}
