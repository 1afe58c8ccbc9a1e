//! `mocap-seg live`: frames from standard input or a loopback socket give the boundaries of
//! the same frames segmented as a file (online mode), faults are reported and skipped.

mod common;

use serde_json::Value;
use std::io::{Read, Write};
use std::process::{Command, Stdio};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mocap-seg"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn frames_of_lines(text: &str) -> Vec<u64> {
    text.lines().map(|l| serde_json::from_str::<Value>(l).unwrap()["frame"].as_u64().unwrap()).collect()
}

/// The bundled take's positions at 30 fps as CSV, and its online boundaries as a file.
fn positions_and_file_boundaries(window: &str, tag: &str) -> (String, Vec<u64>) {
    let dir = std::env::temp_dir().join(format!("mocap-seg-live-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("p.csv");
    let out = common::run(&["positions", "assets/86_01.amc", "--fps", "30", "-o", csv.to_str().unwrap(), "--force"]);
    assert!(out.status.success());
    let seg = common::run(&["segment", csv.to_str().unwrap(), "--window", window, "--mode", "online"]);
    let v: Value = serde_json::from_slice(&seg.stdout).unwrap();
    let want = v["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect();
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    (text, want)
}

#[test]
fn standard_input_gives_the_files_online_boundaries() {
    let (csv, want) = positions_and_file_boundaries("4", "stdin");
    assert!(want.len() > 3);
    let mut child = bin().args(["live", "--window", "4"]).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(csv.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(frames_of_lines(&text), want);
    // each line says how late it came: half the window and filter plus the peak decision
    let first: Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert!(first["latency_frames"].as_u64().unwrap() >= 60, "{first}");
}

#[test]
fn a_loopback_socket_with_faults_gives_the_same_boundaries_and_reports_each_fault() {
    let (csv, want) = positions_and_file_boundaries("4", "tcp");
    let mut child = bin()
        .args(["live", "--listen", "127.0.0.1:0", "--once", "--window", "4"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the first stderr line names the port
    let mut stderr = child.stderr.take().unwrap();
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while stderr.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
        head.push(byte[0]);
    }
    let head = String::from_utf8(head).unwrap();
    let addr = head.strip_prefix("listening on ").unwrap_or_else(|| panic!("{head}")).to_string();
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    // faults that add lines but take none of the frames away
    lines.insert(50, "garbage,not,a,row".into());
    let repeated = lines[40].clone();
    lines.insert(120, repeated); // an old time again: out of order
    // a row between two frames whose first coordinate is NaN
    let row = lines[200].clone();
    let mut cells: Vec<&str> = row.split(',').collect();
    let t: f64 = cells[0].parse().unwrap();
    let late = format!("{}", t + 0.001);
    cells[0] = &late;
    cells[1] = "nan";
    let nan_line = cells.join(",");
    lines.insert(201, nan_line);
    let mut s = std::net::TcpStream::connect(&addr).unwrap();
    s.write_all((lines.join("\n") + "\n").as_bytes()).unwrap();
    drop(s);
    let out = child.wait_with_output().unwrap();
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    assert!(out.status.success(), "{rest}");
    assert_eq!(frames_of_lines(&String::from_utf8(out.stdout).unwrap()), want);
    assert!(rest.contains(":51: "), "the garbage line is reported by number: {rest}");
    assert!(rest.contains("is not after"), "{rest}");
    assert!(rest.contains("non-finite values"), "{rest}");
    assert!(rest.contains("(3 faults reported)"), "{rest}");
}

#[test]
fn a_bvh_stream_is_read_after_its_hierarchy() {
    let bvh = std::fs::read_to_string(common::asset("test_mocapbank.bvh")).unwrap();
    let mut child = bin().args(["live", "--window", "2"]).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(bvh.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let got = frames_of_lines(&String::from_utf8(out.stdout).unwrap());
    let seg = common::run(&["segment", "assets/test_mocapbank.bvh", "--window", "2", "--mode", "online"]);
    let v: Value = serde_json::from_slice(&seg.stdout).unwrap();
    let want: Vec<u64> = v["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect();
    assert!(!want.is_empty());
    assert_eq!(got, want);
}

#[test]
fn settings_that_cannot_work_are_one_error_line_not_a_panic() {
    let csv = "time,A.x,A.y,A.z\n0,1,2,3\n0.1,1,2,4\n";
    let mut child = bin()
        .args(["live", "--pose-weight", "-1"])
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // the settings are refused before anything is read: the pipe may be closed already
    let _ = child.stdin.take().unwrap().write_all(csv.as_bytes());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: the pose weight must be zero or positive"), "{err}");
}

/// Found by the fuzzer: a time of 1e308 stalled the resampler (1/30 s is below the float
/// step there), a hang. Now the clock break restarts the stream and it goes on.
#[test]
fn a_huge_time_in_a_stream_is_a_break_not_a_hang() {
    let csv = "time,A.x,A.y,A.z\n0,1,2,3\n0.1,1,2,4\n1e308,1,2,3\n1e308,1,2,3\n0.5,1,1,1\n";
    let mut child =
        bin().args(["live"]).stdin(Stdio::piped()).stderr(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(csv.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("stdin:4: ") && err.contains("the stream restarts here"), "{err}");
    assert!(err.contains("stdin:5: time 1e308 is not after 1e308"), "{err}");
    assert!(err.contains("(3 faults reported)"), "{err}");
}

/// A marker CSV without a time column (read at `--source-fps 30`): 8 markers on circles whose
/// radius, rate and phase change every 3 to 10 s, 7401 frames.
fn synthetic_markers() -> String {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rand = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut text: String = (0..8).map(|m| format!("m{m}.x,m{m}.y,m{m}.z")).collect::<Vec<_>>().join(",") + "\n";
    let base: Vec<[f64; 3]> = (0..8).map(|_| [rand() * 2.0 - 1.0, rand() * 2.0, rand() * 2.0 - 1.0]).collect();
    let mut f = 0;
    while f < 7401 {
        let len = 90 + (rand() * 210.0) as usize;
        let motion: Vec<[f64; 3]> =
            (0..8).map(|_| [0.05 + 0.35 * rand(), 0.3 + 1.7 * rand(), std::f64::consts::TAU * rand()]).collect();
        for g in f..(f + len).min(7401) {
            let t = g as f64 / 30.0;
            let row: Vec<String> = base
                .iter()
                .zip(&motion)
                .flat_map(|(b, [r, rate, phase])| {
                    let a = std::f64::consts::TAU * rate * t + phase;
                    [b[0] + r * a.cos(), b[1] + 0.5 * r * a.sin(), b[2] + r * a.sin()]
                })
                .map(|v| format!("{v:.6}"))
                .collect();
            text.push_str(&row.join(","));
            text.push('\n');
        }
        f += len;
    }
    text
}

#[test]
fn live_is_the_online_file_run_without_a_time_column_under_each_rule() {
    let dir = std::env::temp_dir().join(format!("mocap-seg-live-{}-synthetic", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("markers.csv");
    let text = synthetic_markers();
    assert_eq!(text.lines().count(), 7402);
    std::fs::write(&csv, &text).unwrap();
    // a 4 s window without a filter, the defaults (the automatic window's octave of widths,
    // averaged as the frames arrive), the paper's method (whose strength is measured as its
    // rule decides) and a peak horizon of its own
    let cases: [(&[&str], usize); 4] = [
        (&["--source-fps", "30", "--window", "4", "--filter", "1"], 20),
        (&["--source-fps", "30"], 12),
        (&["--source-fps", "30", "--method", "paper"], 20),
        (&["--source-fps", "30", "--window", "4", "--peak-horizon", "2"], 20),
    ];
    for (opts, at_least) in cases {
        let mut args = vec!["live"];
        args.extend(opts);
        let mut child = bin().args(&args).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
        child.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success());
        let lines: Vec<Value> =
            String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let mut args = vec!["segment", csv.to_str().unwrap(), "--mode", "online"];
        args.extend(opts);
        let seg = common::run(&args);
        assert!(seg.status.success(), "{}", String::from_utf8_lossy(&seg.stderr));
        let v: Value = serde_json::from_slice(&seg.stdout).unwrap();
        let want = v["boundaries"].as_array().unwrap();
        // one change of motion every 3 to 10 s: dozens of boundaries, every one at the same
        // frame, with the same novelty and strength up to rounding (the file sums its
        // distances in another order)
        assert!(want.len() > at_least, "{opts:?}: {want:?}");
        assert_eq!(lines.len(), want.len(), "{opts:?}");
        let close = |a: &Value, b: &Value| {
            (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() <= 1e-12 * b.as_f64().unwrap().abs().max(1.0)
        };
        assert!(want.iter().any(|w| w["strength"].as_f64().unwrap() > 0.1), "{opts:?}: strengths are measured");
        for (l, w) in lines.iter().zip(want) {
            assert_eq!(l["frame"], w["frame"], "{opts:?}");
            assert!(close(&l["novelty"], &w["novelty"]) && close(&l["strength"], &w["strength"]), "{opts:?}: {l} {w}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `mocap-seg live` on `csv` with `args` and with `args --provisional`: the lines of both.
fn plain_and_provisional(csv: &str, args: &[&str]) -> (Vec<Value>, Vec<Value>) {
    let run_live = |extra: &[&str]| {
        let mut all = vec!["live"];
        all.extend_from_slice(args);
        all.extend_from_slice(extra);
        let mut child = bin().args(&all).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
        child.stdin.take().unwrap().write_all(csv.as_bytes()).unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<Value>(l).unwrap())
            .collect::<Vec<_>>()
    };
    (run_live(&[]), run_live(&["--provisional"]))
}

/// Checks the provisional run `lines` against the plain run: the confirmed lines are the
/// plain ones, every withdrawn one was provisional before; returns how many confirmed ones
/// were announced within `reach` frames before, each earlier and within `max_latency` s.
fn check_provisional(plain: &[Value], lines: &[Value], reach: u64, max_latency: f64) -> usize {
    let of = |state: &str| -> Vec<&Value> { lines.iter().filter(|l| l["state"] == state).collect() };
    let confirmed: Vec<&Value> = of("confirmed");
    assert_eq!(confirmed.len(), plain.len());
    for (c, p) in confirmed.iter().zip(plain) {
        assert_eq!((&c["frame"], &c["novelty"], &c["index"]), (&p["frame"], &p["novelty"], &p["index"]));
        assert_eq!(p["state"], "confirmed");
    }
    // every withdrawn boundary was provisional before, with the same frame and novelty
    let provisional = of("provisional");
    for w in of("withdrawn") {
        let at = lines.iter().position(|l| std::ptr::eq(l, w)).unwrap();
        assert!(
            lines[..at]
                .iter()
                .any(|l| l["state"] == "provisional" && l["frame"] == w["frame"] && l["novelty"] == w["novelty"])
        );
    }
    let frame = |v: &Value| v["frame"].as_u64().unwrap();
    let mut early = 0;
    for c in &confirmed {
        let at = lines.iter().position(|l| std::ptr::eq(l, *c)).unwrap();
        if let Some(p) = provisional.iter().find(|p| frame(p).abs_diff(frame(c)) <= reach) {
            assert!(lines[..at].iter().any(|l| std::ptr::eq(l, *p)), "announced before: {p} {c}");
            early += 1;
            assert!(p["latency_seconds"].as_f64() < c["latency_seconds"].as_f64(), "{p} {c}");
            assert!(p["latency_seconds"].as_f64().unwrap() <= max_latency + 1e-9, "{p}");
        }
    }
    early
}

#[test]
fn provisional_boundaries_come_early_and_settle_to_the_same_confirmed_ones() {
    let (csv, want) = positions_and_file_boundaries("4", "provisional");
    let (plain, lines) = plain_and_provisional(&csv, &["--window", "4"]);
    let frames = |v: &[Value]| v.iter().map(|c| c["frame"].as_u64().unwrap()).collect::<Vec<_>>();
    assert_eq!(frames(&plain), want, "the plain run's are the file's");
    // most confirmed ones were announced at their frame, each earlier than confirmed: the
    // novelty's own delay (half the kernel and the filter, 2.5 s at 4 s) instead of that and
    // the peak rule
    let early = check_provisional(&plain, &lines, 0, 2.0 + 0.5);
    assert!(early * 10 >= plain.len() * 8, "{early} of {} announced", plain.len());
    // the defaults (the octave around 9 s): announced by its narrowest width (6.4 s: its half
    // and its filter's, about 4 s), within half the 3 s minimum segment of the average's
    // boundary, at most half the central window plus 0.5 s after the change
    let (plain, lines) = plain_and_provisional(&csv, &[]);
    assert!(plain.len() >= 4, "{plain:?}");
    let early = check_provisional(&plain, &lines, 45, 4.5 + 0.5);
    assert!(early * 10 >= plain.len() * 8, "{early} of {} announced", plain.len());
    // the paper's rule has no provisional state: a clear error
    let out = bin().args(["live", "--method", "paper", "--provisional"]).stdin(Stdio::null()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--provisional needs prominent peaks"));
}
