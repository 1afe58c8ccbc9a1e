//! A motion library in a game (issue 26): the folder `mocap-seg library export` writes,
//! loaded from its `database.json` as a [`MotionLibrary`] asset (its `motions.glb` loads as
//! Bevy's own glTF, its features are read whole). Clips are found by kind
//! ([`MotionLibrary::clips_of_kind`]) or by their matching features
//! ([`MotionLibrary::nearest`]), and [`PlayLibraryClip`] on a spawned scene of the GLB plays
//! one on its take's skeleton.

use crate::library::features::nearest_row;
use bevy::asset::{AssetLoader, LoadContext, io::Reader};
use bevy::gltf::Gltf;
use bevy::prelude::*;
use serde::Deserialize;
use std::ops::Range;

/// One clip of a [`MotionLibrary`] (a segment, or the loop in one).
#[derive(Clone, Debug, PartialEq, Reflect)]
pub struct LibraryClip {
    /// `<take>_<NN>_<kind>` or `<take>_<NN>_<kind>_loop`, the animation's name.
    pub name: String,
    /// The take it comes from (the GLB node its skeleton hangs under).
    pub take: String,
    /// Its kind in the library, if the library has kinds.
    pub kind: Option<usize>,
    /// The user's tags.
    pub tags: Vec<String>,
    /// Its automatic tags (`walk`, `forward`, `turn-left`, ...; see `library::query`).
    pub auto_tags: Vec<String>,
    /// What it is as locomotion (`None` in databases made before it was exported).
    pub locomotion: Option<crate::method::locomotion::Locomotion>,
    /// Whether it is a loop (plays over and over without a seam).
    pub looping: bool,
    /// Its animation's index in the GLB.
    pub animation: usize,
    /// Its length, seconds.
    pub duration: f32,
    /// Its rows of the feature matrix.
    pub rows: Range<usize>,
}

/// The exported library: its clips, the GLB that animates them, and their matching features.
#[derive(Asset, TypePath, Debug)]
pub struct MotionLibrary {
    /// Clips in the database's order.
    pub clips: Vec<LibraryClip>,
    /// The GLB (its animation `clip.animation` is the clip's).
    pub gltf: Handle<Gltf>,
    /// Feature rows per second of clip.
    pub rate: f64,
    /// Values per feature row.
    pub width: usize,
    /// The normalised feature rows, one after another.
    pub features: Vec<f32>,
    /// Each feature's mean and scale (a raw value `v` is stored as `(v - mean) / scale`).
    pub mean: Vec<f64>,
    /// See `mean`.
    pub scale: Vec<f64>,
}

/// A clip found by [`MotionLibrary::nearest`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// The clip.
    pub clip: usize,
    /// The time in it of the row found, seconds.
    pub time: f32,
    /// The squared distance of its row to the query (normalised features).
    pub distance: f32,
}

impl MotionLibrary {
    /// The clips of kind `kind`, with their indices.
    pub fn clips_of_kind(&self, kind: usize) -> impl Iterator<Item = (usize, &LibraryClip)> {
        self.clips.iter().enumerate().filter(move |(_, c)| c.kind == Some(kind))
    }

    /// The clips whose locomotion `keep` accepts, with their indices: for example every walk
    /// turning left faster than 20 degrees a second,
    /// `clips_where(|l| l.gait == Gait::Walk && l.turn_deg_s.is_some_and(|t| t > 20.0))`.
    /// Clips without locomotion are left out.
    pub fn clips_where(
        &self,
        keep: impl Fn(&crate::method::locomotion::Locomotion) -> bool,
    ) -> impl Iterator<Item = (usize, &LibraryClip)> {
        self.clips.iter().enumerate().filter(move |(_, c)| c.locomotion.as_ref().is_some_and(&keep))
    }

    /// The kinds of the library's clips, ascending.
    pub fn kinds(&self) -> Vec<usize> {
        let mut k: Vec<usize> = self.clips.iter().filter_map(|c| c.kind).collect();
        k.sort_unstable();
        k.dedup();
        k
    }

    /// The clip's animation, once the GLB has loaded.
    pub fn animation(&self, clip: usize, gltfs: &Assets<Gltf>) -> Option<Handle<AnimationClip>> {
        gltfs.get(&self.gltf)?.animations.get(self.clips.get(clip)?.animation).cloned()
    }

    /// Plays clip `clip` on `player` (the `AnimationPlayer` of its take in the GLB's scene),
    /// stopping what it played: looped when the clip is a loop. Returns the graph to insert
    /// on the player's entity (as `AnimationGraphHandle`) and the clip's node in it; `None`
    /// until the GLB has loaded, or for a clip the library does not have.
    pub fn play(
        &self,
        clip: usize,
        gltfs: &Assets<Gltf>,
        graphs: &mut Assets<AnimationGraph>,
        player: &mut AnimationPlayer,
    ) -> Option<(AnimationGraphHandle, AnimationNodeIndex)> {
        let (graph, node) = AnimationGraph::from_clip(self.animation(clip, gltfs)?);
        player.stop_all();
        let active = player.play(node);
        if self.clips[clip].looping {
            active.repeat();
        }
        Some((AnimationGraphHandle(graphs.add(graph)), node))
    }

    /// A feature row, normalised.
    pub fn row(&self, row: usize) -> &[f32] {
        &self.features[row * self.width..(row + 1) * self.width]
    }

    /// Normalises raw feature values (as `library::features` computes them) for a query.
    pub fn normalise(&self, raw: &[f64]) -> Vec<f32> {
        raw.iter().zip(self.mean.iter().zip(&self.scale)).map(|(v, (m, s))| ((v - m) / s) as f32).collect()
    }

    /// The row nearest `query` (normalised, `width` values) among the clips `keep` accepts:
    /// a brute-force search over every row (`None` when no clip is accepted, or when the
    /// query is not `width` values long).
    pub fn nearest(&self, query: &[f32], keep: impl Fn(&LibraryClip) -> bool) -> Option<Nearest> {
        if query.len() != self.width {
            return None;
        }
        let mut best: Option<Nearest> = None;
        for (k, c) in self.clips.iter().enumerate().filter(|(_, c)| keep(c)) {
            if let Some((r, d)) = nearest_row(&self.features, query, c.rows.clone())
                && best.is_none_or(|b| d < b.distance)
            {
                best = Some(Nearest { clip: k, time: (r - c.rows.start) as f32 / self.rate as f32, distance: d });
            }
        }
        best
    }
}

/// `database.json` as the loader reads it (the fields a game needs).
#[derive(Deserialize)]
struct Database {
    format: String,
    version: u32,
    glb: String,
    features: FeatureLayout,
    clips: Vec<ClipEntry>,
}

#[derive(Deserialize)]
struct FeatureLayout {
    file: String,
    rate: f64,
    rows: usize,
    width: usize,
    mean: Vec<f64>,
    scale: Vec<f64>,
}

#[derive(Deserialize)]
struct ClipEntry {
    name: String,
    source: String,
    #[serde(default)]
    take: Option<String>,
    animation: usize,
    kind: Option<usize>,
    #[serde(default)]
    tags: Vec<String>,
    #[serde(default)]
    auto_tags: Vec<String>,
    #[serde(default)]
    locomotion: Option<crate::method::locomotion::Locomotion>,
    #[serde(rename = "loop")]
    looping: bool,
    fps: f64,
    start_frame: usize,
    end_frame: usize,
    feature_rows: RowRange,
}

#[derive(Deserialize)]
struct RowRange {
    first: usize,
    count: usize,
}

/// Loads a [`MotionLibrary`] from the `database.json` of an export.
#[derive(Default, TypePath)]
pub struct MotionLibraryLoader;

/// Why a library could not be loaded (the message names the file).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct LibraryLoadError(String);

impl AssetLoader for MotionLibraryLoader {
    type Asset = MotionLibrary;
    type Settings = ();
    type Error = LibraryLoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _: &(),
        ctx: &mut LoadContext<'_>,
    ) -> Result<MotionLibrary, LibraryLoadError> {
        let path = ctx.path().clone();
        let err = |m: String| LibraryLoadError(format!("{path}: {m}"));
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await.map_err(|e| err(format!("cannot read: {e}")))?;
        let db: Database = serde_json::from_slice(&bytes).map_err(|e| err(format!("not a motion database: {e}")))?;
        if db.format != crate::library::export::DATABASE_FORMAT || db.version != 1 {
            return Err(err(format!("not a version 1 motion database (format '{}')", db.format)));
        }
        let f = &db.features;
        if f.mean.len() != f.width || f.scale.len() != f.width {
            return Err(err(format!("{} features but {} means and {} scales", f.width, f.mean.len(), f.scale.len())));
        }
        let file = path.resolve_embed_str(&f.file).map_err(|e| err(e.to_string()))?;
        let raw = ctx.read_asset_bytes(file.clone()).await.map_err(|e| err(format!("{file}: {e}")))?;
        // the file's own length decides what is read; the database's counts are checked against it
        if Some(raw.len()) != f.rows.checked_mul(f.width).and_then(|n| n.checked_mul(4)) {
            return Err(err(format!("{file} holds {} bytes, not {} rows of {} f32", raw.len(), f.rows, f.width)));
        }
        let features: Vec<f32> = raw.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let mut clips = Vec::with_capacity(db.clips.len());
        for c in db.clips {
            let rows = c.feature_rows.first..c.feature_rows.first.saturating_add(c.feature_rows.count);
            if rows.end > f.rows || !(c.fps.is_finite() && c.fps > 0.0) || c.end_frame < c.start_frame {
                return Err(err(format!("clip {} lies outside the features or has no frames", c.name)));
            }
            let frames = (c.end_frame - c.start_frame) as f64;
            // (the node name; older databases had none and named nodes by the file's stem)
            let take = c.take.unwrap_or_else(|| {
                std::path::Path::new(&c.source)
                    .file_stem()
                    .map_or_else(String::new, |s| s.to_string_lossy().to_string())
            });
            clips.push(LibraryClip {
                name: c.name,
                take,
                kind: c.kind,
                tags: c.tags,
                auto_tags: c.auto_tags,
                locomotion: c.locomotion,
                looping: c.looping,
                animation: c.animation,
                // a segment's animation ends at its last frame, a loop's on its first again
                duration: ((if c.looping { frames } else { (frames - 1.0).max(0.0) }) / c.fps) as f32,
                rows,
            });
        }
        let glb = path.resolve_embed_str(&db.glb).map_err(|e| err(e.to_string()))?;
        Ok(MotionLibrary {
            clips,
            gltf: ctx.load(glb),
            rate: f.rate,
            width: f.width,
            features,
            mean: f.mean.clone(),
            scale: f.scale.clone(),
        })
    }

    fn extensions(&self) -> &[&str] {
        &["json"]
    }
}

/// Plays clip `clip` of `library` on the scene of its GLB this entity spawned (a
/// `WorldAssetRoot` of the GLB's scene): on the `AnimationPlayer` of the clip's take, looped
/// when the clip is a loop. Change it to switch clips.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct PlayLibraryClip {
    /// The library.
    pub library: Handle<MotionLibrary>,
    /// The clip's index.
    pub clip: usize,
}

/// Where a [`PlayLibraryClip`] plays: the take's player, and the clip it plays.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct PlayingLibraryClip {
    /// The entity of the take's `AnimationPlayer`.
    pub player: Entity,
    /// The clip playing.
    pub clip: usize,
    /// Its node in the player's graph.
    pub node: AnimationNodeIndex,
}

/// Starts (or switches) the clips [`PlayLibraryClip`] asks for, once the library, its GLB
/// and the scene are in.
#[allow(clippy::too_many_arguments)]
pub fn play_library_clips(
    mut commands: Commands,
    q: Query<(Entity, &PlayLibraryClip, Option<&PlayingLibraryClip>)>,
    libraries: Res<Assets<MotionLibrary>>,
    // (an app without Bevy's glTF plugin has no GLBs to play)
    gltfs: Option<Res<Assets<Gltf>>>,
    children: Query<&Children>,
    names: Query<&Name>,
    mut players: Query<&mut AnimationPlayer>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
) {
    let Some(gltfs) = gltfs else { return };
    for (e, want, playing) in &q {
        // (a scene that finishes loading spawns its instance again: a new player to start)
        let still = |p: &PlayingLibraryClip| players.get(p.player).is_ok_and(|pl| pl.animation(p.node).is_some());
        if playing.is_some_and(|p| p.clip == want.clip && still(p)) {
            continue;
        }
        let Some(lib) = libraries.get(&want.library) else { continue };
        let Some(clip) = lib.clips.get(want.clip) else {
            warn_once!("{e}: the library has no clip {}", want.clip);
            continue;
        };
        // the take's node carries its player (Bevy's glTF loader puts one on each animated root)
        let Some(player) = children
            .iter_descendants(e)
            .find(|&c| players.contains(c) && names.get(c).is_ok_and(|n| n.as_str() == clip.take))
        else {
            continue;
        };
        let Ok(mut p) = players.get_mut(player) else { continue };
        let Some((graph, node)) = lib.play(want.clip, &gltfs, &mut graphs, &mut p) else { continue };
        commands.entity(player).insert(graph);
        commands.entity(e).insert(PlayingLibraryClip { player, clip: want.clip, node });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_row_is_the_brute_force_minimum() {
        let clip = |name: &str, kind, rows: Range<usize>| LibraryClip {
            name: name.into(),
            take: "t".into(),
            kind: Some(kind),
            tags: vec![],
            auto_tags: vec![],
            locomotion: None,
            looping: false,
            animation: 0,
            duration: 1.0,
            rows,
        };
        let width = 11; // lanes of 8 and a remainder
        let features: Vec<f32> = (0..6 * width).map(|i| ((i * 37) % 17) as f32 / 4.0).collect();
        let lib = MotionLibrary {
            clips: vec![clip("a", 0, 0..3), clip("b", 1, 3..6)],
            gltf: Handle::default(),
            rate: 10.0,
            width,
            features,
            mean: vec![0.0; width],
            scale: vec![1.0; width],
        };
        let q: Vec<f32> = lib.row(4).iter().map(|v| v + 0.01).collect();
        let n = lib.nearest(&q, |_| true).unwrap();
        assert_eq!((n.clip, n.time), (1, 0.1));
        let brute = |r: usize| lib.row(r).iter().zip(&q).map(|(a, b)| (a - b) * (a - b)).sum::<f32>();
        assert!((n.distance - brute(4)).abs() < 1e-6);
        // only kind 0: the best of rows 0..3
        let n = lib.nearest(&q, |c| c.kind == Some(0)).unwrap();
        let best = (0..3).min_by(|&a, &b| brute(a).total_cmp(&brute(b))).unwrap();
        assert_eq!(n.time, best as f32 / 10.0);
        assert_eq!(lib.nearest(&q[1..], |_| true), None, "a query of another width");
        assert_eq!(lib.clips_of_kind(1).map(|(k, _)| k).collect::<Vec<_>>(), vec![1]);
        assert_eq!(lib.kinds(), vec![0, 1]);
    }
}
