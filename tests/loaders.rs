//! Loaders and forward kinematics on the real files in `../shared/data`, checked against
//! hand calculations and physical invariants.
#![allow(clippy::needless_range_loop)]

mod common;

use bevy_mocap_seg::motion::{LoadOptions, asf, bvh, load};

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Rotation matrices by hand (column vectors), independent of glam.
fn rx(d: f64) -> [[f64; 3]; 3] {
    let (s, c) = d.to_radians().sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}
fn ry(d: f64) -> [[f64; 3]; 3] {
    let (s, c) = d.to_radians().sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}
fn rz(d: f64) -> [[f64; 3]; 3] {
    let (s, c) = d.to_radians().sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}
fn mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}
fn apply(m: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| m[i][k] * v[k]).sum())
}

#[test]
fn bvh_first_frame_matches_a_hand_calculation() {
    let Some(data) = common::shared_data("bvh_first_frame") else { return };
    let path = data.join("bvh/test_mocapbank.bvh");
    let b = bvh::read(&path).unwrap();
    assert_eq!((b.frames, b.joints.len(), b.fps()), (455, 19, 30.0));
    let clip = load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(clip.names[0], "Hips");
    // Hips: CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation,
    // frame 0 = -44.0003 93.5663 229.0256 -7.98 -20.33 -7.46
    let hips = [-44.0003, 93.5663, 229.0256];
    assert_eq!(clip.point(0, 0), hips);
    let r_hips = mul(mul(rz(-7.98), rx(-20.33)), ry(-7.46));
    // Chest: OFFSET -0.1728 10.2870 0.1254
    let off = apply(r_hips, [-0.1728, 10.2870, 0.1254]);
    let chest = [hips[0] + off[0], hips[1] + off[1], hips[2] + off[2]];
    assert!(dist(clip.point(0, 1), chest) < 1e-9, "{:?} vs {chest:?}", clip.point(0, 1));
    // Chest2 = Chest + R_hips * R_chest * OFFSET(0.3229 15.8173 -2.6440), chest = 5.71 17.50 -3.05
    let r_chest = mul(r_hips, mul(mul(rz(5.71), rx(17.50)), ry(-3.05)));
    let off = apply(r_chest, [0.3229, 15.8173, -2.6440]);
    let chest2 = [chest[0] + off[0], chest[1] + off[1], chest[2] + off[2]];
    assert!(dist(clip.point(0, 2), chest2) < 1e-9);
    // bone lengths are the offsets' lengths in every frame
    for f in [0, 100, 454] {
        for (i, j) in b.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                let len = dist(j.offset, [0.0; 3]);
                assert!((dist(clip.point(f, i), clip.point(f, p)) - len).abs() < 1e-9);
            }
        }
    }
    // End Sites as extra points
    let with_ends = load(&path, &LoadOptions { end_sites: true, ..Default::default() }).unwrap();
    assert_eq!(with_ends.points(), 19 + 5);
    assert!(with_ends.names.contains(&"LeftWrist_End".to_string()));
}

#[test]
fn amc_bone_lengths_match_the_asf_and_the_pose_is_physical() {
    let Some(data) = common::shared_data("amc_fk") else { return };
    let amc = data.join("cmu/86_01.amc");
    let skel = asf::read_asf(&data.join("cmu/86.asf")).unwrap();
    // the skeleton beside the file is found by the subject number
    let clip = load(&amc, &LoadOptions::default()).unwrap();
    assert_eq!((clip.points(), clip.fps), (31, 120.0));
    assert_eq!(clip.frames, 4579);
    let scale = skel.metres_per_unit();
    for f in (0..clip.frames).step_by(97) {
        for (i, b) in skel.bones.iter().enumerate() {
            let p = b.parent.map_or(0, |p| p + 1);
            let d = dist(clip.point(f, i + 1), clip.point(f, p));
            assert!((d - b.length * scale).abs() < 1e-9, "frame {f} bone {}: {d}", b.name);
        }
    }
    // a person: Y is up, the head is above the hips, and the lower foot touches a floor
    let idx = |n: &str| clip.names.iter().position(|x| x == n).unwrap();
    let (head, root, lt, rt) = (idx("head"), idx("root"), idx("ltoes"), idx("rtoes"));
    let mut floor = Vec::new();
    let mut above = Vec::new();
    for f in 0..clip.frames {
        above.push(clip.point(f, head)[1] - clip.point(f, root)[1]);
        floor.push(clip.point(f, lt)[1].min(clip.point(f, rt)[1]));
    }
    // upright: head about 0.6 m above the pelvis when standing, above it nearly always
    // (the take has crouches and bends)
    above.sort_by(f64::total_cmp);
    let median = above[above.len() / 2];
    assert!((0.5..0.7).contains(&median), "head above root: median {median}");
    assert!(above[above.len() / 100] > 0.1, "head below the pelvis in over 1% of frames");
    floor.sort_by(f64::total_cmp);
    let (p10, p50) = (floor[floor.len() / 10], floor[floor.len() / 2]);
    assert!(p50 - p10 < 0.1, "floor contact varies: p10 {p10} p50 {p50}");
    // the body is about 1.6-1.9 m tall standing (head end to floor, first frame)
    let height = clip.point(0, head)[1] - p10;
    assert!((1.4..1.9).contains(&height), "height {height}");
}

fn transpose(m: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[j][i]))
}

/// Euler angles (degrees) about x, then y, then z (static axes): `Rz * Ry * Rx`.
fn euler_xyz(a: [f64; 3]) -> [[f64; 3]; 3] {
    mul(rz(a[2]), mul(ry(a[1]), rx(a[0])))
}

#[test]
fn amc_positions_match_a_matrix_reimplementation_of_the_acclaim_formulas() {
    // A second implementation, with 3x3 matrices written out here, of the formulas the
    // reference AMC readers use: M_bone = M_parent C L C^-1, end = parent_end +
    // length * M_bone * direction; C from the ASF axis, L from the AMC dofs.
    let Some(data) = common::shared_data("amc_matrix_fk") else { return };
    let skel = asf::read_asf(&data.join("cmu/86.asf")).unwrap();
    let text = std::fs::read_to_string(data.join("cmu/86_09.amc")).unwrap();
    let amc = skel.parse_amc(&text).unwrap();
    let clip = skel.to_clip(&amc, 120.0);
    let scale = skel.metres_per_unit();
    for b in &skel.bones {
        assert_eq!(b.axis_order, [0, 1, 2], "CMU axes are XYZ");
    }
    for f in (0..amc.frames).step_by(53) {
        let row = &amc.values[f * amc.stride..(f + 1) * amc.stride];
        // root: TX TY TZ RX RY RZ
        let root_pos = [row[0] * scale, row[1] * scale, row[2] * scale];
        let root_m = euler_xyz([row[3], row[4], row[5]]);
        let mut mats = vec![[[0.0; 3]; 3]; skel.bones.len()];
        let mut ends = vec![[0.0; 3]; skel.bones.len()];
        let mut done = vec![false; skel.bones.len()];
        let mut at = 6;
        let mut firsts = Vec::new();
        for b in &skel.bones {
            firsts.push(at);
            at += b.dof.len();
        }
        while done.iter().any(|d| !d) {
            for (i, b) in skel.bones.iter().enumerate() {
                if done[i] || b.parent.is_some_and(|p| !done[p]) {
                    continue;
                }
                let (pm, pe) = b.parent.map_or((root_m, root_pos), |p| (mats[p], ends[p]));
                let c = euler_xyz(b.axis);
                let mut angles = [0.0; 3];
                for (k, d) in b.dof.iter().enumerate() {
                    angles[["rx", "ry", "rz"].iter().position(|n| *n == d.name()).unwrap()] = row[firsts[i] + k];
                }
                let m = mul(mul(mul(pm, c), euler_xyz(angles)), transpose(c));
                let v = apply(m, b.direction);
                let l = b.length * scale;
                mats[i] = m;
                ends[i] = [pe[0] + l * v[0], pe[1] + l * v[1], pe[2] + l * v[2]];
                done[i] = true;
            }
        }
        assert!(dist(clip.point(f, 0), root_pos) < 1e-12);
        for i in 0..skel.bones.len() {
            let d = dist(clip.point(f, i + 1), ends[i]);
            assert!(d < 1e-9, "frame {f} bone {}: off by {d} m", skel.bones[i].name);
        }
    }
}

#[test]
fn gltf_rest_pose_agrees_with_the_inverse_bind_matrices() {
    // In the bind pose, joint_world * inverse_bind is the same matrix (the mesh's bind
    // transform) for every joint: a check of the node hierarchy walk against data the
    // exporter computed independently.
    let Some(data) = common::shared_data("gltf_bind_pose") else { return };
    // (RobotExpressive's nodes rest in a pose that is not its bind pose, so it cannot be
    // checked this way; its joint count is still checked.)
    let robot = bevy_mocap_seg::motion::gltf::read(&data.join("gltf/RobotExpressive.glb")).unwrap();
    assert_eq!((robot.joints.len(), robot.animations.len()), (43, 14));
    for (file, joints) in [("Fox.glb", 24), ("CesiumMan.glb", 19)] {
        let rig = bevy_mocap_seg::motion::gltf::read(&data.join("gltf").join(file)).unwrap();
        assert_eq!(rig.joints.len(), joints, "{file}");
        let rest = rig.rest_joint_matrices();
        let first = rest[0] * rig.inverse_bind[0];
        let mut worst = 0.0f64;
        for (w, ibm) in rest.iter().zip(&rig.inverse_bind) {
            let m = *w * *ibm;
            let diff = (m - first).to_cols_array().iter().map(|v| v.abs()).fold(0.0, f64::max);
            worst = worst.max(diff / first.to_cols_array().iter().map(|v| v.abs()).fold(0.0, f64::max));
        }
        eprintln!("{file}: worst relative difference {worst:e}");
        assert!(worst < 1e-4, "{file}: rest pose is not the bind pose ({worst})");
    }
}

#[test]
fn gltf_animation_samples_hit_the_keys() {
    let Some(data) = common::shared_data("gltf_keys") else { return };
    let path = data.join("gltf/Fox.glb");
    let rig = bevy_mocap_seg::motion::gltf::read(&path).unwrap();
    let names: Vec<_> = rig.animations.iter().map(|a| a.name.clone().unwrap_or_default()).collect();
    assert_eq!(names, vec!["Survey", "Walk", "Run"]);
    let walk = load(
        &path,
        &LoadOptions { animation: Some("Walk".parse().unwrap()), source_fps: Some(30.0), ..Default::default() },
    )
    .unwrap();
    let by_index = load(
        &path,
        &LoadOptions { animation: Some("1".parse().unwrap()), source_fps: Some(30.0), ..Default::default() },
    )
    .unwrap();
    assert_eq!(walk, by_index);
    let dur = rig.animations[1].duration;
    assert_eq!(walk.frames, bevy_mocap_seg::motion::gltf::frames_at(dur, 30.0));
    assert!((walk.frames - 1) as f64 / 30.0 <= dur + 1e-4);
    // joints move in the walk, and the sampled positions are finite
    assert!(walk.positions.iter().all(|v| v.is_finite()));
    let moved = (0..walk.points()).filter(|&p| dist(walk.point(0, p), walk.point(walk.frames / 2, p)) > 1e-3).count();
    assert!(moved > walk.points() / 2, "only {moved} joints move");
    // errors name the choices
    let e = load(&path, &LoadOptions { animation: Some("Dance".parse().unwrap()), ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("Survey") && e.to_string().contains("Fox.glb"), "{e}");
}

#[test]
fn local_transforms_compose_back_to_the_world_positions() {
    let Some(data) = common::shared_data("local_transforms") else { return };
    let bvh = bvh::read(&data.join("bvh/test_mocapbank.bvh")).unwrap().posed(true);
    let skel = asf::read_asf(&data.join("cmu/86.asf")).unwrap();
    let amc = skel.parse_amc(&std::fs::read_to_string(data.join("cmu/86_01.amc")).unwrap()).unwrap();
    let amc = skel.posed(&amc, 120.0);
    for posed in [bvh, amc] {
        let clip = posed.to_clip();
        let n = posed.points();
        for f in [0, posed.frames / 2, posed.frames - 1] {
            // compose parent * local along the chain, in the order parents are resolved
            let mut world: Vec<Option<(glam::DVec3, glam::DQuat)>> = vec![None; n];
            while world.iter().any(Option::is_none) {
                for p in 0..n {
                    if world[p].is_some() {
                        continue;
                    }
                    let (t, r) = posed.local(f, p);
                    world[p] = match posed.parents[p] {
                        None => Some((t, r)),
                        Some(q) => world[q].map(|(pt, pr)| (pt + pr * t, pr * r)),
                    };
                }
            }
            for (p, w) in world.iter().enumerate() {
                let got = w.unwrap().0.to_array();
                assert!(dist(got, clip.point(f, p)) < 1e-9, "{:?} frame {f} point {p}", posed.format);
            }
        }
    }
}

/// The registry's two roads into a file give the same motion: from a path, and from bytes
/// already in memory (as the Bevy asset loader has them, with the AMC's skeleton beside).
/// A file whose extension names no format is read by its signature, and one whose content
/// is another format's is refused with both names.
#[test]
fn the_registry_reads_bytes_as_it_reads_files_and_knows_files_by_their_signature() {
    use bevy_mocap_seg::motion::{Companion, Format, Motion};
    let Some(data) = common::shared_data("registry_bytes") else { return };
    let files = [
        "bvh/test_mocapbank.bvh",
        "cmu/86_09.amc",
        "gltf/CesiumMan.glb",
        "mendoza/man_heaven_six.tsv",
        "c3d/gait-pig.c3d",
        "fbx/samba_dancing.fbx",
    ];
    // equal to the bit: marker gaps are NaN, which `==` would call unequal
    let bits = |c: &bevy_mocap_seg::motion::Clip| {
        (c.names.clone(), c.fps, c.frames, c.positions.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
    };
    let opts = LoadOptions::default();
    let dir = std::env::temp_dir().join(format!("mocap-seg-registry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for file in files {
        let path = data.join(file);
        let read = Motion::read(&path, &opts).unwrap();
        assert_eq!(read.format, Format::from_path(&path).unwrap());
        let companion = (read.format == Format::Amc).then(|| {
            let asf = asf::find_skeleton(&path).unwrap();
            Companion { bytes: std::fs::read(&asf).unwrap(), path: asf }
        });
        let bytes = Motion::from_bytes(&path, std::fs::read(&path).unwrap(), companion, &opts).unwrap();
        let clip = read.clip();
        assert!(clip.frames > 0, "{file}");
        assert!(bits(&bytes.clip()) == bits(&clip), "{file}: bytes and path give one clip");
        assert!(bytes.posed() == read.posed(), "{file}: bytes and path give one skeleton");
        assert!(bits(&load(&path, &opts).unwrap()) == bits(&clip), "{file}: `load` is the same road");
        // a skeleton's posed points are the clip the segmenter reads
        if !read.format.is_markers() {
            assert!(read.posed().to_clip() == clip, "{file}: the posed skeleton's points are the clip");
        }
        // renamed to an extension no format has: found by its signature, where it has one
        if read.format.spec().magic.is_some() {
            let renamed = dir.join("take.dat");
            std::fs::copy(&path, &renamed).unwrap();
            let m = Motion::read(&renamed, &opts).unwrap_or_else(|e| panic!("{file} as .dat: {e}"));
            assert!(m.format == read.format && bits(&m.clip()) == bits(&clip), "{file} as .dat");
        }
    }
    // a GLB named .bvh is refused with both formats named
    let wrong = dir.join("fox.bvh");
    std::fs::copy(data.join("gltf/Fox.glb"), &wrong).unwrap();
    let e = Motion::read(&wrong, &opts).unwrap_err().to_string();
    assert!(e.contains("fox.bvh") && e.contains("glTF/GLB") && e.contains("BVH"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
