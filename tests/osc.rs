//! OSC both ways, against independent tools: python-osc (PyPI) sends VMC made from a BVH take
//! to `live --vmc`, and its boundaries are those of the same frames read as a file; liblo's
//! `oscdump` (Debian's liblo-tools) receives `--osc-out`, and its messages are the JSON lines.
//!
//! The tools are installed by `.ci/run`; with `MOCAP_SEG_REQUIRE_OSC` set (CI) their absence
//! fails the tests, otherwise they are skipped with a message.

mod common;

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

fn tools_present(test: &str) -> bool {
    if !common::python_osc_or_skip(test) {
        return false;
    }
    if Command::new("oscdump").arg("-h").output().is_ok() {
        return true;
    }
    assert!(std::env::var_os("MOCAP_SEG_REQUIRE_OSC").is_none(), "{test}: oscdump is missing");
    eprintln!("SKIPPED {test}: oscdump (liblo-tools) is missing");
    false
}

fn boundaries(v: &Value) -> Vec<u64> {
    v["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect()
}

/// The take sent as VMC by python-osc to `live --vmc` with `args`: the live boundaries, the
/// BVH of the frames sent, and the server's error lines.
fn vmc_run(args: &[&str], tag: &str) -> (Vec<u64>, std::path::PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("mocap-seg-vmc-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (child, addr, mut stderr) =
        common::start_live(&[&["--vmc", "127.0.0.1:0", "--once", "--idle-timeout", "1"][..], args].concat());
    let port = addr.rsplit(':').next().unwrap();
    let sent = dir.join("sent.bvh");
    // paced a little: UDP drops what a busy receiver has no room for
    let send = common::vmc_sender(port, &sent, &["--pace", "0.001", "--laps", "3"]).output().unwrap();
    assert!(send.status.success(), "{}", String::from_utf8_lossy(&send.stderr));
    let out = child.wait_with_output().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut err).unwrap();
    assert!(out.status.success(), "{err}");
    let live = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap()["frame"].as_u64().unwrap())
        .collect();
    (live, sent, err)
}

#[test]
fn vmc_from_python_osc_gives_the_boundaries_of_the_same_frames_as_a_file() {
    if !tools_present("vmc") {
        return;
    }
    for (tag, args) in [("default", vec![]), ("paper", vec!["--method", "paper"])] {
        let (live, sent, err) = vmc_run(&args, tag);
        // every frame arrived and none was bridged, and the stream ended as the sender stopped
        // (three laps of the take: 44 s, long enough for the automatic window of a file)
        assert!(
            err.contains("stream ended, nothing received for 1 s (the idle limit): 1363 frames (0 faults"),
            "{err}"
        );
        let mut seg = vec!["segment", sent.to_str().unwrap(), "--mode", "online"];
        seg.extend(&args);
        let file = common::run(&seg);
        assert!(file.status.success(), "{}", String::from_utf8_lossy(&file.stderr));
        let want = boundaries(&serde_json::from_slice(&file.stdout).unwrap());
        assert!(!want.is_empty(), "{tag}");
        assert_eq!(live, want, "{tag}: live VMC vs the file of the frames sent");
        std::fs::remove_dir_all(sent.parent().unwrap()).unwrap();
    }
}

#[test]
fn osc_out_sends_what_the_json_lines_say_to_oscdump() {
    if !tools_present("osc-out") {
        return;
    }
    // a free UDP port for oscdump
    let port = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let mut dump = Command::new("oscdump").args(["-L", &port.to_string()]).stdout(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    // the bundled take at exactly 30 fps (its clock is the analysis rate: live and file
    // interpolate nothing)
    let dir = std::env::temp_dir().join(format!("mocap-seg-osc-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("take.csv");
    let made = common::run(&["positions", "assets/86_01.amc", "--fps", "30", "-o", csv.to_str().unwrap()]);
    assert!(made.status.success());
    let text = std::fs::read(&csv).unwrap();
    let mut live = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["live", "--window", "4", "--provisional", "--osc-out", &format!("127.0.0.1:{port}"), "--osc-novelty"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    live.stdin.take().unwrap().write_all(&text).unwrap();
    let out = live.wait_with_output().unwrap();
    assert!(out.status.success());
    std::thread::sleep(std::time::Duration::from_millis(500));
    dump.kill().unwrap();
    let dumped = String::from_utf8(dump.wait_with_output().unwrap().stdout).unwrap();
    let lines: Vec<Value> =
        String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(lines.iter().any(|v| v["state"] == "provisional") && lines.iter().any(|v| v["state"] == "confirmed"));
    // oscdump: "<timetag> <address> <types> <args...>"
    let msgs: Vec<Vec<&str>> = dumped.lines().map(|l| l.split_whitespace().skip(1).collect()).collect();
    let bounds: Vec<&Vec<&str>> = msgs.iter().filter(|m| m[0] == "/mocap-seg/boundary").collect();
    let segs: Vec<&Vec<&str>> = msgs.iter().filter(|m| m[0] == "/mocap-seg/segment").collect();
    assert_eq!(bounds.len(), lines.len(), "{dumped}");
    let num = |s: &str| s.parse::<f64>().unwrap();
    for (m, v) in bounds.iter().zip(&lines) {
        assert_eq!(m[1], "iiffsii");
        assert_eq!(num(m[2]), v["connection"].as_f64().unwrap());
        assert_eq!(num(m[3]), v["index"].as_f64().unwrap());
        let t = v["frame"].as_f64().unwrap() / 30.0;
        assert!((num(m[4]) - t).abs() < 2e-6, "{m:?} vs {v}");
        assert!((num(m[5]) - v["strength"].as_f64().unwrap()).abs() < 2e-6, "{m:?} vs {v}");
        assert_eq!(m[6].trim_matches('"'), v["state"].as_str().unwrap());
        assert_eq!(num(m[7]), v["level"].as_f64().unwrap());
        assert_eq!(num(m[8]), v["frame"].as_f64().unwrap());
    }
    // a segment message for each confirmed boundary, numbered as it
    let confirmed: Vec<&Value> = lines.iter().filter(|v| v["state"] == "confirmed").collect();
    assert_eq!(segs.len(), confirmed.len());
    for (m, v) in segs.iter().zip(confirmed) {
        assert_eq!(m[1], "iiifi");
        assert_eq!(num(m[4]), v["index"].as_f64().unwrap());
        assert_eq!(m[6], "-1", "no kinds live");
    }
    // the novelty, one message per analysis frame, is the file's smoothed curve
    let file = common::run(&["segment", csv.to_str().unwrap(), "--window", "4", "--mode", "online", "--curves"]);
    let doc: Value = serde_json::from_slice(&file.stdout).unwrap();
    let curve = doc["curves"]["novelty_filtered"].as_array().unwrap();
    let novelty: Vec<&Vec<&str>> = msgs.iter().filter(|m| m[0] == "/mocap-seg/novelty").collect();
    // (every frame's, from the curve's first value; the last window's values come with the
    // stream's end, as its flush, and are not sent)
    let first = curve.iter().position(|v| v.is_number()).unwrap();
    assert!(novelty.len() > curve.len() - first - 120, "{} of {}", novelty.len(), curve.len() - first);
    for (k, m) in novelty.iter().enumerate() {
        assert_eq!(m[1], "iif");
        let frame = num(m[3]) as usize;
        assert_eq!(frame, first + k, "one message per frame, in order");
        let want = curve[frame].as_f64().unwrap_or_else(|| panic!("frame {frame} has no value in the file"));
        // (oscdump prints 6 decimals)
        assert!((num(m[4]) - want).abs() < 6e-7 + 1e-6 * want.abs(), "frame {frame}: {} vs {want}", m[4]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
