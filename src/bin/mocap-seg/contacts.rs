//! `mocap-seg contacts`: when each foot is on the ground, and its Foot Strike and Foot Off.

use crate::args::InputArgs;
use anyhow::{Context, Result};
use bevy_mocap_seg::analysis::feet::foot_contacts;
use bevy_mocap_seg::method::contacts::FootOptions;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ContactsCmd {
    #[command(flatten)]
    input: InputArgs,
    /// The feet's points, comma-separated names or glob patterns, each on the side its name
    /// gives (`LHEE,LTOE,RHEE,RTOE`) [default: every point named like a foot's: heel, toe,
    /// ankle, foot, with L/R or Left/Right]
    #[arg(long, value_name = "LIST")]
    feet: Option<String>,
    /// Fastest a foot on the ground moves, body heights per second.
    #[arg(long, default_value_t = FootOptions::default().speed)]
    contact_speed: f64,
    /// Highest a foot on the ground is above its lowest position, body heights.
    #[arg(long, default_value_t = FootOptions::default().height)]
    contact_height: f64,
    /// Shortest contact or lift kept, seconds.
    #[arg(long, default_value_t = FootOptions::default().min_seconds)]
    min_contact: f64,
    /// Write to this file instead of standard output (never overwrites without --force).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

pub fn contacts(cmd: &ContactsCmd) -> Result<()> {
    let clip = cmd.input.load()?;
    let opts = FootOptions { speed: cmd.contact_speed, height: cmd.contact_height, min_seconds: cmd.min_contact };
    let found = foot_contacts(&clip, cmd.feet.as_deref(), &opts)
        .map_err(anyhow::Error::msg)
        .with_context(|| cmd.input.file.display().to_string())?;
    let mut text = serde_json::to_string_pretty(&found)?;
    text.push('\n');
    crate::write_output(cmd.output.as_deref(), cmd.force, &text)
}
