//! Optical marker tables: Qualisys TSV exports and CSV tables of coordinates.
//!
//! Missing samples (an empty cell, `NaN`, or an exact 0, as Qualisys writes them) are kept
//! as NaN/0 here and filled by [`gaps::fill_gaps`](super::gaps::fill_gaps) in the pipeline.

use super::text::{finite, shorten};
use super::{Clip, Format, ParseError, snap_fps};

/// Parses a Qualisys TSV export (header lines `KEY<TAB>value`, `MARKER_NAMES`, then one
/// row of `x y z` per marker per frame, optionally preceded by `Frame` and `Time` columns).
/// `source_fps` overrides the header's `FREQUENCY`.
pub fn parse_tsv(text: &str, source_fps: Option<f64>) -> Result<Clip, ParseError> {
    let mut declared_frames = None;
    let mut declared_markers = None;
    let mut freq = None;
    let mut names: Option<Vec<String>> = None;
    let mut lead_cols = 0; // Frame / Time columns before the coordinates
    let mut values: Vec<f64> = Vec::new();
    let mut frames = 0usize;
    let mut first_data_line = None;
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.trim_end_matches(['\r', '\n']);
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').collect();
        let key = fields[0].trim();
        let starts_numeric = key.parse::<f64>().is_ok() || key.eq_ignore_ascii_case("nan");
        if !starts_numeric {
            if first_data_line.is_some() {
                return Err(ParseError::at(ln, format!("expected a row of numbers, got '{}'", shorten(key))));
            }
            let value = fields.get(1).map(|v| v.trim()).unwrap_or("");
            match key {
                "NO_OF_FRAMES" => declared_frames = Some(header_int(value, ln, key)?),
                "NO_OF_MARKERS" => declared_markers = Some(header_int(value, ln, key)?),
                "FREQUENCY" => {
                    let f = finite(value, ln, "FREQUENCY")?;
                    if f <= 0.0 {
                        return Err(ParseError::at(ln, format!("FREQUENCY must be positive, got {value}")));
                    }
                    freq = Some(f);
                }
                "MARKER_NAMES" => {
                    let list: Vec<String> =
                        fields[1..].iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
                    names = Some(list);
                }
                _ if key.eq_ignore_ascii_case("frame") => {
                    // column header row of newer exports: Frame, Time, then coordinates
                    lead_cols = fields
                        .iter()
                        .take_while(|f| matches!(f.trim().to_ascii_lowercase().as_str(), "frame" | "time"))
                        .count();
                }
                _ => {} // other header keys carry nothing the analysis needs
            }
            continue;
        }
        let names = names.as_ref().ok_or_else(|| ParseError::at(ln, "data before the MARKER_NAMES header line"))?;
        first_data_line.get_or_insert(ln);
        let expected = lead_cols + 3 * names.len();
        // exporters often end rows with a tab
        let mut cells: &[&str] = &fields;
        while cells.len() > expected && cells.last().is_some_and(|c| c.trim().is_empty()) {
            cells = &cells[..cells.len() - 1];
        }
        if cells.len() != expected {
            return Err(ParseError::at(
                ln,
                format!(
                    "expected {expected} columns ({} markers x 3{}), found {}",
                    names.len(),
                    if lead_cols > 0 { format!(" + {lead_cols}") } else { String::new() },
                    cells.len()
                ),
            ));
        }
        for cell in &cells[lead_cols..] {
            values.push(marker_value(cell.trim(), ln)?);
        }
        frames += 1;
    }
    let names = names.ok_or_else(|| ParseError::whole("no MARKER_NAMES line: not a Qualisys TSV export"))?;
    if names.is_empty() {
        return Err(ParseError::whole("MARKER_NAMES lists no markers"));
    }
    if let Some(n) = declared_markers
        && n != names.len()
    {
        return Err(ParseError::whole(format!("NO_OF_MARKERS says {n} but MARKER_NAMES lists {}", names.len())));
    }
    if frames == 0 {
        return Err(ParseError::whole("no frames of data"));
    }
    if let Some(n) = declared_frames
        && n != frames
    {
        return Err(ParseError::whole(format!(
            "NO_OF_FRAMES says {n} but the file has {frames} rows of data{}",
            if frames < n { " (truncated?)" } else { "" }
        )));
    }
    let fps = source_fps
        .or(freq)
        .ok_or_else(|| ParseError::whole("no FREQUENCY header line; give the frame rate with --source-fps"))?;
    check_unique(&names)?;
    Ok(Clip { parents: vec![None; names.len()], names, fps, frames, positions: values, format: Format::Tsv })
}

fn header_int(value: &str, ln: usize, key: &str) -> Result<usize, ParseError> {
    value
        .parse::<usize>()
        .map_err(|_| ParseError::at(ln, format!("{key} must be a whole number, got '{}'", shorten(value))))
}

/// A coordinate cell: a finite number, or NaN / empty for a missing sample.
fn marker_value(cell: &str, ln: usize) -> Result<f64, ParseError> {
    if cell.is_empty() || cell.eq_ignore_ascii_case("nan") || cell.eq_ignore_ascii_case("null") {
        return Ok(f64::NAN);
    }
    finite(cell, ln, "coordinate")
}

fn check_unique(names: &[String]) -> Result<(), ParseError> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if !seen.insert(n.as_str()) {
            return Err(ParseError::whole(format!("point name '{n}' appears twice")));
        }
    }
    Ok(())
}

/// Parses a CSV table of coordinates: a header row of column names `Name.x,Name.y,Name.z`
/// (also `Name_X`, `Name:x`, `Name x`, any case), optionally a `time` (seconds) or
/// `frame` column; one row per frame. Without `source_fps`, the rate comes from a uniform
/// `time` column, else it is an error. Commas, semicolons or tabs separate cells.
pub fn parse_csv(text: &str, source_fps: Option<f64>) -> Result<Clip, ParseError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (hln, header) = lines.next().ok_or_else(|| ParseError::whole("file has no header row"))?;
    let hln = hln + 1;
    let sep = if header.contains(',') {
        ','
    } else if header.contains(';') {
        ';'
    } else if header.contains('\t') {
        '\t'
    } else {
        return Err(ParseError::at(hln, "header row has one column; expected Name.x,Name.y,Name.z,..."));
    };
    let cols: Vec<String> = header.split(sep).map(|c| c.trim().trim_matches('"').to_string()).collect();
    let mut time_col = None;
    // per point: (name, [column of x, y, z])
    let mut points: Vec<(String, [Option<usize>; 3])> = Vec::new();
    for (c, name) in cols.iter().enumerate() {
        let lower = name.to_ascii_lowercase();
        if matches!(lower.as_str(), "time" | "time (s)" | "t" | "seconds") {
            time_col = Some(c);
            continue;
        }
        if matches!(lower.as_str(), "frame" | "frames" | "index") {
            continue;
        }
        let (base, axis) = split_axis(name).ok_or_else(|| {
            ParseError::at(
                hln,
                format!("column '{}' is not of the form Name.x / Name_X (or time, frame)", shorten(name)),
            )
        })?;
        match points.iter_mut().find(|(n, _)| n == base) {
            Some((_, slots)) => {
                if slots[axis].is_some() {
                    return Err(ParseError::at(hln, format!("column '{name}' appears twice")));
                }
                slots[axis] = Some(c);
            }
            None => {
                let mut slots = [None; 3];
                slots[axis] = Some(c);
                points.push((base.to_string(), slots));
            }
        }
    }
    if points.is_empty() {
        return Err(ParseError::at(hln, "no coordinate columns (Name.x, Name.y, Name.z)"));
    }
    let mut index = Vec::with_capacity(points.len() * 3);
    for (name, slots) in &points {
        for (a, s) in slots.iter().enumerate() {
            index.push(
                s.ok_or_else(|| ParseError::at(hln, format!("point '{name}' has no {} column", ["x", "y", "z"][a])))?,
            );
        }
    }
    let mut values = Vec::new();
    let mut times = Vec::new();
    let mut frames = 0;
    for (i, line) in lines {
        let ln = i + 1;
        let cells: Vec<&str> = line.split(sep).map(|c| c.trim().trim_matches('"')).collect();
        if cells.len() != cols.len() {
            return Err(ParseError::at(ln, format!("expected {} cells, found {}", cols.len(), cells.len())));
        }
        for &c in &index {
            values.push(marker_value(cells[c], ln)?);
        }
        if let Some(t) = time_col {
            times.push((finite(cells[t], ln, "time")?, ln));
        }
        frames += 1;
    }
    if frames == 0 {
        return Err(ParseError::whole("no rows of data after the header"));
    }
    let fps = match source_fps {
        Some(f) => f,
        None => fps_from_times(&times)?,
    };
    let names: Vec<String> = points.into_iter().map(|(n, _)| n).collect();
    check_unique(&names)?;
    Ok(Clip { parents: vec![None; names.len()], names, fps, frames, positions: values, format: Format::Csv })
}

/// Splits `Name.x` / `Name_X` / `Name:x` / `Name x` into the name and the axis 0..3.
fn split_axis(col: &str) -> Option<(&str, usize)> {
    // by character, not byte: a name may end in a multi-byte character
    let last_start = col.char_indices().next_back()?.0;
    let (base, last) = col.split_at(last_start);
    let axis = match last {
        "x" | "X" => 0,
        "y" | "Y" => 1,
        "z" | "Z" => 2,
        _ => return None,
    };
    let base = base.strip_suffix(['.', '_', ':', ' ', '-'])?;
    (!base.is_empty()).then_some((base, axis))
}

/// The frame rate of a uniform time column (snapped to a whole number when within 0.01 %,
/// as printed times are rounded).
fn fps_from_times(times: &[(f64, usize)]) -> Result<f64, ParseError> {
    if times.len() < 2 {
        return Err(ParseError::whole(
            "no frame rate: give --source-fps (the table has no time column, or only one row)",
        ));
    }
    let (t0, _) = times[0];
    let (t1, _) = times[times.len() - 1];
    let dt = (t1 - t0) / (times.len() - 1) as f64;
    if !(dt > 0.0) {
        return Err(ParseError::at(times[1].1, "time column does not increase"));
    }
    for w in times.windows(2) {
        let step = w[1].0 - w[0].0;
        if (step - dt).abs() > 0.01 * dt {
            return Err(ParseError::at(
                w[1].1,
                format!(
                    "time column is not uniform (step {step:.6} s, mean {dt:.6} s); give --source-fps to ignore it"
                ),
            ));
        }
    }
    Ok(snap_fps(1.0 / dt))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tsv_minimal() {
        let t = "NO_OF_FRAMES\t2\nNO_OF_MARKERS\t2\nFREQUENCY\t100\nMARKER_NAMES\tA\tB\n\
                 1\t2\t3\t4\t5\t6\t\n0\t0\t0\tNaN\t5.5\t6\n";
        let c = parse_tsv(t, None).unwrap();
        assert_eq!(c.names, vec!["A", "B"]);
        assert_eq!((c.frames, c.fps), (2, 100.0));
        assert_eq!(&c.positions[..6], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert!(c.positions[9].is_nan());
    }

    #[test]
    fn tsv_errors_name_the_line() {
        let t = "NO_OF_FRAMES\t2\nFREQUENCY\t100\nMARKER_NAMES\tA\n1\t2\t3\n1\tx\t3\n";
        let e = parse_tsv(t, None).unwrap_err();
        assert_eq!(e.line, Some(5));
        assert!(e.message.contains("'x'"), "{}", e.message);
        let t = "NO_OF_FRAMES\t3\nFREQUENCY\t100\nMARKER_NAMES\tA\n1\t2\t3\n";
        assert!(parse_tsv(t, None).unwrap_err().message.contains("truncated"));
        let t = "FREQUENCY\t100\nMARKER_NAMES\tA\n1\t2\n";
        assert_eq!(parse_tsv(t, None).unwrap_err().line, Some(3));
    }

    #[test]
    fn csv_with_time_column_and_mixed_names() {
        let t = "time,Hip.x,Hip.y,Hip.z,Toe_X,Toe_Y,Toe_Z\n0,1,2,3,4,5,6\n0.01,1,2,3,,5,6\n0.02,1,2,3,4,5,6\n";
        let c = parse_csv(t, None).unwrap();
        assert_eq!(c.names, vec!["Hip", "Toe"]);
        assert!((c.fps - 100.0).abs() < 1e-9);
        assert!(c.positions[9].is_nan());
        let e = parse_csv("a.x,a.y\n1,2\n", Some(30.0)).unwrap_err();
        assert!(e.message.contains("no z column"), "{}", e.message);
        let e = parse_csv("a.x,a.y,a.z\n1,2,3\n", None).unwrap_err();
        assert!(e.message.contains("--source-fps"));
        let e = parse_csv("a.x,a.y,a.z\n1,2,inf\n", Some(30.0)).unwrap_err();
        assert_eq!(e.line, Some(2));
    }
}
