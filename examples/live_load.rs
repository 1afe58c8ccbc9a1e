//! Figures for `mocap-seg live --listen` under load: N performers stream the bundled take at
//! 120 fps in real time over loopback, each on its own connection; the server's CPU, its
//! memory per stream, the latency from the arrival of the frame that decides a boundary to
//! the boundary's line, and frames lost are measured. With `--faults`, each stream also gets
//! a garbage line, a NaN frame, an out-of-order frame and 3 dropped frames every 10 s, and
//! reconnects once half-way; lost frames are counted outside them.
//!
//! ```text
//! cargo build --release --no-default-features --features cli --bin mocap-seg --example live_load
//! target/release/examples/live_load target/release/mocap-seg 50 600 --faults [-- live options]
//! ```
//!
//! Prints one JSON line of figures.

use bevy_mocap_seg::motion::{Clip, LoadOptions, load};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const FPS: f64 = 120.0;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: live_load MOCAP_SEG N SECONDS [--faults] [-- live options]");
        std::process::exit(2);
    }
    let (bin, n, seconds): (&str, usize, f64) =
        (&args[1], args[2].parse().expect("N"), args[3].parse().expect("SECONDS"));
    let faults = args.iter().any(|a| a == "--faults");
    let extra: Vec<String> = args.iter().skip_while(|a| *a != "--").skip(1).cloned().collect();
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/86_01.amc");
    let clip = load(&path, &LoadOptions::default()).expect("the bundled take");
    assert_eq!(clip.fps, FPS);
    let mut header = String::from("time");
    for name in &clip.names {
        header.push_str(&format!(",{name}.x,{name}.y,{name}.z"));
    }
    // the take forwards, then backwards, and so on: any length without a jump
    let frames = (seconds * FPS) as usize;
    let clip = Arc::new(clip);
    let rows: Arc<Vec<String>> = Arc::new((0..frames).map(|i| row(&clip, i, false)).collect());
    let header = Arc::new(header);

    let mut server = Command::new(bin)
        .args(["live", "--listen", "127.0.0.1:0", "--max-connections", &(2 * n + 8).to_string()])
        .args(&extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("mocap-seg");
    let pid = server.id();
    let mut err = BufReader::new(server.stderr.take().unwrap());
    let mut first = String::new();
    err.read_line(&mut first).unwrap();
    let addr = first.trim().strip_prefix("listening on ").expect("the address").to_string();
    let (tx, rx) = channel::<(Instant, String, bool)>();
    let etx = tx.clone();
    std::thread::spawn(move || {
        for l in err.lines().map_while(Result::ok) {
            let _ = etx.send((Instant::now(), l, true));
        }
    });
    let out = BufReader::new(server.stdout.take().unwrap());
    std::thread::spawn(move || {
        for l in out.lines().map_while(Result::ok) {
            let _ = tx.send((Instant::now(), l, false));
        }
    });
    std::thread::sleep(Duration::from_millis(300));
    let (cpu0, rss0) = (cpu_seconds(pid), rss_kib(pid, "VmRSS:"));

    // per connection (by the sender's local address): when each row was sent, and what the
    // sender took out on purpose
    type Sent = Arc<Mutex<HashMap<String, (Vec<Instant>, u64)>>>;
    let sent: Sent = Arc::default();
    let start = Instant::now();
    let senders: Vec<_> = (0..n)
        .map(|c| {
            let (rows, sent, addr, clip, header) =
                (rows.clone(), sent.clone(), addr.clone(), clip.clone(), header.clone());
            std::thread::spawn(move || {
                // staggered starts, as performers come one by one
                let offset = Duration::from_secs_f64(c as f64 / n as f64 / FPS);
                // with faults, a reconnect half-way
                let cut = if faults { rows.len() / 2 } else { rows.len() };
                let halves = [0..cut, cut..rows.len()];
                for range in halves.into_iter().filter(|r| !r.is_empty()) {
                    let mut sock = TcpStream::connect(&addr).expect("connect");
                    sock.set_nodelay(true).unwrap();
                    let me = sock.local_addr().unwrap().to_string();
                    let mut times = Vec::with_capacity(range.len());
                    let mut planned = 0u64;
                    writeln!(sock, "{header}").unwrap();
                    for i in range.clone() {
                        let due = start + offset + Duration::from_secs_f64(i as f64 / FPS);
                        if let Some(d) = due.checked_duration_since(Instant::now()) {
                            std::thread::sleep(d);
                        }
                        let local = i - range.start;
                        let mut line = rows[i].clone();
                        if faults && local % 1200 == 600 {
                            line = row(&clip, i, true); // NaN: skipped and bridged
                            planned += 1;
                        } else if faults && local % 1200 == 900 {
                            planned += 1; // dropped
                            times.push(Instant::now());
                            continue;
                        }
                        line.push('\n');
                        if faults && local % 1200 == 300 {
                            line.push_str("garbage,line\n");
                        }
                        if faults && local % 1200 == 450 && i > 10 {
                            line.push_str(&rows[i - 10]);
                            line.push('\n');
                        }
                        if sock.write_all(line.as_bytes()).is_err() {
                            break;
                        }
                        times.push(Instant::now());
                    }
                    sent.lock().unwrap().insert(me, (times, planned));
                }
            })
        })
        .collect();

    // the server's lines while the streams run
    let mut peers: HashMap<u64, String> = HashMap::new();
    let mut lines: Vec<(Instant, String)> = Vec::new();
    let mut ended: Vec<String> = Vec::new();
    let mut rss = Vec::new();
    let mut next_sample = Instant::now();
    let expected_streams = if faults { 2 * n } else { n };
    while ended.len() < expected_streams {
        if Instant::now() >= next_sample {
            rss.push((start.elapsed().as_secs_f64(), rss_kib(pid, "VmRSS:")));
            next_sample += Duration::from_secs(5);
        }
        let Ok((at, l, is_err)) = rx.recv_timeout(Duration::from_millis(200)) else {
            if senders.iter().all(|s| s.is_finished()) && start.elapsed().as_secs_f64() > seconds + 120.0 {
                break;
            }
            continue;
        };
        if !is_err {
            lines.push((at, l));
        } else if let Some(rest) = l.strip_prefix("connection ") {
            let mut it = rest.split(" from ");
            if let (Some(id), Some(peer)) = (it.next().and_then(|s| s.parse().ok()), it.next()) {
                peers.insert(id, peer.to_string());
            }
        } else if l.contains("stream ended") {
            ended.push(l);
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds(pid) - cpu0;
    let peak = rss_kib(pid, "VmHWM:");
    for s in senders {
        s.join().unwrap();
    }
    let _ = server.kill();
    let _ = server.wait();

    // latency: the boundary's line minus the arrival of the frame that completed its tick
    let sent = sent.lock().unwrap();
    let mut lat = Vec::new();
    let mut analysis_delay = Vec::new();
    let mut at_end = 0;
    for (at, l) in &lines {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        let id = v["connection"].as_u64().unwrap();
        let tick = v["frame"].as_u64().unwrap() + v["latency_frames"].as_u64().unwrap();
        analysis_delay.push(v["latency_seconds"].as_f64().unwrap());
        let Some((times, _)) = peers.get(&id).and_then(|p| sent.get(p)) else { continue };
        // tick k is interpolated at k / 30 s, made when the first row at or after it came
        let row = ((tick as f64 - 1.0) / 30.0 * FPS).ceil() as usize;
        // (a boundary of the flush at a stream's end has no frame that decided it)
        if times.last().is_some_and(|last| at > last) {
            at_end += 1;
            continue;
        }
        if let Some(t) = times.get(row) {
            lat.push(at.saturating_duration_since(*t).as_secs_f64() * 1e3);
            if std::env::var_os("LIVE_LOAD_DEBUG").is_some() {
                let after = times.iter().filter(|x| *x > t && *x < at).count();
                eprintln!("connection {id} tick {tick} row {row}: {after} rows sent after it before the line");
            }
        }
    }
    lat.sort_by(f64::total_cmp);
    analysis_delay.sort_by(f64::total_cmp);
    let pct = |v: &[f64], p: f64| if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p).round() as usize] };
    // frames: what the server took against what was sent, less what was taken out on purpose
    let taken: u64 =
        ended.iter().filter_map(|l| l.rsplit(": ").next()?.split(" frame").next()?.parse::<u64>().ok()).sum();
    let sent_rows: u64 = sent.values().map(|(t, p)| t.len() as u64 - p).sum();
    let after = rss.iter().filter(|(t, _)| *t > 10.0 && *t < wall - 10.0).map(|&(_, r)| r).collect::<Vec<_>>();
    let (first_min, last) = (after.first().copied().unwrap_or(0), after.last().copied().unwrap_or(0));
    println!(
        "{}",
        serde_json::json!({
            "streams": n, "seconds": seconds, "faults": faults, "options": extra,
            "cpu_percent_of_one_core": 100.0 * cpu / wall,
            "rss_idle_kib": rss0, "rss_peak_kib": peak,
            "rss_per_stream_kib": (peak.saturating_sub(rss0)) as f64 / n as f64,
            "rss_first_kib": first_min, "rss_last_kib": last,
            "boundaries": lines.len(), "boundaries_at_stream_end": at_end,
            "latency_ms_p50": pct(&lat, 0.5), "latency_ms_p99": pct(&lat, 0.99), "latency_ms_max": pct(&lat, 1.0),
            "analysis_delay_s_median": pct(&analysis_delay, 0.5),
            "frames_sent": sent_rows, "frames_taken": taken, "frames_lost": sent_rows as i64 - taken as i64,
            "streams_ended": ended.len(),
            // resident memory every 30 s (MiB)
            "rss_mib_every_30s": rss.iter().step_by(6).map(|&(_, r)| (r as f64 / 1024.0 * 10.0).round() / 10.0).collect::<Vec<_>>(),
        })
    );
}

/// Row `i` of the take played forwards, then backwards, and so on (NaN in its first value).
fn row(clip: &Clip, i: usize, nan: bool) -> String {
    let (lap, k) = (i / (clip.frames - 1), i % (clip.frames - 1));
    let f = if lap % 2 == 0 { k } else { clip.frames - 1 - k };
    let mut s = format!("{}", i as f64 / FPS);
    for (c, v) in clip.frame(f).iter().enumerate() {
        if nan && c == 0 {
            s.push_str(",nan");
        } else {
            s.push_str(&format!(",{v:.4}"));
        }
    }
    s
}

fn cpu_seconds(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // fields after the command's closing parenthesis: utime is the 12th, stime the 13th
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11).and_then(|v| v.parse().ok()).unwrap_or(0.0)
        + f.get(12).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    ticks / 100.0
}

fn rss_kib(pid: u32, key: &str) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}
