//! Python arguments to the library's types: keyword options to [`Settings`] and
//! [`LoadOptions`], paths, and arrays of positions to a [`motion::Clip`].

use crate::error;
use bevy_mocap_seg::analysis::settings::Settings;
use bevy_mocap_seg::motion::{self, AnimationChoice, Format, LoadOptions};
use numpy::{AllowTypeChange, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// Most points an array may have: as many as a live stream may (a marker set has a few
/// hundred at most), so a mistaken shape is an error, not a huge analysis.
const MAX_POINTS: usize = bevy_mocap_seg::analysis::stream::MAX_STREAM_POINTS;

/// What a call's keyword options ask for: how to read a file, and how to segment it.
pub struct Call {
    pub load: LoadOptions,
    pub settings: Settings,
}

impl Call {
    /// Splits `options` into load options and [`Settings`] (by the command line's option
    /// names with `_`; `analysis_fps` is its `--fps`). `fps` is a file's source rate when
    /// the caller gave one. Without a `file` to read, load options are an error, not ignored.
    pub fn parse(py: Python<'_>, options: Option<&Bound<'_, PyDict>>, fps: Option<f64>, file: bool) -> PyResult<Call> {
        // the keys that say how a file is read come out; all others are settings
        let rest = match options {
            Some(d) => d.copy()?,
            None => PyDict::new(py),
        };
        let take = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
            let v = rest.get_item(key)?;
            if v.is_some() {
                rest.del_item(key)?;
            }
            Ok(v.filter(|v| !v.is_none()))
        };
        let skeleton = take("skeleton")?.map(|v| v.extract::<PathBuf>()).transpose()?;
        let animation = take("animation")?;
        let source_fps = take("source_fps")?.map(|v| v.extract::<f64>()).transpose()?;
        let end_sites = take("end_sites")?.map(|v| v.is_truthy()).transpose()?.unwrap_or(false);
        let analysis_fps = take("analysis_fps")?.map(|v| v.extract::<f64>()).transpose()?;
        if rest.contains("fps")? {
            // `fps` is the data's own rate in this package; the command's `--fps` is this one
            return Err(error("fps is a take's own rate here: give the analysis rate as analysis_fps"));
        }
        if !file && (skeleton.is_some() || animation.is_some() || source_fps.is_some() || end_sites) {
            return Err(error(
                "skeleton, animation, source_fps and end_sites say how a file is read: not for this input",
            ));
        }
        if fps.is_some() && source_fps.is_some() {
            return Err(error("give fps or source_fps, not both"));
        }
        let load = load_options(skeleton, animation.as_ref(), fps.or(source_fps), end_sites)?;
        let mut settings: Settings =
            pythonize::depythonize(rest.as_any()).map_err(|e| error(format!("options: {e}")))?;
        if analysis_fps.is_some() {
            settings.fps = analysis_fps;
        }
        Ok(Call { load, settings })
    }
}

/// The load options of `load` and of the keyword options.
pub fn load_options(
    skeleton: Option<PathBuf>,
    animation: Option<&Bound<'_, PyAny>>,
    source_fps: Option<f64>,
    end_sites: bool,
) -> PyResult<LoadOptions> {
    let animation = match animation {
        None => None,
        Some(a) if a.is_instance_of::<PyString>() => Some(a.extract::<String>()?.parse().expect("infallible")),
        Some(a) => Some(AnimationChoice::Index(
            a.extract::<usize>().map_err(|_| error("animation: a name or a 0-based index"))?,
        )),
    };
    Ok(LoadOptions { skeleton, animation, source_fps, end_sites })
}

/// A path (`str` or `os.PathLike`), or `None` for anything else.
pub fn path_of(obj: &Bound<'_, PyAny>) -> Option<PathBuf> {
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__").unwrap_or(false) {
        obj.extract::<PathBuf>().ok()
    } else {
        None
    }
}

/// An array of float64 values (any array-like numpy can convert): its shape and values in
/// row-major order.
pub fn float_array(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> =
        obj.extract().map_err(|e| error(format!("positions: not an array of numbers ({e})")))?;
    let shape = a.shape().to_vec();
    let values = a.as_array().iter().copied().collect();
    Ok((shape, values))
}

/// A clip of `values` shaped (frames, points, 3) or (frames, 3 * points) at `fps`: a
/// skeleton when `parents` names any parent, else a marker set.
pub fn clip_of(
    (shape, positions): (Vec<usize>, Vec<f64>),
    fps: f64,
    names: Option<Vec<String>>,
    parents: Option<Vec<Option<usize>>>,
) -> PyResult<motion::Clip> {
    let (frames, points) = match shape[..] {
        [f, p, 3] => (f, p),
        [f, c] if c % 3 == 0 => (f, c / 3),
        _ => return Err(error(format!("positions: shape {shape:?}, not (frames, points, 3) or (frames, 3 * points)"))),
    };
    if frames == 0 || points == 0 {
        return Err(error(format!("positions: shape {shape:?} has no frames or no points")));
    }
    if points > MAX_POINTS {
        return Err(error(format!("positions: {points} points, more than {MAX_POINTS}")));
    }
    if !(fps.is_finite() && fps > 0.0 && fps <= 1e6) {
        return Err(error(format!("fps must be between 0 and 1e6, got {fps}")));
    }
    let names = names.unwrap_or_else(|| (0..points).map(|p| format!("P{p}")).collect());
    if names.len() != points {
        return Err(error(format!("names: {} names for {points} points", names.len())));
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(n) = names.iter().find(|n| !seen.insert(n.as_str())) {
        return Err(error(format!("names: '{n}' is given twice")));
    }
    let parents = hierarchy(parents, points)?;
    let format = if parents.iter().any(Option::is_some) { Format::Bvh } else { Format::Csv };
    Ok(motion::Clip { names, parents, fps, frames, positions, format })
}

/// `parents` (one per point, `None` for a root; all `None` when not given) checked to be a
/// hierarchy of `points` points: each chain of parents reaches a root.
pub fn hierarchy(parents: Option<Vec<Option<usize>>>, points: usize) -> PyResult<Vec<Option<usize>>> {
    let parents = parents.unwrap_or_else(|| vec![None; points]);
    if parents.len() != points {
        return Err(error(format!("parents: {} parents for {points} points", parents.len())));
    }
    for (i, p) in parents.iter().enumerate() {
        // within `points` steps, or it is a cycle
        let (mut at, mut steps) = (Some(i), 0);
        while let Some(j) = at {
            match parents.get(j) {
                Some(next) if steps <= points => (at, steps) = (*next, steps + 1),
                _ => return Err(error(format!("parents: point {i}'s parent {p:?} is not a point or makes a cycle"))),
            }
        }
    }
    Ok(parents)
}
