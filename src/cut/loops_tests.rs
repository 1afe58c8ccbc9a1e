use super::*;
use crate::cut::playable::play;
use crate::motion::Format;

/// Two markers walking +x at 1 unit a frame, bobbing up and down with period 4, Z up.
fn walker(frames: usize) -> LoopSource {
    let mut positions = Vec::new();
    for t in 0..frames {
        let z = [0.0, 1.0, 0.0, -1.0][t % 4];
        positions.extend([t as f64, 0.0, 10.0 + z, t as f64, 0.0, 20.0 + z]);
    }
    LoopSource::markers(Clip {
        names: vec!["a".into(), "b".into()],
        parents: vec![None, None],
        fps: 10.0,
        frames,
        positions,
        format: Format::Csv,
    })
}

#[test]
fn raw_frames_are_the_takes_own() {
    let s = walker(20);
    let p = play(&s, 4, 12, LoopClipOptions { raw: true, blend: None }).unwrap();
    assert_eq!(p.rows.len(), 8);
    for (i, r) in p.rows.iter().enumerate() {
        assert_eq!(&r[..], s.row(4 + i));
    }
    assert!(p.root_motion.is_none());
}

#[test]
fn by_default_the_travel_is_out_and_the_bob_stays() {
    let s = walker(20);
    let p = play(&s, 4, 12, LoopClipOptions { raw: false, blend: Some(0) }).unwrap();
    // the walker's x is 4 + i, its travel over the loop 8: it stays at x = 4
    for (i, r) in p.rows.iter().enumerate() {
        assert!((r[0] - 4.0).abs() < 1e-12 && (r[3] - 4.0).abs() < 1e-12, "frame {i}: {r:?}");
        assert_eq!(r[2], s.row(4 + i)[2], "the vertical bob is kept");
    }
    let m = p.root_motion.unwrap();
    // no hips: forward is the plane's first axis (x for Z up)
    assert!((m.forward - 1.0).abs() < 1e-12 && m.left.abs() < 1e-12 && m.turn_deg.abs() < 1e-12, "{m:?}");
    assert!((m.loop_forward - 8.0).abs() < 1e-12);
    // a whole number of bobs repeats exactly: the seam is a step like the others
    assert!(p.check.why().is_none(), "{:?}", p.check);
}

#[test]
fn an_ease_ends_on_the_frame_before_the_first() {
    let s = walker(20);
    let p = play(&s, 6, 14, LoopClipOptions { raw: false, blend: Some(3) }).unwrap();
    // untouched before the ease
    assert!((p.rows[4][0] - 6.0).abs() < 1e-12 && p.rows[4][2] == s.row(10)[2]);
    // the last frame is frame 5 in place (where the loop's first frame is, x = 6), the z of frame 5
    assert!((p.rows[7][0] - 6.0).abs() < 1e-12, "{:?}", p.rows[7]);
    assert!((p.rows[7][2] - s.row(5)[2]).abs() < 1e-12);
    // no room before the loop: the first frames come from after it instead
    let p = play(&s, 1, 9, LoopClipOptions { raw: false, blend: Some(2) }).unwrap();
    assert!((p.rows[0][0] - 1.0).abs() < 1e-12, "frame 9 in place is x = 1");
    assert_eq!(p.rows[2][2], s.row(3)[2]);
    let e = play(&s, 6, 14, LoopClipOptions { raw: false, blend: Some(5) }).unwrap_err();
    assert!(e.to_string().contains("longer than half the loop"), "{e}");
}

/// A skeleton turning at a constant rate while walking forward along an arc: aligned, its
/// root stays put and its heading stays the first one; the root motion is the arc's.
#[test]
fn a_turning_walk_is_turned_back_at_a_constant_rate() {
    let mut b = crate::motion::bvh::parse(
        "HIERARCHY\nROOT r\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
         JOINT LeftHip\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT LeftKnee\n  {\n   OFFSET 0 -1 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 -1 0\n   }\n  }\n }\n \
         JOINT RightHip\n {\n  OFFSET -1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT RightKnee\n  {\n   OFFSET 0 -1 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 -1 0\n   }\n  }\n }\n}\n\
         MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n",
    )
    .unwrap();
    // 3 degrees a frame left (about +Y), moving 0.5 a frame forward (+Z at yaw 0) along the arc
    let frames = 60;
    let (mut x, mut z) = (0.0f64, 0.0f64);
    b.frames = frames;
    b.motion.clear();
    for t in 0..frames {
        let yaw = 3.0 * t as f64;
        let swing = 20.0 * (t as f64 * std::f64::consts::TAU / 12.0).sin();
        let knee = swing.abs();
        b.motion.extend([x, 1.0 + 0.05 * swing.abs(), z, 0.0, 0.0, yaw, 0.0, swing, 0.0, 0.0, knee, 0.0]);
        b.motion.extend([0.0, -swing, 0.0, 0.0, knee, 0.0]);
        x += 0.5 * yaw.to_radians().sin();
        z += 0.5 * yaw.to_radians().cos();
    }
    let s = LoopSource::skeleton(b);
    let p = play(&s, 12, 36, LoopClipOptions { raw: false, blend: Some(0) }).unwrap();
    let m = p.root_motion.unwrap();
    assert!((m.turn_deg - 3.0).abs() < 1e-6 && (m.loop_turn_deg - 72.0).abs() < 1e-6, "{m:?}");
    assert!(m.left.abs() < 0.02 && (m.forward - 0.5).abs() < 0.02, "{m:?}");
    let pos = s.positions_of(&p.rows);
    for t in 0..p.rows.len() {
        let r = pos[t * 5];
        assert!((r[0] - pos[0][0]).abs() < 0.05 && (r[2] - pos[0][2]).abs() < 0.05, "frame {t}: root {r:?}");
        // the hips keep the first frame's heading
        let (l, rr) = (pos[t * 5 + 1], pos[t * 5 + 3]);
        let (l0, r0) = (pos[1], pos[3]);
        let a = (l[2] - rr[2]).atan2(l[0] - rr[0]) - (l0[2] - r0[2]).atan2(l0[0] - r0[0]);
        assert!(a.abs() < 1e-6, "frame {t}: turned {a}");
    }
    // the seam is a step like the others
    assert!(p.check.why().is_none(), "{:?}", p.check);
}

#[test]
fn angles_are_eased_the_short_way_round() {
    let mut b = crate::motion::bvh::parse(
        "HIERARCHY\nROOT r\n{\n OFFSET 0 0 0\n CHANNELS 4 Xposition Yposition Zposition Yrotation\n \
         End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0\n",
    )
    .unwrap();
    b.frames = 12;
    b.motion = (0..12)
        .flat_map(|t| {
            let a = 170.0 + 2.0 * t as f64;
            [0.0, 0.0, 0.0, if a > 180.0 { a - 360.0 } else { a }]
        })
        .collect();
    let s = LoopSource::skeleton(b);
    let mut row = s.row(8).to_vec();
    s.ease(&mut row, s.row(2), 0.5);
    // frame 8 (186 = -174) eased halfway to frame 2 (174): 180 or -180, never 0
    assert!((row[3].abs() - 180.0).abs() < 1e-9, "{row:?}");
}
