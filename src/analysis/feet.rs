//! Foot contacts of a loaded clip (issue 25): the feet found by name or chosen, the marker
//! gaps filled, then [`method::contacts`](crate::method::contacts) at the clip's own rate.

use crate::method::body::valid;
use crate::method::contacts::{
    Contact, Foot, FootEvent, FootOptions, Side, contacts, feet_of, find_feet, find_pelvis, foot_events, gait_phase,
};
use crate::method::cycles::{GaitCycles, gait_cycles};
use crate::method::gait::Take;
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
    /// The points the pelvis (the progression's origin and the walking speed's) was taken
    /// from: the iliac spines and sacrum, a pelvis or hips joint, else the body's root, else
    /// every point.
    pub pelvis: Vec<String>,
    /// The strides, stance and swing, cadence and walking speed of these events.
    pub cycles: GaitCycles,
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
    /// Those that place its strikes (heel; else ankle), measured somewhere in the take.
    pub heel: Vec<String>,
    /// Those that place its offs (toe and metatarsals; else the heel's).
    pub toe: Vec<String>,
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
    if parts.is_empty() {
        let looked: Vec<&str> = found.iter().flat_map(|f| f.points.iter().map(|&i| clip.names[i].as_str())).collect();
        return Err(ParamError::unusable(format!(
            "the foot points ({}) hold no measured position in any frame: choose others with --feet",
            looked.join(", ")
        )));
    }
    let take = Take {
        positions: &filled.positions,
        measured: &clip.positions,
        points: filled.points(),
        fps: filled.fps,
        up: rig.up,
    };
    let tracks = take.tracks(&parts, &pelvis);
    let found_contacts = contacts(&take, &tracks, opts);
    let events = foot_events(&found_contacts, filled.frames, filled.fps);
    let cycles = gait_cycles(&found_contacts, &events, &tracks, rig.up, filled.fps, clip.format.spec().metres_per_unit);
    let names = |v: &[usize]| -> Vec<String> { v.iter().map(|&i| clip.names[i].clone()).collect() };
    Ok(FootContacts {
        fps: filled.fps,
        frames: filled.frames,
        feet: found
            .iter()
            .map(|f| {
                let used = parts.iter().find(|(s, ..)| *s == f.side);
                FootPoints {
                    side: f.side,
                    points: names(&f.points),
                    heel: used.map_or_else(Vec::new, |(_, h, _)| names(h)),
                    toe: used.map_or_else(Vec::new, |(_, _, t)| names(t)),
                }
            })
            .collect(),
        options: *opts,
        pelvis: names(&pelvis),
        cycles,
        phase: found
            .iter()
            .map(|f| FootPhase { side: f.side, values: gait_phase(&events, f.side, filled.frames) })
            .collect(),
        contacts: found_contacts,
        events,
    })
}
