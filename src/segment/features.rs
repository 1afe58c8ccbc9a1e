//! Feature frames (ALGORITHM.md section 1) and the distance between two of them.

use super::params::{Distance, ParamError};

/// Feature frames of a clip: derivative `order` (0 positions, 1 velocity, 2 acceleration)
/// by plain differences, **not** divided by the time step. `positions` is `frames * dim`,
/// row-major; the first `order` feature frames are all zeros.
pub fn features(positions: &[f64], dim: usize, order: u8) -> Result<Vec<f64>, ParamError> {
    let mut diff = Derivative::new(order, dim)?;
    let mut out = Vec::with_capacity(positions.len());
    for frame in positions.chunks_exact(dim) {
        out.extend_from_slice(diff.push(frame));
    }
    Ok(out)
}

/// Streaming plain-difference derivative of order 0, 1 or 2, for live input: one position
/// frame in, one feature frame out, no allocation after construction.
#[derive(Clone, Debug)]
pub struct Derivative {
    order: u8,
    dim: usize,
    seen: usize,
    /// Last input frame (orders 1 and 2), and for order 2 the last first difference (empty
    /// where the order does not use them).
    prev: Vec<f64>,
    prev_diff: Vec<f64>,
    out: Vec<f64>,
}

impl Derivative {
    /// A differentiator for frames of `dim` values.
    pub fn new(order: u8, dim: usize) -> Result<Self, ParamError> {
        if order > 2 {
            return Err(ParamError::range("derivative order", "0 (position), 1 (velocity) or 2 (acceleration)", order));
        }
        if dim == 0 {
            return Err(ParamError::unusable("no points selected: feature frames would be empty"));
        }
        // only what the order reads is kept (a live crowd holds one per skeleton)
        let held = |from: u8| vec![0.0; if order >= from { dim } else { 0 }];
        Ok(Derivative { order, dim, seen: 0, prev: held(1), prev_diff: held(2), out: vec![0.0; dim] })
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        8 * (self.prev.capacity() + self.prev_diff.capacity() + self.out.capacity())
    }

    /// The derivative order.
    pub fn order(&self) -> u8 {
        self.order
    }

    /// Takes the next position frame, returns the next feature frame.
    pub fn push(&mut self, frame: &[f64]) -> &[f64] {
        debug_assert_eq!(frame.len(), self.dim);
        match self.order {
            0 => self.out.copy_from_slice(frame),
            1 => {
                for i in 0..self.dim {
                    self.out[i] = if self.seen >= 1 { frame[i] - self.prev[i] } else { 0.0 };
                }
                self.prev.copy_from_slice(frame);
            }
            _ => {
                for i in 0..self.dim {
                    let d = frame[i] - self.prev[i];
                    // first difference is defined from frame 1, the second from frame 2
                    self.out[i] = if self.seen >= 2 { d - self.prev_diff[i] } else { 0.0 };
                    self.prev_diff[i] = if self.seen >= 1 { d } else { 0.0 };
                }
                self.prev.copy_from_slice(frame);
            }
        }
        self.seen += 1;
        &self.out
    }
}

/// Distance between two feature frames of equal length.
#[inline]
pub fn distance(kind: Distance, a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    match kind {
        Distance::Euclidean => a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt(),
        Distance::Cityblock => a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum(),
        Distance::Cosine => {
            let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
            for (x, y) in a.iter().zip(b) {
                ab += x * y;
                aa += x * x;
                bb += y * y;
            }
            super::lanes::cosine(ab, aa, bb)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_by_hand() {
        // one coordinate: 1, 4, 9, 16 (squares)
        let p = [1.0, 4.0, 9.0, 16.0];
        assert_eq!(features(&p, 1, 0).unwrap(), p.to_vec());
        assert_eq!(features(&p, 1, 1).unwrap(), vec![0.0, 3.0, 5.0, 7.0]);
        assert_eq!(features(&p, 1, 2).unwrap(), vec![0.0, 0.0, 2.0, 2.0]);
        assert!(features(&p, 1, 3).is_err());
    }

    #[test]
    fn distances_by_hand() {
        let a = [0.0, 3.0, 0.0];
        let b = [4.0, 0.0, 0.0];
        assert_eq!(distance(Distance::Euclidean, &a, &b), 5.0);
        assert_eq!(distance(Distance::Cityblock, &a, &b), 7.0);
        assert_eq!(distance(Distance::Cosine, &a, &b), 1.0);
        assert!((distance(Distance::Cosine, &a, &[0.0, -6.0, 0.0]) - 2.0).abs() < 1e-15);
        assert_eq!(distance(Distance::Cosine, &[0.0; 3], &[0.0; 3]), 0.0);
        assert_eq!(distance(Distance::Cosine, &[0.0; 3], &a), 1.0);
    }
}
