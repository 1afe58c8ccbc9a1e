//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The workplace's shared data folder (`../shared/data` beside the checkout, or
/// `$MOCAP_SEG_SHARED_DATA`), or `None` with a clear message when it is absent.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("MOCAP_SEG_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else if std::env::var_os("MOCAP_SEG_REQUIRE_SHARED").is_some() {
        // CI must check what these tests check, not skip it
        panic!("{test}: shared data folder {} not found and MOCAP_SEG_REQUIRE_SHARED is set", dir.display());
    } else {
        eprintln!("SKIPPED {test}: shared data folder {} not found (set MOCAP_SEG_SHARED_DATA)", dir.display());
        None
    }
}

/// A bundled asset of this crate.
pub fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets").join(name)
}

/// Runs `mocap-seg` with `args` in the crate folder (built with the `cli` feature; test
/// binaries built without it, such as the plugin's with `--features bevy`, must not call this).
pub fn run(args: &[&str]) -> std::process::Output {
    let Some(bin) = option_env!("CARGO_BIN_EXE_mocap-seg") else {
        panic!("mocap-seg is built with the cli feature only")
    };
    std::process::Command::new(bin).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap()
}

/// Decodes a PNG into (width, height, RGB pixels row by row).
pub fn read_png(path: &std::path::Path) -> (usize, usize, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px = buf[..info.buffer_size()].chunks(channels).map(|c| [c[0], c[1], c[2]]).collect();
    (info.width as usize, info.height as usize, px)
}

/// The four labelled takes of the shared data (`data` is its folder) with their truth.
pub fn labelled_takes(data: &std::path::Path) -> Vec<(PathBuf, bevy_mocap_seg::eval::labels::Truth)> {
    use bevy_mocap_seg::eval::labels::read_labels;
    let cmu = data.join("cmu");
    let zhou = read_labels(&cmu.join("labels_86_zhou.txt"), None, 10.0).unwrap();
    let take = |name: &str| zhou.iter().find(|t| t.take == name).unwrap().clone();
    let blocks =
        |name: &str| read_labels(&cmu.join(format!("mocap6/{name}_labels.txt")), None, 10.0).unwrap().remove(0);
    vec![
        (cmu.join("86_01.amc"), take("86_01")),
        (cmu.join("86_09.amc"), take("86_09")),
        (cmu.join("mocap6/13_30.amc"), blocks("13_30")),
        (cmu.join("mocap6/14_14.amc"), blocks("14_14")),
    ]
}

/// Starts `mocap-seg live` with `args` (a server: `--listen` or `--vmc`), its output piped:
/// the child, the address its first stderr line names (that line's last word), and the rest
/// of its stderr.
pub fn start_live(args: &[&str]) -> (std::process::Child, String, std::io::BufReader<std::process::ChildStderr>) {
    use std::io::BufRead;
    let Some(bin) = option_env!("CARGO_BIN_EXE_mocap-seg") else {
        panic!("mocap-seg is built with the cli feature only")
    };
    let mut child = std::process::Command::new(bin)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("live")
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    stderr.read_line(&mut first).unwrap();
    let addr = first.trim().rsplit(' ').next().unwrap_or_else(|| panic!("{first}")).to_string();
    (child, addr, stderr)
}

/// Whether python-osc can be imported by `python3`; when not, a failure with
/// `MOCAP_SEG_REQUIRE_OSC` set (CI), otherwise a skip message.
pub fn python_osc_or_skip(test: &str) -> bool {
    let py = std::process::Command::new("python3").args(["-c", "import pythonosc"]).output();
    if py.is_ok_and(|o| o.status.success()) {
        return true;
    }
    assert!(std::env::var_os("MOCAP_SEG_REQUIRE_OSC").is_none(), "{test}: python-osc is missing");
    eprintln!("SKIPPED {test}: python-osc (pip) is missing");
    false
}

/// The independent VMC sender (`tests/tools/vmc_send.py`, python-osc): the bundled mocapbank
/// take to 127.0.0.1:`port`, the frames it sends written to `sent` as BVH; `extra` are its
/// options (`--pace`, `--laps`).
pub fn vmc_sender(port: &str, sent: &std::path::Path, extra: &[&str]) -> std::process::Command {
    let tool = asset("../tests/tools/vmc_send.py");
    let take = asset("test_mocapbank.bvh");
    let mut c = std::process::Command::new("python3");
    c.args([tool.to_str().unwrap(), take.to_str().unwrap(), "127.0.0.1", port, sent.to_str().unwrap()]).args(extra);
    c
}
