//! C3D marker captures (Vicon, Qualisys, OptiTrack, Codamotion): the project's own reader of
//! the header, the parameter section and the 3-D point data, and [`events`] written back.
//!
//! - All three processor formats ([`params::Processor`]), integer (scaled by `POINT:SCALE`)
//!   and float storage; analog samples are skipped.
//! - Frame count from the header, or for takes past 65,535 frames from `TRIAL:ACTUAL_*_FIELD`
//!   or `POINT:LONG_FRAMES`; the data must be in the file (a declared count is never
//!   allocated before the bytes are there).
//! - Labels from `POINT:LABELS` (then `LABELS2`, ...), kept whole (`A22:RKNE`) so globs
//!   match them; missing ones named `P<n>`, repeated ones numbered.
//! - Positions in metres (from `POINT:UNITS`, millimetres when absent), in the file's axes.
//!   A sample whose residual is negative (invalid) or that is exactly (0, 0, 0) is a gap:
//!   NaN here, filled by the pipeline as for the other marker formats.

pub mod events;
pub mod params;

use super::{Clip, Format, ParseError, check_size, snap_fps};
use params::{Params, Processor};

/// The header and parameters of a C3D file, and where its point data is.
#[derive(Clone, Debug, PartialEq)]
pub struct C3d {
    /// Parameter section (its first block, 1-based, is `param_block`).
    pub params: Params,
    /// First block of the parameter section (1-based).
    pub param_block: usize,
    /// First block of the data (1-based).
    pub data_block: usize,
    /// 3-D points per frame.
    pub points: usize,
    /// Analog values per 3-D frame (all channels).
    pub analog_per_frame: usize,
    /// Number of the first frame (1-based, as the header gives it).
    pub first_frame: usize,
    /// Number of frames.
    pub frames: usize,
    /// Scale of integer data; negative means float storage.
    pub scale: f64,
    /// 3-D frame rate.
    pub rate: f64,
}

impl C3d {
    /// Parses the header and parameter section of a whole file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<C3d, ParseError> {
        if bytes.len() < 512 {
            return Err(ParseError::whole(format!(
                "not a C3D file: {} bytes, shorter than its 512-byte header",
                bytes.len()
            )));
        }
        if bytes[1] != 0x50 {
            return Err(ParseError::whole(format!(
                "not a C3D file: byte 2 is {:#04x}, not the C3D key 0x50",
                bytes[1]
            )));
        }
        let param_block = bytes[0] as usize;
        if param_block == 0 {
            return Err("the header names block 0 as the parameter section".into());
        }
        let start = (param_block - 1) * 512;
        let params = Params::parse(bytes.get(start..).ok_or_else(|| {
            format!("the parameter section (block {param_block}) is past the end of the file ({} bytes)", bytes.len())
        })?)?;
        let p = params.processor;
        let word = |w: usize| p.i16([bytes[2 * w], bytes[2 * w + 1]]) as u16 as usize;
        let float = |w: usize| p.f32([bytes[2 * w], bytes[2 * w + 1], bytes[2 * w + 2], bytes[2 * w + 3]]) as f64;
        let points = params.unsigned("POINT", "USED").unwrap_or(word(1));
        let first_frame = word(3);
        let last_frame = word(4);
        let scale = params.number("POINT", "SCALE").unwrap_or(float(6));
        let data_block = match word(8) {
            0 => params.unsigned("POINT", "DATA_START").unwrap_or(0),
            b => b,
        };
        let rate = params.number("POINT", "RATE").filter(|r| *r > 0.0).unwrap_or(float(10));
        let mut frames = (last_frame + 1).saturating_sub(first_frame.max(1));
        // past 65,535 frames the header cannot say; the parameters do
        let field = |name: &str| -> Option<usize> {
            let v = params.numbers("TRIAL", name)?;
            Some(*v.first()? as u16 as usize + 65536 * *v.get(1)? as u16 as usize)
        };
        if let (Some(a), Some(b)) = (field("ACTUAL_START_FIELD"), field("ACTUAL_END_FIELD"))
            && b >= a
        {
            frames = frames.max(b - a + 1);
        } else if let Some(n) = params.number("POINT", "LONG_FRAMES").filter(|n| n.is_finite() && *n > 0.0) {
            frames = frames.max(n as usize);
        } else if let Some(n) = params.unsigned("POINT", "FRAMES") {
            frames = frames.max(n);
        }
        Ok(C3d { analog_per_frame: word(2), params, param_block, data_block, points, first_frame, frames, scale, rate })
    }

    /// Bytes per frame of point and analog data.
    pub fn frame_bytes(&self) -> usize {
        let value = if self.scale < 0.0 { 4 } else { 2 };
        (4 * self.points + self.analog_per_frame) * value
    }

    /// Byte offset of the data.
    pub fn data_offset(&self) -> usize {
        self.data_block.saturating_sub(1) * 512
    }

    /// Point labels, one per point (see the module notes).
    pub fn labels(&self) -> Vec<String> {
        let labels = self.raw_labels();
        super::unique_names(
            (0..self.points)
                .map(|i| labels.get(i).filter(|l| !l.is_empty()).cloned().unwrap_or_else(|| format!("P{}", i + 1))),
        )
    }

    /// Which points are a gait model's outputs rather than markers: those `POINT:ANGLES`,
    /// `FORCES`, `MOMENTS`, `POWERS`, `SCALARS` or `REACTIONS` list (Vicon's Plug-in Gait
    /// stores joint angles, forces, moments and powers as 3-D "points" in degrees, newtons,
    /// newton-millimetres and watts).
    pub fn model_outputs(&self) -> Vec<bool> {
        let listed: std::collections::HashSet<String> =
            ["ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS"]
                .iter()
                .filter_map(|g| self.params.strings("POINT", g))
                .flatten()
                .filter(|l| !l.is_empty())
                .collect();
        let labels = self.raw_labels();
        (0..self.points).map(|i| labels.get(i).is_some_and(|l| listed.contains(l))).collect()
    }

    /// `POINT:LABELS` (and `LABELS2`, ...) as stored, trimmed, at most one per point.
    fn raw_labels(&self) -> Vec<String> {
        let mut labels: Vec<String> = Vec::new();
        for name in std::iter::once("LABELS".to_string()).chain((2..100).map(|k| format!("LABELS{k}"))) {
            match self.params.strings("POINT", &name) {
                Some(l) => labels.extend(l),
                None => break,
            }
            if labels.len() >= self.points {
                break;
            }
        }
        labels.truncate(self.points);
        labels
    }

    /// Metres per unit of the file's `POINT:UNITS`.
    pub fn metres_per_unit(&self) -> f64 {
        let units = self.params.strings("POINT", "UNITS").and_then(|u| u.into_iter().next()).unwrap_or_default();
        match units.to_ascii_lowercase().as_str() {
            "m" => 1.0,
            "cm" => 0.01,
            "in" | "inch" | "inches" => 0.0254,
            _ => 0.001, // "mm", and the spec's default when the parameter is absent
        }
    }
}

/// Parses a whole C3D file's bytes into a clip of its markers (a gait model's outputs,
/// [`C3d::model_outputs`], are left out: they are not positions).
pub fn parse(bytes: &[u8], source_fps: Option<f64>) -> Result<Clip, ParseError> {
    let c = C3d::parse(bytes)?;
    if c.points == 0 {
        return Err("the file has no 3-D points".into());
    }
    if c.data_block == 0 {
        return Err("the header gives no data block".into());
    }
    let fps = source_fps.unwrap_or(snap_fps(c.rate));
    if !(fps.is_finite() && fps > 0.0) {
        return Err(ParseError::whole(format!("the point rate is {} (use --source-fps)", c.rate)));
    }
    let avail = bytes.len().saturating_sub(c.data_offset()) / c.frame_bytes().max(1);
    if c.frames > avail {
        return Err(ParseError::whole(format!(
            "truncated: it declares {} frames of {} points but holds data for {avail}",
            c.frames, c.points
        )));
    }
    if c.frames == 0 {
        return Err("the file has no frames".into());
    }
    check_size(c.frames as f64, 3 * c.points, "the file").map_err(|e| e.to_string())?;
    let p = c.params.processor;
    let float = c.scale < 0.0;
    let unit = c.metres_per_unit() * if float { 1.0 } else { c.scale.abs() };
    let model = c.model_outputs();
    let kept = model.iter().filter(|m| !**m).count();
    if kept == 0 {
        return Err("the file's points are all model outputs (angles, forces, moments, powers): no markers".into());
    }
    let mut positions = Vec::with_capacity(c.frames * kept * 3);
    let mut at = c.data_offset();
    for _ in 0..c.frames {
        let frame_start = at;
        for &skip in &model {
            let mut v = [0f64; 4];
            for x in &mut v {
                *x = if float {
                    let b = [bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]];
                    at += 4;
                    p.f32(b) as f64
                } else {
                    let b = [bytes[at], bytes[at + 1]];
                    at += 2;
                    p.i16(b) as f64
                };
            }
            // a negative residual marks an invalid sample; some writers leave zeros instead
            if skip {
                continue;
            }
            let gap = v[3] < 0.0 || (v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0) || !v.iter().all(|x| x.is_finite());
            positions.extend(v[..3].iter().map(|x| if gap { f64::NAN } else { x * unit }));
        }
        at = frame_start + c.frame_bytes();
    }
    let names = c.labels().into_iter().zip(&model).filter(|(_, m)| !**m).map(|(n, _)| n).collect();
    Ok(Clip { names, parents: vec![None; kept], fps, frames: c.frames, positions, format: Format::C3d })
}

/// A copy of a C3D file holding only its frames `start..end` (0-based, of the stored ones):
/// the header's first and last frame and the frame-count parameters updated, everything
/// else (parameters, events, analog data of those frames) as it was.
pub fn piece(bytes: &[u8], start: usize, end: usize) -> Result<Vec<u8>, ParseError> {
    let c = C3d::parse(bytes)?;
    if !(start < end && end <= c.frames) {
        return Err(ParseError::whole(format!("frames {start}..{end} are not within the file's {} frames", c.frames)));
    }
    let fb = c.frame_bytes();
    let data = c.data_offset() + start * fb..c.data_offset() + end * fb;
    if data.end > bytes.len() {
        return Err("truncated: the frames are past the end of the file".into());
    }
    let n = end - start;
    let first = c.first_frame.max(1) + start;
    let mut params = c.params.clone();
    params.set_number("POINT", "FRAMES", n as f64);
    params.set_number("POINT", "LONG_FRAMES", n as f64);
    for (name, frame) in [("ACTUAL_START_FIELD", first), ("ACTUAL_END_FIELD", first + n - 1)] {
        if let Some(id) = params.group_id("TRIAL")
            && let Some(e) = params.entries.iter_mut().find(|e| e.group == id && !e.is_group && e.name == name)
            && e.kind == 2
            && e.data.len() >= 4
        {
            e.data[..2].copy_from_slice(&params.processor.i16_bytes(frame as u16 as i16));
            e.data[2..4].copy_from_slice(&params.processor.i16_bytes((frame >> 16) as u16 as i16));
        }
    }
    let p = params.processor;
    // the parameters keep their size (values changed in place): the data stays where it was
    let start_at = (c.param_block - 1) * 512;
    let section = params.to_bytes();
    let keep = c.data_offset().saturating_sub(start_at);
    if section.len() > keep {
        return Err("the parameter section overlaps the data".into());
    }
    let mut out = bytes[..c.data_offset()].to_vec();
    out[start_at..start_at + section.len()].copy_from_slice(&section);
    out.extend(&bytes[data]);
    out.resize(out.len().div_ceil(512) * 512, 0);
    out[6..8].copy_from_slice(&p.i16_bytes(first.min(u16::MAX as usize) as u16 as i16));
    out[8..10].copy_from_slice(&p.i16_bytes((first + n - 1).min(u16::MAX as usize) as u16 as i16));
    Ok(out)
}

/// The processor format of a file (for messages and tests).
pub fn processor(bytes: &[u8]) -> Option<Processor> {
    let start = (*bytes.first()? as usize).checked_sub(1)? * 512;
    Processor::from_byte(*bytes.get(start + 3)?)
}
