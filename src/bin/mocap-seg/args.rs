//! Options shared by the commands: how to read a file, and how to segment it.

use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::granularity::Granularity;
use bevy_mocap_seg::analysis::settings::{Method, Peaks, Settings};
use bevy_mocap_seg::analysis::{AnalysisOptions, DEFAULT_FPS};
use bevy_mocap_seg::method::body::FeatureKind;
use bevy_mocap_seg::motion::{self, AnimationChoice, Clip, LoadOptions, Motion};
use bevy_mocap_seg::segment::{Distance, Mode};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// How to read a motion file (everything but its path).
#[derive(Args, Debug, Clone)]
pub struct ReadArgs {
    /// ASF skeleton of an AMC file [default: the .asf beside it, e.g. 86_01.amc -> 86.asf].
    #[arg(long, value_name = "ASF")]
    pub skeleton: Option<PathBuf>,
    /// glTF animation by name or 0-based index [default: the first].
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
    /// Source frame rate: needed for CSV without a time column; overrides AMC's 120 fps and
    /// TSV's FREQUENCY; for glTF the rate the animation is sampled at [default glTF: 30].
    #[arg(long, value_name = "F")]
    pub source_fps: Option<f64>,
    /// Add BVH End Sites as extra points.
    #[arg(long)]
    pub end_sites: bool,
    /// Points to use: comma-separated names or glob patterns, e.g. 'Left*,Right*,Hips'
    /// [default: all].
    #[arg(long, value_name = "LIST")]
    pub points: Option<String>,
}

impl ReadArgs {
    pub fn load_options(&self) -> LoadOptions {
        LoadOptions {
            skeleton: self.skeleton.clone(),
            animation: self.animation.as_deref().map(|a| a.parse::<AnimationChoice>().expect("infallible")),
            source_fps: self.source_fps,
            end_sites: self.end_sites,
        }
    }
}

/// The input file and how to read it.
#[derive(Args, Debug, Clone)]
pub struct InputArgs {
    /// Motion file (the formats of the registry, listed by `motion::format::extension_list`).
    #[arg(help = format!("Motion file: {}", motion::format::extension_list()))]
    pub file: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
}

impl InputArgs {
    /// The file as a point clip.
    pub fn load(&self) -> Result<Clip> {
        Ok(motion::load(&self.file, &self.read.load_options())?)
    }

    /// The file read once, for commands that need more than its points.
    pub fn read(&self) -> Result<Motion> {
        Ok(Motion::read(&self.file, &self.read.load_options())?)
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum OutFormat {
    /// The segments document.
    Json,
    /// One row per boundary.
    Csv,
    /// One row per segment, with its kind and its locomotion.
    SegmentsCsv,
}

/// Segmentation settings, shared by the commands that segment.
#[derive(Args, Debug, Clone)]
pub struct SegArgs {
    /// Analysis frame rate.
    #[arg(long, default_value_t = DEFAULT_FPS)]
    pub fps: f64,
    /// Novelty kernel width in seconds [default: automatic, the octave of widths around 9 s,
    /// live too; 8 with --method paper]. Odd frame counts round up to even.
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["n_nov", "levels", "granularity"], allow_negative_numbers = true)]
    pub window: Option<f64>,
    /// Granularity of the automatic window: the boundaries that persist to the scale of 18 s
    /// (coarse) or 9 s (medium), or all of them (fine, 4.5 s); one analysis, so coarse
    /// boundaries are medium ones and medium ones fine ones. Live: the octave around 18, 9
    /// or 4.5 s alone.
    #[arg(long, value_enum, conflicts_with_all = ["n_nov", "levels"])]
    pub granularity: Option<Granularity>,
    /// Novelty kernel width in analysis frames (even).
    #[arg(long, value_name = "FRAMES", conflicts_with = "levels")]
    pub n_nov: Option<usize>,
    /// Smoothing filter width in seconds [default: window / 4]; 0 for none.
    #[arg(long, value_name = "SECONDS", conflicts_with = "n_filt", allow_negative_numbers = true)]
    pub filter: Option<f64>,
    /// Smoothing filter width in analysis frames (odd; 0 or 1 for none).
    #[arg(long, value_name = "FRAMES")]
    pub n_filt: Option<usize>,
    /// Peak threshold theta, in feature units per frame (e.g. mm/frame for TSV).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub theta: f64,
    /// Offline (whole clip, no edge artefacts) or online (frame by frame, then flushed).
    #[arg(long, value_enum, default_value = "offline")]
    pub mode: Mode,
    /// Feature derivative order: 0 position, 1 velocity, 2 acceleration.
    #[arg(long, default_value_t = 1)]
    pub derivative: u8,
    /// Distance between feature frames.
    #[arg(long, value_enum, default_value = "euclidean")]
    pub distance: Distance,
    /// Gaussian taper of the novelty kernel.
    #[arg(long, default_value_t = 2.5)]
    pub alpha_nov: f64,
    /// Gaussian shape of the smoothing filter.
    #[arg(long, default_value_t = 2.5)]
    pub alpha_filt: f64,
    /// Several granularities in one pass: window lengths in seconds, e.g. "10,4,1.5"
    /// (each with filter = window / 4 unless --filter/--n-filt is given).
    #[arg(long, value_name = "LIST")]
    pub levels: Option<String>,
    /// Preset: `default` (body-centric features, prominent peaks) or `paper` (the author's
    /// method exactly: world velocities, every peak above theta). Options below override it.
    #[arg(long, value_enum, default_value = "default")]
    pub method: Method,
    /// Feature frames: `body` (pose, energy and root groups in the body's frame) or `world`
    /// (plain differences of world positions, at --derivative).
    #[arg(long, value_enum)]
    pub features: Option<FeatureKind>,
    /// Weight of the body pose group.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub pose_weight: Option<f64>,
    /// Weight of the body energy (RMS velocity) group.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub energy_weight: Option<f64>,
    /// Weight of the root group (travel speed, vertical velocity, turning rate).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub root_weight: Option<f64>,
    /// Averaging window of the body features, seconds.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub feature_window: Option<f64>,
    /// Peak selection: `prominent` (by prominence, scale-free) or `all` (every local maximum
    /// at or above theta, the paper's rule).
    #[arg(long, value_enum)]
    pub peaks: Option<Peaks>,
    /// Minimum segment length, seconds (prominent peaks).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub min_segment: Option<f64>,
    /// Minimum prominence of a boundary, times the novelty's running mean (prominent peaks).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub min_prominence: Option<f64>,
    /// Minimum strength of a boundary, prominence / height in 0..1 (prominent peaks).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub min_strength: Option<f64>,
    /// How far on each side a peak's prominence is measured, in windows (prominent peaks).
    #[arg(long, value_name = "WINDOWS", allow_negative_numbers = true)]
    pub peak_horizon: Option<f64>,
}

impl SegArgs {
    /// The settings these options state (the library's [`Settings`], which the Python
    /// package fills from keyword arguments), with `points` and `curves` from the command;
    /// `Settings::options` checks them, for both.
    pub fn settings(&self, points: Option<String>, curves: bool) -> Result<Settings> {
        let levels = match &self.levels {
            Some(list) => {
                let mut v = Vec::new();
                for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                    let s: f64 =
                        item.parse().with_context(|| format!("--levels: '{item}' is not a number of seconds"))?;
                    v.push(s);
                }
                Some(v)
            }
            None => None,
        };
        Ok(Settings {
            method: self.method,
            fps: Some(self.fps),
            window: self.window,
            granularity: self.granularity,
            n_nov: self.n_nov,
            levels,
            filter: self.filter,
            n_filt: self.n_filt,
            theta: Some(self.theta),
            mode: Some(self.mode),
            derivative: Some(self.derivative),
            distance: Some(self.distance),
            alpha_nov: Some(self.alpha_nov),
            alpha_filt: Some(self.alpha_filt),
            features: self.features,
            pose_weight: self.pose_weight,
            energy_weight: self.energy_weight,
            root_weight: self.root_weight,
            feature_window: self.feature_window,
            peaks: self.peaks,
            min_segment: self.min_segment,
            min_prominence: self.min_prominence,
            min_strength: self.min_strength,
            peak_horizon: self.peak_horizon,
            points,
            curves,
        })
    }

    /// The analysis these options ask for.
    pub fn options(&self, points: Option<String>, curves: bool) -> Result<AnalysisOptions> {
        Ok(self.settings(points, curves)?.options()?)
    }
}

/// `--color-by segment|kind`.
pub fn color_by(s: &str) -> Result<bevy_mocap_seg::palette::ColorBy> {
    use bevy_mocap_seg::palette::ColorBy;
    match s {
        "segment" => Ok(ColorBy::Segment),
        "kind" => Ok(ColorBy::Kind),
        other => bail!("--color-by must be segment or kind, got '{other}'"),
    }
}
