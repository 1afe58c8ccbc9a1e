//! Frames as they arrive, one text line at a time: CSV rows (a header with a `time` column
//! and `Name.x,Name.y,Name.z` columns, as `mocap-seg positions` writes them) or a BVH stream
//! (the HIERARCHY, then MOTION lines, as streaming mocap servers send them). The same parsers
//! as for files do the work, one row at a time.

use super::ParseError;
use super::bvh::{self, Bvh};
use super::markers::parse_csv;

/// Longest BVH hierarchy a stream may send before its MOTION line (bytes): far above any
/// skeleton's, and a bound on what a peer that never ends its hierarchy costs.
pub const MAX_HIERARCHY_BYTES: usize = 1 << 20;

/// One decoded frame.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamFrame {
    /// Seconds since the stream's clock started (the `time` column, or frame x frame time).
    pub time: f64,
    /// World positions, `3 * points` values; NaN where a value is missing.
    pub positions: Vec<f64>,
}

enum State {
    Start,
    Csv { header: String, time_col: Option<usize>, sep: char, rows: usize },
    BvhHeader(String),
    BvhMotion { bvh: Bvh, frames: usize, dt: Option<f64> },
}

/// Decodes a stream line by line; the first line decides CSV or BVH.
pub struct StreamDecoder {
    state: State,
    source_fps: Option<f64>,
    names: Vec<String>,
    parents: Vec<Option<usize>>,
}

impl StreamDecoder {
    /// A decoder; `source_fps` times CSV rows without a time column (and overrides BVH's
    /// frame time).
    pub fn new(source_fps: Option<f64>) -> Self {
        StreamDecoder { state: State::Start, source_fps, names: Vec::new(), parents: Vec::new() }
    }

    /// Point names (known after the header).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Parents of the points (a BVH skeleton's; `None` everywhere for CSV).
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// Takes one line. `Ok(Some(frame))` for a frame, `Ok(None)` for a header line, `Err`
    /// for a line that cannot be used (the stream goes on; the caller reports it).
    pub fn line(&mut self, line: &str) -> Result<Option<StreamFrame>, ParseError> {
        let l = line.trim_end_matches(['\r', '\n']);
        if l.trim().is_empty() {
            return Ok(None);
        }
        match &mut self.state {
            State::Start => {
                if l.trim().eq_ignore_ascii_case("HIERARCHY") {
                    self.state = State::BvhHeader(format!("{l}\n"));
                    return Ok(None);
                }
                let sep = [',', ';', '\t'].into_iter().find(|&c| l.contains(c)).unwrap_or(',');
                let time_col = l.split(sep).position(|c| {
                    matches!(
                        c.trim().trim_matches('"').to_ascii_lowercase().as_str(),
                        "time" | "time (s)" | "t" | "seconds"
                    )
                });
                if time_col.is_none() && self.source_fps.is_none() {
                    return Err("the CSV header has no time column: give --source-fps".into());
                }
                // the file parser checks the header (with a row of zeros)
                let zeros = vec!["0"; l.split(sep).count()].join(&sep.to_string());
                let probe = parse_csv(&format!("{l}\n{zeros}\n"), Some(1.0)).map_err(|e| e.message)?;
                self.names = probe.names;
                self.parents = vec![None; self.names.len()];
                self.state = State::Csv { header: l.to_string(), time_col, sep, rows: 0 };
                Ok(None)
            }
            State::Csv { header, time_col, sep, rows } => {
                let clip = parse_csv(&format!("{header}\n{l}\n"), Some(1.0)).map_err(|e| e.message)?;
                let time = match *time_col {
                    Some(c) => {
                        let cell = l.split(*sep).nth(c).unwrap_or("").trim();
                        cell.parse::<f64>()
                            .ok()
                            .filter(|t| t.is_finite())
                            .ok_or(format!("time '{cell}' is not a number"))?
                    }
                    None => *rows as f64 / self.source_fps.unwrap_or(1.0),
                };
                *rows += 1;
                Ok(Some(StreamFrame { time, positions: clip.positions }))
            }
            State::BvhHeader(text) => {
                if text.len() + l.len() > MAX_HIERARCHY_BYTES {
                    return Err(format!("a BVH hierarchy longer than {MAX_HIERARCHY_BYTES} bytes (the limit)").into());
                }
                text.push_str(l);
                text.push('\n');
                if l.trim().eq_ignore_ascii_case("MOTION") {
                    // the file parser reads the hierarchy (with one frame of zeros)
                    let probe = format!("{text}Frames: 1\nFrame Time: 1\n0\n");
                    let bvh = match bvh::parse(&probe) {
                        Ok(b) => b,
                        // one zero is the wrong count unless the hierarchy has one channel:
                        // parse again with the right number
                        Err(_) => {
                            let n = header_channels(text).ok_or("the BVH hierarchy cannot be read")?;
                            let zeros = vec!["0"; n].join(" ");
                            bvh::parse(&format!("{text}Frames: 1\nFrame Time: 1\n{zeros}\n")).map_err(|e| e.message)?
                        }
                    };
                    let posed = bvh.posed(false);
                    self.names = posed.names.clone();
                    self.parents = posed.parents.clone();
                    self.state = State::BvhMotion { bvh, frames: 0, dt: self.source_fps.map(|f| 1.0 / f) };
                }
                Ok(None)
            }
            State::BvhMotion { bvh, frames, dt } => {
                let t = l.trim();
                if let Some(v) = t.strip_prefix("Frames:") {
                    let _ = v; // a stream's declared count means nothing
                    return Ok(None);
                }
                if let Some(v) = t.strip_prefix("Frame Time:") {
                    let ft: f64 = v.trim().parse().map_err(|_| format!("Frame Time '{}' is not a number", v.trim()))?;
                    if !(ft.is_finite() && ft > 0.0) {
                        return Err(ParseError::whole(format!("Frame Time must be positive, got {}", v.trim())));
                    }
                    if dt.is_none() {
                        *dt = Some(ft);
                    }
                    return Ok(None);
                }
                let dt = dt.ok_or("a MOTION line before 'Frame Time:' (or give --source-fps)")?;
                let values: Vec<f64> = t
                    .split_whitespace()
                    .map(|x| x.parse::<f64>().map_err(|_| format!("'{x}' is not a number")))
                    .collect::<Result<_, _>>()?;
                if values.len() != bvh.channels() {
                    return Err(ParseError::whole(format!(
                        "{} values, the hierarchy has {} channels",
                        values.len(),
                        bvh.channels()
                    )));
                }
                bvh.motion.clear();
                bvh.motion.extend_from_slice(&values);
                let time = *frames as f64 * dt;
                *frames += 1;
                Ok(Some(StreamFrame { time, positions: bvh.to_clip(false).positions }))
            }
        }
    }
}

/// The number of channels a BVH hierarchy declares (sum of its CHANNELS counts).
fn header_channels(text: &str) -> Option<usize> {
    let mut n = 0usize;
    let mut toks = text.split_whitespace();
    while let Some(t) = toks.next() {
        if t.eq_ignore_ascii_case("CHANNELS") {
            n = n.checked_add(toks.next()?.parse::<usize>().ok()?)?;
        }
    }
    (n > 0 && n < 100_000).then_some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_with_their_times() {
        let mut d = StreamDecoder::new(None);
        assert_eq!(d.line("time,A.x,A.y,A.z").unwrap(), None);
        assert_eq!(d.names(), ["A"]);
        let f = d.line("0.5,1,2,3").unwrap().unwrap();
        assert_eq!((f.time, f.positions), (0.5, vec![1.0, 2.0, 3.0]));
        assert!(d.line("0.6,1,x,3").is_err());
        let gap = d.line("0.7,1,,3").unwrap().unwrap();
        assert!(gap.positions[1].is_nan());
        assert!(StreamDecoder::new(None).line("A.x,A.y,A.z").is_err(), "no time and no rate");
    }

    #[test]
    fn bvh_frames_after_the_hierarchy() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/test_mocapbank.bvh")).unwrap();
        let file = bvh::parse(&text).unwrap();
        let clip = file.to_clip(false);
        let mut d = StreamDecoder::new(None);
        let mut got = Vec::new();
        for l in text.lines() {
            if let Some(f) = d.line(l).unwrap() {
                got.push(f);
            }
        }
        assert_eq!(got.len(), clip.frames);
        assert_eq!(d.names(), &clip.names[..]);
        assert_eq!(got[10].positions, clip.frame(10));
        assert!((got[10].time - 10.0 * file.frame_time).abs() < 1e-12);
    }
}
