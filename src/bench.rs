//! The paper's Table 1 settings and synthetic motion for speed measurements
//! (`mocap-seg bench`, `cargo bench`).

use crate::kinds::Described;
use crate::library::{Entry, Library, Take};
use crate::segment::{self, Mode, SegmentParams};
use std::path::PathBuf;
use std::time::Instant;

/// One row of the paper's Table 1 (30 fps, velocity, euclidean).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperSetting {
    /// Label as in the paper (`1a` ... `5d`).
    pub label: &'static str,
    /// Number of markers.
    pub markers: usize,
    /// Novelty kernel width in frames.
    pub n_nov: usize,
    /// Filter width in frames.
    pub n_filt: usize,
    /// Threshold.
    pub theta: f64,
    /// The paper's T_data / T_comp (Matlab on a Core 2 Duo).
    pub paper_ratio: f64,
}

const fn row(
    label: &'static str,
    markers: usize,
    n_nov: usize,
    n_filt: usize,
    theta: f64,
    paper_ratio: f64,
) -> PaperSetting {
    PaperSetting { label, markers, n_nov, n_filt, theta, paper_ratio }
}

/// Table 1 of the paper, as quoted in ALGORITHM.md section 6.
pub const PAPER_TABLE_1: [PaperSetting; 13] = [
    row("1a", 27, 144, 35, 6.0, 35.6),
    row("1b", 27, 74, 19, 0.0, 72.2),
    row("2a", 16, 450, 111, 0.0, 5.0),
    row("2b", 16, 54, 13, 0.0, 103.0),
    row("3a", 41, 108, 27, 0.0, 36.5),
    row("3b", 41, 16, 3, 5.0, 205.0),
    row("4a", 17, 540, 135, 0.0, 3.1),
    row("4b", 17, 330, 87, 1.3, 9.6),
    row("4c", 17, 210, 53, 1.9, 25.5),
    row("5a", 24, 240, 81, 0.0, 19.0),
    row("5b", 24, 240, 59, 0.0, 17.4),
    row("5c", 24, 198, 49, 0.0, 23.8),
    row("5d", 24, 198, 33, 0.0, 23.9),
];

/// A deterministic stream of uniform numbers in `[0, 1)` for a seed (xorshift).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Smooth synthetic marker trajectories (`frames x 3 * markers`, millimetres) that change
/// character every few seconds, deterministic for a seed.
pub fn synthetic_motion(frames: usize, markers: usize, fps: f64, seed: u64) -> Vec<f64> {
    let mut rand = uniform(seed);
    let dim = 3 * markers;
    let segment_len = (4.0 * fps) as usize;
    let mut freq = vec![0.0; dim];
    let mut amp = vec![0.0; dim];
    let mut phase: Vec<f64> = (0..dim).map(|_| rand() * std::f64::consts::TAU).collect();
    let base: Vec<f64> = (0..dim).map(|_| 1000.0 * (rand() - 0.5)).collect();
    let mut out = Vec::with_capacity(frames * dim);
    for t in 0..frames {
        if t % segment_len.max(1) == 0 {
            for i in 0..dim {
                freq[i] = 0.2 + 2.0 * rand();
                amp[i] = 20.0 + 200.0 * rand();
            }
        }
        for i in 0..dim {
            phase[i] += std::f64::consts::TAU * freq[i] / fps;
            out.push(base[i] + amp[i] * phase[i].sin());
        }
    }
    out
}

/// A measured row: the setting, seconds of data, compute seconds per mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchRow {
    /// The paper's setting.
    pub setting: PaperSetting,
    /// Seconds of motion segmented.
    pub data_seconds: f64,
    /// Online: features + segmentation + flush.
    pub online_seconds: f64,
    /// Offline: features + banded distances + segmentation.
    pub offline_seconds: f64,
    /// Boundaries found online (a sanity figure: the work was done).
    pub boundaries: usize,
    /// Floating-point operations the online run spends
    /// ([`online_flops`](segment::blocks::online_flops)).
    pub online_flops: f64,
}

/// Runs one setting on `seconds` of synthetic motion at 30 fps.
pub fn run_setting(s: &PaperSetting, seconds: f64) -> Result<BenchRow, segment::ParamError> {
    let fps = 30.0;
    let frames = (seconds * fps) as usize;
    let dim = 3 * s.markers;
    let pos = synthetic_motion(frames, s.markers, fps, s.n_nov as u64);
    let p = SegmentParams::new(s.n_nov, s.n_filt, s.theta)?;
    let t0 = Instant::now();
    let f = segment::features(&pos, dim, 1)?;
    let on = segment::segment_levels(&f, dim, &[p], Mode::Online, false)?;
    let online_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let f = segment::features(&pos, dim, 1)?;
    let _off = segment::segment_levels(&f, dim, &[p], Mode::Offline, false)?;
    let offline_seconds = t1.elapsed().as_secs_f64();
    Ok(BenchRow {
        setting: *s,
        data_seconds: frames as f64 / fps,
        online_seconds,
        offline_seconds,
        boundaries: on[0].boundaries.len(),
        online_flops: segment::blocks::online_flops(frames, dim, &[p]),
    })
}

/// A synthetic library for timing `kinds` and `find` at scale: `segments` segments (takes of
/// 50) whose descriptors (`width` values) scatter around `kinds` centres, the kind of each
/// returned alongside. The two halves of a segment differ about as much as two segments of
/// one kind do (a little more: real halves also differ in phase), as in real takes.
pub fn synthetic_library(segments: usize, kinds: usize, width: usize, seed: u64) -> (Library, Vec<usize>) {
    let mut rand = uniform(seed);
    let spread = 0.05;
    let centres: Vec<Vec<f64>> = (0..kinds.max(1)).map(|_| (0..width).map(|_| 2.0 * rand() - 1.0).collect()).collect();
    let mut lib = Library::new(PathBuf::from("synthetic"), "synthetic".into());
    let mut truth = Vec::with_capacity(segments);
    for s in 0..segments {
        if s % 50 == 0 {
            lib.takes.push(Take {
                file: format!("take_{:05}.bvh", s / 50),
                segments: Vec::new(),
                described: Described::default(),
            });
        }
        let k = (rand() * centres.len() as f64) as usize % centres.len();
        truth.push(k);
        // uniform noise of this half-width has the standard deviation `spread`
        let d: Vec<f32> = centres[k].iter().map(|c| (c + spread * 3f64.sqrt() * (2.0 * rand() - 1.0)) as f32).collect();
        let take = lib.takes.last_mut().expect("a take was pushed");
        let n = take.segments.len() as f64;
        take.segments.push(Entry {
            segment: take.segments.len(),
            start_time: 4.0 * n,
            end_time: 4.0 * n + 4.0,
            tags: Vec::new(),
            locomotion: None,
        });
        take.described.descriptors.push(Some(d));
        take.described.halves.push(1.5 * spread * 2f64.sqrt() * (0.9 + 0.2 * rand()));
    }
    (lib, truth)
}
