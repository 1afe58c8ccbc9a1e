//! Tests of the glTF reader.

use super::*;

fn track(interp: Interp, property: Property, times: &[f64], values: &[[f64; 4]]) -> Track {
    Track { node: 0, property, interp, times: times.to_vec(), values: values.to_vec() }
}

#[test]
fn linear_step_and_cubic_by_hand() {
    let v = [[0.0, 0.0, 0.0, 0.0], [2.0, 4.0, 6.0, 0.0]];
    let lin = track(Interp::Linear, Property::Translation, &[0.0, 2.0], &v);
    assert_eq!(sample(&lin, 0.5), [0.5, 1.0, 1.5, 0.0]);
    assert_eq!(sample(&lin, -1.0), v[0]);
    assert_eq!(sample(&lin, 9.0), v[1]);
    let step = track(Interp::Step, Property::Translation, &[0.0, 2.0], &v);
    assert_eq!(sample(&step, 1.99), v[0]);
    // cubic with zero tangents: smoothstep 3s^2 - 2s^3, at s = 0.25: 0.15625
    let z = [0.0; 4];
    let cub = track(Interp::CubicSpline, Property::Translation, &[0.0, 2.0], &[z, v[0], z, z, v[1], z]);
    let got = sample(&cub, 0.5);
    assert!((got[0] - 2.0 * 0.15625).abs() < 1e-12);
    // a unit out-tangent adds h10 * dt: at s = 0.25, h10 = 0.140625, dt = 2
    let t = [1.0, 0.0, 0.0, 0.0];
    let cub = track(Interp::CubicSpline, Property::Translation, &[0.0, 2.0], &[z, v[0], t, z, v[1], z]);
    assert!((sample(&cub, 0.5)[0] - (2.0 * 0.15625 + 0.140625 * 2.0)).abs() < 1e-12);
}

#[test]
fn rotation_slerp_halfway() {
    let a = DQuat::IDENTITY.to_array();
    let b = DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2).to_array();
    let tr = track(Interp::Linear, Property::Rotation, &[0.0, 1.0], &[a, b]);
    let q = DQuat::from_array(sample(&tr, 0.5));
    assert!(q.angle_between(DQuat::from_rotation_y(std::f64::consts::FRAC_PI_4)) < 1e-12);
}
