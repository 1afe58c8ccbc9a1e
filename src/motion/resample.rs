//! Resampling to the analysis rate by plain linear interpolation (ALGORITHM.md section 1):
//! samples at `0, 1/fps, 2/fps, ...` up to the last source time, no anti-alias filter.

use super::Clip;

/// Number of analysis frames of a clip of `frames` source frames at `src_fps` resampled to
/// `fps`: every time `k / fps` not after the last source time `(frames - 1) / src_fps`.
pub fn resampled_len(frames: usize, src_fps: f64, fps: f64) -> usize {
    if frames == 0 {
        return 0;
    }
    // the tolerance keeps exact multiples (60 -> 30 fps) from losing their last frame
    let last = (frames - 1) as f64 * fps / src_fps;
    (last + 1e-9).floor() as usize + 1
}

/// Source position (fractional frame index) of analysis frame `k`.
#[inline]
pub fn source_position(k: usize, src_fps: f64, fps: f64) -> f64 {
    k as f64 * src_fps / fps
}

/// Resamples a `frames x dim` row-major matrix from `src_fps` to `fps`.
pub fn resample(data: &[f64], dim: usize, src_fps: f64, fps: f64) -> Vec<f64> {
    let frames = data.len() / dim.max(1);
    if src_fps == fps {
        return data.to_vec();
    }
    let n = resampled_len(frames, src_fps, fps);
    let mut out = Vec::with_capacity(n * dim);
    for k in 0..n {
        let x = source_position(k, src_fps, fps);
        let mut i0 = x.floor() as usize;
        let mut frac = x - i0 as f64;
        if frac < 1e-9 {
            frac = 0.0;
        } else if frac > 1.0 - 1e-9 {
            i0 += 1;
            frac = 0.0;
        }
        let i0 = i0.min(frames - 1);
        let a = &data[i0 * dim..(i0 + 1) * dim];
        if frac == 0.0 {
            out.extend_from_slice(a);
        } else {
            let b = &data[(i0 + 1) * dim..(i0 + 2) * dim];
            out.extend(a.iter().zip(b).map(|(y0, y1)| y0 + frac * (y1 - y0)));
        }
    }
    out
}

/// Why a clip cannot be resampled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ResampleError {
    /// The rate is not a positive number.
    #[error("the resampling rate must be positive, got {0}")]
    Rate(f64),
    /// The result would be larger than the limits.
    #[error(transparent)]
    Limit(#[from] super::LimitError),
}

impl Clip {
    /// This clip resampled to `fps`, or why it cannot be: a rate so low or a clip so long
    /// that the result would pass [`MAX_FRAMES`](super::MAX_FRAMES) (checked before allocating).
    pub fn try_resampled(&self, fps: f64) -> Result<Clip, ResampleError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ResampleError::Rate(fps));
        }
        if self.frames > 0 && self.fps != fps {
            let last = (self.frames - 1) as f64 * fps / self.fps;
            super::check_size(
                last + 1.0,
                self.dim(),
                &format!("the clip resampled from {} fps to {fps} fps ({:.0} s)", self.fps, self.duration()),
            )?;
        }
        Ok(self.resampled(fps))
    }

    /// This clip resampled to `fps` (a copy when the rate is already `fps`); see
    /// [`Clip::try_resampled`] for input whose size is not yet checked.
    pub fn resampled(&self, fps: f64) -> Clip {
        let positions = resample(&self.positions, self.dim(), self.fps, fps);
        Clip {
            frames: positions.len() / self.dim().max(1),
            positions,
            fps,
            names: self.names.clone(),
            parents: self.parents.clone(),
            format: self.format,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths() {
        assert_eq!(resampled_len(3150, 60.0, 30.0), 1575);
        assert_eq!(resampled_len(4579, 120.0, 30.0), 1145);
        assert_eq!(resampled_len(1, 120.0, 30.0), 1);
        assert_eq!(resampled_len(455, 30.0, 30.0), 455);
        // 100 -> 30 fps: last source time 0.99 s, samples at 0 .. 0.9667 s
        assert_eq!(resampled_len(100, 100.0, 30.0), 30);
    }

    #[test]
    fn linear_values() {
        // one column sampled at 100 fps: v = t (seconds) * 10
        let data: Vec<f64> = (0..11).map(|i| i as f64 / 10.0).collect();
        let out = resample(&data, 1, 100.0, 30.0);
        assert_eq!(out.len(), 4);
        for (k, v) in out.iter().enumerate() {
            assert!((v - k as f64 / 3.0).abs() < 1e-12, "k={k} v={v}");
        }
        // upsampling interpolates between frames
        let out = resample(&[0.0, 10.0], 1, 1.0, 4.0);
        assert_eq!(out, vec![0.0, 2.5, 5.0, 7.5, 10.0]);
    }
}
