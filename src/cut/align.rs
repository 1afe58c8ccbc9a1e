//! Taking a loop's travel and turn out at a constant rate (issue 39), so that a clip made of
//! it ends where and facing how it began, and the engine puts them back as root motion.
//!
//! Over a loop `start..end` the body goes from where and how it faces at `start` to where
//! and how it faces at `end`: a horizontal rigid motion `M` (a turn about the vertical, then
//! a move). The constant-rate path from the one to the other is the screw `M^f` (`f` from 0 at
//! the loop's first frame to 1 one loop later): the body moves at a constant velocity in its
//! own frame and turns at a constant rate, an arc for a turning walk and a line for a straight
//! one. Frame `t` is aligned by undoing `M^f` at its `f`, so what is left is the sway within a
//! cycle, and what was taken out is the clip's root motion: `M^(1/len)` per frame.

use crate::method::gait::horizontal_axes;
use glam::{DQuat, DVec3, EulerRot};
use serde::Serialize;

fn rot(turn: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = turn.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// `V(turn) = (1/turn) * integral of R(s) over s in 0..turn` as `(a, b)`: `V u = a u + b K u`,
/// `K` the quarter turn.
fn v_coefficients(turn: f64) -> (f64, f64) {
    if turn.abs() < 1e-9 { (1.0, 0.5 * turn) } else { (turn.sin() / turn, (1.0 - turn.cos()) / turn) }
}

/// A horizontal rigid motion: a turn by `turn` radians (counter-clockwise seen from above)
/// about the origin, then a move by `shift` (in the [`horizontal_axes`]'s axes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Planar {
    /// Radians, counter-clockwise seen from above.
    pub turn: f64,
    /// The move after the turn.
    pub shift: [f64; 2],
}

impl Planar {
    /// No motion.
    pub const IDENTITY: Planar = Planar { turn: 0.0, shift: [0.0, 0.0] };

    /// Where `p` goes.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let r = rot(self.turn, p);
        [r[0] + self.shift[0], r[1] + self.shift[1]]
    }

    /// The motion that undoes this one.
    pub fn inverse(&self) -> Planar {
        let s = rot(-self.turn, self.shift);
        Planar { turn: -self.turn, shift: [-s[0], -s[1]] }
    }

    /// `self` after `first`: `(self ∘ first)(p) = self(first(p))`.
    pub fn after(&self, first: &Planar) -> Planar {
        let s = self.apply(first.shift);
        Planar { turn: self.turn + first.turn, shift: s }
    }

    /// This motion taken `f` of the way along its screw (constant velocity in the moving
    /// frame, constant turn rate): `f = 0` is no motion, `f = 1` this one, and
    /// `fraction(f + g) = fraction(f) ∘ fraction(g)` for any `f`, `g`.
    pub fn fraction(&self, f: f64) -> Planar {
        // the twist u with shift = V(turn) u (turns within half a turn either way)
        let (a, b) = v_coefficients(self.turn);
        let d = self.shift;
        let k = a * a + b * b;
        let u = [(a * d[0] + b * d[1]) / k, (a * d[1] - b * d[0]) / k];
        let (a, b) = v_coefficients(f * self.turn);
        let fu = [f * u[0], f * u[1]];
        Planar { turn: f * self.turn, shift: [a * fu[0] - b * fu[1], a * fu[1] + b * fu[0]] }
    }
}

/// The signed angle from `from` to `to` (horizontal vectors in the [`horizontal_axes`]'s axes),
/// radians in `(-pi, pi]`.
pub fn angle_between(from: [f64; 2], to: [f64; 2]) -> f64 {
    (from[0] * to[1] - from[1] * to[0]).atan2(from[0] * to[0] + from[1] * to[1])
}

/// Undoing a loop's motion at a constant rate: a frame `f` of the way through the loop has
/// `motion.fraction(f)` taken out, about the root's place at the loop's first frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// The vertical axis.
    pub up: usize,
    /// The root's horizontal place at the loop's first frame (the [`horizontal_axes`]'s axes).
    pub pivot: [f64; 2],
    /// The motion over one loop, about `pivot`.
    pub motion: Planar,
}

impl Alignment {
    /// The 3D point `x` of a frame `f` of the way through the loop, with the motion taken
    /// out (its height kept).
    pub fn point(&self, f: f64, x: [f64; 3]) -> [f64; 3] {
        let (a, b) = horizontal_axes(self.up);
        let undo = self.motion.fraction(f).inverse();
        let p = undo.apply([x[a] - self.pivot[0], x[b] - self.pivot[1]]);
        let mut out = x;
        out[a] = p[0] + self.pivot[0];
        out[b] = p[1] + self.pivot[1];
        out
    }

    /// The turn taken out of a frame `f` of the way through, as a rotation about the vertical.
    pub fn rotation(&self, f: f64) -> DQuat {
        let mut axis = DVec3::ZERO;
        axis[self.up] = 1.0;
        DQuat::from_axis_angle(axis, -f * self.motion.turn)
    }
}

/// The Euler order of three rotation channels (axes 0 = X, applied in that order), as glam's
/// intrinsic rotation; `None` unless they are three different axes.
pub fn euler_order(axes: [usize; 3]) -> Option<EulerRot> {
    Some(match axes {
        [0, 1, 2] => EulerRot::XYZ,
        [0, 2, 1] => EulerRot::XZY,
        [1, 0, 2] => EulerRot::YXZ,
        [1, 2, 0] => EulerRot::YZX,
        [2, 0, 1] => EulerRot::ZXY,
        [2, 1, 0] => EulerRot::ZYX,
        _ => return None,
    })
}

/// Euler angles (degrees, in `order`) of `q`, the solution nearest `near` (each angle
/// taken the nearest way round, and of the two solutions of a three-axis order the one closer):
/// consecutive frames keep consecutive values, so a player interpolating them does not spin.
pub fn euler_near(q: DQuat, order: EulerRot, near: [f64; 3]) -> [f64; 3] {
    let (x, y, z) = q.to_euler(order);
    let first = [x.to_degrees(), y.to_degrees(), z.to_degrees()];
    let second = [first[0] + 180.0, 180.0 - first[1], first[2] + 180.0];
    let unwrap = |v: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|i| near[i] + (v[i] - near[i] + 180.0).rem_euclid(360.0) - 180.0)
    };
    let (p, s) = (unwrap(first), unwrap(second));
    let dist = |v: &[f64; 3]| (0..3).map(|i| (v[i] - near[i]).abs()).sum::<f64>();
    if dist(&s) < dist(&p) { s } else { p }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fraction_composes_and_ends_at_the_motion() {
        let m = Planar { turn: 1.3, shift: [2.0, -0.7] };
        let one = m.fraction(1.0);
        assert!((one.turn - m.turn).abs() < 1e-12);
        assert!((one.shift[0] - 2.0).abs() < 1e-12 && (one.shift[1] + 0.7).abs() < 1e-12, "{one:?}");
        let (f, g) = (0.3, 0.45);
        let both = m.fraction(f).after(&m.fraction(g));
        let sum = m.fraction(f + g);
        assert!((both.turn - sum.turn).abs() < 1e-12);
        assert!((both.shift[0] - sum.shift[0]).abs() < 1e-12 && (both.shift[1] - sum.shift[1]).abs() < 1e-12);
        // ten tenths are the whole, and undoing is the inverse
        let mut p = Planar::IDENTITY;
        for _ in 0..10 {
            p = m.fraction(0.1).after(&p);
        }
        assert!((p.shift[0] - 2.0).abs() < 1e-9 && (p.turn - 1.3).abs() < 1e-12);
        let q = m.inverse().after(&m);
        assert!(q.turn.abs() < 1e-12 && q.shift[0].abs() < 1e-12 && q.shift[1].abs() < 1e-12);
        // a straight motion's fraction is the straight fraction
        let s = Planar { turn: 0.0, shift: [3.0, 1.0] }.fraction(0.5);
        assert!((s.shift[0] - 1.5).abs() < 1e-12 && (s.shift[1] - 0.5).abs() < 1e-12);
    }

    /// A turn about +Y in 3D is the plane's counter-clockwise turn, and aligning undoes it.
    #[test]
    fn the_plane_turns_as_the_rotation_about_up() {
        let (a, b) = horizontal_axes(1);
        let q = DQuat::from_rotation_y(0.4);
        let v = q * DVec3::new(1.0, 0.0, 2.0);
        let p = rot(0.4, [[1.0, 0.0, 2.0][a], [1.0, 0.0, 2.0][b]]);
        assert!((v[a] - p[0]).abs() < 1e-12 && (v[b] - p[1]).abs() < 1e-12);
        let al = Alignment { up: 1, pivot: [0.0, 0.0], motion: Planar { turn: 0.4, shift: [0.0, 0.0] } };
        let back = al.point(1.0, v.to_array());
        assert!((back[0] - 1.0).abs() < 1e-12 && (back[2] - 2.0).abs() < 1e-12, "{back:?}");
        let r = al.rotation(1.0) * q;
        assert!(r.angle_between(DQuat::IDENTITY) < 1e-9);
    }

    /// Euler angles read back as the rotation they were made from, in every order, near the
    /// values asked for (the other of the two solutions, and whole turns, chosen as needed).
    #[test]
    fn euler_angles_round_trip_near_the_reference() {
        let axes = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        for order in axes {
            let e = euler_order(order).unwrap();
            let near: [f64; 3] = [350.0, 120.0, -200.0];
            let q = order.iter().zip(near).fold(DQuat::IDENTITY, |q, (&ax, d)| {
                let r = d.to_radians();
                q * [DQuat::from_rotation_x(r), DQuat::from_rotation_y(r), DQuat::from_rotation_z(r)][ax]
            });
            let got = euler_near(q, e, [351.0, 119.0, -201.0]);
            for i in 0..3 {
                assert!((got[i] - near[i]).abs() < 1e-6, "{order:?}: {got:?}");
            }
        }
        assert!(euler_order([0, 0, 1]).is_none());
    }
}
