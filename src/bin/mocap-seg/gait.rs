//! `mocap-seg contacts-eval`: the foot events found in gait trials against the events their
//! lab annotated (C3D `EVENT` groups), per trial and in all.

use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::feet::foot_contacts;
use bevy_mocap_seg::eval::feet::{FootScore, annotated, score};
use bevy_mocap_seg::method::contacts::FootOptions;
use bevy_mocap_seg::motion::c3d::C3d;
use bevy_mocap_seg::motion::walk::walk_files;
use bevy_mocap_seg::motion::{LoadOptions, load};
use clap::Args;
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ContactsEvalCmd {
    /// C3D trials with annotated Foot Strike / Foot Off events, or folders of them (trials
    /// without such events are skipped and listed).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Tolerances in frames at each trial's capture rate, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "1,2,3")]
    tolerance: String,
    /// The markers' low-pass cutoff, in multiples of the take's stride frequency.
    #[arg(long, value_name = "N", default_value_t = FootOptions::default().harmonics)]
    harmonics: f64,
    /// Smallest swing of a foot relative to the pelvis that makes a step, body heights.
    #[arg(long, value_name = "BH", default_value_t = FootOptions::default().min_step)]
    min_step: f64,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn contacts_eval(cmd: &ContactsEvalCmd) -> Result<()> {
    let tolerances: Vec<f64> = cmd
        .tolerance
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|t| t.is_finite() && *t >= 0.0))
        .collect::<Option<_>>()
        .with_context(|| format!("--tolerance {}: expected frames, comma-separated", cmd.tolerance))?;
    let opts = FootOptions { harmonics: cmd.harmonics, min_step: cmd.min_step };
    let mut files = Vec::new();
    for input in &cmd.inputs {
        if input.is_dir() {
            files.extend(walk_files(input, None, &|f| f.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d"))));
        } else {
            files.push(input.clone());
        }
    }
    let mut rows = Vec::new();
    let mut totals = vec![FootScore::default(); tolerances.len()];
    let mut skipped = Vec::new();
    for file in &files {
        let name = file.display().to_string();
        let bytes = std::fs::read(file).with_context(|| name.clone())?;
        let c3d = C3d::parse(&bytes).map_err(anyhow::Error::msg).with_context(|| name.clone())?;
        let truth = annotated(&c3d);
        if truth.is_empty() {
            skipped.push(name);
            continue;
        }
        let clip = load(file, &LoadOptions::default()).with_context(|| name.clone())?;
        let found = foot_contacts(&clip, None, &opts).map_err(anyhow::Error::msg).with_context(|| name.clone())?;
        let scores: Vec<FootScore> = tolerances.iter().map(|&t| score(&truth, &found.events, t, found.fps)).collect();
        for (total, s) in totals.iter_mut().zip(&scores) {
            total.add(s);
        }
        rows.push((name, found.fps, scores));
    }
    if rows.is_empty() {
        bail!("no trial with annotated foot events among {} file(s)", files.len());
    }
    let text = if cmd.json {
        let row = |s: &FootScore| json!({"annotated": s.annotated, "matched": s.matched, "extra": s.extra, "found": s.found, "recall": s.recall(), "extra_rate": s.extra_rate(), "offsets": s.offsets});
        let per = |scores: &[FootScore]| -> serde_json::Value {
            tolerances
                .iter()
                .zip(scores)
                .map(|(t, s)| (t.to_string(), row(s)))
                .collect::<serde_json::Map<_, _>>()
                .into()
        };
        let trials: Vec<_> =
            rows.iter().map(|(n, fps, s)| json!({"file": n, "fps": fps, "tolerance_frames": per(s)})).collect();
        let mut t = serde_json::to_string_pretty(
            &json!({"options": opts, "trials": trials, "total": per(&totals), "skipped": skipped}),
        )?;
        t.push('\n');
        t
    } else {
        let mut t = String::from("trial\tHz");
        for tol in &tolerances {
            let _ = write!(t, "\twithin {tol}");
        }
        t.push_str("\textra (at the middle tolerance)\n");
        let mid = tolerances.len() / 2;
        let cells = |s: &[FootScore]| -> String {
            let mut c = String::new();
            for x in s {
                let _ = write!(c, "\t{}/{} ({:.0} %)", x.matched, x.annotated, 100.0 * x.recall());
            }
            let _ = write!(c, "\t{}/{} ({:.0} %)", s[mid].extra, s[mid].found, 100.0 * s[mid].extra_rate());
            c
        };
        for (n, fps, s) in &rows {
            let _ = writeln!(t, "{n}\t{fps}{}", cells(s));
        }
        let _ = writeln!(t, "all {} trials\t{}", rows.len(), cells(&totals));
        for s in &skipped {
            let _ = writeln!(t, "skipped (no annotated foot events): {s}");
        }
        t
    };
    print!("{text}");
    Ok(())
}
