//! Writing results: files never overwritten unless asked, the hash a document records of its
//! source, and the CSV of boundaries (the JSON document is [`crate::document`]).

use crate::analysis::Analysis;
use std::fmt::Write as _;

/// Writes `bytes` to `path`. Without `overwrite` the file must not exist: it is created
/// atomically with `create_new`, so a file that appears between a check and the write is
/// never replaced either.
pub fn write_file(path: &std::path::Path, bytes: &[u8], overwrite: bool) -> std::io::Result<()> {
    use std::io::Write;
    if overwrite {
        return std::fs::write(path, bytes);
    }
    let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(path)?;
    f.write_all(bytes)
}

/// SHA-256 of a file's bytes as lower-case hex, read in pieces.
pub fn file_sha256(path: &std::path::Path) -> Option<String> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).ok()?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).ok()?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Some(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// CSV with one row per boundary:
/// `level,index,frame,time,source_frame,novelty,strength,scale,scale_strength` (`level` counts
/// from 0 in the order the levels were given).
pub fn to_csv(a: &Analysis) -> String {
    let mut s = String::from("level,index,frame,time,source_frame,novelty,strength,scale,scale_strength\n");
    for (li, l) in a.levels.iter().enumerate() {
        for (bi, b) in l.boundaries.iter().enumerate() {
            let _ = writeln!(
                s,
                "{li},{bi},{},{},{},{},{},{},{}",
                b.frame, b.time, b.source_frame, b.novelty, b.strength, b.scale, b.scale_strength
            );
        }
    }
    s
}

/// One row per segment of every level: `level,index,start_frame,end_frame,start_time,end_time,
/// kind`, then its locomotion (`gait,speed,speed_bh,travel_angle_deg,turn_deg_s,steps,
/// cadence_hz,flight,double_support,bounce`); a value that is not known is an empty cell.
pub fn segments_csv(a: &Analysis) -> String {
    let mut s = String::from(
        "level,index,start_frame,end_frame,start_time,end_time,kind,gait,speed,speed_bh,travel_angle_deg,turn_deg_s,steps,cadence_hz,flight,double_support,bounce\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for (li, l) in a.levels.iter().enumerate() {
        for g in &l.segments {
            let _ = write!(
                s,
                "{li},{},{},{},{},{},{}",
                g.index,
                g.start_frame,
                g.end_frame,
                g.start_time,
                g.end_time,
                g.kind.map_or(String::new(), |k| k.to_string())
            );
            match &g.locomotion {
                Some(m) => {
                    let _ = writeln!(
                        s,
                        ",{},{},{},{},{},{},{},{},{},{}",
                        m.gait.name(),
                        opt(m.speed),
                        m.speed_bh,
                        opt(m.travel_angle_deg),
                        opt(m.turn_deg_s),
                        m.steps,
                        opt(m.cadence_hz),
                        m.flight,
                        m.double_support,
                        opt(m.bounce)
                    );
                }
                None => s.push_str(",,,,,,,,,,\n"),
            }
        }
    }
    s
}

/// `time,<point>.x,<point>.y,<point>.z,...`; a missing marker sample (NaN) is an empty cell.
pub fn positions_csv(clip: &crate::motion::Clip) -> String {
    let mut s = String::from("time");
    for n in &clip.names {
        let _ = write!(s, ",{n}.x,{n}.y,{n}.z");
    }
    s.push('\n');
    for f in 0..clip.frames {
        let _ = write!(s, "{}", f as f64 / clip.fps);
        for v in clip.frame(f) {
            if v.is_nan() {
                s.push(',');
            } else {
                let _ = write!(s, ",{v}");
            }
        }
        s.push('\n');
    }
    s
}
