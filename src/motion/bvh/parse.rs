//! The BVH parser: names kept whole, any channel order, position channels on any joint, and
//! a line-numbered error for every malformed input.

use super::{Bvh, Channel, Joint};
use crate::motion::ParseError;
use crate::motion::text::{finite, shorten};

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
