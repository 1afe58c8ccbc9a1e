//! Tests of the BVH reader and writer.

use super::*;

const TWO: &str = "HIERARCHY\nROOT mixamorig:Hips\n{\n OFFSET 1 2 3\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
    JOINT mixamorig:Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\n\
    MOTION\nFrames: 2\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0\n5 6 7 90 0 0 0 0 90\n";

#[test]
fn names_kept_whole_and_positions_by_hand() {
    let b = parse(TWO).unwrap();
    assert_eq!(b.joints[0].name, "mixamorig:Hips");
    assert_eq!(b.joints[1].name, "mixamorig:Spine");
    assert_eq!(b.fps(), 30.0);
    let c = b.to_clip(true);
    assert_eq!(c.names, vec!["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine_End"]);
    // frame 0: position channels (0,0,0) replace the root offset
    let p = |f, i| c.point(f, i);
    assert_eq!(p(0, 0), [0.0, 0.0, 0.0]);
    assert_eq!(p(0, 1), [0.0, 10.0, 0.0]);
    assert_eq!(p(0, 2), [0.0, 15.0, 0.0]);
    // frame 1: root at (5,6,7) turned 90 deg about Z: +Y goes to -X.
    // The spine's own Z turn by 90 deg sends its End Site's +Y to -X in its parent's frame,
    // which the root turns again to -Y.
    let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    assert!(close(p(1, 1), [5.0 - 10.0, 6.0, 7.0]), "{:?}", p(1, 1));
    assert!(close(p(1, 2), [-5.0, 6.0 - 5.0, 7.0]), "{:?}", p(1, 2));
}

#[test]
fn written_file_parses_back_identically() {
    let b = parse(TWO).unwrap();
    let again = parse(&b.write(0..2)).unwrap();
    assert_eq!(again, b);
    let tail = parse(&b.write(1..2)).unwrap();
    assert_eq!(tail.motion, b.frame(1).to_vec());
}

#[test]
fn malformed_inputs_have_lines() {
    let cases: &[(&str, usize, &str)] = &[
        ("HIERARCHY\nROOT a\n{\n OFFSET 0 0 x\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n", 4, "expected a number"),
        (
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1\n",
            5,
            "unknown channel",
        ),
        (
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1\n",
            10,
            "truncated",
        ),
        (
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0\n1\n",
            9,
            "positive",
        ),
        (
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2\n",
            10,
            "has 2 values",
        ),
        (
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1\n",
            7,
            "expected 'ROOT'",
        ),
        (
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\nMOTION\nFrames: 1\nFrame Time: 0.1\n1\n",
            5,
            "end of the hierarchy",
        ),
    ];
    for (text, line, msg) in cases {
        let e = parse(text).unwrap_err();
        assert_eq!(e.line, Some(*line), "{text:?}: {}", e.message);
        assert!(e.message.contains(msg), "{text:?}: {}", e.message);
    }
}
