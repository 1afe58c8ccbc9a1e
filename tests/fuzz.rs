//! A mutation fuzzer on the stable toolchain: every loader, the segmenter with arbitrary
//! parameters and frames, the live stream decoder and analysis, the label and boundary
//! readers and the cut planner get mutated real inputs (the seeds in `tests/fuzz_corpus/`,
//! the bad-input folder, the bundled files and, where present, the shared data). Each input
//! must give `Ok` or an error: no panic, no input slower than 5 s of CPU (a watchdog ends
//! a run that hangs), and no single allocation above 1 GiB (the allocator below refuses
//! it, which aborts the run: an over-limit allocation cannot pass unseen).
//!
//! CI runs every target for `MOCAP_SEG_FUZZ_SECONDS` (default 2) with a fixed seed
//! (`MOCAP_SEG_FUZZ_SEED`); run longer by hand, e.g.
//! `MOCAP_SEG_FUZZ_SECONDS=1800 cargo test --release --no-default-features --features cli --test fuzz -- --test-threads 1`.
//! A failing input is written to `target/fuzz-failures/` and named in the failure; replay it
//! with `MOCAP_SEG_FUZZ_REPLAY=FILE cargo test ... --test fuzz TARGET -- --nocapture`;
//! `MOCAP_SEG_FUZZ_ONLY=NAME` (e.g. `csv`) runs one target of a test that has several.

mod common;

use bevy_mocap_seg::analysis::stream::LiveStream;
use bevy_mocap_seg::analysis::{AnalysisOptions, PeakRule, analyze};
use bevy_mocap_seg::eval::labels::{LabelFormat, parse_blocks, parse_segments_json, parse_times, parse_zhou};
use bevy_mocap_seg::motion::{Clip, Format, asf, bvh, c3d, gltf, markers};
use bevy_mocap_seg::segment::{Distance, Mode, SegmentOptions, Width};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Largest single allocation the code under test may ask for.
const ALLOC_CAP: usize = 1 << 30;

struct Capped;

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if l.size() > ALLOC_CAP {
            // no allocation here: a fixed message, then the null that aborts the run
            use std::io::Write;
            let _ = std::io::stderr().write_all(b"fuzz: an allocation above 1 GiB was requested\n");
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if new > ALLOC_CAP {
            use std::io::Write;
            let _ = std::io::stderr().write_all(b"fuzz: a reallocation above 1 GiB was requested\n");
            return std::ptr::null_mut();
        }
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static ALLOC: Capped = Capped;

/// xorshift64*: reproducible from the seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values that have broken parsers before: huge, tiny, negative, non-finite, non-ASCII.
const NASTY: &[&str] = &[
    "1000000000000",
    "1e9",
    "1e-9",
    "0",
    "-1",
    "nan",
    "inf",
    "-0",
    "18446744073709551615",
    "1e308",
    "é",
    "Frames:",
    "\u{feff}",
    "",
    "\t",
    "{",
    "}",
    "0.0000001",
];

fn mutate(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        let len = v.len().max(1);
        match rng.below(8) {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] = rng.next() as u8;
            }
            1 => {
                let i = rng.below(len);
                v.insert(i.min(v.len()), rng.next() as u8);
            }
            2 if !v.is_empty() => {
                let a = rng.below(v.len());
                let b = (a + rng.below(64)).min(v.len());
                v.drain(a..b);
            }
            3 if !v.is_empty() => {
                let a = rng.below(v.len());
                let b = (a + rng.below(256)).min(v.len());
                let chunk = v[a..b].to_vec();
                let at = rng.below(v.len());
                v.splice(at..at, chunk);
            }
            4 => v.truncate(rng.below(len)),
            _ => {
                // replace a token (a run of digits, letters or dots) with a nasty one
                if v.is_empty() {
                    continue;
                }
                let i = rng.below(v.len());
                let tok = |c: u8| c.is_ascii_alphanumeric() || c == b'.' || c == b'-';
                let (mut a, mut b) = (i, i);
                while a > 0 && tok(v[a - 1]) {
                    a -= 1;
                }
                while b < v.len() && tok(v[b]) {
                    b += 1;
                }
                let n = NASTY[rng.below(NASTY.len())].as_bytes();
                v.splice(a..b, n.iter().copied());
            }
        }
    }
    v
}

fn seeds(names: &[&str]) -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut dirs = vec![root.join("tests/fuzz_corpus"), root.join("tests/bad_input"), root.join("assets")];
    if let Some(d) = common::shared_data("fuzz seeds") {
        dirs.extend(["gltf", "bvh", "mendoza"].iter().map(|s| d.join(s)));
    }
    let mut out = Vec::new();
    for d in dirs {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        let mut files: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        files.sort();
        for p in files {
            let name = p.file_name().unwrap().to_string_lossy().to_lowercase();
            let small = std::fs::metadata(&p).map(|m| m.len() < 2_000_000).unwrap_or(false);
            if small
                && names.iter().any(|n| name.ends_with(n))
                && let Ok(b) = std::fs::read(&p)
            {
                out.push(b);
            }
        }
    }
    assert!(!out.is_empty(), "no seeds for {names:?}");
    out
}

/// Runs `target` on mutations of `seeds` for the configured time; panics name the input.
fn fuzz(name: &str, seeds: &[Vec<u8>], target: impl Fn(&[u8]) + std::panic::RefUnwindSafe) {
    // one target of a test that runs several (long runs side by side)
    if std::env::var("MOCAP_SEG_FUZZ_ONLY").is_ok_and(|only| only != name) {
        return;
    }
    let secs: f64 = std::env::var("MOCAP_SEG_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let seed: u64 = std::env::var("MOCAP_SEG_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x5eed);
    let mut rng =
        Rng(seed ^ name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3)));
    // replay one saved input with the panic message shown
    if let Some(p) = std::env::var_os("MOCAP_SEG_FUZZ_REPLAY") {
        let input = std::fs::read(&p).unwrap();
        let t = Instant::now();
        target(&input);
        eprintln!("fuzz {name}: replayed {} in {:.2} s", Path::new(&p).display(), t.elapsed().as_secs_f64());
        return;
    }
    if cfg!(target_os = "linux") {
        assert!(cpu_seconds(&thread_id()).is_some(), "the CPU time of a thread cannot be read here");
    }
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let watch = watchdog();
    let start = Instant::now();
    let mut runs = 0u64;
    let mut failure = None;
    while start.elapsed() < Duration::from_secs_f64(secs) {
        let input = if runs < seeds.len() as u64 {
            seeds[runs as usize].clone()
        } else {
            let pick = rng.below(seeds.len());
            mutate(&mut rng, &seeds[pick])
        };
        let t = Instant::now();
        *watch.lock().unwrap_or_else(|e| e.into_inner()) = Some((runs, name.to_string(), input.clone(), thread_id()));
        let ok = std::panic::catch_unwind(|| target(&input)).is_ok();
        *watch.lock().unwrap_or_else(|e| e.into_inner()) = None;
        // slow by the clock may be a loaded machine: timed again by this thread's CPU time
        let slow = ok
            && t.elapsed() > Duration::from_secs(5)
            && match cpu_seconds(&thread_id()) {
                Some(before) => {
                    let _ = std::panic::catch_unwind(|| target(&input));
                    cpu_seconds(&thread_id()).is_some_and(|after| after - before > 5.0)
                }
                None => true,
            };
        runs += 1;
        if !ok || slow {
            failure = Some((input, if slow { "took more than 5 s" } else { "panicked" }));
            break;
        }
    }
    std::panic::set_hook(hook);
    if let Some((input, what)) = failure {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
        let _ = std::fs::create_dir_all(&dir);
        let file = dir.join(format!("{name}-{runs}"));
        let _ = std::fs::write(&file, &input);
        panic!("{name}: input {runs} {what}; saved to {}", file.display());
    }
    eprintln!(
        "fuzz {name}: {runs} inputs in {:.1} s, no panic, no hang, no allocation above 1 GiB",
        start.elapsed().as_secs_f64()
    );
}

/// The input running now (its number, target, bytes and thread), watched by a thread: one
/// that has used over 20 s of CPU is a hang, which no later check would see (the input
/// never returns). It is saved, and the run ends.
type Watched = std::sync::Mutex<Option<(u64, String, Vec<u8>, Option<String>)>>;

/// This thread's id in `/proc` (Linux), for its CPU time.
fn thread_id() -> Option<String> {
    let link = std::fs::read_link("/proc/thread-self").ok()?;
    Some(link.file_name()?.to_string_lossy().into_owned())
}

/// CPU seconds used by a thread of this process (user + system), where `/proc` tells.
fn cpu_seconds(tid: &Option<String>) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/self/task/{}/stat", tid.as_ref()?)).ok()?;
    let mut f = stat.rsplit(')').next()?.split_whitespace();
    // after the name: state is field 3, utime and stime fields 14 and 15 (clock ticks of 1/100 s)
    let utime: f64 = f.nth(11)?.parse().ok()?;
    let stime: f64 = f.next()?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

fn watchdog() -> &'static Watched {
    static WATCH: std::sync::OnceLock<Watched> = std::sync::OnceLock::new();
    let mut first = false;
    let w = WATCH.get_or_init(|| {
        first = true;
        std::sync::Mutex::new(None)
    });
    if first {
        std::thread::spawn(move || {
            // (input number, target, CPU seconds when first seen, clock when first seen)
            let mut seen: Option<(u64, String, Option<f64>, Instant)> = None;
            loop {
                std::thread::sleep(Duration::from_secs(1));
                let now = w.lock().unwrap_or_else(|e| e.into_inner());
                let Some((run, name, input, tid)) = now.as_ref() else { continue };
                match &seen {
                    Some((r, n, _, _)) if r == run && n == name => {}
                    _ => seen = Some((*run, name.clone(), cpu_seconds(tid), Instant::now())),
                }
                let (_, _, cpu0, t0) = seen.as_ref().expect("set above");
                let used = match (cpu0, cpu_seconds(tid)) {
                    (Some(a), Some(b)) => b - a,
                    _ => t0.elapsed().as_secs_f64(),
                };
                if used > 20.0 {
                    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
                    let _ = std::fs::create_dir_all(&dir);
                    let file = dir.join(format!("{name}-hang"));
                    let _ = std::fs::write(&file, input);
                    eprintln!("fuzz {name}: an input has used 20 s of CPU (a hang); saved to {}", file.display());
                    std::process::exit(101);
                }
            }
        });
    }
    w
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The pipeline on a loaded clip, when it is small enough to be quick. (Duration too: two
/// frames at a declared 0.001 Hz are a legal 33-minute clip, 3.7 s to segment, which the
/// 5-s rule flagged.)
fn segment_small(clip: &Clip) {
    if clip.frames > 0 && clip.frames < 3000 && clip.points() < 100 && clip.duration() < 120.0 {
        let _ = analyze(clip, &AnalysisOptions::default());
    }
}

#[test]
fn fuzz_bvh() {
    fuzz("bvh", &seeds(&[".bvh"]), |b| {
        if let Ok(f) = bvh::parse(&text(b)) {
            segment_small(&f.to_clip(true));
        }
    });
}

#[test]
fn fuzz_asf_amc() {
    let asf_text = std::fs::read_to_string(common::asset("86.asf")).unwrap();
    let skel = asf::parse_asf(&asf_text).unwrap();
    fuzz("amc", &seeds(&[".amc"]), |b| {
        if let Ok(amc) = skel.parse_amc(&text(b)) {
            let _ = skel.posed(&amc, 120.0);
        }
    });
    fuzz("asf", &seeds(&[".asf"]), |b| {
        let _ = asf::parse_asf(&text(b));
    });
}

#[test]
fn fuzz_markers() {
    fuzz("tsv", &seeds(&[".tsv"]), |b| {
        if let Ok(c) = markers::parse_tsv(&text(b), None) {
            segment_small(&c);
        }
    });
    fuzz("csv", &seeds(&[".csv"]), |b| {
        if let Ok(c) = markers::parse_csv(&text(b), Some(30.0)) {
            segment_small(&c);
        }
    });
}

#[test]
fn fuzz_c3d() {
    fuzz("c3d", &seeds(&[".c3d"]), |b| {
        if let Ok(c) = c3d::parse(b, None) {
            segment_small(&c);
        }
        // events and pieces of whatever parses: written copies must parse again
        if let Ok(copy) = c3d::events::with_events(b, &[event(0.5)]) {
            c3d::C3d::parse(&copy).expect("a copy with events parses");
        }
        if let Ok(h) = c3d::C3d::parse(b)
            && h.frames > 1
            && let Ok(piece) = c3d::piece(b, 1, h.frames)
        {
            c3d::C3d::parse(&piece).expect("a piece parses");
        }
    });
}

/// FBX through ufbx (C: a memory error would end the process, which fails the test too).
#[cfg(feature = "fbx")]
#[test]
fn fuzz_fbx() {
    fuzz("fbx", &seeds(&[".fbx"]), |b| {
        if let Ok(scene) = bevy_mocap_seg::motion::fbx::FbxScene::parse(b)
            && let Ok(posed) = scene.posed(None, Some(30.0))
            && posed.frames < 3000
        {
            segment_small(&posed.to_clip());
        }
    });
}

fn event(time: f64) -> c3d::events::Event {
    c3d::events::Event { context: "General".into(), label: "Segment 1".into(), description: String::new(), time }
}

#[test]
fn fuzz_gltf() {
    fuzz("gltf", &seeds(&[".glb", ".gltf"]), |b| {
        if let Ok(rig) = gltf::read_slice(b)
            && let Ok(c) = rig.clip(None, 30.0)
        {
            segment_small(&c);
        }
    });
}

#[test]
fn fuzz_labels_and_boundaries() {
    fuzz("labels", &seeds(&[".txt", ".json"]), |b| {
        let t = text(b);
        let _ = LabelFormat::detect(&t, 10.0);
        let _ = parse_zhou(&t, 120.0);
        let _ = parse_blocks(&t, 10.0, "x");
        let _ = parse_times(&t, "x");
        let _ = parse_segments_json(&t, "x");
        if let Ok(tr) = parse_times(&t, "x") {
            let d = tr.boundaries.last().copied().unwrap_or(1.0) + 1.0;
            let _ = bevy_mocap_seg::eval::score(&tr.boundaries, &[0.5, d / 2.0], d, &[0.5, 1.0]);
        }
    });
}

/// Streams (CSV rows, BVH MOTION lines) line by line through the live analysis, with a
/// break (a finish: the source closed) at a random line.
#[test]
fn fuzz_stream() {
    let mut opts = AnalysisOptions::default();
    opts.levels[0].window = Width::Seconds(1.0);
    fuzz("stream", &seeds(&[".csv", ".bvh"]), |b| {
        let t = text(b);
        let cut = t.len() % 97;
        let Ok(mut live) = LiveStream::new(&opts, if cut.is_multiple_of(2) { None } else { Some(120.0) }) else {
            panic!("default settings refused")
        };
        for (i, line) in t.lines().take(600).enumerate() {
            if i == cut {
                live.finish();
            }
            if live.line(line).is_err() {
                // a bad header ends the stream; the next source starts afresh
                live.finish();
            }
            live.drain().for_each(drop);
        }
        live.finish();
        let _ = live.drain().count();
    });
}

/// VMC datagrams (OSC bundles) through the decoder and into a live stream: the whole input
/// as one datagram, then its pieces as datagrams of their own.
#[test]
fn fuzz_vmc() {
    let mut opts = AnalysisOptions::default();
    opts.levels[0].window = Width::Seconds(1.0);
    fuzz("vmc", &seeds(&[".osc"]), |b| {
        let mut decoder = bevy_mocap_seg::motion::vmc::VmcDecoder::new();
        let Ok(mut live) = LiveStream::new(&opts, None) else { panic!("default settings refused") };
        let mut skeleton = false;
        let cut = 1 + b.len() % 61;
        for datagram in std::iter::once(b).chain(b.chunks(cut)) {
            let Ok(out) = decoder.packet(datagram) else { continue };
            for (k, f) in out.frames.iter().enumerate() {
                if !skeleton {
                    skeleton = live.skeleton(decoder.names(), decoder.parents().to_vec()).is_ok();
                }
                if skeleton {
                    let _ = live.frame(f.time.unwrap_or(k as f64 / 30.0), &f.positions);
                }
                live.drain().for_each(drop);
            }
        }
        live.finish();
        let _ = live.drain().count();
    });
}

/// Arbitrary parameters and frames through the whole pipeline and the cut planner.
#[test]
fn fuzz_segmenter_and_cut() {
    let bytes: Vec<Vec<u8>> = (0u8..16).map(|i| vec![i; 64]).collect();
    fuzz("segmenter", &bytes, |b| {
        let mut r = Rng(b.iter().fold(1u64, |h, &x| h.wrapping_mul(31).wrapping_add(x as u64)) | 1);
        let points = 1 + r.below(6);
        let frames = r.below(200);
        let f = |r: &mut Rng| -> f64 {
            match r.below(10) {
                0 => f64::NAN,
                1 => 0.0,
                2 => 1e12,
                _ => (r.next() % 10_000) as f64 / 100.0,
            }
        };
        let positions: Vec<f64> = (0..frames * points * 3).map(|_| f(&mut r)).collect();
        let clip = Clip {
            names: (0..points).map(|i| format!("p{i}")).collect(),
            parents: (0..points).map(|i| if i == 0 || r.below(2) == 0 { None } else { Some(r.below(i)) }).collect(),
            // 1e-6 fps makes a clip past the frame limit (refused); long but legal clips are
            // slow, not wrong, and are left out
            fps: [30.0, 120.0, 7.5, 1e-6][r.below(4)],
            frames,
            positions,
            format: [Format::Bvh, Format::Csv, Format::Tsv][r.below(3)],
        };
        let window = match r.below(4) {
            0 => Width::Auto(0.5 + r.below(4) as f64),
            1 => Width::Frames(r.below(200)),
            _ => Width::Seconds((r.next() % 2000) as f64 / 100.0 - 1.0),
        };
        let level = SegmentOptions {
            window,
            filter: [None, Some(Width::Frames(r.below(40))), Some(Width::Seconds(f(&mut r)))][r.below(3)],
            theta: f(&mut r),
            alpha_nov: f(&mut r),
            alpha_filt: 2.5,
            distance: [Distance::Euclidean, Distance::Cityblock, Distance::Cosine][r.below(3)],
        };
        let mut opts = if r.below(2) == 0 { AnalysisOptions::default() } else { AnalysisOptions::paper() };
        opts.levels = vec![level];
        opts.mode = if r.below(2) == 0 { Mode::Offline } else { Mode::Online };
        opts.body.window = [0.0, 0.5, f(&mut r)][r.below(3)];
        if let Some(p) = opts.peaks.as_mut() {
            *p = PeakRule {
                min_length: Some(f(&mut r)),
                horizon: f(&mut r),
                min_prominence: f(&mut r),
                min_strength: f(&mut r) / 100.0,
            };
        }
        if std::env::var_os("MOCAP_SEG_FUZZ_REPLAY").is_some() {
            eprintln!("{} frames at {} fps, {points} points, {:?}, {opts:?}", clip.frames, clip.fps, clip.format);
        }
        if let Ok(a) = analyze(&clip, &opts) {
            let bounds: Vec<usize> = a.levels[0].boundaries.iter().map(|b| b.frame).collect();
            let merged = bevy_mocap_seg::cut::merge_short(&bounds, a.frames, r.below(50));
            let _ = bevy_mocap_seg::cut::plan(&merged, a.frames, r.below(20));
        }
        let random: Vec<usize> = (0..r.below(10)).map(|_| r.below(frames + 10)).collect();
        let _ = bevy_mocap_seg::cut::plan(
            &bevy_mocap_seg::cut::merge_short(&random, frames, r.below(50)),
            frames,
            r.below(20),
        );
    });
}
