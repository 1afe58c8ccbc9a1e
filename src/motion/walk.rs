//! Finding files under a folder, for the commands that take one (`batch`, `eval`, `kinds`)
//! and the Python package.

use std::path::{Path, PathBuf};

/// Every file under `dir` (recursively) that `keep` accepts, sorted; hidden entries and the
/// folders below it that are `skip` (e.g. the results folder inside the library) are left out, and a symlink
/// cycle is walked once.
pub fn walk_files(dir: &Path, skip: Option<&Path>, keep: &dyn Fn(&Path) -> bool) -> Vec<PathBuf> {
    let skip = skip.and_then(|s| s.canonicalize().ok());
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    let mut seen = std::collections::HashSet::new();
    while let Some(d) = stack.pop() {
        if !seen.insert(d.canonicalize().unwrap_or_else(|_| d.clone())) {
            continue;
        }
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.')) {
                continue;
            }
            if p.is_dir() {
                if skip.is_none() || p.canonicalize().ok() != skip {
                    stack.push(p);
                }
            } else if keep(&p) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}
