//! The viewer in a real window (Xvfb + Mesa's software Vulkan): screenshots at two times in
//! different segments, checked as a person would look at them.

mod common;

use serde_json::Value;
use std::path::Path;
use std::process::Command;

use common::read_png;

/// Hue in degrees and saturation of an sRGB colour.
fn hue_sat(c: [u8; 3]) -> (f64, f64) {
    let [r, g, b] = c.map(|v| v as f64 / 255.0);
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    let d = max - min;
    if d < 1e-9 {
        return (0.0, 0.0);
    }
    let h = if max == r {
        60.0 * (((g - b) / d).rem_euclid(6.0))
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, d / max)
}

fn hue_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).abs() % 360.0;
    d.min(360.0 - d)
}

/// Whether the X tests can run: xvfb-run is there, or (when it is not) the test is skipped
/// with a message - unless `MOCAP_SEG_REQUIRE_XVFB` is set (CI), where that is a failure.
fn xvfb_or_skip(test: &str) -> bool {
    if Command::new("xvfb-run").arg("--help").output().is_ok() {
        return true;
    }
    if std::env::var_os("MOCAP_SEG_REQUIRE_XVFB").is_some() {
        panic!("xvfb-run is not installed (apt-get install xvfb mesa-vulkan-drivers libvulkan1 xauth)");
    }
    eprintln!("SKIPPED {test}: xvfb-run not found");
    false
}

fn shoot(path: &Path, at: f64) -> Value {
    shoot_with(path, at, &[])
}

fn shoot_with(path: &Path, at: f64, extra: &[&str]) -> Value {
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["view", "--screenshot"])
        .arg(path)
        .args(["--at", &at.to_string(), "--size", "1280x720"])
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "viewer failed: {}", String::from_utf8_lossy(&out.stderr));
    let line = String::from_utf8(out.stdout).unwrap();
    serde_json::from_str(line.trim()).unwrap_or_else(|e| panic!("{e}: {line}"))
}

#[test]
fn screenshots_show_the_avatar_in_its_segment_colour_and_the_timeline() {
    if !xvfb_or_skip("viewer screenshots") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // the bundled clip with the default settings: walking at 3 s, a later segment at 20 s
    let shots: Vec<(Value, Vec<[u8; 3]>)> = [3.0, 20.0]
        .iter()
        .map(|&at| {
            let png = dir.join(format!("at_{at}.png"));
            let _ = std::fs::remove_file(&png);
            let v = shoot(&png, at);
            assert_eq!(v["time"].as_f64(), Some(at));
            let (w, h, px) = read_png(&png);
            assert_eq!((w, h), (1280, 720));
            (v, px)
        })
        .collect();
    let color = |v: &Value| -> [u8; 3] {
        let c = v["segment_color"].as_array().unwrap();
        [0, 1, 2].map(|i| c[i].as_u64().unwrap() as u8)
    };
    let (a, b) = (&shots[0].0, &shots[1].0);
    assert_ne!(a["segment"], b["segment"], "the two times are in different segments");
    assert_ne!(color(a), color(b), "different segments, different colours");
    for (v, px) in &shots {
        let c = color(v);
        assert_eq!(c, bevy_mocap_seg::palette::segment_color(v["segment"].as_u64().unwrap() as usize));
        // the 3-D view (between the control panel and the timeline): the avatar's body is
        // drawn unlit, so its pixels are exactly the segment colour
        let body = px[1280 * 70..1280 * 540].iter().filter(|p| **p == c).count();
        assert!(body > 3000, "only {body} pixels of the segment colour {c:?} in the 3-D view");
        // the timeline (bottom 130 rows): segment bands in at least four palette hues, one of
        // them the current segment's
        let timeline = &px[1280 * 590..];
        let hues: Vec<f64> =
            bevy_mocap_seg::palette::PALETTE.iter().map(|&p| hue_sat(p)).filter(|h| h.1 > 0.2).map(|h| h.0).collect();
        let counts: Vec<usize> = hues
            .iter()
            .map(|&h| {
                timeline
                    .iter()
                    .filter(|&&p| {
                        let (ph, ps) = hue_sat(p);
                        ps > 0.18 && hue_distance(ph, h) < 5.0
                    })
                    .count()
            })
            .collect();
        assert!(counts.iter().filter(|&&n| n > 500).count() >= 4, "band hues in the timeline: {counts:?}");
        let (ch, _) = hue_sat(c);
        let current = timeline
            .iter()
            .filter(|&&p| {
                let (ph, ps) = hue_sat(p);
                ps > 0.18 && hue_distance(ph, ch) < 5.0
            })
            .count();
        assert!(current > 500, "the current segment's band is not in the timeline");
    }
}

/// The live viewer under Xvfb on a live `source` (`--listen` or `--vmc`) at a free port, a
/// 4 s window, its screenshot to `png`: the viewer, the address it prints, the rest of its
/// stderr.
fn live_viewer(
    source: &str,
    png: &Path,
) -> (std::process::Child, String, std::io::BufReader<std::process::ChildStderr>) {
    use std::io::BufRead;
    let mut viewer = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["view", source, "127.0.0.1:0", "--window", "4", "--size", "1280x720", "--screenshot"])
        .arg(png)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(viewer.stderr.take().unwrap());
    let addr = loop {
        let mut l = String::new();
        assert!(err.read_line(&mut l).unwrap() > 0, "the viewer ended before listening");
        if let Some(a) = l.trim().strip_prefix("listening on ") {
            break a.to_string();
        }
    };
    (viewer, addr, err)
}

/// The live viewer on VMC: python-osc (tests/tools/vmc_send.py) sends a BVH take to `view
/// --vmc`; the performer's avatar is drawn in its segment's colour, with the boundaries of the
/// frames sent read as a file.
#[test]
fn the_live_viewer_draws_a_vmc_performer_with_its_frames_boundaries() {
    use std::io::Read;
    if !xvfb_or_skip("vmc viewer") {
        return;
    }
    if !common::python_osc_or_skip("vmc viewer") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-vmc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("vmc.png");
    let (viewer, addr, mut err) = live_viewer("--vmc", &png);
    let port = addr.rsplit(':').next().unwrap();
    let sent = dir.join("sent.bvh");
    let send = common::vmc_sender(port, &sent, &["--pace", "0.002"]).output().unwrap();
    assert!(send.status.success(), "{}", String::from_utf8_lossy(&send.stderr));
    // the performer's stream ends at the idle limit (10 s), then the screenshot
    let mut rest = String::new();
    let out = viewer.wait_with_output().unwrap();
    err.read_to_string(&mut rest).unwrap();
    assert!(out.status.success(), "viewer failed: {rest}");
    let v: Value = serde_json::from_str(String::from_utf8(out.stdout).unwrap().trim()).unwrap();
    assert_eq!((v["frames"].as_u64(), v["faults"].as_u64()), (Some(455), Some(0)), "{v}");
    let file = common::run(&["segment", sent.to_str().unwrap(), "--window", "4", "--mode", "online"]);
    let doc: Value = serde_json::from_slice(&file.stdout).unwrap();
    let want: Vec<u64> = doc["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect();
    let got: Vec<u64> = v["boundaries"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap()).collect();
    assert!(!want.is_empty());
    assert_eq!(got, want);
    let c = v["segment_color"].as_array().unwrap();
    let c = [0, 1, 2].map(|i| c[i].as_u64().unwrap() as u8);
    let (_, _, px) = read_png(&png);
    let body = px.iter().filter(|p| **p == c).count();
    assert!(body > 1000, "only {body} pixels of the segment colour {c:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The live viewer: a stream sent to `view --listen` moves the solid avatar; at the end of
/// the stream its last frame is drawn in the colour of its segment, and the boundaries are
/// those of `mocap-seg live` on the same stream.
#[test]
fn the_live_viewer_shows_a_streamed_avatar_in_its_segment_colour() {
    use std::io::{Read, Write};
    if !xvfb_or_skip("live viewer") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-live-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("take.csv");
    let out = common::run(&["positions", "assets/86_01.amc", "--fps", "30", "-o", csv.to_str().unwrap()]);
    assert!(out.status.success());
    let text = std::fs::read(&csv).unwrap();
    // the reference: the same stream through `mocap-seg live`
    let mut live = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["live", "--window", "4"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    live.stdin.take().unwrap().write_all(&text).unwrap();
    let want: Vec<u64> = String::from_utf8(live.wait_with_output().unwrap().stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap()["frame"].as_u64().unwrap())
        .collect();
    assert!(want.len() > 3);

    let png = dir.join("live.png");
    let (viewer, addr, mut err) = live_viewer("--listen", &png);
    let mut s = std::net::TcpStream::connect(&addr).unwrap();
    s.write_all(&text).unwrap();
    drop(s);
    let mut rest = String::new();
    let out = viewer.wait_with_output().unwrap();
    err.read_to_string(&mut rest).unwrap();
    assert!(out.status.success(), "viewer failed: {rest}");
    let v: Value = serde_json::from_str(String::from_utf8(out.stdout).unwrap().trim()).unwrap();
    let got: Vec<u64> = v["boundaries"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap()).collect();
    assert_eq!(got, want);
    assert_eq!(v["segment"].as_u64(), Some(want.len() as u64), "the last frame is in the last segment");
    let c = v["segment_color"].as_array().unwrap();
    let c = [0, 1, 2].map(|i| c[i].as_u64().unwrap() as u8);
    assert_eq!(c, bevy_mocap_seg::palette::segment_color(want.len()));
    let (w, h, px) = read_png(&png);
    assert_eq!((w, h), (1280, 720));
    let body = px.iter().filter(|p| **p == c).count();
    assert!(body > 2000, "only {body} pixels of the segment colour {c:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The viewer on Wayland (a headless Weston compositor, no X display): the same screenshot.
#[test]
fn the_viewer_opens_on_wayland() {
    if Command::new("weston").arg("--version").output().is_err() {
        if std::env::var_os("MOCAP_SEG_REQUIRE_WESTON").is_some() {
            panic!("weston is not installed (apt-get install weston)");
        }
        eprintln!("SKIPPED viewer on Wayland: weston not found");
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-wayland-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // the compositor's socket lives in a private runtime folder
    let runtime = dir.join("xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    std::fs::set_permissions(&runtime, std::os::unix::fs::PermissionsExt::from_mode(0o700)).unwrap();
    let mut weston = Command::new("weston")
        .args(["--backend=headless-backend.so", "--socket=mocap-seg-test", "--width=1280", "--height=720"])
        .env("XDG_RUNTIME_DIR", &runtime)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !runtime.join("mocap-seg-test").exists() {
        assert!(start.elapsed().as_secs() < 20, "weston did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let png = dir.join("wayland.png");
    let out = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["view", "--at", "3", "--size", "1280x720", "--screenshot"])
        .arg(&png)
        .env_remove("DISPLAY")
        .env("WAYLAND_DISPLAY", "mocap-seg-test")
        .env("XDG_RUNTIME_DIR", &runtime)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let _ = weston.kill();
    let _ = weston.wait();
    assert!(out.status.success(), "viewer failed on Wayland: {}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_str(String::from_utf8(out.stdout).unwrap().trim()).unwrap();
    let c = v["segment_color"].as_array().unwrap();
    let c = [0, 1, 2].map(|i| c[i].as_u64().unwrap() as u8);
    let (w, h, px) = read_png(&png);
    assert_eq!((w, h), (1280, 720));
    let body = px[1280 * 70..1280 * 540].iter().filter(|p| **p == c).count();
    assert!(body > 3000, "only {body} pixels of the segment colour {c:?} in the 3-D view");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Colour by kind: in the second walk of the bundled take (segment 2, the same kind as the
/// first) the avatar has the first walk's colour, and the timeline's bands use only the
/// take's four kinds' colours.
#[test]
fn colour_by_kind_gives_every_walk_the_same_colour() {
    if !xvfb_or_skip("colour by kind") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-kind-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("kind.png");
    let v = shoot_with(&png, 12.0, &["--color-by", "kind"]);
    assert_eq!(v["segment"].as_u64(), Some(2), "{v}");
    let c = v["segment_color"].as_array().unwrap();
    let c = [0, 1, 2].map(|i| c[i].as_u64().unwrap() as u8);
    assert_eq!(c, bevy_mocap_seg::palette::segment_color(0), "the second walk in the first walk's colour");
    let (_, _, px) = read_png(&png);
    let body = px[1280 * 70..1280 * 540].iter().filter(|p| **p == c).count();
    assert!(body > 3000, "only {body} pixels of the kind colour {c:?}");
    // bands: 7 segments in 4 kinds, so palette colours 4 and 6 (green, purple) are absent
    // (5, yellow, is the playhead's)
    let timeline = &px[1280 * 590..];
    let count = |p: [u8; 3]| {
        let (h, _) = hue_sat(p);
        timeline
            .iter()
            .filter(|&&q| {
                let (qh, qs) = hue_sat(q);
                qs > 0.18 && hue_distance(qh, h) < 5.0
            })
            .count()
    };
    let pal = bevy_mocap_seg::palette::PALETTE;
    assert!(count(pal[0]) > 500, "the walks' colour is in the timeline");
    for k in [4, 6] {
        assert!(count(pal[k]) < 100, "palette colour {k} in the timeline: {}", count(pal[k]));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The "loop" toggle (`view --loop`): the loop of the segment under the playhead plays, the
/// one `mocap-seg loops` finds there, and the avatar is drawn in that segment's colour.
#[test]
fn the_loop_toggle_plays_the_loop_of_the_segment_under_the_playhead() {
    if !xvfb_or_skip("loop toggle") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("loop.png");
    let v = shoot_with(&png, 6.5, &["--loop"]);
    let o = common::run(&["loops", "assets/86_01.amc"]);
    assert!(o.status.success());
    let loops: Value = serde_json::from_slice(&o.stdout).unwrap();
    let want = loops["loops"].as_array().unwrap().iter().position(|l| l["segment"] == v["segment"]);
    assert!(want.is_some(), "the segment at 6.5 s has a loop: {loops}");
    assert_eq!(v["loop"].as_u64(), want.map(|k| k as u64), "{v}");
    let c = v["segment_color"].as_array().unwrap();
    let c = [0, 1, 2].map(|i| c[i].as_u64().unwrap() as u8);
    let (_, _, px) = read_png(&png);
    let body = px[1280 * 70..1280 * 540].iter().filter(|p| **p == c).count();
    assert!(body > 2000, "only {body} pixels of the segment colour {c:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Tagging from the viewer (`view --library RESULTS`): the library segment under the
/// playhead, or every segment of its kind, gets the tag in the library, as `mocap-seg tag`
/// gives it.
#[test]
fn the_viewer_tags_the_library_segment_under_the_playhead() {
    if !xvfb_or_skip("tagging") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-view-tag-{}", std::process::id()));
    let takes = dir.join("takes");
    std::fs::create_dir_all(&takes).unwrap();
    for f in ["86_01.amc", "86.asf"] {
        std::fs::copy(common::asset(f), takes.join(f)).unwrap();
    }
    let lib = dir.join("lib");
    assert!(common::run(&["batch", takes.to_str().unwrap(), "--out", lib.to_str().unwrap()]).status.success());
    let take = takes.join("86_01.amc");
    let png = dir.join("tag.png");
    let l = lib.to_str().unwrap();
    let v = shoot_with(&png, 12.0, &[take.to_str().unwrap(), "--library", l, "--tag", "second walk", "--force"]);
    assert!(v["message"].as_str().unwrap().starts_with("tagged segment 2 of 86_01.amc"), "{v}");
    let v = shoot_with(&png, 12.0, &[take.to_str().unwrap(), "--library", l, "--tag", "walk", "--tag-kind", "--force"]);
    assert!(v["message"].as_str().unwrap().contains("every segment of kind"), "{v}");
    let read = bevy_mocap_seg::library::Library::read(&lib).unwrap().unwrap();
    let kinds = read.kinds.as_ref().unwrap();
    let segs = &read.takes[0].segments;
    let at12 = segs.iter().position(|e| e.start_time <= 12.0 && 12.0 < e.end_time).unwrap();
    assert_eq!(segs[at12].tags, ["second walk", "walk"]);
    for (k, e) in segs.iter().enumerate() {
        assert_eq!(
            e.tags.contains(&"walk".to_string()),
            kinds.kind[k] == kinds.kind[at12],
            "segment {k}: {:?}",
            e.tags
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `view --frame-stats`: the clip plays for the time asked, then the frame times are printed
/// and the viewer exits by itself.
#[test]
fn frame_stats_play_the_clip_and_report_its_frame_times() {
    if !xvfb_or_skip("frame stats") {
        return;
    }
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["view", "--frame-stats", "2", "--size", "1280x720"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "viewer failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_str(String::from_utf8(out.stdout).unwrap().trim()).unwrap();
    let ms = |k: &str| v["frame_ms"][k].as_f64().unwrap();
    let frames = v["frames"].as_u64().unwrap();
    // two seconds of frames, whatever their rate; the times add up to the seconds played
    assert!(frames >= 4 && v["seconds"].as_f64().unwrap() >= 2.0, "{v}");
    assert!((ms("mean") * frames as f64 / 1000.0 - v["seconds"].as_f64().unwrap()).abs() < 1e-6, "{v}");
    assert!(0.0 < ms("median") && ms("median") <= ms("p95") && ms("p95") <= ms("p99") && ms("p99") <= ms("max"), "{v}");
    // a screenshot and frame stats at once is a clear error
    let out = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["view", "--frame-stats", "2", "--screenshot", "x.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}
