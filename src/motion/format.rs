//! The one registry of file formats: for each, its extensions, its magic bytes, whether it
//! needs a skeleton file beside it, and what its points are. Loading ([`super::read`]), the
//! CLI's help, the viewer, `cut`, `batch` and the Bevy asset loader all take their format
//! facts from [`FORMATS`], so a new format is added here once.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// A file format the loaders read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Biovision hierarchy (skeleton and channels).
    Bvh,
    /// Acclaim motion (`.amc`) with its skeleton (`.asf`).
    Amc,
    /// glTF 2.0 (`.gltf` or binary `.glb`) with a skin and an animation.
    Gltf,
    /// Qualisys Track Manager TSV export of 3-D marker trajectories.
    Tsv,
    /// A CSV table of marker (or joint) coordinates.
    Csv,
    /// A C3D marker capture (Vicon, Qualisys, OptiTrack, Codamotion).
    C3d,
    /// An FBX take (skeleton and animation stacks), binary or ASCII.
    Fbx,
}

/// What the registry knows of one format.
#[derive(Debug)]
pub struct FormatSpec {
    /// The format.
    pub format: Format,
    /// Lower-case name, as in the JSON output.
    pub name: &'static str,
    /// What users call it (help and README lists name every format by this).
    pub label: &'static str,
    /// File extensions, lower case, without the dot; the first is the usual one.
    pub extensions: &'static [&'static str],
    /// The extension of a second file the format needs beside it (AMC needs its `.asf`).
    pub companion: Option<&'static str>,
    /// Whether points are optical markers (whose gaps are filled) rather than joints.
    pub markers: bool,
    /// Metres per unit of the positions it loads as, where the format says (`None`: BVH and
    /// CSV files do not state their units).
    pub metres_per_unit: Option<f64>,
    /// Recognises the start of a file of this format; `None` where the format has no
    /// signature (plain tables, AMC).
    pub magic: Option<fn(&[u8]) -> bool>,
}

/// Every format, in the order help and docs list them.
pub const FORMATS: &[FormatSpec] = &[
    FormatSpec {
        format: Format::Bvh,
        name: "bvh",
        label: "BVH",
        extensions: &["bvh"],
        companion: None,
        markers: false,
        metres_per_unit: None,
        magic: Some(|b| text_start(b).starts_with(b"HIERARCHY")),
    },
    FormatSpec {
        format: Format::Amc,
        name: "amc",
        label: "ASF/AMC",
        extensions: &["amc"],
        companion: Some("asf"),
        markers: false,
        metres_per_unit: Some(1.0),
        magic: None,
    },
    FormatSpec {
        format: Format::Gltf,
        name: "gltf",
        label: "glTF/GLB",
        extensions: &["gltf", "glb"],
        companion: None,
        markers: false,
        metres_per_unit: Some(1.0),
        magic: Some(|b| b.starts_with(b"glTF") || text_start(b).starts_with(b"{")),
    },
    FormatSpec {
        format: Format::Tsv,
        name: "tsv",
        label: "Qualisys TSV",
        extensions: &["tsv"],
        companion: None,
        markers: true,
        metres_per_unit: Some(0.001),
        magic: Some(|b| text_start(b).starts_with(b"NO_OF_FRAMES")),
    },
    FormatSpec {
        format: Format::Csv,
        name: "csv",
        label: "CSV",
        extensions: &["csv"],
        companion: None,
        markers: true,
        metres_per_unit: None,
        magic: None,
    },
    FormatSpec {
        format: Format::C3d,
        name: "c3d",
        label: "C3D",
        extensions: &["c3d"],
        companion: None,
        markers: true,
        metres_per_unit: Some(1.0),
        // byte 1 is the C3D key 0x50; byte 0 points at the parameter block (2 or later)
        magic: Some(|b| b.len() >= 512 && b[1] == 0x50 && b[0] >= 2),
    },
    FormatSpec {
        format: Format::Fbx,
        name: "fbx",
        label: "FBX",
        extensions: &["fbx"],
        companion: None,
        markers: false,
        metres_per_unit: Some(1.0),
        magic: Some(|b| b.starts_with(b"Kaydara FBX Binary") || text_start(b).starts_with(b"; FBX")),
    },
];

/// The bytes after a UTF-8 byte-order mark and leading white space.
fn text_start(b: &[u8]) -> &[u8] {
    let b = b.strip_prefix(b"\xef\xbb\xbf").unwrap_or(b);
    let skip = b.iter().take_while(|c| c.is_ascii_whitespace()).count();
    &b[skip..]
}

impl Format {
    /// Everything the registry knows of this format.
    pub fn spec(self) -> &'static FormatSpec {
        FORMATS.iter().find(|s| s.format == self).expect("every format is registered")
    }

    /// The format a file name's extension implies.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        FORMATS.iter().find(|s| s.extensions.contains(&ext.as_str())).map(|s| s.format)
    }

    /// The format whose signature the bytes start with, if exactly one's does.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        let mut found = FORMATS.iter().filter(|s| s.magic.is_some_and(|m| m(bytes)));
        match (found.next(), found.next()) {
            (Some(s), None) => Some(s.format),
            _ => None,
        }
    }

    /// Lower-case name, as in the JSON output.
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// Whether points are optical markers (whose gaps are filled) rather than joints.
    pub fn is_markers(self) -> bool {
        self.spec().markers
    }

    /// Whether this build reads the format (FBX needs the `fbx` feature).
    pub fn available(self) -> bool {
        self != Format::Fbx || cfg!(feature = "fbx")
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Every extension the loaders accept, lower case, in registry order.
pub fn extensions() -> impl Iterator<Item = &'static str> {
    FORMATS.iter().flat_map(|s| s.extensions.iter().copied())
}

/// Whether a path's extension is one the loaders read (the walk of `batch` and `kinds`).
pub fn is_motion_file(path: &Path) -> bool {
    Format::from_path(path).is_some()
}

/// The formats as a help string lists them: `.bvh, .amc (with its .asf), .gltf/.glb, ...`.
pub fn extension_list() -> String {
    FORMATS
        .iter()
        .map(|s| {
            let exts = s.extensions.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join("/");
            match s.companion {
                Some(c) => format!("{exts} (with its .{c})"),
                None => exts,
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The formats by name for prose: `BVH, ASF/AMC, glTF/GLB, Qualisys TSV, CSV, C3D and FBX`.
pub fn label_list() -> String {
    let labels: Vec<&str> = FORMATS.iter().map(|s| s.label).collect();
    match labels.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => labels.concat(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_format_is_registered_once_with_its_own_extensions() {
        let all = [Format::Bvh, Format::Amc, Format::Gltf, Format::Tsv, Format::Csv, Format::C3d, Format::Fbx];
        assert_eq!(FORMATS.len(), all.len());
        for f in all {
            assert_eq!(FORMATS.iter().filter(|s| s.format == f).count(), 1, "{f:?}");
            for e in f.spec().extensions {
                assert_eq!(Format::from_path(Path::new(&format!("take.{}", e.to_uppercase()))), Some(f));
            }
        }
        let mut exts: Vec<&str> = extensions().collect();
        let n = exts.len();
        exts.sort_unstable();
        exts.dedup();
        assert_eq!(exts.len(), n, "an extension belongs to one format");
        assert_eq!(Format::from_path(Path::new("notes.txt")), None);
    }

    #[test]
    fn signatures_recognise_their_own_format_only() {
        let mut c3d = vec![0u8; 512];
        c3d[0] = 2;
        c3d[1] = 0x50;
        let cases: [(&[u8], Option<Format>); 8] = [
            (b"\xef\xbb\xbf  HIERARCHY\nROOT Hips", Some(Format::Bvh)),
            (b"glTF\x02\x00\x00\x00", Some(Format::Gltf)),
            (b"{ \"asset\": {} }", Some(Format::Gltf)),
            (b"NO_OF_FRAMES\t10\n", Some(Format::Tsv)),
            (&c3d, Some(Format::C3d)),
            (b"Kaydara FBX Binary  \x00", Some(Format::Fbx)),
            (b"time,Hips.x,Hips.y,Hips.z\n", None),
            (b"", None),
        ];
        for (bytes, want) in cases {
            assert_eq!(Format::sniff(bytes), want, "{:?}", String::from_utf8_lossy(&bytes[..bytes.len().min(12)]));
        }
    }

    #[test]
    fn the_lists_name_every_format() {
        assert_eq!(extension_list(), ".bvh, .amc (with its .asf), .gltf/.glb, .tsv, .csv, .c3d, .fbx");
        assert_eq!(label_list(), "BVH, ASF/AMC, glTF/GLB, Qualisys TSV, CSV, C3D and FBX");
    }
}
