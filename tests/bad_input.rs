//! Every file in `tests/bad_input/` (listed with its expected message in `cases.txt`) makes
//! `mocap-seg segment` print one `error:` line naming the file (and line), exit with code 2,
//! and not panic.

use std::path::Path;
use std::process::Command;

#[test]
fn bad_input_gives_one_clear_error_line_and_exit_code_2() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cases = std::fs::read_to_string(root.join("tests/bad_input/cases.txt")).unwrap();
    let mut failures = Vec::new();
    let mut count = 0;
    for line in cases.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
        let parts: Vec<&str> = line.splitn(3, '|').collect();
        assert_eq!(parts.len(), 3, "malformed case line: {line}");
        let (file, args, expected) = (parts[0].trim(), parts[1].trim(), parts[2].trim());
        let path = format!("tests/bad_input/{file}");
        let out = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
            .current_dir(root)
            .arg("segment")
            .arg(&path)
            .args(args.split_whitespace())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let lines: Vec<&str> = stderr.lines().collect();
        let ok = out.status.code() == Some(2)
            && lines.len() == 1
            && lines[0].starts_with("error: ")
            && lines[0].contains(expected)
            && !stderr.contains("panicked")
            && out.stdout.is_empty();
        if !ok {
            failures
                .push(format!("{file} {args}: exit {:?}, stderr {stderr:?}, expected {expected:?}", out.status.code()));
        }
        count += 1;
    }
    assert!(count >= 40, "only {count} cases");
    assert!(failures.is_empty(), "{} of {count} cases failed:\n{}", failures.len(), failures.join("\n"));
}
