//! BVH, AMC, FBX and C3D files as Bevy assets (C3D markers become parentless joints that
//! only move): a [`MotionAsset`] holds the posed skeleton (for
//! spawning and for offline segmentation) and, as the labeled sub-asset `"clip"`, an
//! [`AnimationClip`] with a rotation and a translation curve per joint, so the motion plays
//! with Bevy's own `AnimationPlayer`.

use crate::motion::skeleton::PosedSkeleton;
use crate::motion::{ParseError, asf, bvh, c3d, text};
use bevy::animation::{AnimationTargetId, animated_field, prelude::AnimatableCurve};
use bevy::asset::{AssetLoader, LoadContext, io::Reader};
use bevy::math::curve::{Interval, SampleAutoCurve};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};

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

/// Loads `.bvh`, `.amc` (with its `.asf`), `.fbx` and `.c3d`.
#[derive(Default, TypePath)]
pub struct MotionAssetLoader;

/// Why a motion asset failed to load; the message names the file and line.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct MotionLoadError(pub String);

fn fail(path: &str, e: ParseError) -> MotionLoadError {
    MotionLoadError(match e.line {
        Some(l) => format!("{path}:{l}: {}", e.message),
        None => format!("{path}: {}", e.message),
    })
}

impl AssetLoader for MotionAssetLoader {
    type Asset = MotionAsset;
    type Settings = MotionLoaderSettings;
    type Error = MotionLoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &Self::Settings,
        ctx: &mut LoadContext<'_>,
    ) -> Result<Self::Asset, Self::Error> {
        let path = ctx.path().clone();
        let name = path.to_string();
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await.map_err(|e| MotionLoadError(format!("{name}: cannot read: {e}")))?;
        let ext = path.path().extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let whole = |m: String| MotionLoadError(format!("{name}: {m}"));
        let text = || text::text_from_bytes(&bytes).map_err(|e| fail(&name, e));
        let skeleton = match ext.as_str() {
            "bvh" => bvh::parse(&text()?).map_err(|e| fail(&name, e))?.posed(settings.end_sites),
            "c3d" => PosedSkeleton::from_markers(&c3d::parse(&bytes, settings.fps).map_err(whole)?),
            #[cfg(feature = "fbx")]
            "fbx" => {
                let choice = settings.animation.as_deref().map(|a| a.parse().expect("infallible"));
                crate::motion::fbx::FbxScene::parse(&bytes)
                    .and_then(|s| s.posed(choice.as_ref(), settings.fps))
                    .map_err(whole)?
            }
            "amc" => {
                let asf_path = match &settings.skeleton {
                    Some(s) => path.resolve_embed_str(s).map_err(|e| MotionLoadError(format!("{name}: {e}")))?,
                    None => {
                        let stem = path.path().file_stem().and_then(|s| s.to_str()).unwrap_or("");
                        let subject = stem.split_once('_').map_or(stem, |(s, _)| s);
                        path.resolve_embed_str(&format!("{subject}.asf"))
                            .map_err(|e| MotionLoadError(format!("{name}: {e}")))?
                    }
                };
                let asf_bytes = ctx
                    .read_asset_bytes(asf_path.clone())
                    .await
                    .map_err(|e| MotionLoadError(format!("{name}: cannot read its skeleton {asf_path}: {e}")))?;
                let asf_text = text::text_from_bytes(&asf_bytes).map_err(|e| fail(&asf_path.to_string(), e))?;
                let skel = asf::parse_asf(&asf_text).map_err(|e| fail(&asf_path.to_string(), e))?;
                let amc = skel.parse_amc(&text()?).map_err(|e| fail(&name, e))?;
                skel.posed(&amc, settings.fps.unwrap_or(asf::CMU_FPS))
            }
            other => return Err(MotionLoadError(format!("{name}: not a motion file (.{other})"))),
        };
        let (clip, targets, duration) = build_clip(&skeleton);
        let clip = ctx.add_labeled_asset("clip", clip);
        Ok(MotionAsset { skeleton, clip, targets, duration })
    }

    fn extensions(&self) -> &[&str] {
        if cfg!(feature = "fbx") { &["bvh", "amc", "c3d", "fbx"] } else { &["bvh", "amc", "c3d"] }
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
