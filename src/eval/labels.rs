//! Ground truth and predictions as boundary times: the Zhou/HACA label file, per-frame or
//! per-block label files, plain lists of times, and the JSON that `segment` and `cut` write.

use crate::motion::text::{read_text, shorten};
use crate::motion::{LoadError, ParseError};
use std::path::Path;

/// The labelled segmentation of one take.
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    /// Take name (`86_01`), or the file's stem.
    pub take: String,
    /// Boundaries in seconds, ascending.
    pub boundaries: Vec<f64>,
    /// Duration in seconds, when the labels define it.
    pub duration: Option<f64>,
    /// Action name of each segment (`boundaries.len() + 1` of them), when the labels have one.
    pub actions: Vec<String>,
}

/// Rate of the Zhou/HACA label frames (CMU's 120 fps).
pub const ZHOU_RATE: f64 = 120.0;
/// Default rate of per-block label files (the mocap6 labels: one label per 10-fps block).
pub const DEFAULT_BLOCK_RATE: f64 = 10.0;

/// A label file's layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LabelFormat {
    /// Blocks `86 NN` of rows `<label> <early> <nominal> <late>`, segment ends in 1-based
    /// frames at `rate` (120 for CMU): the next segment starts at 0-based frame `nominal`.
    Zhou {
        /// Frames per second of the frame numbers.
        rate: f64,
    },
    /// One integer label per frame or block at `rate` per second: a boundary wherever the
    /// label changes.
    Blocks {
        /// Labels per second.
        rate: f64,
    },
    /// Boundary times in seconds, the first number of each line (a non-numeric first line is
    /// a header); or the JSON of `mocap-seg segment` / `cut`.
    Times,
}

impl LabelFormat {
    /// Guesses the layout of `text`: JSON, a Zhou file, integer labels with repeats
    /// (blocks, at `block_rate`), otherwise a list of times.
    pub fn detect(text: &str, block_rate: f64) -> LabelFormat {
        let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
        let ints = |l: &str| l.split_whitespace().all(|t| t.parse::<i64>().is_ok());
        if lines.len() >= 2 && lines[0].split_whitespace().count() == 2 && ints(lines[0]) {
            let t: Vec<&str> = lines[1].split_whitespace().collect();
            if t.len() == 4 && t[0].parse::<f64>().is_err() && t[1..].iter().all(|x| x.parse::<i64>().is_ok()) {
                return LabelFormat::Zhou { rate: ZHOU_RATE };
            }
        }
        let tokens: Vec<&str> = text.split_whitespace().collect();
        if !tokens.is_empty()
            && tokens.iter().all(|t| t.parse::<i64>().is_ok())
            && tokens.windows(2).any(|w| w[0] == w[1])
        {
            return LabelFormat::Blocks { rate: block_rate };
        }
        LabelFormat::Times
    }
}

/// Every take of a Zhou/HACA file.
pub fn parse_zhou(text: &str, rate: f64) -> Result<Vec<Truth>, ParseError> {
    let mut takes: Vec<(String, Vec<(String, f64)>)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t: Vec<&str> = raw.split_whitespace().collect();
        match t.len() {
            0 => continue,
            2 if t.iter().all(|x| x.parse::<u32>().is_ok()) => takes.push((format!("{}_{}", t[0], t[1]), Vec::new())),
            4 => {
                let Some(take) = takes.last_mut() else {
                    return Err(ParseError::at(line, "a label row before the first take line (e.g. '86 01')"));
                };
                let nominal: u64 = t[2]
                    .parse()
                    .map_err(|_| ParseError::at(line, format!("expected a frame number, got '{}'", shorten(t[2]))))?;
                for x in [t[1], t[3]] {
                    x.parse::<u64>()
                        .map_err(|_| ParseError::at(line, format!("expected a frame number, got '{}'", shorten(x))))?;
                }
                take.1.push((t[0].to_string(), nominal as f64 / rate));
            }
            _ => {
                return Err(ParseError::at(
                    line,
                    "expected a take line ('86 01') or a label row ('<label> <early> <nominal> <late>')",
                ));
            }
        }
    }
    if takes.is_empty() {
        return Err(ParseError::whole("no takes (lines such as '86 01')"));
    }
    takes
        .into_iter()
        .map(|(take, rows)| {
            let Some(last) = rows.last() else {
                return Err(ParseError::whole(format!("take {take} has no label rows")));
            };
            let duration = last.1;
            let mut sorted: Vec<f64> = rows[..rows.len() - 1].iter().map(|r| r.1).collect();
            sorted.sort_by(f64::total_cmp);
            Ok(Truth {
                take,
                boundaries: sorted,
                duration: Some(duration),
                actions: rows.into_iter().map(|r| r.0).collect(),
            })
        })
        .collect()
}

/// A per-frame or per-block label file: one integer per entry at `rate` entries per second.
pub fn parse_blocks(text: &str, rate: f64, take: &str) -> Result<Truth, ParseError> {
    let mut z: Vec<i64> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        for tok in raw.split_whitespace() {
            z.push(
                tok.parse()
                    .map_err(|_| ParseError::at(i + 1, format!("expected an integer label, got '{}'", shorten(tok))))?,
            );
        }
    }
    if z.is_empty() {
        return Err(ParseError::whole("no labels"));
    }
    let mut boundaries = Vec::new();
    let mut actions = vec![z[0].to_string()];
    for i in 1..z.len() {
        if z[i] != z[i - 1] {
            boundaries.push(i as f64 / rate);
            actions.push(z[i].to_string());
        }
    }
    Ok(Truth { take: take.to_string(), boundaries, duration: Some(z.len() as f64 / rate), actions })
}

/// Boundary times: the first number of each line (comma, tab or space separated); a first
/// line that is not a number is a header.
pub fn parse_times(text: &str, take: &str) -> Result<Truth, ParseError> {
    let mut boundaries = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let Some(tok) = raw.split([',', '\t', ' ', ';']).map(str::trim).find(|t| !t.is_empty()) else { continue };
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => boundaries.push(v),
            Ok(_) => return Err(ParseError::at(i + 1, format!("a boundary time must be >= 0 seconds, got '{tok}'"))),
            Err(_) if boundaries.is_empty() && i == 0 => continue,
            Err(_) => return Err(ParseError::at(i + 1, format!("expected a time in seconds, got '{}'", shorten(tok)))),
        }
    }
    boundaries.sort_by(f64::total_cmp);
    Ok(Truth { take: take.to_string(), boundaries, duration: None, actions: Vec::new() })
}

/// Boundaries of a `segment` or `cut` JSON document: `boundaries[].time` (of the first level
/// when there are several), with the analysed duration (`analysis.frames / analysis.fps`).
pub fn parse_segments_json(text: &str, take: &str) -> Result<Truth, ParseError> {
    use crate::document::{AnyDocument, DocumentError};
    let doc = AnyDocument::from_json(text).map_err(|e| match e {
        DocumentError::Json { line, .. } => ParseError::at(line, e.to_string()),
        e => ParseError::whole(e.to_string()),
    })?;
    let duration = match &doc {
        AnyDocument::Segments(d) => d.duration(),
        AnyDocument::Cut(_) => None,
    };
    // (JSON numbers are finite: serde_json refuses those out of range)
    let mut boundaries = doc.boundary_times();
    boundaries.sort_by(f64::total_cmp);
    Ok(Truth { take: take.to_string(), boundaries, duration, actions: Vec::new() })
}

/// The take name a path stands for: its stem without a `_labels` suffix (`13_30_labels.txt`
/// and `13_30.amc` are both `13_30`).
pub fn take_name(path: &Path) -> String {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    stem.strip_suffix("_labels").map(str::to_string).unwrap_or(stem)
}

/// Reads a label (or boundary) file: every take it holds (a Zhou file holds many).
/// `format` `None` detects the layout ([`LabelFormat::detect`]).
pub fn read_labels(path: &Path, format: Option<LabelFormat>, block_rate: f64) -> Result<Vec<Truth>, LoadError> {
    let text = read_text(path)?;
    let take = take_name(path);
    let is_json = text.trim_start().starts_with('{');
    let format = format.unwrap_or_else(|| LabelFormat::detect(&text, block_rate));
    let r = match format {
        _ if is_json => parse_segments_json(&text, &take).map(|t| vec![t]),
        LabelFormat::Zhou { rate } => parse_zhou(&text, rate),
        LabelFormat::Blocks { rate } => parse_blocks(&text, rate, &take).map(|t| vec![t]),
        LabelFormat::Times => parse_times(&text, &take).map(|t| vec![t]),
    };
    r.map_err(|e| e.in_file(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZHOU: &str = "86 01\nwalk 500 550 600\njump 1100 1150 1200\npunch 4579 4579 4579\n\n86 02\nwalk 980 1010 1100\nrun 2400 2400 2400\n";

    #[test]
    fn zhou_rows_are_segment_ends_at_120_fps() {
        assert_eq!(LabelFormat::detect(ZHOU, 10.0), LabelFormat::Zhou { rate: 120.0 });
        let t = parse_zhou(ZHOU, 120.0).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].take, "86_01");
        assert_eq!(t[0].boundaries, vec![550.0 / 120.0, 1150.0 / 120.0]);
        assert_eq!(t[0].duration, Some(4579.0 / 120.0));
        assert_eq!(t[0].actions, vec!["walk", "jump", "punch"]);
        assert_eq!(t[1].boundaries, vec![1010.0 / 120.0]);
        assert_eq!(t[1].duration, Some(20.0));
        assert!(parse_zhou("walk 1 2 3\n", 120.0).is_err());
        assert_eq!(parse_zhou("86 01\nwalk 1 x 3\n", 120.0).unwrap_err().line, Some(2));
    }

    #[test]
    fn blocks_change_at_label_changes() {
        let text = "1 1 1 6 6\n6 4 4\n";
        assert_eq!(LabelFormat::detect(text, 10.0), LabelFormat::Blocks { rate: 10.0 });
        let t = parse_blocks(text, 10.0, "13_30").unwrap();
        assert_eq!(t.boundaries, vec![0.3, 0.6]);
        assert_eq!(t.duration, Some(0.8));
        assert_eq!(t.actions, vec!["1", "6", "4"]);
        assert_eq!(parse_blocks("1 2\n3 x\n", 10.0, "a").unwrap_err().line, Some(2));
    }

    #[test]
    fn times_with_or_without_a_header() {
        let text = "time,novelty\n1.5,0.2\n4.25,0.1\n";
        assert_eq!(LabelFormat::detect(text, 10.0), LabelFormat::Times);
        assert_eq!(parse_times(text, "x").unwrap().boundaries, vec![1.5, 4.25]);
        // strictly increasing integers are times, not blocks
        assert_eq!(LabelFormat::detect("5\n10\n20\n", 10.0), LabelFormat::Times);
        assert_eq!(parse_times("3\n1\n", "x").unwrap().boundaries, vec![1.0, 3.0]);
        assert_eq!(parse_times("1\nabc\n", "x").unwrap_err().line, Some(2));
        assert!(parse_times("-1\n", "x").is_err());
    }

    #[test]
    fn segment_json() {
        let text =
            r#"{"analysis":{"fps":30.0,"frames":300},"boundaries":[{"frame":60,"time":2.0},{"frame":150,"time":5.0}]}"#;
        let t = parse_segments_json(text, "x").unwrap();
        assert_eq!((t.boundaries, t.duration), (vec![2.0, 5.0], Some(10.0)));
        let multi = r#"{"levels":[{"boundaries":[{"time":1.0}]},{"boundaries":[]}]}"#;
        assert_eq!(parse_segments_json(multi, "x").unwrap().boundaries, vec![1.0]);
        assert!(parse_segments_json("{}", "x").is_err());
    }

    #[test]
    fn take_names() {
        assert_eq!(take_name(Path::new("a/13_30_labels.txt")), "13_30");
        assert_eq!(take_name(Path::new("86_01.amc")), "86_01");
    }
}
