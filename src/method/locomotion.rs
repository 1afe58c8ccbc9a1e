//! What a span of a take is as locomotion (issue 40): still, a walk, a run or other; how fast
//! (metres a second where the format states units, body heights a second always); which way
//! relative to where the body faces; how fast the facing turns; its steps.
//!
//! Read from the body's root (its horizontal path, smoothed over one stride so the sway of
//! each step is not travel), the facing (the hips or pelvis across the body, not the root's
//! rotation, which many files leave fixed) and the foot contacts:
//! - `still`: fewer than two steps and the root slower than [`STILL_BH`];
//! - `walk`: steps with more time on both feet than on neither (double support);
//! - `run`: steps with more time on neither foot (flight) than on both, or faster than any
//!   walk (a Froude number `v^2 / (g * leg)` over 1);
//! - `other`: steps with neither, or travel without steps (a dance, a slide, feet not found).

use super::contacts::{Contact, FootEvent, FootEventKind, Side};
use super::gait::horizontal_axes;
use serde::{Deserialize, Serialize};

/// Below this root speed, body heights a second, a span without steps is still: a tenth of a
/// body height a second (0.17 m/s for a 1.7 m person) is under the slowest walking speeds
/// measured in people who still walk (household ambulation, under 0.4 m/s: Fritz & Lusardi
/// 2009, "White paper: walking speed: the sixth vital sign").
pub const STILL_BH: f64 = 0.1;

/// The height of a body whose file does not state its units, metres: an adult's (the mean
/// stature of adults is 1.6-1.8 m; the Froude number below needs a length).
pub const HUMAN_HEIGHT: f64 = 1.7;

/// Leg length as a share of body height (greater trochanter to floor: Winter,
/// "Biomechanics and Motor Control of Human Movement", anthropometric table, 0.530 H).
pub const LEG: f64 = 0.53;

/// Gravity, m/s^2.
const G: f64 = 9.81;

/// How a span moves.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gait {
    /// No steps, the root barely travels.
    Still,
    /// Steps with double support.
    Walk,
    /// Steps with a flight phase.
    Run,
    /// Steps with neither, or travel without steps.
    Other,
}

impl Gait {
    /// The name written in documents (`walk`).
    pub fn name(self) -> &'static str {
        match self {
            Gait::Still => "still",
            Gait::Walk => "walk",
            Gait::Run => "run",
            Gait::Other => "other",
        }
    }
}

/// A span of a take as locomotion.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Locomotion {
    /// Still, walk, run or other.
    pub gait: Gait,
    /// The root's horizontal speed along its path, metres a second (`None` where the format
    /// does not state its units).
    pub speed: Option<f64>,
    /// The same in body heights a second.
    pub speed_bh: f64,
    /// The direction of travel relative to where the body faces, degrees: 0 forward, +90
    /// left, -90 right, +-180 backward (`None` when still, or without a facing).
    pub travel_angle_deg: Option<f64>,
    /// The facing's mean yaw rate, degrees a second, + turning left (counter-clockwise seen
    /// from above); `None` without a facing.
    pub turn_deg_s: Option<f64>,
    /// Foot strikes in the span.
    pub steps: usize,
    /// Steps a second (`None` with fewer than two).
    pub cadence_hz: Option<f64>,
    /// The share of the time from the first strike to the last with no foot down.
    pub flight: f64,
    /// The share of that time with both feet down.
    pub double_support: f64,
    /// How the root's height goes with its forward speed (their correlation, each less its
    /// average over a stride): below zero the body vaults over the stance leg (a walk),
    /// above zero it bounces on it (a run); `None` where either is constant.
    pub bounce: Option<f64>,
}

/// Which way a travel angle goes, by quarters: `forward` within 45 degrees of ahead,
/// `backward` within 45 of behind, `left` or `right` between (the automatic tags, the
/// coverage's cells and the kinds by locomotion all read it so).
pub fn way(travel_angle_deg: f64) -> &'static str {
    match travel_angle_deg {
        a if a.abs() <= 45.0 => "forward",
        a if a.abs() >= 135.0 => "backward",
        a if a > 0.0 => "left",
        _ => "right",
    }
}

/// Whether a facing that turns `total` degrees (+ left) over a span turns: `turn-left` or
/// `turn-right` from 45 degrees, an eighth of a turn (El-Gohary et al. 2014 count turns
/// from 45 degrees), else `None`.
pub fn turning(total: f64) -> Option<&'static str> {
    match total {
        t if t >= 45.0 => Some("turn-left"),
        t if t <= -45.0 => Some("turn-right"),
        _ => None,
    }
}

/// One line for people: `walk 1.21 m/s (0.71 body heights/s), forward, turning left 12 deg/s, 6 steps at 1.85/s`.
pub fn describe(l: &Locomotion) -> String {
    let mut s = l.gait.name().to_string();
    if l.gait == Gait::Still {
        return s;
    }
    match l.speed {
        Some(v) => s += &format!(" {v:.2} m/s ({:.2} body heights/s)", l.speed_bh),
        None => s += &format!(" {:.2} body heights/s", l.speed_bh),
    }
    if let Some(a) = l.travel_angle_deg {
        s += &format!(", {} ({a:.0} deg)", way(a));
    }
    if let Some(t) = l.turn_deg_s {
        s += &format!(", turning {} {:.0} deg/s", if t >= 0.0 { "left" } else { "right" }, t.abs());
    }
    if let Some(c) = l.cadence_hz {
        s += &format!(", {} steps at {c:.2}/s", l.steps);
    }
    s
}

/// A take's body as locomotion reads it, per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyTrack {
    /// The body's root (a skeleton's pelvis joint, a marker set's pelvis markers).
    pub root: Vec<[f64; 3]>,
    /// The body's left, horizontal ([`horizontal_axes`]), where there is a facing.
    pub left: Vec<Option<[f64; 2]>>,
    /// The vertical axis.
    pub up: usize,
    /// The body's height, in the take's units.
    pub height: f64,
    /// Frames per second.
    pub fps: f64,
    /// Metres per unit, where the format states its units.
    pub metres_per_unit: Option<f64>,
}

/// The centred moving average over `w` frames of `x`'s frames `a..b`, reading the frames around
/// the span too (fewer at the take's ends).
fn moving_average(x: &[[f64; 2]], (a, b): (usize, usize), w: usize) -> Vec<[f64; 2]> {
    let h = w / 2;
    let (lo, hi) = (a.saturating_sub(h), (b + h).min(x.len()));
    let mut sum = vec![[0.0; 2]; hi - lo + 1];
    for (i, p) in x[lo..hi].iter().enumerate() {
        sum[i + 1] = [sum[i][0] + p[0], sum[i][1] + p[1]];
    }
    (a..b)
        .map(|i| {
            let (l, r) = (i.saturating_sub(h).max(lo) - lo, (i + h + 1).min(hi) - lo);
            let n = (r - l) as f64;
            [(sum[r][0] - sum[l][0]) / n, (sum[r][1] - sum[l][1]) / n]
        })
        .collect()
}

/// The correlation over frames `a..b` of the root's height with its horizontal speed (on a
/// treadmill, `moving` false, its speed along the `facing`'s forward), each less its
/// average over `w` frames: below
/// zero the body vaults (a walk), above it bounces (a run); `None` where either is constant.
fn bounce(track: &BodyTrack, facing: &[[f64; 2]], (a, b): (usize, usize), w: usize, moving: bool) -> Option<f64> {
    let (h0, h1) = horizontal_axes(track.up);
    let len = track.root.len();
    if b < a + 3 || len < 3 {
        return None;
    }
    let mut height = Vec::with_capacity(b - a);
    let mut speed = Vec::with_capacity(b - a);
    for t in a..b {
        let (p, q) = (track.root[t.saturating_sub(1)], track.root[(t + 1).min(len - 1)]);
        let v = [q[h0] - p[h0], q[h1] - p[h1]];
        let l = facing[t - a];
        // a body that travels: its horizontal speed (the same backwards and round a curve);
        // on a treadmill its speed along its facing (the fluctuation is the same)
        let along = if moving {
            v[0].hypot(v[1])
        } else if l[0] != 0.0 || l[1] != 0.0 {
            v[0] * l[1] - v[1] * l[0]
        } else {
            return None;
        };
        height.push([track.root[t][track.up], 0.0]);
        speed.push([along, 0.0]);
    }
    // less their averages over a stride (the span's own frames)
    let (hs, vs) = (moving_average(&height, (0, height.len()), w), moving_average(&speed, (0, speed.len()), w));
    let x: Vec<f64> = height.iter().zip(&hs).map(|(p, m)| p[0] - m[0]).collect();
    let y: Vec<f64> = speed.iter().zip(&vs).map(|(p, m)| p[0] - m[0]).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (p, q) in x.iter().zip(&y) {
        sxy += (p - mx) * (q - my);
        sxx += (p - mx).powi(2);
        syy += (q - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// The take's stride time, seconds: the median time between one foot's consecutive strikes.
pub fn stride_time(events: &[FootEvent]) -> Option<f64> {
    let mut d = Vec::new();
    for side in [Side::Left, Side::Right] {
        let t: Vec<f64> =
            events.iter().filter(|e| e.side == side && e.kind == FootEventKind::Strike).map(|e| e.time).collect();
        d.extend(t.windows(2).map(|w| w[1] - w[0]));
    }
    d.sort_by(f64::total_cmp);
    (!d.is_empty()).then(|| d[d.len() / 2])
}

/// The locomotion of frames `a..b` of `track`, with the take's foot `contacts` and `events`
/// and its `stride` time (the smoothing window; 1 s, about a walking stride, without one).
pub fn locomotion(
    track: &BodyTrack,
    contacts: &[Contact],
    events: &[FootEvent],
    (a, b): (usize, usize),
    stride: Option<f64>,
) -> Locomotion {
    let b = b.min(track.root.len());
    let fps = track.fps;
    let n = b.saturating_sub(a);
    let seconds = n as f64 / fps;
    let (h0, h1) = horizontal_axes(track.up);
    let b = b.max(a);
    let flat: Vec<[f64; 2]> = track.root.iter().map(|p| [p[h0], p[h1]]).collect();
    let w = ((stride.unwrap_or(1.0) * fps).round() as usize).max(1);
    let path = moving_average(&flat, (a, b), w);
    let length: f64 = path.windows(2).map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1])).sum();
    let speed_u = if seconds > 0.0 { length / seconds } else { 0.0 };
    let height = if track.height > 0.0 { track.height } else { 1.0 };
    let speed_bh = speed_u / height;
    // the facing: its unwrapped yaw, and the travel in its frame
    let mut yaw: Vec<(f64, f64)> = Vec::new();
    let (mut fwd_sum, mut left_sum) = (0.0, 0.0);
    let mut last: Option<f64> = None;
    // the facing averaged over a stride (the pelvis swings either way with each step)
    let unit: Vec<[f64; 2]> = track
        .left
        .iter()
        .map(|l| {
            l.map_or([0.0, 0.0], |v| {
                let m = v[0].hypot(v[1]);
                [v[0] / m, v[1] / m]
            })
        })
        .collect();
    let facing = moving_average(&unit, (a, b), w);
    for i in 0..n {
        let l = facing[i];
        if track.left[a + i].is_none() || (l[0] == 0.0 && l[1] == 0.0) {
            continue;
        }
        let mut psi = l[1].atan2(l[0]);
        if let Some(p) = last {
            psi = p + (psi - p + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        }
        last = Some(psi);
        yaw.push((i as f64 / fps, psi));
        if i + 1 < n {
            let v = [path[i + 1][0] - path[i][0], path[i + 1][1] - path[i][1]];
            let (c, s) = (psi.cos(), psi.sin());
            // left is (c, s); forward a quarter turn clockwise from it, (s, -c)
            fwd_sum += v[0] * s - v[1] * c;
            left_sum += v[0] * c + v[1] * s;
        }
    }
    let turn_deg_s = (yaw.len() >= 2).then(|| {
        let m = yaw.len() as f64;
        let (mt, my) = (yaw.iter().map(|y| y.0).sum::<f64>() / m, yaw.iter().map(|y| y.1).sum::<f64>() / m);
        let (num, den) = yaw.iter().fold((0.0, 0.0), |(n, d), y| (n + (y.0 - mt) * (y.1 - my), d + (y.0 - mt).powi(2)));
        if den > 0.0 { (num / den).to_degrees() } else { 0.0 }
    });
    let moving = speed_bh >= STILL_BH;
    let travel_angle_deg = (moving && !yaw.is_empty()).then(|| left_sum.atan2(fwd_sum).to_degrees());
    // steps and how the feet share the time between the first strike and the last
    let strikes: Vec<&FootEvent> =
        events.iter().filter(|e| e.kind == FootEventKind::Strike && (a..b).contains(&e.frame)).collect();
    let steps = strikes.len();
    let cadence_hz = (steps >= 2)
        .then(|| (steps - 1) as f64 / (strikes[steps - 1].time - strikes[0].time))
        .filter(|c| c.is_finite());
    let (mut flight, mut double) = (0.0, 0.0);
    if steps >= 2 {
        let (from, to) = (strikes[0].frame, strikes[steps - 1].frame);
        let down =
            |t: usize, side: Side| contacts.iter().any(|c| c.side == side && (c.start_frame..c.end_frame).contains(&t));
        let (mut none, mut both) = (0usize, 0usize);
        for t in from..to {
            match (down(t, Side::Left), down(t, Side::Right)) {
                (false, false) => none += 1,
                (true, true) => both += 1,
                _ => {}
            }
        }
        let span = (to - from).max(1) as f64;
        (flight, double) = (none as f64 / span, both as f64 / span);
    }
    let stepping = steps >= 2 || (steps == 1 && moving);
    // no walk is faster than a Froude number of 1 (the body vaulting over a stiff leg would
    // leave the ground: Alexander 1989), whatever the contacts say
    let metres = track.metres_per_unit.map_or(HUMAN_HEIGHT, |m| m * height);
    let froude = (speed_bh * metres).powi(2) / (G * LEG * metres);
    // the pendulum or the spring: walking vaults over the stance leg, highest when slowest,
    // running bounces on it, lowest when slowest (Cavagna et al. 1977; McMahon et al. 1987:
    // a run without flight, "Groucho running", still bounces)
    let r = bounce(track, &facing, (a, b), w, moving);
    let gait = match (stepping, moving) {
        (false, false) => Gait::Still,
        (false, true) => Gait::Other,
        (true, _) if froude > 1.0 => Gait::Run,
        (true, _) => match r {
            Some(r) if r > 0.0 => Gait::Run,
            Some(r) if r < 0.0 => Gait::Walk,
            _ if flight > double => Gait::Run,
            _ if double > flight => Gait::Walk,
            _ => Gait::Other,
        },
    };
    Locomotion {
        gait,
        speed: track.metres_per_unit.map(|m| m * speed_u),
        speed_bh,
        travel_angle_deg,
        turn_deg_s,
        steps,
        cadence_hz,
        flight,
        double_support: double,
        bounce: r,
    }
}
