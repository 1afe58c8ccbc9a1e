//! Tagging from the viewer (`view FILE --library RESULTS`): the segment under the playhead,
//! or every segment of its kind, gets a tag in the `batch` library that holds the take, the
//! way `mocap-seg tag` does it (the library's segments, which may differ from the ones the
//! viewer's sliders show).

use crate::library::Library;
use crate::library::tags::Target;
use std::path::Path;

/// Tags the library segment of `file` at take time `time` (or, with `kind`, every segment of
/// its kind) with `tag`, and writes the library; a message for the user either way.
pub fn tag_at(library: &Path, file: &Path, time: f64, tag: &str, kind: bool) -> Result<String, String> {
    let mut lib = Library::read(library)
        .map_err(|e| e.to_string())?
        .ok_or_else(|| format!("{}: no library.json", library.display()))?;
    let want = file.canonicalize().map_err(|e| format!("{}: {e}", file.display()))?;
    let t = lib
        .takes
        .iter()
        .position(|t| lib.root.join(&t.file).canonicalize().is_ok_and(|p| p == want))
        .ok_or_else(|| format!("{} is not a take of the library in {}", file.display(), library.display()))?;
    let take = &lib.takes[t];
    let s = take
        .segments
        .iter()
        .position(|e| time >= e.start_time && time < e.end_time)
        .or_else(|| take.segments.len().checked_sub(1))
        .ok_or_else(|| format!("{} has no segments in the library", take.file))?;
    let item = lib.items().position(|i| i == (t, s)).unwrap_or(0);
    let (file_name, segment) = (take.file.clone(), take.segments[s].segment);
    let target = match (kind, lib.kinds.as_ref()) {
        (true, Some(k)) => Target::Kind(k.kind[item]),
        (true, None) => return Err("the library has no kinds (its takes' skeletons differ)".into()),
        (false, _) => Target::Segment { take: &file_name, segment },
    };
    let what = match target {
        Target::Kind(k) => format!("every segment of kind {}", k + 1),
        Target::Segment { segment, .. } => format!("segment {segment} of {file_name}"),
    };
    let changed = lib.tag(&target, &[tag.to_string()], &[]).map_err(|e| e.to_string())?;
    lib.write(library).map_err(|e| e.to_string())?;
    Ok(format!("tagged {what} '{tag}' ({changed} changed)"))
}
