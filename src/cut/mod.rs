//! Cutting a take into clips, one per segment, in the source's own format where the project
//! can write it: BVH for BVH and AMC sources, the original rows for TSV and CSV marker
//! tables, C3D for C3D (the source's bytes with the piece's frames), BVH for FBX (no Rust
//! FBX writer exists). Pieces are planned in source frames; handles add overlap, a minimum length merges
//! short segments into a neighbour.

use crate::document::{
    AnyDocument, Conventions, CutIndex, CutParams, CutPoint, DOCUMENT_FORMAT, DOCUMENT_VERSION, PieceEntry, SourceInfo,
};
use crate::motion::bvh::Bvh;
use crate::motion::{Document, Format, Motion, ParseError, c3d, gltf, text};
use std::path::{Path, PathBuf};

pub mod align;
pub mod loops;
pub mod playable;

/// Why the pieces of a take could not be written.
#[derive(Debug, thiserror::Error)]
pub enum CutError {
    /// Files to write exist and overwriting was not asked for (nothing is written then).
    #[error(
        "{} of the files to write already exist{} (use --force to overwrite): {}",
        existing.len(),
        if *all { "" } else { ", nothing was written" },
        existing.iter().take(3).map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    Exists {
        /// The files that exist.
        existing: Vec<PathBuf>,
        /// Whether every file to write exists.
        all: bool,
    },
    /// The output folder cannot be made.
    #[error("cannot create {}: {error}", path.display())]
    Create {
        /// The folder.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A file cannot be written.
    #[error("cannot write {}: {error}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A piece cannot be made from the source.
    #[error(transparent)]
    Piece(#[from] ParseError),
    /// A loop clip cannot be made as asked (its seam blend needs more frames than there are).
    #[error("{0}")]
    Loop(String),
}

/// One clip to write: source frames `start..end` (handles included), holding segment
/// `index`, whose own frames are `seg_start..seg_end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Piece {
    /// Segment number, from 0.
    pub index: usize,
    /// First source frame written.
    pub start: usize,
    /// One past the last source frame written.
    pub end: usize,
    /// First source frame of the segment itself.
    pub seg_start: usize,
    /// One past the segment's last source frame.
    pub seg_end: usize,
}

/// Removes boundaries until every segment of a clip of `frames` frames is at least
/// `min_len` frames long (when the clip itself is): the shortest segment is merged into its
/// shorter neighbour, again and again. Boundaries outside `1..frames` and repeats are
/// dropped first, and the rest sorted.
pub fn merge_short(bounds: &[usize], frames: usize, min_len: usize) -> Vec<usize> {
    let mut b: Vec<usize> = bounds.iter().copied().filter(|&x| x > 0 && x < frames).collect();
    b.sort_unstable();
    b.dedup();
    loop {
        let edges: Vec<usize> = std::iter::once(0).chain(b.iter().copied()).chain(std::iter::once(frames)).collect();
        let lens: Vec<usize> = edges.windows(2).map(|w| w[1] - w[0]).collect();
        let Some((k, &len)) = lens.iter().enumerate().min_by_key(|&(_, l)| *l) else { break };
        if len >= min_len || b.is_empty() {
            break;
        }
        // segment k lies between boundary k-1 (its start) and boundary k (its end)
        // (the last segment, or a shorter-or-equal left neighbour: merge to the left)
        let remove = if k == 0 {
            0
        } else if k == lens.len() - 1 || lens[k - 1] <= lens[k + 1] {
            k - 1
        } else {
            k
        };
        b.remove(remove);
    }
    b
}

/// The pieces for ascending source-frame boundaries, each widened by `handles` frames on
/// both sides (clamped to the clip).
pub fn plan(bounds: &[usize], frames: usize, handles: usize) -> Vec<Piece> {
    let edges: Vec<usize> = std::iter::once(0)
        .chain(bounds.iter().copied().filter(|&b| b > 0 && b < frames))
        .chain(std::iter::once(frames))
        .collect();
    edges
        .windows(2)
        .enumerate()
        .map(|(index, w)| Piece {
            index,
            start: w[0].saturating_sub(handles),
            end: (w[1] + handles).min(frames),
            seg_start: w[0],
            seg_end: w[1],
        })
        .collect()
}

/// A source ready to be cut: what can be written, and how many source frames it has.
pub enum Source {
    /// A BVH file (or an AMC converted to BVH): frames are written from its channels.
    Bvh(Bvh),
    /// A marker table: header lines and the data rows exactly as read.
    Table {
        /// Header lines (TSV `NO_OF_FRAMES` is rewritten per piece).
        header: Vec<String>,
        /// Data rows, one per frame, verbatim.
        rows: Vec<String>,
        /// TSV or CSV.
        format: Format,
    },
    /// A skeleton the project cannot write in its own format (FBX): BVH pieces, and beside
    /// them one GLB with an animation per piece.
    Skeleton {
        /// The take as BVH.
        bvh: Bvh,
        /// The take as a GLB with one animation (see [`crate::motion::glb`]).
        glb: Vec<u8>,
    },
    /// A C3D file: each piece is a copy holding its frames.
    C3d {
        /// The file's bytes.
        bytes: Vec<u8>,
        /// Its frames.
        frames: usize,
    },
    /// A glTF file: its pieces become animations of one GLB.
    Gltf {
        /// The file's bytes.
        bytes: Vec<u8>,
        /// Its folder (for external buffers).
        base: Option<std::path::PathBuf>,
        /// The animation cut.
        animation: usize,
        /// Sampling rate (frames of the pieces).
        fps: f64,
        /// Frames of the animation at that rate.
        frames: usize,
    },
}

impl Source {
    /// Reads a source for cutting, with the options it was loaded with (AMC skeleton and
    /// rate, glTF animation and sampling rate).
    pub fn read(path: &Path, opts: &crate::motion::LoadOptions) -> Result<Source, crate::motion::LoadError> {
        Source::of(&Motion::read(path, opts)?)
    }

    /// The source for cutting a file already read.
    pub fn of(m: &Motion) -> Result<Source, crate::motion::LoadError> {
        let path = m.path.as_path();
        Ok(match (&m.document, m.format) {
            (Document::Bvh(b), _) => Source::Bvh(b.clone()),
            (Document::Amc { .. }, _) => Source::Bvh(m.to_bvh()?),
            (Document::Markers(_), Format::Tsv | Format::Csv) => {
                let t = text::text_from_bytes(&m.bytes).map_err(|e| e.in_file(path))?;
                split_table(&t, m.format).map_err(|e| e.in_file(path))?
            }
            (Document::Markers(clip), _) => Source::C3d { bytes: m.bytes.clone(), frames: clip.frames },
            // no Rust FBX writer exists: an FBX take is cut into BVH pieces
            (Document::Posed(posed), _) => {
                Source::Skeleton { bvh: Bvh::from_posed(posed), glb: crate::motion::glb::from_posed(posed, "take") }
            }
            (Document::Gltf { animation, posed, .. }, _) => Source::Gltf {
                bytes: m.bytes.clone(),
                base: path.parent().map(Path::to_path_buf),
                animation: *animation,
                fps: posed.fps,
                frames: posed.frames,
            },
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        match self {
            Source::Bvh(b) | Source::Skeleton { bvh: b, .. } => b.frames,
            Source::Table { rows, .. } => rows.len(),
            Source::Gltf { frames, .. } | Source::C3d { frames, .. } => *frames,
        }
    }

    /// File extension of the pieces.
    pub fn extension(&self) -> &'static str {
        match self {
            Source::Bvh(_) | Source::Skeleton { .. } => "bvh",
            Source::Table { format: Format::Tsv, .. } => "tsv",
            Source::Table { .. } => "csv",
            Source::Gltf { .. } => "glb",
            Source::C3d { .. } => "c3d",
        }
    }

    /// The bytes of a piece (a glTF source is written whole by [`write_plan`]).
    pub fn write(&self, piece: &Piece) -> Result<Vec<u8>, ParseError> {
        Ok(match self {
            Source::Gltf { .. } => Vec::new(),
            Source::C3d { bytes, .. } => c3d::piece(bytes, piece.start, piece.end)?,
            Source::Bvh(b) | Source::Skeleton { bvh: b, .. } => b.write(piece.start..piece.end).into_bytes(),
            Source::Table { header, rows, format } => {
                let mut s = String::new();
                for h in header {
                    if *format == Format::Tsv && h.starts_with("NO_OF_FRAMES") {
                        s.push_str(&format!("NO_OF_FRAMES\t{}\n", piece.end - piece.start));
                    } else {
                        s.push_str(h);
                        s.push('\n');
                    }
                }
                for r in &rows[piece.start..piece.end] {
                    s.push_str(r);
                    s.push('\n');
                }
                s.into_bytes()
            }
        })
    }
}

/// Splits a marker table into header lines and data rows, as the loaders read them (the
/// loader has already validated the file).
fn split_table(text: &str, format: Format) -> Result<Source, ParseError> {
    let mut header = Vec::new();
    let mut rows = Vec::new();
    for line in text.lines() {
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let first = match format {
            Format::Tsv => line.split('\t').next().unwrap_or(""),
            _ => line.split([',', ';', '\t']).next().unwrap_or(""),
        }
        .trim()
        .trim_matches('"');
        let numeric = first.parse::<f64>().is_ok()
            || first.eq_ignore_ascii_case("nan")
            || (format == Format::Csv && first.is_empty());
        if numeric && (format == Format::Tsv || !header.is_empty()) {
            rows.push(line.to_string());
        } else if rows.is_empty() {
            header.push(line.to_string());
        } else {
            return Err(ParseError::whole(format!("unexpected text among the data rows: '{}'", text::shorten(line))));
        }
    }
    Ok(Source::Table { header, rows, format })
}

/// A planned cut: the pieces, their file names, and the `segments.json` index.
#[derive(Clone, Debug, PartialEq)]
pub struct CutPlan {
    /// Pieces in time order.
    pub pieces: Vec<Piece>,
    /// File name of each piece.
    pub names: Vec<String>,
    /// The index written as `segments.json` (source, parameters, boundaries, pieces).
    pub index: CutIndex,
}

/// Plans the cut of a take of `frames` source frames at `fps` at the given source-frame
/// boundaries: short segments merged (`min_len` frames), `handles` frames added each side.
/// `params` describes where the boundaries came from, for the index. The pieces are in
/// `source`'s own format where it has a writer; a source without one (FBX) gets BVH pieces
/// and the GLB beside them that the index names ([`companion_glb`]).
#[allow(clippy::too_many_arguments)]
pub fn make_plan(
    file: &Path,
    format: Format,
    fps: f64,
    frames: usize,
    bounds: &[usize],
    min_len: usize,
    handles: usize,
    source: &Source,
    params: CutParams,
) -> CutPlan {
    let ext = source.extension();
    let mut b: Vec<usize> = bounds.iter().copied().filter(|&f| f > 0 && f < frames).collect();
    b.sort_unstable();
    b.dedup();
    let b = merge_short(&b, frames, min_len);
    let pieces = plan(&b, frames, handles);
    let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
    // glTF pieces are animations of one GLB, named as the files of other formats would be
    let clip_names: Vec<String> = pieces.iter().map(|p| piece_name(stem, p, pieces.len(), ext)).collect();
    let names: Vec<String> =
        if ext == "glb" { vec![format!("{stem}_segments.glb"); pieces.len()] } else { clip_names.clone() };
    let index = CutIndex {
        format: DOCUMENT_FORMAT.into(),
        version: DOCUMENT_VERSION,
        conventions: Conventions::default(),
        source: SourceInfo::of_file(file, format, frames, fps),
        params,
        output_format: ext.into(),
        boundaries: b.iter().map(|&f| CutPoint { source_frame: f, time: f as f64 / fps }).collect(),
        pieces: pieces
            .iter()
            .zip(&names)
            .zip(&clip_names)
            .map(|((p, name), clip)| PieceEntry {
                index: p.index,
                file: name.clone(),
                animation: (ext == "glb").then(|| clip.trim_end_matches(".glb").to_string()),
                start_frame: p.start,
                end_frame: p.end,
                segment_start_frame: p.seg_start,
                segment_end_frame: p.seg_end,
                start_time: p.start as f64 / fps,
                end_time: p.end as f64 / fps,
            })
            .collect(),
        glb: companion_glb(source, file),
    };
    CutPlan { pieces, names, index }
}

/// The file name of the GLB written beside BVH pieces of a source with no writer of its own
/// (FBX), `None` for the others.
pub fn companion_glb(source: &Source, file: &Path) -> Option<String> {
    let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
    matches!(source, Source::Skeleton { .. }).then(|| format!("{stem}_segments.glb"))
}

/// Writes the pieces and `segments.json` into `out` (created if missing), and the GLB the
/// index names as `glb` (one animation per piece). Existing files are an error unless
/// `force`, checked before anything is written.
pub fn write_plan(plan: &CutPlan, source: &Source, out: &Path, force: bool) -> Result<Vec<PathBuf>, CutError> {
    let index_file = out.join("segments.json");
    let companion = plan.index.glb.as_ref().map(|n| out.join(n));
    let targets: Vec<PathBuf> = plan
        .names
        .iter()
        .map(|n| out.join(n))
        .chain(companion.clone())
        .chain(std::iter::once(index_file.clone()))
        .collect();
    prepare_folder(out, &targets, force)?;
    if let Source::Gltf { bytes, base, animation, fps, .. } = source {
        let pieces: Vec<gltf::CutAnimation> = plan
            .pieces
            .iter()
            .zip(&plan.index.pieces)
            .map(|(p, j)| gltf::CutAnimation {
                start: p.start,
                end: p.end,
                name: j.animation.clone().unwrap_or_else(|| "segment".into()),
            })
            .collect();
        let glb = gltf::cut_glb(bytes, base.as_deref(), *animation, *fps, &pieces)?;
        crate::export::write_file(&targets[0], &glb, force)
            .map_err(|e| CutError::Write { path: targets[0].clone(), error: e })?;
    } else {
        for (p, path) in plan.pieces.iter().zip(&targets) {
            crate::export::write_file(path, &source.write(p)?, force)
                .map_err(|e| CutError::Write { path: path.clone(), error: e })?;
        }
    }
    if let (Source::Skeleton { glb, bvh }, Some(path)) = (source, &companion) {
        let fps = bvh.fps();
        let pieces: Vec<gltf::CutAnimation> = plan
            .pieces
            .iter()
            .zip(&plan.names)
            .map(|(p, n)| gltf::CutAnimation {
                start: p.start,
                end: p.end,
                name: n.trim_end_matches(".bvh").to_string(),
            })
            .collect();
        let bytes = gltf::cut_glb(glb, None, 0, fps, &pieces)?;
        crate::export::write_file(path, &bytes, force).map_err(|e| CutError::Write { path: path.clone(), error: e })?;
    }
    let text = plan.index.to_json_text();
    crate::export::write_file(&index_file, text.as_bytes(), force)
        .map_err(|e| CutError::Write { path: index_file.clone(), error: e })?;
    Ok(targets)
}

/// Checks that none of `targets` exists (unless `force`: nothing is written when one does)
/// and creates the folder `out`.
pub fn prepare_folder(out: &Path, targets: &[PathBuf], force: bool) -> Result<(), CutError> {
    if !force {
        let existing: Vec<PathBuf> = targets.iter().filter(|p| p.exists()).cloned().collect();
        if !existing.is_empty() {
            return Err(CutError::Exists { all: existing.len() == targets.len(), existing });
        }
    }
    std::fs::create_dir_all(out).map_err(|e| CutError::Create { path: out.to_path_buf(), error: e })
}

/// File name of a piece: `<stem>_<NN>_<first>-<last>.<ext>` with the first and last source
/// frames written (inclusive) and `NN` the segment number, zero-padded to the count's width.
pub fn piece_name(stem: &str, piece: &Piece, count: usize, ext: &str) -> String {
    let width = count.saturating_sub(1).to_string().len().max(2);
    format!("{stem}_{:0width$}_{}-{}.{ext}", piece.index, piece.start, piece.end.saturating_sub(1))
}

/// Reads boundary times in seconds from a file: the JSON of `mocap-seg segment` (its
/// `boundaries[].time`, first level) or of `mocap-seg cut` (`segments.json`), a JSON array of
/// numbers, or text with one time per line (a CSV from `segment --format csv` works: its
/// `time` column is used).
pub fn read_boundary_times(path: &Path) -> Result<Vec<f64>, crate::motion::LoadError> {
    let t = text::read_text(path)?;
    let err = |line: Option<usize>, m: String| crate::motion::LoadError { path: path.to_path_buf(), line, message: m };
    let trimmed = t.trim_start();
    let mut times = Vec::new();
    if trimmed.starts_with('{') || trimmed.starts_with('[') {
        let v: serde_json::Value =
            serde_json::from_str(&t).map_err(|e| err(Some(e.line()), format!("not valid JSON: {e}")))?;
        times = match v {
            serde_json::Value::Array(list) => list
                .iter()
                .map(|x| x.as_f64().ok_or_else(|| err(None, format!("{x} is not a time in seconds"))))
                .collect::<Result<_, _>>()?,
            v => AnyDocument::from_value(v).map_err(|e| err(None, e.to_string()))?.boundary_times(),
        };
    } else {
        let mut time_col = 0;
        for (i, line) in t.lines().enumerate() {
            let cells: Vec<&str> = line.split([',', '\t', ';']).map(str::trim).collect();
            if cells.iter().all(|c| c.is_empty()) || line.trim_start().starts_with('#') {
                continue;
            }
            if let Some(c) = cells.iter().position(|c| c.eq_ignore_ascii_case("time")) {
                time_col = c;
                continue;
            }
            let cell = cells.get(time_col).copied().unwrap_or("");
            times.push(text::finite(cell, i + 1, "boundary time").map_err(|e| e.in_file(path))?);
        }
    }
    if let Some(bad) = times.iter().find(|t| !t.is_finite() || **t < 0.0) {
        return Err(err(None, format!("boundary time {bad} is not a non-negative number of seconds")));
    }
    times.sort_by(f64::total_cmp);
    times.dedup();
    Ok(times)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merging_short_segments() {
        // segments: 0-10 (10), 10-12 (2), 12-30 (18), 30-31 (1), 31-50 (19)
        let b = merge_short(&[10, 12, 30, 31], 50, 5);
        // 30-31 merges into its shorter neighbour 12-30; then 10-12 into 0-10
        assert_eq!(b, vec![12, 31]);
        assert_eq!(merge_short(&[1], 3, 5), Vec::<usize>::new());
        assert_eq!(merge_short(&[10, 20], 30, 0), vec![10, 20]);
    }

    #[test]
    fn plans_tile_the_clip_and_handles_overlap() {
        let p = plan(&[10, 25], 40, 0);
        assert_eq!(p.iter().map(|p| (p.start, p.end)).collect::<Vec<_>>(), vec![(0, 10), (10, 25), (25, 40)]);
        let p = plan(&[10, 25], 40, 3);
        assert_eq!(p.iter().map(|p| (p.start, p.end)).collect::<Vec<_>>(), vec![(0, 13), (7, 28), (22, 40)]);
        assert_eq!(p[1].seg_start, 10);
        assert_eq!(piece_name("take", &p[1], 3, "bvh"), "take_01_7-27.bvh");
    }
}
