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
    /// Overwrite the files if they exist.
    #[arg(long)]
    force: bool,
}

pub fn library(cmd: &LibraryCmd) -> Result<()> {
    match &cmd.action {
        LibraryAction::Export(e) => export_cmd(e),
    }
}

fn export_cmd(cmd: &ExportCmd) -> Result<()> {
    let Some(dir) = crate::kinds::library_dir(&cmd.results) else {
        bail!(
            "{}: not a library folder (no library.json; `mocap-seg batch DIR --out RESULTS` makes one)",
            cmd.results.display()
        );
    };
    let Some(lib) = Library::read(dir)? else { bail!("{}: no library.json", dir.display()) };
    if lib.takes.is_empty() {
        bail!("{}: the library has no takes", dir.display());
    }
    let opts = ExportOptions { rate: cmd.rate, loops: (!cmd.no_loops).then(LoopOptions::default) };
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
