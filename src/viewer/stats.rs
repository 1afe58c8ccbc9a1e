//! `mocap-seg view --frame-stats SECONDS`: plays the clip for that long (wall time, once it
//! is open and has rendered a second), then prints its frame times as one JSON line and exits.
//! How smooth the viewer is in a given build, measured where it runs.

use super::Viewer;
use bevy::prelude::*;

/// Frame times being gathered.
#[derive(Resource, Debug)]
pub(super) struct FrameStats {
    /// How long to gather, seconds.
    seconds: f64,
    /// Frames rendered with the clip open, before the gathering starts (warm-up).
    warm: u32,
    /// Wall time gathered so far, seconds.
    elapsed: f64,
    /// Each frame's time, milliseconds.
    times: Vec<f64>,
}

impl FrameStats {
    /// Gathers for `seconds`.
    pub(super) fn new(seconds: f64) -> Self {
        FrameStats { seconds, warm: 0, elapsed: 0.0, times: Vec::new() }
    }
}

/// The `q` quantile (0..1) of sorted `v`.
fn quantile(v: &[f64], q: f64) -> f64 {
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Counts each frame's real time while the clip plays; prints and exits when done.
pub(super) fn gather(
    mut stats: ResMut<FrameStats>,
    mut viewer: ResMut<Viewer>,
    time: Res<Time<Real>>,
    mut exit: MessageWriter<AppExit>,
) {
    if viewer.loaded.is_none() {
        return;
    }
    viewer.playing = true;
    // a second of frames first: shaders and the first analysis settle
    if stats.warm < 60 {
        stats.warm += 1;
        return;
    }
    let dt = time.delta_secs_f64();
    stats.elapsed += dt;
    stats.times.push(1000.0 * dt);
    if stats.elapsed < stats.seconds {
        return;
    }
    let mut v = stats.times.clone();
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "{}",
        serde_json::json!({
            "frames": v.len(),
            "seconds": stats.elapsed,
            "frame_ms": { "mean": mean, "median": quantile(&v, 0.5), "p95": quantile(&v, 0.95), "p99": quantile(&v, 0.99), "max": v[v.len() - 1] },
        })
    );
    exit.write(AppExit::Success);
}
