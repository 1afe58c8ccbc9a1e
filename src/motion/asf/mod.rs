//! Acclaim ASF (skeleton) and AMC (motion), the CMU motion capture database's native
//! format, with forward kinematics.
//!
//! Conventions (Acclaim, as used by CMU): every rotation list applies its first axis
//! first, so `axis ... XYZ` and `dof rx ry rz` both mean `R = Rz * Ry * Rx` for column
//! vectors. A bone's world rotation is `R_parent * C * M * C^-1` with `C` from its `axis`
//! and `M` from its AMC values; its end point is its parent's end plus `R * direction *
//! length`. Lengths are scaled to metres by `0.0254 / length_unit` (`:units length 0.45`
//! in CMU files: inches times 0.45). AMC files carry no frame rate; CMU captured at 120 fps.

use super::text::{finite, read_text, shorten};
use super::{LoadError, ParseError};
use glam::DVec3;
use std::path::{Path, PathBuf};

mod amc;

/// Frame rate of the CMU database's captures, used when none is given.
pub const CMU_FPS: f64 = 120.0;

/// A degree of freedom: rotations for bones, rotations and translations for the root.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dof {
    /// Rotation about the local X axis.
    Rx,
    /// Rotation about Y.
    Ry,
    /// Rotation about Z.
    Rz,
    /// Translation along X (the root).
    Tx,
    /// Translation along Y.
    Ty,
    /// Translation along Z.
    Tz,
}

impl Dof {
    fn parse(s: &str) -> Option<Dof> {
        Some(match s.to_ascii_lowercase().as_str() {
            "rx" => Dof::Rx,
            "ry" => Dof::Ry,
            "rz" => Dof::Rz,
            "tx" => Dof::Tx,
            "ty" => Dof::Ty,
            "tz" => Dof::Tz,
            _ => return None,
        })
    }

    /// The name as written in ASF files.
    pub fn name(self) -> &'static str {
        match self {
            Dof::Rx => "rx",
            Dof::Ry => "ry",
            Dof::Rz => "rz",
            Dof::Tx => "tx",
            Dof::Ty => "ty",
            Dof::Tz => "tz",
        }
    }
}

/// A bone of the skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Bone {
    /// Name.
    pub name: String,
    /// Parent bone, `None` when attached to the root.
    pub parent: Option<usize>,
    /// Direction in world coordinates at rest, normalised to unit length.
    pub direction: [f64; 3],
    /// Length in file units.
    pub length: f64,
    /// Axis angles (file angle unit) and their order, e.g. `[0, 0, 20]` and `"XYZ"`.
    pub axis: [f64; 3],
    /// Order of the axis rotations, as axis indices (0 = X).
    pub axis_order: [usize; 3],
    /// Degrees of freedom in the order AMC lines give them.
    pub dof: Vec<Dof>,
}

/// A parsed ASF skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Asf {
    /// Bones in file order.
    pub bones: Vec<Bone>,
    /// Order of the root's AMC values (e.g. TX TY TZ RX RY RZ).
    pub root_order: Vec<Dof>,
    /// Root orientation angles and their axis order.
    pub root_orientation: [f64; 3],
    /// Order of the root orientation rotations.
    pub root_axis_order: [usize; 3],
    /// `:units length`: file lengths are inches times this.
    pub length_unit: f64,
    /// Whether angles are in degrees (`:units angle deg`, the default).
    pub degrees: bool,
}

/// A parsed AMC motion: per frame, the values of the root and each bone with dofs.
#[derive(Clone, Debug, PartialEq)]
pub struct Amc {
    /// Whether the AMC header says `:RADIANS` (otherwise degrees).
    pub radians: bool,
    /// Values per frame: root values (in `root_order`), then for each bone with dofs its
    /// values in `dof` order, bones in ASF order.
    pub values: Vec<f64>,
    /// Number of frames.
    pub frames: usize,
    /// Values per frame.
    pub stride: usize,
}

fn axis_order(s: &str, ln: usize) -> Result<[usize; 3], ParseError> {
    let idx: Vec<usize> = s
        .chars()
        .map(|c| match c.to_ascii_uppercase() {
            'X' => Ok(0),
            'Y' => Ok(1),
            'Z' => Ok(2),
            _ => Err(()),
        })
        .collect::<Result<_, _>>()
        .map_err(|_| ParseError::at(ln, format!("axis order must be a permutation of XYZ, got '{}'", shorten(s))))?;
    match idx[..] {
        [a, b, c] if a != b && b != c && a != c => Ok([a, b, c]),
        _ => Err(ParseError::at(ln, format!("axis order must be a permutation of XYZ, got '{}'", shorten(s)))),
    }
}

/// Parses the text of an ASF file.
pub fn parse_asf(text: &str) -> Result<Asf, ParseError> {
    #[derive(PartialEq)]
    enum Section {
        None,
        Units,
        Root,
        Bones,
        Hierarchy,
        Other,
    }
    let mut section = Section::None;
    let mut asf = Asf {
        bones: Vec::new(),
        root_order: vec![Dof::Tx, Dof::Ty, Dof::Tz, Dof::Rx, Dof::Ry, Dof::Rz],
        root_orientation: [0.0; 3],
        root_axis_order: [0, 1, 2],
        length_unit: 1.0,
        degrees: true,
    };
    let mut saw_root = false;
    let mut saw_hierarchy = false;
    let mut bone: Option<(Bone, usize)> = None;
    let mut children: Vec<(String, Vec<String>, usize)> = Vec::new();
    let mut in_limits = false;
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        if let Some(kw) = line.strip_prefix(':') {
            let kw = kw.split_whitespace().next().unwrap_or("").to_ascii_lowercase();
            if bone.is_some() {
                return Err(ParseError::at(ln, "bone block not closed with 'end'"));
            }
            section = match kw.as_str() {
                "units" => Section::Units,
                "root" => {
                    saw_root = true;
                    Section::Root
                }
                "bonedata" => Section::Bones,
                "hierarchy" => {
                    saw_hierarchy = true;
                    Section::Hierarchy
                }
                _ => Section::Other,
            };
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        let key = toks[0].to_ascii_lowercase();
        match section {
            Section::Units => match key.as_str() {
                "length" => {
                    let v = finite(toks.get(1).copied().unwrap_or(""), ln, "length unit")?;
                    if v <= 0.0 {
                        return Err(ParseError::at(ln, "length unit must be positive"));
                    }
                    asf.length_unit = v;
                }
                "angle" => {
                    asf.degrees = match toks.get(1).map(|s| s.to_ascii_lowercase()).as_deref() {
                        Some("deg") | Some("degrees") => true,
                        Some("rad") | Some("radians") => false,
                        other => {
                            return Err(ParseError::at(
                                ln,
                                format!("angle unit must be deg or rad, got {:?}", other.unwrap_or("")),
                            ));
                        }
                    }
                }
                _ => {}
            },
            Section::Root => match key.as_str() {
                "order" => {
                    asf.root_order = toks[1..]
                        .iter()
                        .map(|t| {
                            Dof::parse(t)
                                .ok_or_else(|| ParseError::at(ln, format!("unknown root channel '{}'", shorten(t))))
                        })
                        .collect::<Result<_, _>>()?;
                }
                "axis" => asf.root_axis_order = axis_order(toks.get(1).copied().unwrap_or(""), ln)?,
                "orientation" => asf.root_orientation = vec3(&toks, ln, "orientation")?,
                _ => {}
            },
            Section::Bones => {
                if key == "begin" {
                    if bone.is_some() {
                        return Err(ParseError::at(ln, "'begin' inside a bone block"));
                    }
                    bone = Some((
                        Bone {
                            name: String::new(),
                            parent: None,
                            direction: [0.0; 3],
                            length: 0.0,
                            axis: [0.0; 3],
                            axis_order: [0, 1, 2],
                            dof: Vec::new(),
                        },
                        ln,
                    ));
                    in_limits = false;
                    continue;
                }
                let Some((b, start)) = bone.as_mut() else {
                    return Err(ParseError::at(ln, format!("'{}' outside a begin/end bone block", shorten(toks[0]))));
                };
                if key != "limits" && in_limits && line.starts_with('(') {
                    continue;
                }
                in_limits = false;
                match key.as_str() {
                    "id" | "bodymass" | "cofmass" => {}
                    "name" => b.name = toks.get(1).copied().unwrap_or("").to_string(),
                    "direction" => b.direction = vec3(&toks, ln, "direction")?,
                    "length" => {
                        b.length = finite(toks.get(1).copied().unwrap_or(""), ln, "length")?;
                        if b.length < 0.0 {
                            return Err(ParseError::at(ln, "bone length is negative"));
                        }
                    }
                    "axis" => {
                        b.axis = vec3(&toks, ln, "axis")?;
                        b.axis_order = axis_order(toks.get(4).copied().unwrap_or("XYZ"), ln)?;
                    }
                    "dof" => {
                        b.dof = toks[1..]
                            .iter()
                            .map(|t| match Dof::parse(t) {
                                Some(d @ (Dof::Rx | Dof::Ry | Dof::Rz)) => Ok(d),
                                _ => Err(ParseError::at(
                                    ln,
                                    format!("unsupported bone dof '{}' (rx, ry, rz)", shorten(t)),
                                )),
                            })
                            .collect::<Result<_, _>>()?;
                    }
                    "limits" => in_limits = true,
                    "end" => {
                        let (b, start) = bone.take().expect("bone open");
                        if b.name.is_empty() {
                            return Err(ParseError::at(start, "bone block without a name"));
                        }
                        if asf.bones.iter().any(|o| o.name == b.name) || b.name == "root" {
                            return Err(ParseError::at(start, format!("bone name '{}' appears twice", b.name)));
                        }
                        let d = DVec3::from_array(b.direction);
                        if !(d.length() > 0.0) && b.length > 0.0 {
                            return Err(ParseError::at(start, format!("bone '{}' has no direction", b.name)));
                        }
                        let mut b = b;
                        // files print directions to 6 digits: make them unit so lengths hold
                        if d.length() > 0.0 {
                            b.direction = d.normalize().to_array();
                        }
                        asf.bones.push(b);
                    }
                    _ => {
                        let _ = start;
                        return Err(ParseError::at(ln, format!("unexpected '{}' in a bone block", shorten(toks[0]))));
                    }
                }
            }
            Section::Hierarchy => match key.as_str() {
                "begin" | "end" => {}
                _ => children.push((toks[0].to_string(), toks[1..].iter().map(|s| s.to_string()).collect(), ln)),
            },
            Section::None => {
                return Err(ParseError::at(
                    ln,
                    format!("expected a ':keyword' line, found '{}': not an ASF file", shorten(toks[0])),
                ));
            }
            Section::Other => {}
        }
    }
    if bone.is_some() {
        return Err(ParseError::whole("truncated: the last bone block has no 'end'"));
    }
    if !saw_root || asf.bones.is_empty() || !saw_hierarchy {
        return Err(ParseError::whole("not a complete ASF skeleton (needs :root, :bonedata and :hierarchy)"));
    }
    // hierarchy lines: parent child child ...
    let names: Vec<String> = asf.bones.iter().map(|b| b.name.clone()).collect();
    let index = |name: &str| names.iter().position(|b| b == name);
    let mut attached = vec![false; asf.bones.len()];
    for (parent, kids, ln) in &children {
        let p =
            if parent == "root" {
                None
            } else {
                Some(index(parent).ok_or_else(|| {
                    ParseError::at(*ln, format!("hierarchy names unknown bone '{}'", shorten(parent)))
                })?)
            };
        for k in kids {
            let c = index(k)
                .ok_or_else(|| ParseError::at(*ln, format!("hierarchy names unknown bone '{}'", shorten(k))))?;
            if attached[c] {
                return Err(ParseError::at(*ln, format!("bone '{k}' has two parents")));
            }
            attached[c] = true;
            asf.bones[c].parent = p;
        }
    }
    if let Some(b) = attached.iter().position(|a| !a) {
        return Err(ParseError::whole(format!("bone '{}' is not in the hierarchy", asf.bones[b].name)));
    }
    // every bone must reach the root (no cycles)
    for start in 0..asf.bones.len() {
        let mut p = asf.bones[start].parent;
        let mut steps = 0;
        while let Some(q) = p {
            steps += 1;
            if steps > asf.bones.len() {
                return Err(ParseError::whole(format!("hierarchy has a cycle through '{}'", asf.bones[start].name)));
            }
            p = asf.bones[q].parent;
        }
    }
    Ok(asf)
}

fn vec3(toks: &[&str], ln: usize, what: &str) -> Result<[f64; 3], ParseError> {
    if toks.len() < 4 {
        return Err(ParseError::at(ln, format!("{what}: expected 3 numbers")));
    }
    Ok([finite(toks[1], ln, what)?, finite(toks[2], ln, what)?, finite(toks[3], ln, what)?])
}

impl Asf {
    /// Values per AMC frame.
    pub fn stride(&self) -> usize {
        self.root_order.len() + self.bones.iter().map(|b| b.dof.len()).sum::<usize>()
    }

    /// Scale from file lengths to metres.
    pub fn metres_per_unit(&self) -> f64 {
        0.0254 / self.length_unit
    }

    /// Point names: `root`, then the bones (each point is the bone's end).
    pub fn point_names(&self) -> (Vec<String>, Vec<Option<usize>>) {
        let mut names = vec!["root".to_string()];
        let mut parents = vec![None];
        for b in &self.bones {
            names.push(b.name.clone());
            parents.push(Some(b.parent.map_or(0, |p| p + 1)));
        }
        (names, parents)
    }
}

/// The skeleton beside an AMC file: the first of
/// [`companion_names`](crate::motion::read::companion_names) that exists (`<stem>.asf`,
/// then CMU's `<subject>.asf`).
pub fn find_skeleton(amc: &Path) -> Result<PathBuf, LoadError> {
    let dir = amc.parent().unwrap_or(Path::new("."));
    let candidates: Vec<PathBuf> =
        crate::motion::read::companion_names(crate::motion::Format::Amc, amc).iter().map(|n| dir.join(n)).collect();
    candidates.iter().find(|p| p.is_file()).cloned().ok_or_else(|| {
        LoadError::new(
            amc,
            format!(
                "no skeleton found (looked for {}); give the .asf with --skeleton",
                candidates.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ),
        )
    })
}

/// Reads and parses an ASF file.
pub fn read_asf(path: &Path) -> Result<Asf, LoadError> {
    let text = read_text(path)?;
    parse_asf(&text).map_err(|e| e.in_file(path))
}
