//! The VMC protocol (Virtual Motion Capture: OSC over UDP, as VSeeFace, XR Animator, SlimeVR
//! and Warudo send it) to position frames. A sender sends, each frame, one OSC bundle of
//! `/VMC/Ext/Root/Pos` (the avatar's root) and `/VMC/Ext/Bone/Pos` messages (each a Unity
//! humanoid bone's position and rotation relative to its parent bone), and may send
//! `/VMC/Ext/T` (its clock, seconds). Forward kinematics down the humanoid hierarchy gives
//! every bone's world position.
//!
//! Conventions: Unity's axes are left-handed (y up, z forward, metres); positions come out
//! right-handed with x negated, as glTF importers of Unity avatars do. The bones of the
//! first frame are the skeleton; a bone's parent is its nearest humanoid ancestor among
//! them (an avatar without `UpperChest` hangs `Neck` from `Chest`, as its sender does). A
//! bundle is a frame; messages sent outside bundles are gathered until a bone comes again.
//! Root scale and offset arguments (VMC 2.1) are not applied.

use glam::{DQuat, DVec3};
use rosc::{OscPacket, OscType};

/// Unity's humanoid bones (`HumanBodyBones`) with their parent bones.
pub const HUMANOID: [(&str, Option<&str>); 55] = {
    const fn b(name: &'static str, parent: &'static str) -> (&'static str, Option<&'static str>) {
        (name, Some(parent))
    }
    [
        ("Hips", None),
        b("LeftUpperLeg", "Hips"),
        b("RightUpperLeg", "Hips"),
        b("LeftLowerLeg", "LeftUpperLeg"),
        b("RightLowerLeg", "RightUpperLeg"),
        b("LeftFoot", "LeftLowerLeg"),
        b("RightFoot", "RightLowerLeg"),
        b("Spine", "Hips"),
        b("Chest", "Spine"),
        b("UpperChest", "Chest"),
        b("Neck", "UpperChest"),
        b("Head", "Neck"),
        b("LeftShoulder", "UpperChest"),
        b("RightShoulder", "UpperChest"),
        b("LeftUpperArm", "LeftShoulder"),
        b("RightUpperArm", "RightShoulder"),
        b("LeftLowerArm", "LeftUpperArm"),
        b("RightLowerArm", "RightUpperArm"),
        b("LeftHand", "LeftLowerArm"),
        b("RightHand", "RightLowerArm"),
        b("LeftToes", "LeftFoot"),
        b("RightToes", "RightFoot"),
        b("LeftEye", "Head"),
        b("RightEye", "Head"),
        b("Jaw", "Head"),
        b("LeftThumbProximal", "LeftHand"),
        b("LeftThumbIntermediate", "LeftThumbProximal"),
        b("LeftThumbDistal", "LeftThumbIntermediate"),
        b("LeftIndexProximal", "LeftHand"),
        b("LeftIndexIntermediate", "LeftIndexProximal"),
        b("LeftIndexDistal", "LeftIndexIntermediate"),
        b("LeftMiddleProximal", "LeftHand"),
        b("LeftMiddleIntermediate", "LeftMiddleProximal"),
        b("LeftMiddleDistal", "LeftMiddleIntermediate"),
        b("LeftRingProximal", "LeftHand"),
        b("LeftRingIntermediate", "LeftRingProximal"),
        b("LeftRingDistal", "LeftRingIntermediate"),
        b("LeftLittleProximal", "LeftHand"),
        b("LeftLittleIntermediate", "LeftLittleProximal"),
        b("LeftLittleDistal", "LeftLittleIntermediate"),
        b("RightThumbProximal", "RightHand"),
        b("RightThumbIntermediate", "RightThumbProximal"),
        b("RightThumbDistal", "RightThumbIntermediate"),
        b("RightIndexProximal", "RightHand"),
        b("RightIndexIntermediate", "RightIndexProximal"),
        b("RightIndexDistal", "RightIndexIntermediate"),
        b("RightMiddleProximal", "RightHand"),
        b("RightMiddleIntermediate", "RightMiddleProximal"),
        b("RightMiddleDistal", "RightMiddleIntermediate"),
        b("RightRingProximal", "RightHand"),
        b("RightRingIntermediate", "RightRingProximal"),
        b("RightRingDistal", "RightRingIntermediate"),
        b("RightLittleProximal", "RightHand"),
        b("RightLittleIntermediate", "RightLittleProximal"),
        b("RightLittleDistal", "RightLittleIntermediate"),
    ]
};

/// Bundles nested deeper than this are refused before they are decoded.
const MAX_NESTING: usize = 8;

fn humanoid_index(name: &str) -> Option<usize> {
    HUMANOID.iter().position(|(n, _)| *n == name)
}

/// A frame of the skeleton's bones.
#[derive(Clone, Debug, PartialEq)]
pub struct VmcFrame {
    /// The sender's clock (`/VMC/Ext/T`), if the frame carried it.
    pub time: Option<f64>,
    /// World positions of [`VmcDecoder::names`]' bones, `3 * bones` values (NaN where a
    /// bone's pose was not finite).
    pub positions: Vec<f64>,
}

/// What one packet gave.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PacketOutcome {
    /// Frames completed by it (usually one: its bundle).
    pub frames: Vec<VmcFrame>,
    /// Messages in it that could not be used, each a one-line reason.
    pub faults: Vec<String>,
}

type Pose = (DVec3, DQuat);

/// Decodes one sender's VMC packets into frames.
#[derive(Default)]
pub struct VmcDecoder {
    root: Option<Pose>,
    /// Each humanoid bone's last local pose.
    local: Vec<Option<Pose>>,
    /// Bones set since the last frame, and whether they came outside a bundle.
    fresh: Vec<bool>,
    loose: bool,
    time: Option<f64>,
    /// The skeleton: humanoid indices and parents, fixed by the first frame.
    bones: Vec<usize>,
    parents: Vec<Option<usize>>,
    world: Vec<Pose>,
    /// Unknown bone names already reported.
    unknown: Vec<String>,
}

impl VmcDecoder {
    /// A decoder with no skeleton yet.
    pub fn new() -> Self {
        VmcDecoder { local: vec![None; HUMANOID.len()], fresh: vec![false; HUMANOID.len()], ..Default::default() }
    }

    /// The skeleton's bone names (empty before the first frame).
    pub fn names(&self) -> Vec<String> {
        self.bones.iter().map(|&b| HUMANOID[b].0.to_string()).collect()
    }

    /// The skeleton's parents, as indices into [`names`](Self::names).
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// Takes one UDP datagram. `Err` when it is not OSC at all (the stream goes on).
    pub fn packet(&mut self, bytes: &[u8]) -> Result<PacketOutcome, String> {
        check_nesting(bytes)?;
        let (_, packet) = rosc::decoder::decode_udp(bytes).map_err(|e| format!("not an OSC packet ({e})"))?;
        let mut out = PacketOutcome::default();
        match packet {
            OscPacket::Message(m) => {
                self.loose = true;
                self.message(&m.addr, &m.args, &mut out);
            }
            OscPacket::Bundle(b) => {
                self.bundle(b.content, &mut out);
                if self.fresh.iter().any(|&f| f) {
                    self.complete(&mut out);
                }
            }
        }
        Ok(out)
    }

    fn bundle(&mut self, content: Vec<OscPacket>, out: &mut PacketOutcome) {
        for p in content {
            match p {
                OscPacket::Message(m) => self.message(&m.addr, &m.args, out),
                OscPacket::Bundle(b) => self.bundle(b.content, out),
            }
        }
    }

    fn message(&mut self, addr: &str, args: &[OscType], out: &mut PacketOutcome) {
        match addr {
            "/VMC/Ext/Root/Pos" | "/VMC/Ext/Bone/Pos" => {
                let Some(pose) = pose_args(args) else {
                    out.faults.push(format!("{addr}: expected a name and 7 numbers, skipped"));
                    return;
                };
                if addr == "/VMC/Ext/Root/Pos" {
                    self.root = Some(pose.1);
                    return;
                }
                let Some(i) = humanoid_index(&pose.0) else {
                    if self.unknown.len() < 64 && !self.unknown.contains(&pose.0) {
                        out.faults.push(format!("bone '{}' is not a Unity humanoid bone, ignored", short(&pose.0)));
                        self.unknown.push(pose.0);
                    }
                    return;
                };
                // outside a bundle, a bone that comes again starts the next frame
                if self.loose && self.fresh[i] {
                    self.complete(out);
                }
                self.local[i] = Some(pose.1);
                self.fresh[i] = true;
            }
            "/VMC/Ext/T" => match args.first().and_then(number) {
                Some(t) => self.time = Some(t),
                None => out.faults.push("/VMC/Ext/T: expected a time in seconds, skipped".into()),
            },
            _ => {}
        }
    }

    /// The frame of the bones set so far.
    fn complete(&mut self, out: &mut PacketOutcome) {
        if self.bones.is_empty() {
            if self.local[0].is_none() {
                out.faults.push("a frame without the Hips bone: no skeleton yet, skipped".into());
                self.fresh.iter_mut().for_each(|f| *f = false);
                return;
            }
            self.bones = (0..HUMANOID.len()).filter(|&i| self.local[i].is_some()).collect();
            self.parents = self.bones.iter().map(|&b| self.parent_of(b)).collect();
        }
        let root = self.root.unwrap_or((DVec3::ZERO, DQuat::IDENTITY));
        self.world.clear();
        let mut positions = Vec::with_capacity(3 * self.bones.len());
        for (k, &b) in self.bones.iter().enumerate() {
            let (p, q) = self.local[b].expect("a skeleton bone has a pose");
            let (pp, pq) = self.parents[k].map_or(root, |j| self.world[j]);
            let w = (pp + pq * p, pq * q);
            self.world.push(w);
            // Unity's left-handed axes to right-handed ones
            positions.extend_from_slice(&[-w.0.x, w.0.y, w.0.z]);
        }
        out.frames.push(VmcFrame { time: self.time.take(), positions });
        self.fresh.iter_mut().for_each(|f| *f = false);
    }

    /// The nearest humanoid ancestor of bone `b` in the skeleton, as a skeleton index.
    fn parent_of(&self, b: usize) -> Option<usize> {
        let mut up = HUMANOID[b].1;
        while let Some(name) = up {
            let i = humanoid_index(name).expect("the table's parents are in the table");
            if let Some(k) = self.bones.iter().position(|&x| x == i) {
                return Some(k);
            }
            up = HUMANOID[i].1;
        }
        None
    }
}

fn number(v: &OscType) -> Option<f64> {
    match v {
        OscType::Float(f) => Some(f64::from(*f)),
        OscType::Double(d) => Some(*d),
        _ => None,
    }
}

/// A name and a pose (position, then rotation x y z w, normalised; NaN if it has no length).
fn pose_args(args: &[OscType]) -> Option<(String, Pose)> {
    let OscType::String(name) = args.first()? else { return None };
    let v: Vec<f64> = args.get(1..8)?.iter().map(number).collect::<Option<_>>()?;
    let q = DQuat::from_xyzw(v[3], v[4], v[5], v[6]);
    let q = if q.length() > 1e-9 { q.normalize() } else { DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 0.0) };
    Some((name.clone(), (DVec3::new(v[0], v[1], v[2]), q)))
}

fn short(s: &str) -> String {
    s.chars().take(40).collect()
}

/// Refuses bundles nested more than [`MAX_NESTING`] deep (the decoder recurses into them).
fn check_nesting(bytes: &[u8]) -> Result<(), String> {
    const TAG: &[u8] = b"#bundle\0";
    // (start, end, depth) of bundles still to look into
    let mut todo = vec![(0usize, bytes.len(), 1usize)];
    while let Some((start, end, depth)) = todo.pop() {
        if !bytes[start..end].starts_with(TAG) {
            continue;
        }
        if depth > MAX_NESTING {
            return Err(format!("OSC bundles nested more than {MAX_NESTING} deep, packet skipped"));
        }
        let mut at = start + 16;
        while at + 4 <= end {
            let size = u32::from_be_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as usize;
            let from = at + 4;
            let Some(to) = from.checked_add(size).filter(|&t| t <= end) else { break };
            todo.push((from, to, depth + 1));
            at = to;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosc::{OscBundle, OscMessage, OscTime, encoder};

    fn bone(addr: &str, name: &str, p: [f32; 3], q: [f32; 4]) -> OscPacket {
        let mut args = vec![OscType::String(name.into())];
        args.extend(p.iter().chain(&q).map(|&v| OscType::Float(v)));
        OscPacket::Message(OscMessage { addr: addr.into(), args })
    }

    fn bundle(content: Vec<OscPacket>) -> Vec<u8> {
        encoder::encode(&OscPacket::Bundle(OscBundle { timetag: OscTime::from((0, 1)), content })).unwrap()
    }

    #[test]
    fn a_bundle_is_a_frame_placed_by_forward_kinematics() {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let mut d = VmcDecoder::new();
        // root 1 m up; hips 0.1 m forward of it, turned 90 degrees about y; the spine 0.2 m
        // along the hips' x, which the turn takes to -z; the neck hangs from the spine
        // (no chest or upper chest in this avatar)
        let packet = bundle(vec![
            bone("/VMC/Ext/Root/Pos", "root", [0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
            bone("/VMC/Ext/Bone/Pos", "Hips", [0.0, 0.0, 0.1], [0.0, s, 0.0, s]),
            bone("/VMC/Ext/Bone/Pos", "Spine", [0.2, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
            bone("/VMC/Ext/Bone/Pos", "Neck", [0.0, 0.3, 0.0], [0.0, 0.0, 0.0, 1.0]),
            OscPacket::Message(OscMessage { addr: "/VMC/Ext/T".into(), args: vec![OscType::Float(2.5)] }),
        ]);
        let out = d.packet(&packet).unwrap();
        assert!(out.faults.is_empty(), "{:?}", out.faults);
        assert_eq!(d.names(), ["Hips", "Spine", "Neck"]);
        assert_eq!(d.parents(), [None, Some(0), Some(1)]);
        let f = &out.frames[0];
        assert_eq!(f.time, Some(2.5));
        let want = [[0.0, 1.0, 0.1], [0.0, 1.0, 0.1 - 0.2], [0.0, 1.3, 0.1 - 0.2]];
        for (k, w) in want.iter().enumerate() {
            // (x negated: right-handed)
            let got = [-f.positions[3 * k], f.positions[3 * k + 1], f.positions[3 * k + 2]];
            for a in 0..3 {
                assert!((got[a] - w[a]).abs() < 1e-6, "bone {k}: {got:?} vs {w:?}");
            }
        }
    }

    #[test]
    fn loose_messages_make_a_frame_when_a_bone_comes_again_and_bad_ones_are_faults() {
        let mut d = VmcDecoder::new();
        let enc = |p: OscPacket| encoder::encode(&p).unwrap();
        let id = [0.0, 0.0, 0.0, 1.0];
        assert!(d.packet(&enc(bone("/VMC/Ext/Bone/Pos", "Hips", [0.0, 1.0, 0.0], id))).unwrap().frames.is_empty());
        assert!(d.packet(&enc(bone("/VMC/Ext/Bone/Pos", "Head", [0.0, 0.5, 0.0], id))).unwrap().frames.is_empty());
        let out = d.packet(&enc(bone("/VMC/Ext/Bone/Pos", "Hips", [0.0, 2.0, 0.0], id))).unwrap();
        assert_eq!(out.frames.len(), 1);
        assert_eq!(out.frames[0].positions, [-0.0, 1.0, 0.0, -0.0, 1.5, 0.0]);
        assert_eq!(out.frames[0].time, None);
        // a bone with too few numbers, a name that is no humanoid bone (said once), not OSC
        let short = OscPacket::Message(OscMessage {
            addr: "/VMC/Ext/Bone/Pos".into(),
            args: vec![OscType::String("Head".into()), OscType::Float(1.0)],
        });
        assert_eq!(d.packet(&enc(short)).unwrap().faults.len(), 1);
        let tail = bone("/VMC/Ext/Bone/Pos", "Tail", [0.0; 3], id);
        assert_eq!(d.packet(&enc(tail.clone())).unwrap().faults.len(), 1);
        assert!(d.packet(&enc(tail)).unwrap().faults.is_empty());
        assert!(d.packet(b"hello").is_err());
        // a frame without hips before any skeleton is a fault, not a skeleton
        let mut d = VmcDecoder::new();
        let out = d.packet(&bundle(vec![bone("/VMC/Ext/Bone/Pos", "Head", [0.0; 3], id)])).unwrap();
        assert!(out.frames.is_empty() && out.faults[0].contains("Hips"));
    }

    #[test]
    fn deeply_nested_bundles_are_refused_before_decoding() {
        let mut p = OscPacket::Message(OscMessage { addr: "/VMC/Ext/T".into(), args: vec![OscType::Float(1.0)] });
        for _ in 0..2000 {
            p = OscPacket::Bundle(OscBundle { timetag: OscTime::from((0, 1)), content: vec![p] });
        }
        let bytes = encoder::encode(&p).unwrap();
        let err = VmcDecoder::new().packet(&bytes).unwrap_err();
        assert!(err.contains("nested more than 8"), "{err}");
        // a datagram cut short anywhere is an error, not a panic
        let good = bundle(vec![bone("/VMC/Ext/Bone/Pos", "Hips", [0.0; 3], [0.0, 0.0, 0.0, 1.0])]);
        for n in 0..good.len() {
            let _ = VmcDecoder::new().packet(&good[..n]);
        }
    }
}
