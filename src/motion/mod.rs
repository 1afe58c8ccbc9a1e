//! Motion input: a [`Clip`] of named 3-D points over frames, the loaders that produce one
//! from each supported format, and the preparation steps of ALGORITHM.md section 1 (point
//! selection, gap filling, resampling).
//!
//! Positions are `f64` in the source's units: millimetres for Qualisys TSV, metres for
//! ASF/AMC (converted from CMU's Acclaim units) and C3D (from its `POINT:UNITS`), and
//! whatever the file uses for BVH, CSV and glTF. Units matter only for theta, which is in feature units per frame.

pub mod asf;
pub mod bvh;
pub mod c3d;
#[cfg(feature = "fbx")]
pub mod fbx;
pub mod format;
pub mod gaps;
pub mod glb;
pub mod gltf;
pub mod markers;
pub mod read;
pub mod resample;
pub mod select;
pub mod skeleton;
pub mod stream;
pub(crate) mod text;
pub mod vmc;
pub mod walk;

pub use format::{FORMATS, Format, FormatSpec};
pub use read::{Companion, Document, Motion, load};

use std::fmt;
use std::path::{Path, PathBuf};

/// Frame rates this close (relative) to a whole number are taken as that number: files
/// print frame times with few digits (BVH `0.033333` is 30 fps, not 30.0003).
const FPS_SNAP: f64 = 1e-4;

/// Snaps a frame rate derived from a printed frame time to the nearest whole number when
/// within [`FPS_SNAP`].
pub(crate) fn snap_fps(fps: f64) -> f64 {
    let r = fps.round();
    if r > 0.0 && ((fps - r) / r).abs() < FPS_SNAP { r } else { fps }
}

/// Names made unique by numbering repeats (`Bone`, `Bone#2`, `Bone#3`), for the formats
/// whose files may repeat a name (C3D labels, FBX bones). A set keeps it linear: a file may
/// hold tens of thousands of points.
pub(crate) fn unique_names(names: impl IntoIterator<Item = String>) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for base in names {
        let mut name = base.clone();
        let mut k = 2;
        while seen.contains(&name) {
            name = format!("{base}#{k}");
            k += 1;
        }
        seen.insert(name.clone());
        out.push(name);
    }
    out
}

/// Most frames a clip may have, at its own rate or after resampling (about 11.5 hours at
/// 120 fps): a file or an option that implies more is refused before anything is allocated.
pub const MAX_FRAMES: usize = 5_000_000;
/// Most values (frames x points x 3, or feature values) a clip may hold (800 MB of `f64`,
/// so that no single allocation passes 1 GiB).
pub const MAX_VALUES: usize = 100_000_000;

/// A clip larger than [`MAX_FRAMES`] or [`MAX_VALUES`] allow, refused before anything is
/// allocated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// More frames than [`MAX_FRAMES`].
    #[error("{what} would have {frames:.0} frames, more than the limit of {MAX_FRAMES}")]
    Frames {
        /// What would be that long.
        what: String,
        /// Its frames.
        frames: f64,
    },
    /// More values than [`MAX_VALUES`].
    #[error("{what} would hold {:.0} values ({frames:.0} frames x {dim}), more than the limit of {MAX_VALUES}", frames * *dim as f64)]
    Values {
        /// What would be that large.
        what: String,
        /// Its frames.
        frames: f64,
        /// Values per frame.
        dim: usize,
    },
}

/// Checks that `frames` frames of `dim` values fit the limits; the error names the limit.
pub fn check_size(frames: f64, dim: usize, what: &str) -> Result<(), LimitError> {
    if !(frames.is_finite() && frames <= MAX_FRAMES as f64) {
        return Err(LimitError::Frames { what: what.to_string(), frames });
    }
    if frames * dim as f64 > MAX_VALUES as f64 {
        return Err(LimitError::Values { what: what.to_string(), frames, dim });
    }
    Ok(())
}

impl From<LimitError> for ParseError {
    fn from(e: LimitError) -> Self {
        ParseError::whole(e.to_string())
    }
}

/// A motion clip: `frames` frames of `names.len()` points in 3-D at `fps`.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Point names (joints or markers), unique.
    pub names: Vec<String>,
    /// Parent point of each point where there is a skeleton (`None` for roots and markers).
    pub parents: Vec<Option<usize>>,
    /// Frames per second.
    pub fps: f64,
    /// Number of frames.
    pub frames: usize,
    /// World positions, `frames * points * 3`, row-major (frame, point, xyz).
    pub positions: Vec<f64>,
    /// The format the clip came from.
    pub format: Format,
}

impl Clip {
    /// Number of points.
    pub fn points(&self) -> usize {
        self.names.len()
    }

    /// Values per frame (`3 * points`).
    pub fn dim(&self) -> usize {
        3 * self.names.len()
    }

    /// The positions of frame `f`, `3 * points` values.
    pub fn frame(&self, f: usize) -> &[f64] {
        let d = self.dim();
        &self.positions[f * d..(f + 1) * d]
    }

    /// Position of point `p` at frame `f`.
    pub fn point(&self, f: usize, p: usize) -> [f64; 3] {
        let i = (f * self.points() + p) * 3;
        [self.positions[i], self.positions[i + 1], self.positions[i + 2]]
    }

    /// Duration in seconds from the first to the last frame's time.
    pub fn duration(&self) -> f64 {
        self.frames.saturating_sub(1) as f64 / self.fps
    }

    /// Duration of the data in seconds, `frames / fps` (the paper's T_data).
    pub fn data_seconds(&self) -> f64 {
        self.frames as f64 / self.fps
    }

    /// The frames `range` (clamped to the clip) as a clip of their own.
    pub fn frames_in(&self, range: std::ops::Range<usize>) -> Clip {
        let (a, b) = (range.start.min(self.frames), range.end.min(self.frames));
        let b = b.max(a);
        let d = self.dim();
        Clip {
            names: self.names.clone(),
            parents: self.parents.clone(),
            fps: self.fps,
            frames: b - a,
            positions: self.positions[a * d..b * d].to_vec(),
            format: self.format,
        }
    }
}

/// A load failure: which file, where in it (when there is a line), and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct LoadError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, for text formats where the problem has one.
    pub line: Option<usize>,
    /// What is wrong, for the user.
    pub message: String,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}", self.path.display(), l, self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl LoadError {
    /// An error about the file as a whole.
    pub fn new(path: &Path, message: impl Into<String>) -> Self {
        LoadError { path: path.to_path_buf(), line: None, message: message.into() }
    }

    /// An error at a 1-based line.
    pub fn at(path: &Path, line: usize, message: impl Into<String>) -> Self {
        LoadError { path: path.to_path_buf(), line: Some(line), message: message.into() }
    }
}

/// A parse failure before the path is known: a 1-based line (if any) and a message. Every
/// reader of file content reports it ([`ParseError::in_file`] adds the path).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct ParseError {
    /// 1-based line, if the problem has one.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// A message about the content as a whole (the readers' inner steps build them as text).
impl From<String> for ParseError {
    fn from(message: String) -> Self {
        ParseError::whole(message)
    }
}

/// The message, where a caller keeps text (`ParseError`'s own `Display` adds the line).
impl From<ParseError> for String {
    fn from(e: ParseError) -> Self {
        e.to_string()
    }
}

impl From<LimitError> for String {
    fn from(e: LimitError) -> Self {
        e.to_string()
    }
}

impl From<&str> for ParseError {
    fn from(message: &str) -> Self {
        ParseError::whole(message)
    }
}

impl ParseError {
    /// An error at a 1-based line.
    pub fn at(line: usize, message: impl Into<String>) -> Self {
        ParseError { line: Some(line), message: message.into() }
    }

    /// An error with no particular line.
    pub fn whole(message: impl Into<String>) -> Self {
        ParseError { line: None, message: message.into() }
    }

    /// Attaches the file.
    pub fn in_file(self, path: &Path) -> LoadError {
        LoadError { path: path.to_path_buf(), line: self.line, message: self.message }
    }
}

/// Which animation of a glTF file (or animation stack of an FBX file) to use.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AnimationChoice {
    /// By index (0-based).
    Index(usize),
    /// By name.
    Name(String),
}

impl std::str::FromStr for AnimationChoice {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.parse::<usize>() {
            Ok(i) => AnimationChoice::Index(i),
            Err(_) => AnimationChoice::Name(s.to_string()),
        })
    }
}

/// Options for [`load`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// The `.asf` skeleton of an `.amc` file (default: the `.asf` beside it, see
    /// [`asf::find_skeleton`]).
    pub skeleton: Option<PathBuf>,
    /// The glTF animation or FBX animation stack (default: the first; for FBX the first
    /// that animates anything).
    pub animation: Option<AnimationChoice>,
    /// Source frame rate: required for CSV without a time column; overrides AMC's 120 fps;
    /// for glTF, the rate at which the animation is sampled (default 30).
    pub source_fps: Option<f64>,
    /// Include BVH End Sites as extra points.
    pub end_sites: bool,
}
