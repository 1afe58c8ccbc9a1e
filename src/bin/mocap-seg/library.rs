//! `mocap-seg library export`: a `batch` library as a GLB of clips, a database and a matrix
//! of matching features, for a game to load.

use anyhow::{Context, Result, bail};
use bevy_mocap_seg::library::Library;
use bevy_mocap_seg::library::export::{ExportOptions, export};
use bevy_mocap_seg::method::loops::LoopOptions;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct LibraryCmd {
    #[command(subcommand)]
    action: LibraryAction,
}

#[derive(Subcommand, Debug)]
enum LibraryAction {
    /// Write motions.glb (one animation per segment and loop), database.json and features.f32.
    Export(ExportCmd),
    /// What the library holds as locomotion (gait, which way, how it turns, how fast) and
    /// what it lacks; --plot draws speed against travel angle and against turn rate.
    Coverage(CoverageCmd),
}

#[derive(Args, Debug)]
struct CoverageCmd {
    /// The library folder `batch` wrote (holding library.json).
    results: PathBuf,
    /// Draw the coverage into this PNG file (one dot per segment, coloured by gait).
    #[arg(long, value_name = "PNG")]
    plot: Option<PathBuf>,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct ExportCmd {
    /// The library folder `batch` wrote (holding library.json).
    results: PathBuf,
    /// The folder to write into (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Matching feature rows per second.
    #[arg(long, default_value_t = ExportOptions::default().rate)]
    rate: f64,
    /// No loop clips (only one clip per segment).
    #[arg(long)]
    no_loops: bool,
    /// Also write each segment's mirror image (`<clip>_mirror`: left and right swapped).
    #[arg(long)]
    mirrors: bool,
    /// Overwrite the files if they exist.
    #[arg(long)]
    force: bool,
}

/// `mocap-seg tag`.
#[derive(Args, Debug)]
pub struct TagCmd {
    /// The library folder `batch` wrote (holding library.json).
    results: PathBuf,
    /// The take whose segment is tagged, as the library lists it (relative to its root).
    #[arg(long, requires = "segment", conflicts_with = "kind")]
    take: Option<String>,
    /// The segment's number (0-based, as in `segment`'s output).
    #[arg(long, requires = "take")]
    segment: Option<usize>,
    /// Tag every segment of this kind (1-based, as `kinds` prints them) instead.
    #[arg(long, required_unless_present = "take")]
    kind: Option<usize>,
    /// Tags to add, comma-separated.
    #[arg(long, value_delimiter = ',')]
    add: Vec<String>,
    /// Tags to remove, comma-separated.
    #[arg(long, value_delimiter = ',')]
    remove: Vec<String>,
}

/// `mocap-seg tag`: adds or removes tags on a segment or on every segment of a kind.
pub fn tag(cmd: &TagCmd) -> Result<()> {
    use bevy_mocap_seg::library::tags::Target;
    let Some(dir) = bevy_mocap_seg::library::library_dir(&cmd.results) else {
        bail!(
            "{}: not a library folder (no library.json; `mocap-seg batch DIR --out RESULTS` makes one)",
            cmd.results.display()
        );
    };
    let Some(mut lib) = Library::read(dir)? else { bail!("{}: no library.json", dir.display()) };
    let target = match (&cmd.take, cmd.segment, cmd.kind) {
        (Some(take), Some(segment), _) => Target::Segment { take, segment },
        (_, _, Some(0)) => bail!("kinds are numbered from 1"),
        (_, _, Some(k)) => Target::Kind(k - 1),
        _ => bail!("--take FILE --segment N or --kind K says what to tag"),
    };
    if cmd.add.is_empty() && cmd.remove.is_empty() {
        bail!("nothing to do: give --add TAGS or --remove TAGS");
    }
    let changed = lib.tag(&target, &cmd.add, &cmd.remove).with_context(|| dir.display().to_string())?;
    lib.write(dir)?;
    let tagged: Vec<serde_json::Value> = lib
        .takes
        .iter()
        .flat_map(|t| t.segments.iter().filter(|e| !e.tags.is_empty()).map(move |e| (t, e)))
        .map(|(t, e)| serde_json::json!({ "take": t.file, "segment": e.segment, "tags": e.tags }))
        .collect();
    println!("{}", serde_json::json!({ "changed": changed, "tagged": tagged }));
    Ok(())
}

pub fn library(cmd: &LibraryCmd) -> Result<()> {
    match &cmd.action {
        LibraryAction::Export(e) => export_cmd(e),
        LibraryAction::Coverage(c) => coverage_cmd(c),
    }
}

/// The library of a results folder, or a one-line error naming it.
fn read_library(results: &std::path::Path) -> Result<Library> {
    let Some(dir) = bevy_mocap_seg::library::library_dir(results) else {
        bail!(
            "{}: not a library folder (no library.json; `mocap-seg batch DIR --out RESULTS` makes one)",
            results.display()
        );
    };
    let Some(lib) = Library::read(dir)? else { bail!("{}: no library.json", dir.display()) };
    if lib.takes.is_empty() {
        bail!("{}: the library has no takes", dir.display());
    }
    Ok(lib)
}

fn coverage_cmd(cmd: &CoverageCmd) -> Result<()> {
    use bevy_mocap_seg::coverage::{coverage, coverage_png};
    let lib = read_library(&cmd.results)?;
    let c = coverage(&lib);
    if c.dots.is_empty() {
        bail!("{}: no segment has locomotion (a library made before it: run `batch` again)", cmd.results.display());
    }
    if let Some(png) = &cmd.plot {
        let title = format!("{}: {} segments as locomotion", cmd.results.display(), c.dots.len());
        coverage_png(&c, &title, png)?;
    }
    if cmd.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(());
    }
    let gaits: Vec<String> = c.gaits.iter().map(|(g, n)| format!("{n} {g}")).collect();
    println!("{} segments: {}", c.dots.len(), gaits.join(", "));
    println!("{:6} {:9} {:>10} {:>10} {:>10}", "", "", "turn-left", "straight", "turn-right");
    for chunk in c.cells.chunks(3) {
        let cell = |k: usize| format!("{} ({:.0} s)", chunk[k].segments, chunk[k].seconds);
        println!("{:6} {:9} {:>10} {:>10} {:>10}", chunk[0].gait, chunk[0].way, cell(0), cell(1), cell(2));
    }
    println!("missing: {}", if c.missing.is_empty() { "nothing".into() } else { c.missing.join(", ") });
    Ok(())
}

fn export_cmd(cmd: &ExportCmd) -> Result<()> {
    let lib = read_library(&cmd.results)?;
    let dir = bevy_mocap_seg::library::library_dir(&cmd.results).expect("read from there");
    let opts =
        ExportOptions { rate: cmd.rate, loops: (!cmd.no_loops).then(LoopOptions::default), mirrors: cmd.mirrors };
    let done = export(&lib, &cmd.out, &opts, cmd.force).with_context(|| format!("exporting {}", dir.display()))?;
    println!(
        "{}",
        serde_json::json!({
            "clips": done.clips,
            "feature_rows": done.rows,
            "files": done.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        })
    );
    Ok(())
}
