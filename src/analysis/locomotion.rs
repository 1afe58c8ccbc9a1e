//! Locomotion of a loaded clip's segments (issue 40): the body's track and the foot contacts
//! taken once, then [`method::locomotion`](crate::method::locomotion) per segment at the
//! clip's own rate.

use super::feet::{FootPoints, foot_contacts};
use crate::method::body::BodyRig;
use crate::method::contacts::{
    Contact, FootEvent, FootEventKind, FootOptions, Side, body_height, find_pelvis, side_of,
};
use crate::method::gait::horizontal_axes;
use crate::method::locomotion::{BodyTrack, Locomotion, locomotion, stride_time};
use crate::motion::{Clip, gaps};

/// The body's track of a clip: its root (a skeleton's body root, else a marker set's pelvis
/// markers, else every marker's mean) and its left (a skeleton's hips, a marker set's left
/// pelvis markers less its right ones, turned by their names' sides).
pub fn body_track(clip: &Clip) -> BodyTrack {
    body_track_of_filled(&gaps::filled(clip).0)
}

/// [`body_track`] of a clip whose gaps are filled.
fn body_track_of_filled(filled: &Clip) -> BodyTrack {
    let rig = super::body_rig(filled);
    let n = filled.points();
    let mean = |t: usize, set: &[usize]| -> Option<[f64; 3]> {
        let ok: Vec<[f64; 3]> =
            set.iter().map(|&p| filled.point(t, p)).filter(|v| v.iter().all(|x| x.is_finite())).collect();
        (!ok.is_empty()).then(|| {
            let k = ok.len() as f64;
            [0, 1, 2].map(|i| ok.iter().map(|v| v[i]).sum::<f64>() / k)
        })
    };
    let (h0, h1) = horizontal_axes(rig.up);
    let (root_set, left_set, right_set) = match rig.root {
        Some(r) => {
            let (l, rr) = sided_pair(&filled.names, &rig);
            (vec![r], l, rr)
        }
        None => {
            let pelvis = find_pelvis(&filled.names);
            let side = |s: Side| -> Vec<usize> {
                pelvis.iter().copied().filter(|&p| side_of(&filled.names[p]) == Some(s)).collect()
            };
            let root = if pelvis.is_empty() { (0..n).collect() } else { pelvis.clone() };
            (root, side(Side::Left), side(Side::Right))
        }
    };
    let root = (0..filled.frames).map(|t| mean(t, &root_set).unwrap_or([f64::NAN; 3])).collect();
    let left = (0..filled.frames)
        .map(|t| {
            let (l, r) = (mean(t, &left_set)?, mean(t, &right_set)?);
            let v = [l[h0] - r[h0], l[h1] - r[h1]];
            (v[0] != 0.0 || v[1] != 0.0).then_some(v)
        })
        .collect();
    BodyTrack {
        root,
        left,
        up: rig.up,
        height: body_height(&filled.positions, n, rig.up),
        fps: filled.fps,
        metres_per_unit: filled.format.spec().metres_per_unit,
    }
}

/// A skeleton's hips as (left, right) points: the rig's pair across the body, in the order
/// their names' sides give (as found where the names do not tell).
fn sided_pair(names: &[String], rig: &BodyRig) -> (Vec<usize>, Vec<usize>) {
    match rig.across {
        Some((a, b)) => match (side_of(&names[a]), side_of(&names[b])) {
            (Some(Side::Right), _) | (_, Some(Side::Left)) => (vec![b], vec![a]),
            _ => (vec![a], vec![b]),
        },
        None => (Vec::new(), Vec::new()),
    }
}

/// The events of steps: a Foot Strike counts only if its foot swung to it, its heel moving
/// horizontally relative to the root by at least `min_step` body heights since the foot's
/// last Foot Off (a foot that only rocks while the hands wave takes no step; on a treadmill
/// the swing is as long as overground).
fn swung(filled: &Clip, track: &BodyTrack, feet: &[FootPoints], events: &[FootEvent], min_step: f64) -> Vec<FootEvent> {
    let (h0, h1) = horizontal_axes(track.up);
    // each side's heel points, found once
    let heels: [Vec<usize>; 2] = [Side::Left, Side::Right].map(|side| {
        feet.iter()
            .filter(|f| f.side == side)
            .flat_map(|f| f.heel.iter().filter_map(|n| filled.names.iter().position(|m| m == n)))
            .collect()
    });
    let heel = |side: Side, t: usize| -> Option<[f64; 2]> {
        let idx = &heels[usize::from(side == Side::Right)];
        let ok: Vec<[f64; 3]> =
            idx.iter().map(|&p| filled.point(t, p)).filter(|v| v.iter().all(|x| x.is_finite())).collect();
        let r = track.root.get(t)?;
        (!ok.is_empty()).then(|| {
            let k = ok.len() as f64;
            let m = |a: usize| ok.iter().map(|v| v[a]).sum::<f64>() / k;
            [m(h0) - r[h0], m(h1) - r[h1]]
        })
    };
    let mut last_off: [Option<usize>; 2] = [None, None];
    let mut out = Vec::with_capacity(events.len());
    for e in events {
        let k = usize::from(e.side == Side::Right);
        match e.kind {
            FootEventKind::Off => {
                last_off[k] = Some(e.frame);
                out.push(*e);
            }
            FootEventKind::Strike => {
                // (a foot's first strike swung from where the foot was when the take began)
                let from = last_off[k].unwrap_or(0);
                let swing = heel(e.side, from).zip(heel(e.side, e.frame));
                let long = swing.is_some_and(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]) >= min_step * track.height);
                if long {
                    out.push(*e);
                }
            }
        }
    }
    out
}

/// A clip ready to say what its spans are as locomotion.
#[derive(Clone, Debug)]
pub struct ClipLocomotion {
    /// The body's track.
    pub track: BodyTrack,
    /// The foot contacts (none where no feet were found).
    pub contacts: Vec<Contact>,
    /// Their events.
    pub events: Vec<FootEvent>,
    /// The take's stride time, seconds, where it steps.
    pub stride: Option<f64>,
}

impl ClipLocomotion {
    /// The body's track and foot contacts of `clip` (a clip without feet has no steps).
    pub fn of(clip: &Clip) -> ClipLocomotion {
        let (filled, _) = gaps::filled(clip);
        let track = body_track_of_filled(&filled);
        let opts = FootOptions::default();
        let (contacts, events) = match foot_contacts(clip, None, &opts) {
            Ok(c) => {
                let events = swung(&filled, &track, &c.feet, &c.events, opts.min_step);
                (c.contacts, events)
            }
            Err(_) => (Vec::new(), Vec::new()),
        };
        let stride = stride_time(&events);
        ClipLocomotion { track, contacts, events, stride }
    }

    /// The locomotion of the clip's frames `a..b`.
    pub fn span(&self, a: usize, b: usize) -> Locomotion {
        locomotion(&self.track, &self.contacts, &self.events, (a, b), self.stride)
    }

    /// The locomotion from `start` to `end`, seconds.
    pub fn between(&self, start: f64, end: f64) -> Locomotion {
        let frames = self.track.root.len();
        let at = |t: f64| ((t * self.track.fps).round().max(0.0) as usize).min(frames);
        self.span(at(start), at(end))
    }
}
