//! Foot contacts of a loaded clip (issue 25): the feet found by name or chosen, the marker
//! gaps filled, then [`method::contacts`](crate::method::contacts) at the clip's own rate.

use crate::method::body::valid;
use crate::method::contacts::{
    Contact, Foot, FootEvent, FootOptions, Side, Take, contacts, feet_of, find_feet, find_pelvis, foot_events,
    gait_phase,
};
use crate::motion::{Clip, gaps, select};
use crate::segment::ParamError;
use serde::Serialize;

/// A clip's foot contacts and their events, at the clip's rate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FootContacts {
    /// Frames per second of the clip (the frames below are its frames).
    pub fps: f64,
    /// Number of frames.
    pub frames: usize,
    /// The points each foot was made of, by name.
    pub feet: Vec<FootPoints>,
    /// The thresholds used.
    pub options: FootOptions,
    /// Each foot's contacts, in order of start.
    pub contacts: Vec<Contact>,
    /// Their Foot Strike and Foot Off events, in order of frame.
    pub events: Vec<FootEvent>,
    /// Each foot's gait phase per frame ([`gait_phase`]: 0 at a strike, to 1 at the next).
    pub phase: Vec<FootPhase>,
}

/// One foot's gait phase per frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FootPhase {
    /// Which foot.
    pub side: Side,
    /// Per frame, `null` outside its first and last strikes.
    pub values: Vec<Option<f64>>,
}

/// The points of one foot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FootPoints {
    /// Which foot.
    pub side: Side,
    /// Its points' names.
    pub points: Vec<String>,
}

/// The foot contacts of `clip`: feet from `feet` (comma-separated names or glob patterns,
/// each on the side its name gives) or, without it, every point named like a foot's.
pub fn foot_contacts(clip: &Clip, feet: Option<&str>, opts: &FootOptions) -> Result<FootContacts, ParamError> {
    for (name, v) in [("the filter's stride harmonics", opts.harmonics), ("the smallest step", opts.min_step)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ParamError::range(name, "positive", v));
        }
    }
    let found = match feet {
        Some(list) => {
            let chosen = select::select_indices(&clip.names, list).map_err(|e| ParamError::unusable(e.to_string()))?;
            feet_of(&clip.names, chosen)
        }
        None => find_feet(&clip.names),
    };
    if found.is_empty() {
        return Err(ParamError::unusable(
            "no foot points found (names like LHEE, LTOE, LeftFoot, lfoot): choose them with --feet",
        ));
    }
    let (filled, _) = gaps::filled(clip);
    let rig = super::body_rig(&filled);
    // the pelvis by name; else the body's root; else every point's mean
    let mut pelvis = find_pelvis(&clip.names);
    if pelvis.is_empty() {
        pelvis = rig.root.map_or_else(|| (0..clip.points()).collect(), |r| vec![r]);
    }
    // a point never measured (a marker the lab labelled but did not capture) is no foot point
    let measured = |p: usize| (0..clip.frames).any(|t| valid(&clip.positions[3 * (t * clip.points() + p)..][..3]));
    let parts: Vec<(Side, Vec<usize>, Vec<usize>)> = found
        .iter()
        .filter_map(|f| {
            let kept = Foot { side: f.side, points: f.points.iter().copied().filter(|&p| measured(p)).collect() };
            let (heel, toe) = kept.heel_and_toe(&clip.names);
            (!heel.is_empty()).then_some((f.side, heel, toe))
        })
        .collect();
    let take = Take {
        positions: &filled.positions,
        measured: &clip.positions,
        points: filled.points(),
        fps: filled.fps,
        up: rig.up,
    };
    let found_contacts = contacts(&take, &parts, &pelvis, opts);
    let events = foot_events(&found_contacts, filled.frames, filled.fps);
    Ok(FootContacts {
        fps: filled.fps,
        frames: filled.frames,
        feet: found
            .iter()
            .map(|f| FootPoints { side: f.side, points: f.points.iter().map(|&i| clip.names[i].clone()).collect() })
            .collect(),
        options: *opts,
        phase: found
            .iter()
            .map(|f| FootPhase { side: f.side, values: gait_phase(&events, f.side, filled.frames) })
            .collect(),
        contacts: found_contacts,
        events,
    })
}
