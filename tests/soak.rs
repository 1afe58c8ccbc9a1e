//! Soak: `mocap-seg live --listen` takes a long 120 fps stream over the loopback, faster
//! than real time, with faults injected (dropped frames, NaN frames, garbage lines, frames
//! out of order, a disconnect and reconnect). It must not stop, must report every fault,
//! keep its memory flat, and give the boundaries of a file run of the same frames wherever
//! no fault touched the frames (a fault that removes frames changes what is interpolated
//! within about a window of it).
//!
//! `MOCAP_SEG_SOAK_SECONDS` sets the stream's length (default 120 s of motion; the closing
//! figures come from 3600: `MOCAP_SEG_SOAK_SECONDS=3600 cargo test --release --test soak --
//! --nocapture`).

mod common;

use bevy_mocap_seg::motion::{LoadOptions, load};
use serde_json::Value;
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

const FPS: f64 = 120.0;
const WINDOW_SECONDS: f64 = 8.0;

/// The bundled take played forwards, then backwards, and so on: a long motion with no jump.
fn motion(frames: usize) -> (Vec<String>, Vec<Vec<f64>>) {
    let clip = load(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap();
    assert_eq!(clip.fps, FPS);
    let n = clip.frames;
    let rows = (0..frames)
        .map(|i| {
            let (lap, k) = (i / (n - 1), i % (n - 1));
            let f = if lap % 2 == 0 { k } else { n - 1 - k };
            clip.frame(f).to_vec()
        })
        .collect();
    (clip.names.clone(), rows)
}

fn header(names: &[String]) -> String {
    let mut h = String::from("time");
    for n in names {
        h.push_str(&format!(",{n}.x,{n}.y,{n}.z"));
    }
    h
}

/// A row as sent: the time at full precision (it reads back exactly), positions to 0.1 mm.
fn row(i: usize, p: &[f64], nan: bool) -> String {
    let mut s = format!("{}", i as f64 / FPS);
    for (k, v) in p.iter().enumerate() {
        if nan && k == 4 {
            s.push_str(",nan");
        } else {
            s.push_str(&format!(",{v:.4}"));
        }
    }
    s
}

#[derive(Default, Debug)]
struct Faults {
    garbage: usize,
    out_of_order: usize,
    dropped: usize,
    nan: usize,
    /// Analysis frames (of its connection) near which a fault removed frames.
    touched: Vec<Vec<usize>>,
}

fn rss_kib(pid: u32, key: &str) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

#[test]
fn an_hour_of_faulty_stream_gives_the_file_boundaries_in_flat_memory() {
    let seconds: f64 = std::env::var("MOCAP_SEG_SOAK_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(120.0);
    let total = (seconds * FPS) as usize;
    let (names, frames) = motion(total);
    let dir = std::env::temp_dir().join(format!("mocap-seg-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();

    let window = format!("{WINDOW_SECONDS}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
        .args(["live", "--listen", "127.0.0.1:0", "--window", &window])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    stderr.read_line(&mut first).unwrap();
    let addr = first.trim().strip_prefix("listening on ").unwrap_or_else(|| panic!("{first}")).to_string();
    // the server's output, read while it runs (a full pipe would stall it)
    let out_reader = {
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || BufReader::new(out).lines().map(Result::unwrap).collect::<Vec<String>>())
    };
    let (err_tx, err_rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for l in stderr.lines() {
            let _ = err_tx.send(l.unwrap());
        }
    });

    // two connections: the disconnect is half-way
    let halves = [0..total / 2, total / 2..total];
    let mut faults = Faults::default();
    let mut files = Vec::new();
    let mut rss = Vec::new();
    let started = std::time::Instant::now();
    for (c, range) in halves.iter().enumerate() {
        let mut sock = std::io::BufWriter::new(std::net::TcpStream::connect(&addr).unwrap());
        let mut file = String::new();
        let mut touched = Vec::new();
        let h = header(&names);
        writeln!(sock, "{h}").unwrap();
        file.push_str(&h);
        file.push('\n');
        let mut i = range.start;
        while i < range.end {
            let local = i - range.start;
            let line = row(i, &frames[i], false);
            file.push_str(&line);
            file.push('\n');
            // faults that remove frames: rare, as each hides the boundaries near it
            if local % 36_000 == 4_000 && i + 3 < range.end {
                // three frames dropped
                for k in 1..3 {
                    let l = row(i + k, &frames[i + k], false);
                    file.push_str(&l);
                    file.push('\n');
                }
                faults.dropped += 1;
                touched.push(local / 4);
                let after = row(i + 3, &frames[i + 3], false);
                writeln!(sock, "{after}").unwrap();
                file.push_str(&after);
                file.push('\n');
                i += 4;
                continue;
            }
            if local % 36_000 == 22_000 {
                faults.nan += 1;
                touched.push(local / 4);
                writeln!(sock, "{}", row(i, &frames[i], true)).unwrap();
                i += 1;
                continue;
            }
            writeln!(sock, "{line}").unwrap();
            // faults that take nothing away: frequent
            if local % 1_000 == 500 {
                writeln!(sock, "{}", ["garbage", "1,2,3", "\u{fffd}\u{0}", ",,,"][local / 1_000 % 4]).unwrap();
                faults.garbage += 1;
            }
            if local % 1_500 == 700 && local > 100 {
                writeln!(sock, "{}", row(i - 50, &frames[i - 50], false)).unwrap();
                faults.out_of_order += 1;
            }
            if local % 2_400 == 0 {
                sock.flush().unwrap();
                rss.push(rss_kib(pid, "VmRSS:"));
            }
            i += 1;
        }
        sock.flush().unwrap();
        drop(sock);
        faults.touched.push(touched);
        let path = dir.join(format!("connection{}.csv", c + 1));
        std::fs::write(&path, file).unwrap();
        files.push(path);
    }
    // the server has taken every line when its stderr says the second stream ended; then
    // its peak memory is read and it is stopped
    let mut err = Vec::new();
    while err.iter().filter(|l: &&String| l.contains("stream ended")).count() < 2 {
        match err_rx.recv_timeout(std::time::Duration::from_secs(600)) {
            Ok(l) => err.push(l),
            Err(e) => panic!(
                "the server stopped or stalled ({e}); its last lines: {:?}",
                err.iter().rev().take(5).collect::<Vec<_>>()
            ),
        }
    }
    let peak = rss_kib(pid, "VmHWM:");
    let elapsed = started.elapsed().as_secs_f64();
    child.kill().unwrap();
    let _ = child.wait();
    let out = out_reader.join().unwrap();

    // every fault reported, one line each, and both connections ended normally
    let count = |what: &str| err.iter().filter(|l| l.contains(what)).count();
    assert_eq!(count("frames missing, bridged"), faults.dropped, "{faults:?}");
    assert_eq!(count("non-finite values"), faults.nan);
    assert_eq!(count("is not after"), faults.out_of_order);
    let unreadable =
        err.iter().filter(|l| l.starts_with("warning:")).count() - faults.dropped - faults.nan - faults.out_of_order;
    assert_eq!(unreadable, faults.garbage, "{:?}", &err[..err.len().min(20)]);
    assert_eq!(count("stream ended"), 2, "{:?}", err.iter().rev().take(5).collect::<Vec<_>>());

    // boundaries per connection = the file run of its frames, away from frame-removing faults
    let reach = (2.0 * WINDOW_SECONDS * 30.0) as usize;
    let mut compared = 0;
    let mut hidden = 0;
    let mut hidden_equal = 0;
    for (c, path) in files.iter().enumerate() {
        let live: Vec<u64> = out
            .iter()
            .map(|l| serde_json::from_str::<Value>(l).unwrap())
            .filter(|v| v["connection"] == c as u64 + 1)
            .map(|v| v["frame"].as_u64().unwrap())
            .collect();
        let seg = common::run(&["segment", path.to_str().unwrap(), "--window", &window, "--mode", "online"]);
        assert!(seg.status.success(), "{}", String::from_utf8_lossy(&seg.stderr));
        let v: Value = serde_json::from_slice(&seg.stdout).unwrap();
        let want: Vec<u64> = v["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect();
        let clear = |f: &u64| faults.touched[c].iter().all(|&t| (*f as i64 - t as i64).unsigned_abs() as usize > reach);
        let live_clear: Vec<u64> = live.iter().copied().filter(clear).collect();
        let want_clear: Vec<u64> = want.iter().copied().filter(clear).collect();
        assert_eq!(live_clear, want_clear, "connection {}", c + 1);
        compared += want_clear.len();
        hidden += want.len() - want_clear.len();
        hidden_equal += want.iter().filter(|f| !clear(f) && live.contains(f)).count();
    }
    assert!(compared > (seconds / 30.0) as usize, "{compared} boundaries compared");

    // memory flat: the second half's samples no higher than the first quarter's
    let quarter = rss.len().div_ceil(4);
    let early = rss[..quarter].iter().max().copied().unwrap_or(0);
    let late = rss[rss.len() / 2..].iter().max().copied().unwrap_or(0);
    eprintln!(
        "soak: {total} frames ({seconds} s at 120 fps) in {elapsed:.1} s, faults {faults:?} (all reported), \
         {compared} boundaries equal to the file run, {hidden} near a fault not compared ({hidden_equal} of them equal too), \
         RSS early {early} KiB late {late} KiB, peak {peak} KiB"
    );
    assert!(late <= early + early / 10 + 2048, "memory grew: {early} KiB then {late} KiB ({rss:?})");
    std::fs::remove_dir_all(&dir).unwrap();
}
