//! A motion library index: the segments of many takes with their descriptors and kinds,
//! kept in a folder so that later runs extend it without reloading the takes, and searched
//! for the segments nearest a query.
//!
//! On disk (written by `mocap-seg batch`, read by `kinds` and `find`):
//! - `library.json`: the settings it was made with, the takes (file, segments with times,
//!   kind, and where their descriptor is), the kinds (threshold, representative, size);
//! - `library.f32`: the descriptors, little-endian `f32`, after the 8 bytes `MSEGLIB1`.
//!
//! Both are written to a temporary name and renamed, so an interrupted run leaves the last
//! complete index.

use crate::kinds::{Described, Kinds, distance};

pub mod export;
pub mod features;
pub mod mirror;
pub mod query;
pub mod tags;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Name of the index in its folder.
pub const INDEX: &str = "library.json";
/// Name of the descriptors in its folder.
pub const DESCRIPTORS: &str = "library.f32";
const MAGIC: &[u8; 8] = b"MSEGLIB1";
const VERSION: u32 = 1;

/// A library index that cannot be read or written: the message names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct LibraryError(pub String);

/// One segment of a take.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Segment number in its take.
    pub segment: usize,
    /// Start in seconds.
    pub start_time: f64,
    /// End in seconds.
    pub end_time: f64,
    /// The user's tags (`mocap-seg tag`), kept by later runs of `batch`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tags: Vec<String>,
    /// What it is as locomotion (libraries made before issue 40 have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub locomotion: Option<crate::method::locomotion::Locomotion>,
}

impl Entry {
    /// Its automatic tags ([`query::auto_tags`]), from its locomotion.
    pub fn auto_tags(&self) -> Vec<String> {
        self.locomotion.as_ref().map_or_else(Vec::new, |l| query::auto_tags(l, self.end_time - self.start_time))
    }

    /// Whether it meets a filter (its user's and automatic tags both count).
    pub fn meets(&self, filter: &query::Where) -> bool {
        let mut tags = self.tags.clone();
        tags.extend(self.auto_tags());
        filter.matches(self.locomotion.as_ref(), self.end_time - self.start_time, &tags)
    }
}

/// One take of the library: its segments and their descriptors.
#[derive(Clone, Debug, PartialEq)]
pub struct Take {
    /// The take's file, relative to the library's root.
    pub file: String,
    /// Its segments.
    pub segments: Vec<Entry>,
    /// Their descriptors (one per segment) and half-distances.
    pub described: Described,
}

/// A library: takes, and the kinds formed over all their segments.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Library {
    /// The folder the takes' paths are relative to.
    pub root: PathBuf,
    /// The analysis settings the segments were made with (a library extended with other
    /// settings would mix incomparable segments).
    pub settings: String,
    /// The takes, in file order.
    pub takes: Vec<Take>,
    /// The kinds over all segments in take order (`None` until [`group`](Self::group)).
    pub kinds: Option<Kinds>,
}

/// A segment found by [`Library::nearest`].
#[derive(Clone, Debug, PartialEq)]
pub struct Hit {
    /// Distance of its descriptor to the query's.
    pub distance: f64,
    /// Index of its take in [`Library::takes`].
    pub take: usize,
    /// Index of the segment in its take.
    pub segment: usize,
    /// Its kind, when the library is grouped.
    pub kind: Option<usize>,
}

impl Take {
    /// The first level of an analysis as a take (`None` without descriptors: the paper's
    /// world features are not compared).
    pub fn from_analysis(file: String, a: &crate::analysis::Analysis) -> Option<Take> {
        let level = a.levels.first()?;
        Some(Take {
            file,
            segments: level
                .segments
                .iter()
                .map(|s| Entry {
                    segment: s.index,
                    start_time: s.start_time,
                    end_time: s.end_time,
                    tags: Vec::new(),
                    locomotion: s.locomotion,
                })
                .collect(),
            described: level.described.clone()?,
        })
    }
}

/// Every take of `paths` in one library, ready to [`group`](Library::group): library folders
/// (written by `batch`) read, their files joined to their root; motion files, and every
/// motion file below a folder, read with `load` and segmented with `opts`. What `mocap-seg
/// kinds` and `find` search, and the Python package's `kinds`. `Err` is a one-line message
/// naming the file.
pub fn pool(
    paths: &[PathBuf],
    load: &crate::motion::LoadOptions,
    opts: &crate::analysis::AnalysisOptions,
) -> Result<Library, String> {
    let mut lib = Library::new(PathBuf::new(), format!("{opts:?}"));
    let mut files = Vec::new();
    for p in paths {
        if let Some(dir) = library_dir(p) {
            let stored = Library::read(dir).map_err(|e| e.to_string())?;
            let stored = stored.ok_or_else(|| format!("{}: no library", dir.display()))?;
            lib.takes.extend(stored.takes.into_iter().map(|mut t| {
                t.file = stored.root.join(&t.file).display().to_string();
                t
            }));
        } else if p.is_dir() {
            files.extend(crate::motion::walk::walk_files(p, None, &crate::motion::format::is_motion_file));
        } else {
            files.push(p.clone());
        }
    }
    for file in &files {
        let clip = crate::motion::load(file, load).map_err(|e| e.to_string())?;
        let a = crate::analysis::analyze(&clip, opts).map_err(|e| format!("{}: {e}", file.display()))?;
        let take = Take::from_analysis(file.display().to_string(), &a);
        lib.takes.push(take.ok_or_else(|| format!("{}: no descriptors", file.display()))?);
    }
    Ok(lib)
}

/// The library folder `p` names (a folder holding [`INDEX`], or that file).
pub fn library_dir(p: &Path) -> Option<&Path> {
    if p.is_dir() && p.join(INDEX).is_file() {
        Some(p)
    } else if p.file_name().is_some_and(|n| n == INDEX) && p.is_file() {
        p.parent()
    } else {
        None
    }
}

/// Why [`Library::group`] failed, as `kinds` says it.
pub const MIXED_SKELETONS: &str =
    "the takes' skeletons differ in their number of points: their segments cannot be compared";

impl Library {
    /// An empty library of takes under `root` made with `settings`.
    pub fn new(root: PathBuf, settings: String) -> Self {
        Library { root, settings, ..Default::default() }
    }

    /// Number of segments in all.
    pub fn len(&self) -> usize {
        self.takes.iter().map(|t| t.segments.len()).sum()
    }

    /// True without segments.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The take of `file` (relative to the root).
    pub fn take(&self, file: &str) -> Option<&Take> {
        self.takes.iter().find(|t| t.file == file)
    }

    /// Every segment's (take, segment) in take order: the order of [`Kinds::kind`].
    pub fn items(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.takes.iter().enumerate().flat_map(|(t, take)| (0..take.segments.len()).map(move |s| (t, s)))
    }

    /// Forms the kinds over all segments by their descriptors (`factor` as in
    /// [`Described::group`]). `false` when the takes' descriptors differ in width (different
    /// skeletons).
    pub fn group(&mut self, factor: f64) -> bool {
        self.group_as(factor, false)
    }

    /// [`group`](Self::group), and with `locomotion` the segments of a walk or a run are of
    /// the kind of their locomotion ([`query::bout_classes`]: gait, direction, turn) whatever
    /// their style, the others (standing, gestures, dances) grouped by how they move
    /// ([`crate::kinds::motion_pattern`]): for a library of locomotion and gesture takes (the
    /// shared studio takes: 6 kinds and a file-level ARI of 1.0, against 30 and 0.11), not
    /// for takes where people punch or kick while they walk (the labelled CMU takes: segment
    /// ARI 0.26 against 0.50).
    pub fn group_as(&mut self, factor: f64, locomotion: bool) -> bool {
        // the descriptors lent, not copied: a library of 100,000 holds 150 MB of them
        let rows: Vec<Option<&[f32]>> =
            self.takes.iter().flat_map(|t| t.described.descriptors.iter().map(|d| d.as_deref())).collect();
        let halves = self.takes.iter().flat_map(|t| t.described.halves.iter().copied()).collect();
        let threshold = crate::kinds::threshold(halves, factor);
        let given: Vec<Option<String>> = if locomotion {
            self.takes.iter().flat_map(|t| query::bout_classes(&t.segments)).collect()
        } else {
            Vec::new()
        };
        self.kinds = crate::kinds::group_rows_given(&rows, &given, threshold, crate::kinds::MAX_EXACT);
        self.kinds.is_some()
    }

    /// One segment as the `kinds` and `find` documents name it: its file, number and times.
    pub fn item_json(&self, (t, s): (usize, usize)) -> serde_json::Value {
        let e = &self.takes[t].segments[s];
        serde_json::json!({
            "file": self.takes[t].file,
            "segment": e.segment,
            "start_time": e.start_time,
            "end_time": e.end_time,
            "locomotion": e.locomotion,
            "auto_tags": e.auto_tags(),
        })
    }

    /// The segments that meet `filter`, in take order, as `find --where --json` prints them
    /// (and the Python package's `segments_where`): the filter, the library's size, and each
    /// segment as [`item_json`](Self::item_json) names it.
    pub fn where_json(&self, filter: &query::Where) -> serde_json::Value {
        let results: Vec<serde_json::Value> =
            self.items().filter(|&(t, s)| self.takes[t].segments[s].meets(filter)).map(|i| self.item_json(i)).collect();
        serde_json::json!({
            "where": filter.0.iter().map(|c| c.to_string()).collect::<Vec<_>>(),
            "library_segments": self.len(),
            "results": results,
        })
    }

    /// The kinds document (`mocap-seg kinds --json`, the Python package's `kinds`): the
    /// threshold, and per kind its representative and its segments. `None` before
    /// [`group`](Self::group) succeeded.
    pub fn kinds_json(&self) -> Option<serde_json::Value> {
        let k = self.kinds.as_ref()?;
        let items: Vec<(usize, usize)> = self.items().collect();
        let members =
            |c: usize| items.iter().zip(&k.kind).filter(move |(_, x)| **x == c).map(|(i, _)| self.item_json(*i));
        Some(serde_json::json!({
            "threshold": k.threshold,
            "kinds": (0..k.representative.len()).map(|c| serde_json::json!({
                "kind": c,
                "representative": self.item_json(items[k.representative[c]]),
                "segments": members(c).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        }))
    }

    /// The `top` segments nearest `query`, nearest first, skipping those `skip` refuses
    /// (take, segment) and those whose descriptor has another width.
    pub fn nearest(&self, query: &[f32], top: usize, skip: &dyn Fn(usize, usize) -> bool) -> Vec<Hit> {
        let mut hits: Vec<Hit> = Vec::new();
        let kinds = self.kinds.as_ref().map(|k| &k.kind);
        for (n, (t, s)) in self.items().enumerate() {
            let Some(d) = self.takes[t].described.descriptors[s].as_deref() else { continue };
            if d.len() != query.len() || skip(t, s) {
                continue;
            }
            let distance = distance(query, d);
            // a bounded list kept sorted: a library of 100,000 is scanned without sorting it
            if hits.len() == top && hits.last().is_none_or(|h| h.distance <= distance) {
                continue;
            }
            let at = hits.partition_point(|h| h.distance <= distance);
            hits.insert(at, Hit { distance, take: t, segment: s, kind: kinds.map(|k| k[n]) });
            hits.truncate(top);
        }
        hits
    }

    /// Reads the library in `dir` (`Ok(None)` when there is none).
    pub fn read(dir: &Path) -> Result<Option<Library>, LibraryError> {
        let index = dir.join(INDEX);
        if !index.is_file() {
            return Ok(None);
        }
        let err = |p: &Path, e: &dyn std::fmt::Display| LibraryError(format!("{}: {e}", p.display()));
        let text = std::fs::read_to_string(&index).map_err(|e| err(&index, &e))?;
        let doc: Doc = serde_json::from_str(&text).map_err(|e| err(&index, &e))?;
        if doc.format != "mocap-seg library" || doc.version != VERSION {
            return Err(err(&index, &format!("not a version {VERSION} mocap-seg library")));
        }
        let bin = dir.join(DESCRIPTORS);
        let bytes = std::fs::read(&bin).map_err(|e| err(&bin, &e))?;
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC || !(bytes.len() - MAGIC.len()).is_multiple_of(4)
        {
            return Err(err(&bin, &"not a mocap-seg descriptor file"));
        }
        let floats = &bytes[MAGIC.len()..];
        let mut takes = Vec::with_capacity(doc.takes.len());
        let mut kind = Vec::new();
        for t in doc.takes {
            let mut descriptors = Vec::with_capacity(t.segments.len());
            for s in &t.segments {
                let d = match (s.offset, s.width) {
                    (_, 0) => None,
                    (o, w) => Some(
                        o.checked_add(w)
                            .and_then(|end| floats.get(o.checked_mul(4)?..end.checked_mul(4)?))
                            .ok_or_else(|| {
                                err(&bin, &format!("too short for segment {} of {}", s.entry.segment, t.file))
                            })?
                            .chunks_exact(4)
                            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                            .collect::<Vec<f32>>(),
                    ),
                };
                if let Some(d) = &d
                    && !d.iter().all(|v| v.is_finite())
                {
                    return Err(err(&bin, &format!("a descriptor of {} is not finite", t.file)));
                }
                descriptors.push(d);
                kind.push(s.kind);
            }
            takes.push(Take {
                file: t.file,
                segments: t.segments.into_iter().map(|s| s.entry).collect(),
                described: Described { descriptors, halves: t.halves },
            });
        }
        let kinds = match (doc.kinds, kind.iter().copied().collect::<Option<Vec<usize>>>()) {
            (Some(k), Some(kind)) if k.representatives.len() == kind.iter().copied().max().map_or(0, |m| m + 1) => {
                let total = kind.len();
                if k.representatives.iter().any(|&r| r >= total) {
                    return Err(err(&index, &"a kind's representative is not one of its segments"));
                }
                Some(Kinds { kind, representative: k.representatives, threshold: k.threshold })
            }
            (None, _) => None,
            _ => return Err(err(&index, &"the kinds do not match the segments")),
        };
        Ok(Some(Library { root: doc.root, settings: doc.settings, takes, kinds }))
    }

    /// Writes the library into `dir` (replacing the one there).
    pub fn write(&self, dir: &Path) -> Result<(), LibraryError> {
        let mut bin: Vec<u8> = MAGIC.to_vec();
        let mut offset = 0;
        let mut n = 0;
        let kinds = self.kinds.as_ref();
        let mut takes = Vec::with_capacity(self.takes.len());
        for t in &self.takes {
            let mut segments = Vec::with_capacity(t.segments.len());
            for (s, e) in t.segments.iter().enumerate() {
                let d = t.described.descriptors.get(s).and_then(|d| d.as_deref()).unwrap_or(&[]);
                d.iter().for_each(|v| bin.extend(v.to_le_bytes()));
                segments.push(DocSegment { entry: e.clone(), kind: kinds.map(|k| k.kind[n]), offset, width: d.len() });
                offset += d.len();
                n += 1;
            }
            takes.push(DocTake { file: t.file.clone(), halves: t.described.halves.clone(), segments });
        }
        let doc = Doc {
            format: "mocap-seg library".into(),
            version: VERSION,
            root: self.root.clone(),
            settings: self.settings.clone(),
            kinds: kinds.map(|k| DocKinds { threshold: k.threshold, representatives: k.representative.clone() }),
            takes,
        };
        let json =
            serde_json::to_string(&doc).map_err(|e| LibraryError(format!("{}: {e}", dir.join(INDEX).display())))?;
        replace(&dir.join(DESCRIPTORS), &bin)?;
        replace(&dir.join(INDEX), json.as_bytes())
    }
}

/// Writes `bytes` to a temporary file beside `path` and renames it over `path`.
fn replace(path: &Path, bytes: &[u8]) -> Result<(), LibraryError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| LibraryError(format!("cannot write {}: {e}", path.display())))
}

#[derive(Serialize, Deserialize)]
struct Doc {
    format: String,
    version: u32,
    root: PathBuf,
    settings: String,
    kinds: Option<DocKinds>,
    takes: Vec<DocTake>,
}

#[derive(Serialize, Deserialize)]
struct DocKinds {
    threshold: f64,
    representatives: Vec<usize>,
}

#[derive(Serialize, Deserialize)]
struct DocTake {
    file: String,
    halves: Vec<f64>,
    segments: Vec<DocSegment>,
}

#[derive(Serialize, Deserialize)]
struct DocSegment {
    #[serde(flatten)]
    entry: Entry,
    kind: Option<usize>,
    offset: usize,
    width: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn take(file: &str, rows: &[&[f32]]) -> Take {
        Take {
            file: file.into(),
            segments: (0..rows.len())
                .map(|s| Entry {
                    segment: s,
                    start_time: s as f64,
                    end_time: s as f64 + 1.0,
                    tags: Vec::new(),
                    locomotion: None,
                })
                .collect(),
            described: Described { descriptors: rows.iter().map(|r| Some(r.to_vec())).collect(), halves: vec![0.5] },
        }
    }

    #[test]
    fn a_library_reads_back_as_written_and_finds_by_distance() {
        let dir = std::env::temp_dir().join(format!("mocap-seg-lib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut lib = Library::new(dir.clone(), "s".into());
        lib.takes.push(take("a.bvh", &[&[0.0, 0.0], &[5.0, 5.0]]));
        lib.takes.push(take("b.bvh", &[&[0.2, 0.0], &[5.0, 5.2], &[9.0, 0.0]]));
        assert!(lib.group(1.0));
        // threshold 0.5: the two near the origin and the two near (5,5) are kinds, (9,0) alone
        assert_eq!(lib.kinds.as_ref().unwrap().kind, [0, 1, 0, 1, 2]);
        lib.write(&dir).unwrap();
        let back = Library::read(&dir).unwrap().unwrap();
        assert_eq!(back, lib);
        // take a skipped; from (4.9, 5): b1 at 0.16, b2 (9, 0) at 4.57, b0 (0.2, 0) at 4.85
        let hits = back.nearest(&[4.9, 5.0], 2, &|t, _| t == 0);
        assert_eq!(
            hits.iter().map(|h| (h.take, h.segment, h.kind)).collect::<Vec<_>>(),
            [(1, 1, Some(1)), (1, 2, Some(2))]
        );
        assert!((hits[1].distance - (4.1f64 * 4.1 + 25.0).sqrt() / 2f64.sqrt()).abs() < 1e-5);
        // a truncated descriptor file is refused, naming it
        let bin = dir.join(DESCRIPTORS);
        let bytes = std::fs::read(&bin).unwrap();
        std::fs::write(&bin, &bytes[..bytes.len() - 4]).unwrap();
        let e = Library::read(&dir).unwrap_err().0;
        assert!(e.contains("library.f32") && e.contains("too short"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
