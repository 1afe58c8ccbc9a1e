//! Biovision BVH: parser, forward kinematics and writer.
//!
//! The project parses BVH itself rather than with `bvh_anim` 0.4, which cuts joint names at
//! `:` (every Mixamo joint becomes `mixamorig`), can panic on malformed input, and reports
//! no line numbers. This parser keeps names whole, accepts any channel order and position
//! channels on any joint, and returns a line-numbered error for every malformed input.

use super::skeleton::PosedSkeleton;
use super::text::{finite, read_text, shorten};
use super::{Clip, Format, LoadError, ParseError, snap_fps};
use glam::{DQuat, DVec3};
use std::fmt::Write as _;
use std::path::Path;

/// One BVH channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, degrees.
    Xrotation,
    /// Rotation about Y, degrees.
    Yrotation,
    /// Rotation about Z, degrees.
    Zrotation,
}

impl Channel {
    fn parse(s: &str) -> Option<Channel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    /// The name as written in BVH files.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Axis index (0 = X) and whether this is a position channel.
    pub fn axis(self) -> (usize, bool) {
        match self {
            Channel::Xposition => (0, true),
            Channel::Yposition => (1, true),
            Channel::Zposition => (2, true),
            Channel::Xrotation => (0, false),
            Channel::Yrotation => (1, false),
            Channel::Zrotation => (2, false),
        }
    }
}

/// A joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name, whole (`mixamorig:Hips` stays `mixamorig:Hips`).
    pub name: String,
    /// Parent joint, `None` for a root.
    pub parent: Option<usize>,
    /// Rest offset from the parent.
    pub offset: [f64; 3],
    /// Channels in the order they apply.
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame row.
    pub first_channel: usize,
    /// Offsets of End Sites below this joint.
    pub end_sites: Vec<[f64; 3]>,
}

/// A parsed BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joints, parents before children, in file order.
    pub joints: Vec<Joint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// The frame time exactly as written, so a written file keeps it exactly.
    pub frame_time_text: String,
    /// Number of frames.
    pub frames: usize,
    /// Channel values, `frames * channels()`, row-major.
    pub motion: Vec<f64>,
}

impl Bvh {
    /// Total channels per frame.
    pub fn channels(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Frames per second, `1 / frame_time` snapped to a whole number when within 0.01 %.
    pub fn fps(&self) -> f64 {
        snap_fps(1.0 / self.frame_time)
    }

    /// Channel values of frame `f`.
    pub fn frame(&self, f: usize) -> &[f64] {
        let c = self.channels();
        &self.motion[f * c..(f + 1) * c]
    }

    /// World rotations and positions of the joints (then, if asked, of the End Sites, which
    /// take their joint's rotation) of frame `f`, appended to `rot` and `pos`.
    pub fn world_poses(&self, f: usize, end_sites: bool, rot_out: &mut Vec<DQuat>, pos_out: &mut Vec<DVec3>) {
        let row = self.frame(f);
        let first = rot_out.len();
        for j in &self.joints {
            let (t, q) = local_transform(j, row);
            let (pr, pp) = match j.parent {
                Some(p) => (rot_out[first + p], pos_out[first + p]),
                None => (DQuat::IDENTITY, DVec3::ZERO),
            };
            rot_out.push(pr * q);
            pos_out.push(pp + pr * t);
        }
        if end_sites {
            for i in 0..self.joints.len() {
                let (r, p) = (rot_out[first + i], pos_out[first + i]);
                for e in &self.joints[i].end_sites {
                    rot_out.push(r);
                    pos_out.push(p + r * DVec3::from_array(*e));
                }
            }
        }
    }

    /// The skeleton posed at every frame (forward kinematics).
    pub fn posed(&self, end_sites: bool) -> PosedSkeleton {
        let (names, parents) = self.point_names(end_sites);
        let mut rotations = Vec::with_capacity(self.frames * names.len());
        let mut positions = Vec::with_capacity(self.frames * names.len());
        for f in 0..self.frames {
            self.world_poses(f, end_sites, &mut rotations, &mut positions);
        }
        PosedSkeleton {
            names,
            parents,
            fps: self.fps(),
            frames: self.frames,
            rotations,
            positions,
            format: Format::Bvh,
        }
    }

    /// Point names: the joints, then (if asked) one `<joint>_End` per End Site.
    pub fn point_names(&self, end_sites: bool) -> (Vec<String>, Vec<Option<usize>>) {
        let mut names: Vec<String> = self.joints.iter().map(|j| j.name.clone()).collect();
        let mut parents: Vec<Option<usize>> = self.joints.iter().map(|j| j.parent).collect();
        if end_sites {
            for (i, j) in self.joints.iter().enumerate() {
                for k in 0..j.end_sites.len() {
                    names.push(if k == 0 { format!("{}_End", j.name) } else { format!("{}_End{}", j.name, k + 1) });
                    parents.push(Some(i));
                }
            }
        }
        (names, parents)
    }

    /// The clip of world positions (forward kinematics of every frame).
    pub fn to_clip(&self, end_sites: bool) -> Clip {
        self.posed(end_sites).to_clip()
    }

    /// Writes the file: the hierarchy, then frames `range` of the motion. Values are
    /// printed in Rust's shortest round-trip form, so parsing the output gives back exactly
    /// the same numbers; the frame time is written as it was read.
    pub fn write(&self, range: std::ops::Range<usize>) -> String {
        let mut s = String::from("HIERARCHY\n");
        let children =
            |p: Option<usize>| self.joints.iter().enumerate().filter(move |(_, j)| j.parent == p).map(|(i, _)| i);
        fn joint(b: &Bvh, s: &mut String, i: usize, depth: usize, children: &dyn Fn(Option<usize>) -> Vec<usize>) {
            let j = &b.joints[i];
            let pad = "  ".repeat(depth);
            let kw = if j.parent.is_none() { "ROOT" } else { "JOINT" };
            let _ = writeln!(s, "{pad}{kw} {}", j.name);
            let _ = writeln!(s, "{pad}{{");
            let _ = writeln!(s, "{pad}  OFFSET {} {} {}", j.offset[0], j.offset[1], j.offset[2]);
            if !j.channels.is_empty() || j.parent.is_none() {
                let names: Vec<&str> = j.channels.iter().map(|c| c.name()).collect();
                let _ = writeln!(s, "{pad}  CHANNELS {} {}", j.channels.len(), names.join(" "));
            }
            for c in children(Some(i)) {
                joint(b, s, c, depth + 1, children);
            }
            for e in &j.end_sites {
                let _ =
                    writeln!(s, "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {} {} {}\n{pad}  }}", e[0], e[1], e[2]);
            }
            let _ = writeln!(s, "{pad}}}");
        }
        let kids = |p: Option<usize>| children(p).collect::<Vec<_>>();
        for r in kids(None) {
            joint(self, &mut s, r, 0, &kids);
        }
        let _ = writeln!(s, "MOTION\nFrames: {}\nFrame Time: {}", range.len(), self.frame_time_text);
        for f in range {
            let row: Vec<String> = self.frame(f).iter().map(|v| v.to_string()).collect();
            s.push_str(&row.join(" "));
            s.push('\n');
        }
        s
    }
}

impl Bvh {
    /// A BVH of a posed skeleton (for AMC or glTF sources): every point becomes a joint in
    /// depth-first order with six channels, `Xposition Yposition Zposition Zrotation
    /// Yrotation Xrotation` (local translation, then `R = Rz * Ry * Rx`, degrees), so any
    /// motion is represented, bone vectors that change length included. OFFSETs are the first
    /// frame's local translations; leaves get a zero End Site, which other tools expect.
    pub fn from_posed(s: &PosedSkeleton) -> Bvh {
        let n = s.points();
        // depth-first preorder: the order a BVH writes joints and channels in
        let mut order = Vec::with_capacity(n);
        let mut stack: Vec<usize> = (0..n).filter(|&p| s.parents[p].is_none()).rev().collect();
        while let Some(p) = stack.pop() {
            order.push(p);
            stack.extend((0..n).filter(|&c| s.parents[c] == Some(p)).rev());
        }
        let mut new_index = vec![0; n];
        for (k, &p) in order.iter().enumerate() {
            new_index[p] = k;
        }
        let has_child = |p: usize| (0..n).any(|c| s.parents[c] == Some(p));
        let channels = [
            Channel::Xposition,
            Channel::Yposition,
            Channel::Zposition,
            Channel::Zrotation,
            Channel::Yrotation,
            Channel::Xrotation,
        ];
        let joints: Vec<Joint> = order
            .iter()
            .enumerate()
            .map(|(k, &p)| Joint {
                name: s.names[p].replace(char::is_whitespace, "_"),
                parent: s.parents[p].map(|q| new_index[q]),
                offset: s.local(0, p).0.to_array(),
                channels: channels.to_vec(),
                first_channel: 6 * k,
                end_sites: if has_child(p) { Vec::new() } else { vec![[0.0; 3]] },
            })
            .collect();
        let mut motion = Vec::with_capacity(s.frames * 6 * n);
        for f in 0..s.frames {
            for &p in &order {
                let (t, r) = s.local(f, p);
                let (z, y, x) = r.to_euler(glam::EulerRot::ZYX);
                motion.extend([t.x, t.y, t.z, z.to_degrees(), y.to_degrees(), x.to_degrees()]);
            }
        }
        let frame_time = 1.0 / s.fps;
        Bvh { joints, frame_time, frame_time_text: frame_time.to_string(), frames: s.frames, motion }
    }
}

/// Local translation and rotation of a joint for one frame row.
fn local_transform(j: &Joint, row: &[f64]) -> (DVec3, DQuat) {
    let mut t = DVec3::from_array(j.offset);
    let mut q = DQuat::IDENTITY;
    for (k, c) in j.channels.iter().enumerate() {
        let v = row[j.first_channel + k];
        match c.axis() {
            (axis, true) => t[axis] = v, // position channels replace the offset
            (0, false) => q *= DQuat::from_rotation_x(v.to_radians()),
            (1, false) => q *= DQuat::from_rotation_y(v.to_radians()),
            (_, false) => q *= DQuat::from_rotation_z(v.to_radians()),
        }
    }
    (t, q)
}

/// Loads a BVH file as world positions.
pub fn load(path: &Path, end_sites: bool) -> Result<Clip, LoadError> {
    Ok(read(path)?.to_clip(end_sites))
}

/// Reads and parses a BVH file.
pub fn read(path: &Path) -> Result<Bvh, LoadError> {
    let text = read_text(path)?;
    parse(&text).map_err(|e| e.in_file(path))
}

/// Maximum nesting of joints: deeper input is malformed (and would exhaust the stack).
const MAX_DEPTH: usize = 512;

struct Tokens<'a> {
    toks: Vec<(&'a str, usize)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self, what: &str) -> Result<(&'a str, usize), ParseError> {
        let t = self.toks.get(self.pos).copied().ok_or_else(|| {
            ParseError::at(self.last_line, format!("unexpected end of the hierarchy, expected {what}"))
        })?;
        self.pos += 1;
        Ok(t)
    }
    fn peek(&self) -> Option<(&'a str, usize)> {
        self.toks.get(self.pos).copied()
    }
    fn expect(&mut self, want: &str) -> Result<usize, ParseError> {
        let (t, ln) = self.next(&format!("'{want}'"))?;
        if t.eq_ignore_ascii_case(want) {
            Ok(ln)
        } else {
            Err(ParseError::at(ln, format!("expected '{want}', found '{}'", shorten(t))))
        }
    }
    fn number(&mut self, what: &str) -> Result<f64, ParseError> {
        let (t, ln) = self.next(what)?;
        finite(t, ln, what)
    }
    fn vec3(&mut self, what: &str) -> Result<[f64; 3], ParseError> {
        Ok([self.number(what)?, self.number(what)?, self.number(what)?])
    }
}

/// Parses the text of a BVH file.
pub fn parse(text: &str) -> Result<Bvh, ParseError> {
    let lines: Vec<&str> = text.lines().collect();
    let motion_line = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("MOTION"))
        .ok_or_else(|| ParseError::whole("no MOTION section: not a BVH file, or truncated"))?;
    let mut toks = Vec::new();
    for (i, l) in lines[..motion_line].iter().enumerate() {
        // braces may touch names or each other: split them off
        for raw in l.split_whitespace() {
            let mut rest = raw;
            while !rest.is_empty() {
                if let Some(tail) = rest.strip_prefix(['{', '}']) {
                    toks.push((&rest[..1], i + 1));
                    rest = tail;
                } else {
                    let end = rest.find(['{', '}']).unwrap_or(rest.len());
                    toks.push((&rest[..end], i + 1));
                    rest = &rest[end..];
                }
            }
        }
    }
    let mut t = Tokens { toks, pos: 0, last_line: motion_line.max(1) };
    let first = t.peek().ok_or_else(|| ParseError::at(1, "expected 'HIERARCHY' at the start of the file"))?;
    if !first.0.eq_ignore_ascii_case("HIERARCHY") {
        return Err(ParseError::at(
            first.1,
            format!("expected 'HIERARCHY', found '{}': not a BVH file", shorten(first.0)),
        ));
    }
    t.pos += 1;
    let mut joints: Vec<Joint> = Vec::new();
    let mut channels = 0usize;
    while let Some((tok, ln)) = t.peek() {
        if !tok.eq_ignore_ascii_case("ROOT") {
            return Err(ParseError::at(ln, format!("expected 'ROOT', found '{}'", shorten(tok))));
        }
        t.pos += 1;
        parse_joint(&mut t, None, &mut joints, &mut channels, 0)?;
    }
    if joints.is_empty() {
        return Err(ParseError::at(motion_line + 1, "the hierarchy has no ROOT joint"));
    }
    let mut seen = std::collections::HashMap::new();
    for j in &joints {
        if seen.insert(j.name.as_str(), ()).is_some() {
            return Err(ParseError::whole(format!("joint name '{}' appears twice", j.name)));
        }
    }
    // MOTION: "Frames: N", "Frame Time: dt", then one row per frame
    let rest_len: usize = lines.iter().skip(motion_line + 1).map(|l| l.len() + 1).sum();
    let mut rest = lines.iter().enumerate().skip(motion_line + 1).filter(|(_, l)| !l.trim().is_empty());
    let (fi, fl) = rest.next().ok_or_else(|| ParseError::at(motion_line + 1, "missing 'Frames:' after MOTION"))?;
    let frames = header_value(fl, "Frames:", fi + 1)?;
    let frames: usize = frames
        .parse()
        .map_err(|_| ParseError::at(fi + 1, format!("Frames: expected a whole number, got '{}'", shorten(frames))))?;
    let (ti, tl) = rest.next().ok_or_else(|| ParseError::at(fi + 1, "missing 'Frame Time:' after 'Frames:'"))?;
    let ft_text = header_value(tl, "Frame Time:", ti + 1)?;
    let frame_time = finite(ft_text, ti + 1, "Frame Time")?;
    if frame_time <= 0.0 {
        return Err(ParseError::at(ti + 1, format!("Frame Time must be positive, got {ft_text}")));
    }
    if frames == 0 {
        return Err(ParseError::at(fi + 1, "the file has zero frames"));
    }
    // what 'Frames:' declares is checked against what the file holds, not allocated
    let mut motion = Vec::with_capacity(frames.saturating_mul(channels).min(rest_len / 2 + 1));
    let mut count = 0;
    let mut last_line = ti + 1;
    for (i, l) in rest {
        let ln = i + 1;
        last_line = ln;
        if count == frames {
            return Err(ParseError::at(ln, format!("more frame rows than the {frames} declared by 'Frames:'")));
        }
        let before = motion.len();
        for tok in l.split_whitespace() {
            motion.push(finite(tok, ln, "channel value")?);
        }
        let got = motion.len() - before;
        if got != channels {
            return Err(ParseError::at(
                ln,
                format!("frame {} has {got} values, the hierarchy has {channels} channels", count + 1),
            ));
        }
        count += 1;
    }
    if count < frames {
        return Err(ParseError::at(
            last_line,
            format!("truncated: 'Frames:' declares {frames} frames, the file has {count}"),
        ));
    }
    Ok(Bvh { joints, frame_time, frame_time_text: ft_text.to_string(), frames, motion })
}

fn header_value<'a>(line: &'a str, key: &str, ln: usize) -> Result<&'a str, ParseError> {
    let l = line.trim();
    // `get` rather than slicing: the line may hold multi-byte characters
    match (l.get(..key.len()), l.get(key.len()..)) {
        (Some(head), Some(tail)) if head.eq_ignore_ascii_case(key) => Ok(tail.trim()),
        _ => Err(ParseError::at(ln, format!("expected '{key}', found '{}'", shorten(l)))),
    }
}

fn parse_joint(
    t: &mut Tokens<'_>,
    parent: Option<usize>,
    joints: &mut Vec<Joint>,
    channels: &mut usize,
    depth: usize,
) -> Result<(), ParseError> {
    let (first, ln) = t.next("a joint name")?;
    if depth > MAX_DEPTH {
        return Err(ParseError::at(ln, format!("joints nested deeper than {MAX_DEPTH} levels")));
    }
    if first == "{" {
        return Err(ParseError::at(ln, "joint has no name"));
    }
    // the name is the rest of its line (names may hold spaces or colons)
    let mut name = first.to_string();
    while let Some((tok, l)) = t.peek() {
        if l != ln || tok == "{" {
            break;
        }
        name.push(' ');
        name.push_str(tok);
        t.pos += 1;
    }
    t.expect("{")?;
    let index = joints.len();
    joints.push(Joint {
        name,
        parent,
        offset: [0.0; 3],
        channels: Vec::new(),
        first_channel: *channels,
        end_sites: Vec::new(),
    });
    let mut has_offset = false;
    loop {
        let (tok, ln) = t.next("'}' closing the joint")?;
        match tok.to_ascii_uppercase().as_str() {
            "OFFSET" => {
                joints[index].offset = t.vec3("OFFSET value")?;
                has_offset = true;
            }
            "CHANNELS" => {
                let (n, nl) = t.next("the channel count")?;
                let n: usize = n
                    .parse()
                    .map_err(|_| ParseError::at(nl, format!("CHANNELS: expected a count, got '{}'", shorten(n))))?;
                if n > 6 {
                    return Err(ParseError::at(nl, format!("CHANNELS: {n} channels (at most 6)")));
                }
                let mut list = Vec::with_capacity(n);
                for _ in 0..n {
                    let (c, cl) = t.next("a channel name")?;
                    let ch = Channel::parse(c).ok_or_else(|| {
                        ParseError::at(cl, format!("unknown channel '{}' (CHANNELS lists {n})", shorten(c)))
                    })?;
                    if list.contains(&ch) {
                        return Err(ParseError::at(cl, format!("channel {c} listed twice")));
                    }
                    list.push(ch);
                }
                if !joints[index].channels.is_empty() {
                    return Err(ParseError::at(ln, "second CHANNELS line for one joint"));
                }
                // channels of children come after this joint's in a frame row
                joints[index].first_channel = *channels;
                *channels += n;
                joints[index].channels = list;
            }
            "JOINT" => parse_joint(t, Some(index), joints, channels, depth + 1)?,
            "END" => {
                t.expect("Site")?;
                t.expect("{")?;
                t.expect("OFFSET")?;
                let e = t.vec3("End Site OFFSET value")?;
                t.expect("}")?;
                joints[index].end_sites.push(e);
            }
            "}" => break,
            _ => {
                return Err(ParseError::at(
                    ln,
                    format!("unexpected '{}' in joint '{}'", shorten(tok), joints[index].name),
                ));
            }
        }
    }
    if !has_offset {
        return Err(ParseError::at(ln, format!("joint '{}' has no OFFSET", joints[index].name)));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
