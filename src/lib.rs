//! # bevy_mocap_seg
//!
//! Temporal segmentation of motion capture with the online novelty algorithm of
//! J. I. Mendoza, "Temporal Segmentation Boundaries in Motion-Captured Exercise and Dance
//! Computed with an Online Algorithm".
//!
//! - [`segment`]: the algorithm (kernels, online, offline, several levels), Bevy-free;
//! - [`method`]: the default method's body-centric features and prominent-peak rule;
//! - [`motion`]: clips of 3-D points, loaders (BVH, ASF/AMC, glTF, TSV/CSV), forward
//!   kinematics, gap filling and resampling;
//! - [`analysis`]: the pipeline from a clip to boundaries and segments;
//! - [`document`]: the segments document (the JSON every command writes and reads), typed;
//! - [`export`]: writing results: files, hashes, CSV;
//! - [`cut`]: cutting takes into one clip per segment;
//! - [`kinds`]: segments of the same action grouped into kinds;
//! - [`library`]: a library index of many takes' segments, kinds and descriptors, searched
//!   for similar motion;
//! - `plot` (feature `cli`): novelty plots as PNG; `coverage`: a library's coverage as locomotion;
//! - [`bench`](mod@bench): the paper's Table 1 settings and synthetic motion for speed figures;
//! - [`palette`]: segment colours shared by the plugin, the viewer and the plots;
//! - `plugin` (feature `bevy`): the Bevy plugin for live segmentation of animated skeletons;
//! - `viewer` (feature `viewer`): the egui timeline viewer.
//!
//! Words used with one meaning throughout:
//! - **marker**: an optical marker of a marker take (C3D, TSV, CSV: [`motion::markers`]); the
//!   plugin's [`SegmentMarker`](plugin::SegmentMarker) is the animation event a clip carries at
//!   a boundary, named for the timeline's markers;
//! - **live**: segmented as frames arrive, online, at the analysis rate
//!   ([`analysis::live`], the plugin's live segmentation, `mocap-seg live`, the live viewer);
//! - **stream**: frames arriving as lines of text, CSV rows or BVH frames, from a file, a
//!   pipe or a socket ([`motion::stream`] decodes them, [`analysis::stream`] segments them,
//!   the plugin's `MotionStream` reads them);
//! - **kind**: a group of segments of the same motion ([`kinds`]; a segment's `kind`).
#![warn(missing_docs)]
// docs.rs builds with every feature and marks what each item needs
#![cfg_attr(docsrs, feature(doc_cfg))]
// `!(x > 0.0)` is how NaN is refused along with the other bad values: kept on purpose
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// index loops over several parallel arrays read more plainly than zipped iterators
#![allow(clippy::needless_range_loop)]

/// The names most programs need: `use bevy_mocap_seg::prelude::*;`.
pub mod prelude {
    pub use crate::analysis::{Analysis, AnalysisOptions, analyze};
    pub use crate::kinds::KindOptions;
    pub use crate::motion::{Clip, Format, LoadOptions, load};
    #[cfg(feature = "bevy")]
    pub use crate::plugin::{
        ColorBy, CurrentSegment, FinishSegmentation, MocapSegPlugin, MocapSegSettings, MocapSegSystems, MotionAsset,
        MotionClipRoot, MotionStream, Performer, PlayOnce, SegmentBoundary, SegmentLive, SegmentMarker,
        SegmentationPlugin, Segmenter, Segments, StreamInputPlugin, StreamStatus,
    };
    pub use crate::segment::Store;
}

pub mod analysis;
pub mod bench;
#[cfg(feature = "cli")]
pub mod coverage;
pub mod cut;
pub mod document;
pub mod eval;
pub mod export;
pub mod kinds;
pub mod library;
pub mod method;
pub mod motion;
pub mod palette;
#[cfg(feature = "cli")]
pub mod plot;
#[cfg(feature = "bevy")]
#[cfg_attr(docsrs, doc(cfg(feature = "bevy")))]
pub mod plugin;
pub mod segment;
pub mod serve;
#[cfg(feature = "viewer")]
#[cfg_attr(docsrs, doc(cfg(feature = "viewer")))]
pub mod viewer;
