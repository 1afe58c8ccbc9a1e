//! Reading a motion file through the format registry: one parse per file, from a path or
//! from bytes already in memory (the Bevy asset loader), and everything a caller needs
//! derived from that one parse: the point clip for the segmenter, the posed skeleton for an
//! engine, BVH for `convert` and `cut`.

use super::bvh::{self, Bvh};
use super::skeleton::PosedSkeleton;
use super::text::{read_bytes, text_from_bytes};
use super::{AnimationChoice, Clip, Format, LoadError, LoadOptions, asf, c3d, format, gltf, markers};
use std::path::{Path, PathBuf};

/// A file's content as its format holds it, with the read options already applied.
#[derive(Debug)]
pub enum Document {
    /// A BVH file: its channels as written (`cut` writes pieces from them).
    Bvh(Bvh),
    /// An AMC motion with its ASF skeleton, at the rate it is read at.
    Amc {
        /// The skeleton.
        skeleton: asf::Asf,
        /// The motion.
        motion: asf::Amc,
        /// Frames per second.
        fps: f64,
    },
    /// A glTF animation, sampled.
    Gltf {
        /// Skins and animations.
        rig: gltf::GltfRig,
        /// The animation read.
        animation: usize,
        /// Its joints sampled at the read rate.
        posed: PosedSkeleton,
    },
    /// A skeleton with no writer of its own format (FBX), posed at every frame.
    Posed(PosedSkeleton),
    /// Optical markers (TSV, CSV, C3D), gaps not yet filled.
    Markers(Clip),
}

/// The second file a format needs (AMC's `.asf`), already read.
#[derive(Clone, Debug)]
pub struct Companion {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

/// A motion file read once.
#[derive(Debug)]
pub struct Motion {
    /// The file.
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
    /// The file's bytes as read (`cut` copies rows and C3D frames from them).
    pub bytes: Vec<u8>,
    /// What they hold.
    pub document: Document,
    end_sites: bool,
}

/// File names, beside `path`, where a format's companion file is looked for: for an AMC,
/// `<stem>.asf`, then CMU's `<subject>.asf` (motions are `<subject>_<trial>.amc`).
pub fn companion_names(format: Format, path: &Path) -> Vec<String> {
    let Some(ext) = format.spec().companion else { return Vec::new() };
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let mut names = vec![format!("{stem}.{ext}")];
    if let Some((subject, _)) = stem.split_once('_') {
        names.push(format!("{subject}.{ext}"));
    }
    names
}

/// Where the companion file of `path` (of `format`) is: `given` when there is one, else the
/// first of [`companion_names`] beside it that exists; `None` for a format that needs none.
pub fn companion_path(format: Format, path: &Path, given: Option<&Path>) -> Result<Option<PathBuf>, LoadError> {
    match (format.spec().companion, given) {
        (None, _) => Ok(None),
        (Some(_), Some(p)) => Ok(Some(p.to_path_buf())),
        (Some(_), None) => asf::find_skeleton(path).map(Some),
    }
}

fn unsupported(path: &Path) -> LoadError {
    let list = format::extensions().map(|e| format!(".{e}")).collect::<Vec<_>>().join(", ");
    LoadError::new(path, format!("unsupported file type (expected one of: {list})"))
}

fn check_options(path: &Path, opts: &LoadOptions) -> Result<(), LoadError> {
    match opts.source_fps {
        Some(fps) if !(fps.is_finite() && fps > 0.0) => {
            Err(LoadError::new(path, format!("source frame rate must be positive, got {fps}")))
        }
        _ => Ok(()),
    }
}

impl Motion {
    /// Reads a motion file and, for a format that needs one, its companion (`opts.skeleton`,
    /// else the first of [`companion_names`] beside it). The format comes from the
    /// extension, or from the file's signature when the extension is not a motion format's.
    pub fn read(path: &Path, opts: &LoadOptions) -> Result<Motion, LoadError> {
        check_options(path, opts)?;
        let Some(format) = Format::from_path(path) else {
            let bytes = read_bytes(path).map_err(|_| unsupported(path))?;
            let format = Format::sniff(&bytes).ok_or_else(|| unsupported(path))?;
            return Motion::decode(path, format, bytes, None, opts);
        };
        let companion = match companion_path(format, path, opts.skeleton.as_deref())? {
            None => None,
            Some(found) => Some(Companion { bytes: read_bytes(&found)?, path: found }),
        };
        Motion::decode(path, format, read_bytes(path)?, companion, opts)
    }

    /// Parses a file already in memory; `path` names it in errors and gives the format (by
    /// extension, else by signature). `companion` is the second file the format needs.
    pub fn from_bytes(
        path: &Path,
        bytes: Vec<u8>,
        companion: Option<Companion>,
        opts: &LoadOptions,
    ) -> Result<Motion, LoadError> {
        check_options(path, opts)?;
        if bytes.is_empty() {
            return Err(LoadError::new(path, "file is empty"));
        }
        let format = Format::from_path(path).or_else(|| Format::sniff(&bytes)).ok_or_else(|| unsupported(path))?;
        Motion::decode(path, format, bytes, companion, opts)
    }

    fn decode(
        path: &Path,
        format: Format,
        bytes: Vec<u8>,
        companion: Option<Companion>,
        opts: &LoadOptions,
    ) -> Result<Motion, LoadError> {
        let spec = format.spec();
        if let Some(magic) = spec.magic
            && !magic(&bytes)
            && let Some(other) = Format::sniff(&bytes)
        {
            return Err(LoadError::new(
                path,
                format!("its content is {}, not the {} its extension names", other.spec().label, spec.label),
            ));
        }
        let text = || text_from_bytes(&bytes).map_err(|e| e.in_file(path));
        let document = match format {
            Format::Bvh => Document::Bvh(bvh::parse(&text()?).map_err(|e| e.in_file(path))?),
            Format::Amc => {
                let Some(c) = companion else {
                    let looked = companion_names(format, path).join(", ");
                    return Err(LoadError::new(path, format!("no skeleton found (looked for {looked})")));
                };
                let asf_text = text_from_bytes(&c.bytes).map_err(|e| e.in_file(&c.path))?;
                let skeleton = asf::parse_asf(&asf_text).map_err(|e| e.in_file(&c.path))?;
                let motion = skeleton.parse_amc(&text()?).map_err(|e| e.in_file(path))?;
                Document::Amc { skeleton, motion, fps: opts.source_fps.unwrap_or(asf::CMU_FPS) }
            }
            Format::Gltf => {
                let rig = gltf::from_bytes(&bytes, path.parent()).map_err(|e| e.in_file(path))?;
                let fps = opts.source_fps.unwrap_or(gltf::DEFAULT_SAMPLE_FPS);
                let animation = rig.animation_index(opts.animation.as_ref()).map_err(|e| e.in_file(path))?;
                let posed = rig.posed(Some(&AnimationChoice::Index(animation)), fps).map_err(|e| e.in_file(path))?;
                Document::Gltf { rig, animation, posed }
            }
            Format::Tsv => {
                Document::Markers(markers::parse_tsv(&text()?, opts.source_fps).map_err(|e| e.in_file(path))?)
            }
            Format::Csv => {
                Document::Markers(markers::parse_csv(&text()?, opts.source_fps).map_err(|e| e.in_file(path))?)
            }
            Format::C3d => Document::Markers(c3d::parse(&bytes, opts.source_fps).map_err(|e| e.in_file(path))?),
            #[cfg(feature = "fbx")]
            Format::Fbx => {
                let scene = super::fbx::FbxScene::parse(&bytes).map_err(|e| e.in_file(path))?;
                Document::Posed(scene.posed(opts.animation.as_ref(), opts.source_fps).map_err(|e| e.in_file(path))?)
            }
            #[cfg(not(feature = "fbx"))]
            Format::Fbx => {
                return Err(LoadError::new(path, "this build reads no FBX (built without the `fbx` feature)"));
            }
        };
        Ok(Motion { path: path.to_path_buf(), format, bytes, document, end_sites: opts.end_sites })
    }

    /// The point clip the segmenter reads: world positions of joints (BVH End Sites too when
    /// asked) or markers.
    pub fn clip(&self) -> Clip {
        match &self.document {
            Document::Bvh(b) => b.to_clip(self.end_sites),
            Document::Amc { skeleton, motion, fps } => skeleton.to_clip(motion, *fps),
            Document::Gltf { posed, .. } | Document::Posed(posed) => posed.to_clip(),
            Document::Markers(c) => c.clone(),
        }
    }

    /// The skeleton posed at every frame, for an engine to play: joints, or markers (gaps
    /// filled) as parentless points that do not turn.
    pub fn posed(&self) -> PosedSkeleton {
        match &self.document {
            Document::Bvh(b) => b.posed(self.end_sites),
            Document::Amc { skeleton, motion, fps } => skeleton.posed(motion, *fps),
            Document::Gltf { posed, .. } | Document::Posed(posed) => posed.clone(),
            Document::Markers(c) => PosedSkeleton::from_markers(c),
        }
    }

    /// The take as BVH: a BVH file's own channels, any other skeleton converted; marker
    /// captures have no skeleton to write.
    pub fn to_bvh(&self) -> Result<Bvh, LoadError> {
        match &self.document {
            Document::Bvh(b) => Ok(b.clone()),
            Document::Markers(_) => Err(LoadError::new(&self.path, "marker captures have no skeleton to write as BVH")),
            _ => Ok(Bvh::from_posed(&self.posed())),
        }
    }

    /// The glTF animation read, for a glTF file.
    pub fn gltf_animation(&self) -> Option<usize> {
        match &self.document {
            Document::Gltf { animation, .. } => Some(*animation),
            _ => None,
        }
    }
}

/// Loads a motion file as a point clip, choosing the reader by extension (see [`Motion`]).
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Clip, LoadError> {
    let m = Motion::read(path, opts)?;
    Ok(match m.document {
        Document::Markers(c) => c,
        _ => m.clip(),
    })
}
