//! Motion files as Bevy assets, every format of the registry but glTF (marker captures
//! become parentless joints that only move): a [`MotionAsset`] holds the posed skeleton (for
//! spawning and for offline segmentation) and, as the labeled sub-asset `"clip"`, an
//! [`AnimationClip`] with a rotation and a translation curve per joint, so the motion plays
//! with Bevy's own `AnimationPlayer`.

use crate::motion::read::{self, Companion, Motion};
use crate::motion::skeleton::PosedSkeleton;
use crate::motion::{FORMATS, Format, LoadError, LoadOptions};
use bevy::animation::{AnimationTargetId, animated_field, prelude::AnimatableCurve};
use bevy::asset::{AssetLoader, LoadContext, io::Reader};
use bevy::math::curve::{Interval, SampleAutoCurve};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A motion file loaded as an asset.
#[derive(Asset, TypePath, Debug)]
pub struct MotionAsset {
    /// The skeleton posed at every source frame (f64, source units).
    pub skeleton: PosedSkeleton,
    /// The animation clip (also the labeled sub-asset `"clip"`).
    pub clip: Handle<AnimationClip>,
    /// Animation target id of every point, from the path of names root to point.
    pub targets: Vec<AnimationTargetId>,
    /// Clip duration in seconds.
    pub duration: f32,
}

/// Loader settings (`.meta` files can set them).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MotionLoaderSettings {
    /// BVH: add End Sites as points.
    pub end_sites: bool,
    /// AMC: the skeleton file, relative to the AMC (default: found beside it as the CLI does).
    pub skeleton: Option<String>,
    /// AMC: frame rate (default 120, CMU's); FBX and C3D: the rate to use instead of the
    /// file's.
    pub fps: Option<f64>,
    /// FBX: the animation stack, by name or index (default: the first that moves).
    pub animation: Option<String>,
}

/// Loads every motion format of the registry but glTF (which Bevy's own loader reads):
/// through [`Motion::from_bytes`], the one reader the CLI and the viewer use too.
#[derive(Default, TypePath)]
pub struct MotionAssetLoader;

/// The extensions the loader registers: the registry's, but glTF's, in this build.
fn loader_extensions() -> &'static [&'static str] {
    static EXTENSIONS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    EXTENSIONS.get_or_init(|| {
        FORMATS
            .iter()
            .filter(|s| s.format != Format::Gltf && s.format.available())
            .flat_map(|s| s.extensions.iter().copied())
            .collect()
    })
}

impl AssetLoader for MotionAssetLoader {
    type Asset = MotionAsset;
    type Settings = MotionLoaderSettings;
    type Error = LoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &Self::Settings,
        ctx: &mut LoadContext<'_>,
    ) -> Result<Self::Asset, Self::Error> {
        let path = ctx.path().clone();
        let file = PathBuf::from(path.to_string());
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await.map_err(|e| LoadError::new(&file, format!("cannot read: {e}")))?;
        let opts = LoadOptions {
            skeleton: None,
            animation: settings.animation.as_deref().map(|a| a.parse().expect("infallible")),
            source_fps: settings.fps,
            end_sites: settings.end_sites,
        };
        // the second file a format needs (AMC's skeleton): the one the settings name, else
        // the first of the names the CLI looks for beside it
        let mut companion = None;
        if let Some(format) = Format::from_path(path.path()) {
            let names = match &settings.skeleton {
                Some(s) if format.spec().companion.is_some() => vec![s.clone()],
                _ => read::companion_names(format, path.path()),
            };
            for name in &names {
                let other = path.resolve_embed_str(name).map_err(|e| LoadError::new(&file, e.to_string()))?;
                if let Ok(b) = ctx.read_asset_bytes(other.clone()).await {
                    companion = Some(Companion { path: PathBuf::from(other.to_string()), bytes: b });
                    break;
                }
            }
            if companion.is_none() && !names.is_empty() {
                let looked = names.join(", ");
                return Err(LoadError::new(&file, format!("cannot read its skeleton (looked for {looked})")));
            }
        }
        let skeleton = Motion::from_bytes(&file, bytes, companion, &opts)?.posed();
        let (clip, targets, duration) = build_clip(&skeleton);
        let clip = ctx.add_labeled_asset("clip", clip);
        Ok(MotionAsset { skeleton, clip, targets, duration })
    }

    fn extensions(&self) -> &[&str] {
        loader_extensions()
    }
}

/// Names from the root down to point `p`.
pub(crate) fn name_path(s: &PosedSkeleton, p: usize) -> Vec<&str> {
    let mut chain = vec![s.names[p].as_str()];
    let mut q = s.parents[p];
    while let Some(i) = q {
        chain.push(s.names[i].as_str());
        q = s.parents[i];
    }
    chain.reverse();
    chain
}

/// An animation clip playing a posed skeleton: per point a translation and a rotation
/// curve of local transforms, sampled evenly at the source rate.
pub fn build_clip(s: &PosedSkeleton) -> (AnimationClip, Vec<AnimationTargetId>, f32) {
    let mut clip = AnimationClip::default();
    let frames = s.frames.max(1);
    // an even curve needs two samples: a one-frame clip holds its pose for one frame time
    let duration = ((frames.max(2) - 1) as f64 / s.fps) as f32;
    let domain = Interval::new(0.0, duration).expect("positive duration");
    let mut targets = Vec::with_capacity(s.points());
    for p in 0..s.points() {
        let target = AnimationTargetId::from_iter(name_path(s, p));
        targets.push(target);
        let (mut ts, mut rs): (Vec<Vec3>, Vec<Quat>) = (0..frames)
            .map(|f| {
                let (t, r) = s.local(f, p);
                (t.as_vec3(), r.as_quat())
            })
            .unzip();
        if frames == 1 {
            ts.push(ts[0]);
            rs.push(rs[0]);
        }
        let tc = SampleAutoCurve::new(domain, ts).expect("two or more samples");
        let rc = SampleAutoCurve::new(domain, rs).expect("two or more samples");
        clip.add_curve_to_target(target, AnimatableCurve::new(animated_field!(Transform::translation), tc));
        clip.add_curve_to_target(target, AnimatableCurve::new(animated_field!(Transform::rotation), rc));
    }
    clip.set_duration(duration);
    (clip, targets, duration)
}
