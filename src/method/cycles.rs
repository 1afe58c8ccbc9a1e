//! Gait cycles a lab reads (issue 38): per side each stride (strike to the same foot's next
//! strike) with its stance and swing, and over the take the cadence, the walking speed and
//! how much of the time both feet, or neither, are down.
//!
//! The walking speed is how fast the pelvis passes over the feet on the ground: over each
//! run of frames with the same feet down (and measured), the pelvis's horizontal
//! displacement relative to them, summed and divided by the time a foot was down. On a
//! treadmill the feet move back with the belt while the pelvis stays, overground they stay
//! while the pelvis moves: the same figure.

use super::contacts::{Contact, FootEvent, FootEventKind, Side};
use super::gait::{Tracks, horizontal_axes};
use serde::{Deserialize, Serialize};

/// One stride of one foot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stride {
    /// Which foot.
    pub side: Side,
    /// Its Foot Strike's frame.
    pub start_frame: usize,
    /// The same foot's next Foot Strike's frame.
    pub end_frame: usize,
    /// The Foot Off between them.
    pub off_frame: usize,
    /// Strike to strike, seconds.
    pub duration: f64,
    /// Strike to off, seconds.
    pub stance: f64,
    /// Off to the next strike, seconds.
    pub swing: f64,
}

/// One side's strides in summary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideCycles {
    /// Which foot.
    pub side: Side,
    /// Its complete strides.
    pub strides: usize,
    /// Mean stride time, seconds.
    pub stride_time: f64,
    /// Mean stance, seconds.
    pub stance: f64,
    /// Mean swing, seconds.
    pub swing: f64,
    /// Stance as a share of the stride, percent (about 60 walking, under 50 running).
    pub stance_percent: f64,
}

/// A take's gait cycles.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GaitCycles {
    /// Every complete stride, in order of start (left before right on a tie).
    pub strides: Vec<Stride>,
    /// Each side's summary (sides with a stride only).
    pub sides: Vec<SideCycles>,
    /// Steps a minute (two per stride), from the mean stride time of both sides.
    pub cadence: Option<f64>,
    /// Walking speed in metres a second, where the format states its units.
    pub speed: Option<f64>,
    /// Walking speed in body heights a second (the points' vertical spread).
    pub speed_bh: Option<f64>,
    /// Share of the time with both feet down, over the frames inside a stride of each foot
    /// (where both feet's states are known).
    pub double_support: Option<f64>,
    /// Share of that time with neither foot down: a run's flight (0 walking).
    pub flight: Option<f64>,
}

/// The strides of `events` (one side's strike, off and next strike), at `fps`.
pub fn strides(events: &[FootEvent], fps: f64) -> Vec<Stride> {
    let mut out = Vec::new();
    for side in [Side::Left, Side::Right] {
        let mine: Vec<&FootEvent> = events.iter().filter(|e| e.side == side).collect();
        for (i, e) in mine.iter().enumerate() {
            if e.kind != FootEventKind::Strike {
                continue;
            }
            let off = mine[i + 1..].iter().find(|o| o.kind == FootEventKind::Off);
            let next = mine[i + 1..].iter().find(|o| o.kind == FootEventKind::Strike);
            if let (Some(off), Some(next)) = (off, next)
                && off.frame < next.frame
            {
                let (a, o, b) = (e.frame, off.frame, next.frame);
                out.push(Stride {
                    side,
                    start_frame: a,
                    end_frame: b,
                    off_frame: o,
                    duration: (b - a) as f64 / fps,
                    stance: (o - a) as f64 / fps,
                    swing: (b - o) as f64 / fps,
                });
            }
        }
    }
    out.sort_by_key(|s| (s.start_frame, s.side == Side::Right));
    out
}

/// The gait cycles of a take's `contacts` and `events`, with its `tracks` (their frames the
/// take's, `up` its vertical axis) at `fps`; the speed in metres where `metres_per_unit` is
/// known.
pub fn gait_cycles(
    contacts: &[Contact],
    events: &[FootEvent],
    tracks: &Tracks,
    up: usize,
    fps: f64,
    metres_per_unit: Option<f64>,
) -> GaitCycles {
    let frames = tracks.pelvis.len();
    let (h0, h1) = horizontal_axes(up);
    let strides = strides(events, fps);
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let sides: Vec<SideCycles> = [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|side| {
            let mine: Vec<&Stride> = strides.iter().filter(|s| s.side == side).collect();
            let of = |f: fn(&Stride) -> f64| mean(&mine.iter().map(|s| f(s)).collect::<Vec<_>>());
            let (t, st, sw) = (of(|s| s.duration)?, of(|s| s.stance)?, of(|s| s.swing)?);
            Some(SideCycles {
                side,
                strides: mine.len(),
                stride_time: t,
                stance: st,
                swing: sw,
                stance_percent: 100.0 * st / t,
            })
        })
        .collect();
    let cadence = mean(&strides.iter().map(|s| s.duration).collect::<Vec<_>>()).map(|t| 120.0 / t);
    // the pelvis over the supporting feet: each run of frames with the same feet down adds
    // the length of the pelvis's displacement relative to them (their mean); a foot is its
    // heel over the first half of its contact and its toe over the second (the heel rises
    // before the foot lifts, the toe stays down to the end)
    let track = |side: Side| tracks.sides.iter().position(|&s| s == side).map(|i| &tracks.feet[i]);
    // per side and frame: the contact covering it, if any (a side's contacts do not overlap)
    let covering = |side: Side| -> Vec<Option<&Contact>> {
        let mut out = vec![None; frames];
        for c in contacts.iter().filter(|c| c.side == side) {
            for slot in &mut out[c.start_frame.min(frames)..c.end_frame.min(frames)] {
                slot.get_or_insert(c);
            }
        }
        out
    };
    let cover = [covering(Side::Left), covering(Side::Right)];
    let state = |i: usize, side: Side, t: usize| -> u8 {
        let seen = track(side).is_some_and(|f| f.heel_seen[t] || f.toe_seen[t]);
        match cover[i][t] {
            Some(c) if seen && tracks.pelvis_seen[t] => {
                1 + u8::from(2 * (t - c.start_frame) >= c.end_frame - c.start_frame)
            }
            _ => 0,
        }
    };
    let support = |t: usize| [state(0, Side::Left, t), state(1, Side::Right, t)];
    let rel = |t: usize, feet: [u8; 2]| -> [f64; 2] {
        let down: Vec<[f64; 2]> = [Side::Left, Side::Right]
            .into_iter()
            .zip(feet)
            .filter(|(_, d)| *d > 0)
            .filter_map(|(s, d)| track(s).map(|f| if d == 2 { f.toe[t] } else { f.heel[t] }))
            .map(|p| [p[h0], p[h1]])
            .collect();
        let k = down.len() as f64;
        let f = down.iter().fold([0.0; 2], |a, p| [a[0] + p[0] / k, a[1] + p[1] / k]);
        [tracks.pelvis[t][h0] - f[0], tracks.pelvis[t][h1] - f[1]]
    };
    let (mut travel, mut time, mut t) = (0.0, 0.0, 0usize);
    while t + 1 < frames {
        let feet = support(t);
        let mut end = t + 1;
        while end + 1 < frames && support(end) == feet {
            end += 1;
        }
        if feet.iter().any(|&d| d > 0) {
            let (a, b) = (rel(t, feet), rel(end, feet));
            travel += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            time += (end - t) as f64 / fps;
        }
        t = end;
    }
    let speed_units = (time > 0.0).then(|| travel / time);
    // both down and neither down, over the frames inside a stride of each foot (where both
    // feet's states are known: a missed event leaves its foot's stride out)
    let within = |side: Side| -> Vec<bool> {
        let mut out = vec![false; frames];
        for s in strides.iter().filter(|s| s.side == side) {
            out[s.start_frame.min(frames)..s.end_frame.min(frames)].fill(true);
        }
        out
    };
    let inside = [within(Side::Left), within(Side::Right)];
    let (mut span, mut both, mut none) = (0usize, 0usize, 0usize);
    for t in 0..frames {
        if inside[0][t] && inside[1][t] {
            span += 1;
            match (cover[0][t].is_some(), cover[1][t].is_some()) {
                (true, true) => both += 1,
                (false, false) => none += 1,
                _ => {}
            }
        }
    }
    let share = |k: usize| (span > 0).then(|| k as f64 / span as f64);
    let (double_support, flight) = (share(both), share(none));
    GaitCycles {
        strides,
        sides,
        cadence,
        speed: speed_units.and_then(|s| metres_per_unit.map(|m| s * m)),
        speed_bh: speed_units.filter(|_| tracks.height > 0.0).map(|s| s / tracks.height),
        double_support,
        flight,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::gait::FootTrack;

    #[test]
    fn strides_and_shares_by_hand() {
        let fps = 100.0;
        let ev = |side, kind, frame: usize| FootEvent { side, kind, frame, time: frame as f64 / fps };
        use FootEventKind::*;
        use Side::*;
        // left: strike 10, off 70, strike 110, off 170, strike 210; right: off 20, strike 60,
        // off 120, strike 160
        let events = [
            ev(Left, Strike, 10),
            ev(Right, Off, 20),
            ev(Right, Strike, 60),
            ev(Left, Off, 70),
            ev(Left, Strike, 110),
            ev(Right, Off, 120),
            ev(Right, Strike, 160),
            ev(Left, Off, 170),
            ev(Left, Strike, 210),
        ];
        let c = |side, a: usize, b: usize| Contact {
            side,
            start_frame: a,
            end_frame: b,
            start_time: a as f64 / fps,
            end_time: b as f64 / fps,
        };
        let contacts = [
            c(Left, 10, 70),
            c(Right, 0, 20),
            c(Right, 60, 120),
            c(Left, 110, 170),
            c(Right, 160, 300),
            c(Left, 210, 300),
        ];
        // the pelvis moves 1 unit a second along x; the feet stay where they are put
        let foot = || FootTrack {
            heel: vec![[0.5, 0.1, 0.0]; 300],
            toe: vec![[0.5, 0.1, 0.0]; 300],
            heel_seen: vec![true; 300],
            toe_seen: vec![true; 300],
        };
        let tracks = Tracks {
            sides: vec![Left, Right],
            feet: vec![foot(), foot()],
            pelvis: (0..300).map(|t| [t as f64 / fps, 0.0, 1.0]).collect(),
            pelvis_seen: vec![true; 300],
            height: 2.0,
        };
        let cy = gait_cycles(&contacts, &events, &tracks, 2, fps, Some(0.001));
        let got: Vec<(Side, usize, usize, usize)> =
            cy.strides.iter().map(|s| (s.side, s.start_frame, s.off_frame, s.end_frame)).collect();
        assert_eq!(got, vec![(Left, 10, 70, 110), (Right, 60, 120, 160), (Left, 110, 170, 210)]);
        assert!((cy.sides[0].stance_percent - 60.0).abs() < 1e-9 && cy.sides[0].strides == 2);
        assert!((cy.cadence.unwrap() - 120.0).abs() < 1e-9, "{:?}", cy.cadence);
        assert!((cy.speed_bh.unwrap() - 0.5).abs() < 1e-9 && (cy.speed.unwrap() - 0.001).abs() < 1e-12);
        // inside strides of both feet: 60..160 (left 10..210, right 60..160): both down
        // 60..70 and 110..120 (20 frames of 100); never none
        assert!((cy.double_support.unwrap() - 0.2).abs() < 1e-9 && cy.flight == Some(0.0), "{cy:?}");
    }
}
