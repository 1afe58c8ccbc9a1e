//! `mocap_seg`: the segmenter as a Python module. Every function is a thin layer over the
//! library the `mocap-seg` command runs (the same loaders, settings rules, documents and
//! live stream), so a result here is the command's result as Python objects. The GIL is
//! released while a take is read and analysed.

mod args;
mod live;

use args::{Call, float_array, path_of};
use bevy_mocap_seg::analysis::{self, Analysis, AnalysisOptions};
use bevy_mocap_seg::document::{SegmentsDocument, SourceInfo};
use bevy_mocap_seg::eval::labels::{
    DEFAULT_BLOCK_RATE, LabelFormat, Truth, parse_segments_json, read_labels, take_name,
};
use bevy_mocap_seg::library;
use bevy_mocap_seg::method::body::FeatureKind;
use bevy_mocap_seg::motion::{self, Format};
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{IntoPyDict, PyDict};
use std::path::{Path, PathBuf};

pyo3::create_exception!(
    mocap_seg,
    Error,
    pyo3::exceptions::PyValueError,
    "Input or settings mocap-seg cannot use; the message is the command line's one-line error."
);

/// The exception for a message meant for the user.
pub(crate) fn error(message: impl std::fmt::Display) -> PyErr {
    Error::new_err(message.to_string())
}

/// Lets one take's novelty use every core, as `mocap-seg segment` does (once per process).
fn all_cores() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        bevy_mocap_seg::segment::set_threads(n);
    });
}

/// A loaded take: world positions of its points, their names and hierarchy, its rate.
#[pyclass(frozen, module = "mocap_seg")]
pub struct Clip {
    clip: motion::Clip,
    path: String,
    /// The positions as numpy holds them, made at the first access and read-only, so every
    /// access is the same array and the clip cannot change under a later `segment(clip)`.
    array: PyOnceLock<Py<PyArray3<f64>>>,
}

impl Clip {
    fn new(clip: motion::Clip, path: String) -> Self {
        Clip { clip, path, array: PyOnceLock::new() }
    }
}

#[pymethods]
impl Clip {
    /// World positions, a read-only float64 array of shape (frames, points, 3); NaN where a
    /// marker is missing.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let array = self.array.get_or_try_init(py, || {
            let c = &self.clip;
            let a = PyArray1::from_slice(py, &c.positions).reshape([c.frames, c.points(), 3])?;
            a.call_method("setflags", (), Some(&[("write", false)].into_py_dict(py)?))?;
            Ok::<_, PyErr>(a.unbind())
        })?;
        Ok(array.bind(py).clone())
    }
    /// Point names (joints or markers).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.clip.names.clone()
    }
    /// Each point's parent index, `None` for roots and markers.
    #[getter]
    fn parents(&self) -> Vec<Option<usize>> {
        self.clip.parents.clone()
    }
    /// Frames per second.
    #[getter]
    fn fps(&self) -> f64 {
        self.clip.fps
    }
    /// Number of frames.
    #[getter]
    fn frames(&self) -> usize {
        self.clip.frames
    }
    /// The format's name (`bvh`, `c3d`, ...).
    #[getter]
    fn format(&self) -> &'static str {
        self.clip.format.name()
    }
    /// The file it was read from.
    #[getter]
    fn path(&self) -> &str {
        &self.path
    }
    fn __len__(&self) -> usize {
        self.clip.frames
    }
    fn __repr__(&self) -> String {
        let c = &self.clip;
        format!("Clip('{}', {} frames of {} points at {} fps)", self.path, c.frames, c.points(), c.fps)
    }
}

/// Reads a motion file: `Clip` with positions (frames x points x 3), names, parents, fps.
#[pyfunction]
#[pyo3(signature = (path, *, skeleton=None, animation=None, source_fps=None, end_sites=false))]
fn load(
    py: Python<'_>,
    path: PathBuf,
    skeleton: Option<PathBuf>,
    animation: Option<&Bound<'_, PyAny>>,
    source_fps: Option<f64>,
    end_sites: bool,
) -> PyResult<Clip> {
    let opts = args::load_options(skeleton, animation, source_fps, end_sites)?;
    let clip = py.detach(|| motion::load(&path, &opts)).map_err(error)?;
    Ok(Clip::new(clip, path.display().to_string()))
}

/// The segments document of `analysis`, as Python objects.
fn document<'py>(py: Python<'py>, doc: &SegmentsDocument) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, doc).map_err(|e| error(format!("cannot convert the document: {e}")))
}

/// Analyses `clip` with `opts` on every core, an error naming the take `name` as
/// `mocap-seg segment` names its file.
fn analyze_named(clip: &motion::Clip, opts: &AnalysisOptions, name: &str) -> Result<Analysis, String> {
    all_cores();
    analysis::analyze(clip, opts).map_err(|e| format!("{name}: {e}"))
}

/// Analyses a file as `mocap-seg segment` does: its errors, word for word (the settings are
/// checked before the file is read, as there).
fn segment_file(path: &Path, call: &Call) -> Result<(Format, Analysis), String> {
    let opts = call.settings.options().map_err(|e| e.to_string())?;
    let clip = motion::load(path, &call.load).map_err(|e| e.to_string())?;
    let a = analyze_named(&clip, &opts, &path.display().to_string())?;
    Ok((clip.format, a))
}

/// Segments a motion file, or an array of positions (then `fps` is its frame rate), and
/// returns the segments document `mocap-seg segment` writes, as dicts and lists.
#[pyfunction]
#[pyo3(signature = (source, fps=None, *, names=None, parents=None, name=None, **options))]
fn segment<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    fps: Option<f64>,
    names: Option<Vec<String>>,
    parents: Option<Vec<Option<usize>>>,
    name: Option<String>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(c) = source.cast::<Clip>() {
        // the clip as loaded, its format included (which gaps it fills: a QTM TSV's zeros),
        // so the document is the file's
        if fps.is_some() || names.is_some() || parents.is_some() || name.is_some() {
            return Err(error(
                "a Clip carries its rate, names and parents: give fps, names, parents or name with an array",
            ));
        }
        let c = c.get();
        let call = Call::parse(py, options, None, false)?;
        let path = PathBuf::from(&c.path);
        let doc = py
            .detach(|| {
                let opts = call.settings.options().map_err(|e| e.to_string())?;
                let a = analyze_named(&c.clip, &opts, &c.path)?;
                Ok::<_, String>(SegmentsDocument::of(&path, c.clip.format, &a))
            })
            .map_err(error)?;
        return document(py, &doc);
    }
    match path_of(source) {
        Some(path) => {
            let call = Call::parse(py, options, fps, true)?;
            let doc = py
                .detach(|| segment_file(&path, &call).map(|(f, a)| SegmentsDocument::of(&path, f, &a)))
                .map_err(error)?;
            document(py, &doc)
        }
        None => {
            let fps = fps.ok_or_else(|| error("an array of positions needs its frame rate: segment(array, fps)"))?;
            segment_positions(py, source, fps, names, parents, name, options)
        }
    }
}

/// Segments positions already in memory: `positions` of shape (frames, points, 3) or
/// (frames, 3 * points) at `fps`; `parents` makes it a skeleton (else a marker set).
#[pyfunction]
#[pyo3(signature = (positions, fps, *, names=None, parents=None, name=None, **options))]
fn segment_positions<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    fps: f64,
    names: Option<Vec<String>>,
    parents: Option<Vec<Option<usize>>>,
    name: Option<String>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let call = Call::parse(py, options, None, false)?;
    let clip = args::clip_of(float_array(positions)?, fps, names, parents)?;
    let name = name.unwrap_or_else(|| "array".into());
    let doc = py
        .detach(|| {
            let opts = call.settings.options().map_err(|e| e.to_string())?;
            let a = analyze_named(&clip, &opts, &name)?;
            let source = SourceInfo {
                path: name.clone(),
                format: "array".into(),
                sha256: None,
                frames: clip.frames,
                fps: clip.fps,
                points: None,
            };
            Ok::<_, String>(SegmentsDocument::of_source(source, &a))
        })
        .map_err(error)?;
    document(py, &doc)
}

/// The boundaries of a result: a segments document (dict), a result file's path (segments
/// JSON or a list of times), or a list of times. With the take it names and its duration.
fn boundaries_of(result: &Bound<'_, PyAny>) -> PyResult<Truth> {
    if let Some(path) = path_of(result) {
        let found = read_labels(&path, Some(LabelFormat::Times), DEFAULT_BLOCK_RATE).map_err(error)?;
        return found.into_iter().next().ok_or_else(|| error(format!("{}: no boundaries", path.display())));
    }
    if result.cast::<PyDict>().is_ok() {
        let v: serde_json::Value = pythonize::depythonize(result).map_err(|e| error(format!("the document: {e}")))?;
        let take = v["source"]["path"].as_str().map(|p| take_name(Path::new(p))).unwrap_or_default();
        return parse_segments_json(&v.to_string(), &take).map_err(error);
    }
    let mut boundaries: Vec<f64> = result.extract().map_err(|_| error("give a document, a path or a list of times"))?;
    boundaries.sort_by(f64::total_cmp);
    Ok(Truth { take: String::new(), boundaries, duration: None, actions: Vec::new() })
}

/// Scores boundaries against human labels (docs/EVALUATION.md), as `mocap-seg eval` does.
#[pyfunction]
#[pyo3(signature = (result, labels, *, tolerances=vec![0.5, 1.0], duration=None, take=None, label_rate=None))]
fn eval<'py>(
    py: Python<'py>,
    result: &Bound<'py, PyAny>,
    labels: &Bound<'py, PyAny>,
    tolerances: Vec<f64>,
    duration: Option<f64>,
    take: Option<String>,
    label_rate: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    if tolerances.is_empty() || tolerances.iter().any(|t| !(t.is_finite() && *t >= 0.0)) {
        return Err(error("tolerances: every tolerance must be a number of seconds >= 0"));
    }
    if let Some(r) = label_rate
        && !(r.is_finite() && r > 0.0)
    {
        return Err(error(format!("label_rate must be positive, got {r}")));
    }
    let predicted = boundaries_of(result)?;
    let take = take.unwrap_or_else(|| predicted.take.clone());
    let truth = match path_of(labels) {
        Some(path) => {
            let rate = label_rate.unwrap_or(DEFAULT_BLOCK_RATE);
            let mut all = read_labels(&path, None, rate).map_err(error)?;
            match all.iter().position(|t| t.take == take) {
                Some(k) => all.swap_remove(k),
                None if all.len() == 1 => all.remove(0),
                None => return Err(error(format!("{}: no labels for take '{take}' (give take=)", path.display()))),
            }
        }
        None => boundaries_of(labels)?,
    };
    let duration = truth
        .duration
        .or(predicted.duration)
        .or(duration)
        .ok_or_else(|| error("the take's duration is unknown (give duration=SECONDS)"))?;
    let scores = bevy_mocap_seg::eval::score(&predicted.boundaries, &truth.boundaries, duration, &tolerances);
    let out = serde_json::json!({ "take": take, "duration": duration, "scores": scores });
    pythonize::pythonize(py, &out).map_err(|e| error(e.to_string()))
}

/// Groups the segments of takes into kinds across all of them: motion files, folders (every
/// motion file below) and library folders written by `mocap-seg batch`. Returns the document
/// `mocap-seg kinds --json` prints.
#[pyfunction]
#[pyo3(signature = (paths, *, factor=None, by_locomotion=false, **options))]
fn kinds<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    factor: Option<f64>,
    by_locomotion: bool,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    if paths.is_empty() {
        return Err(error("kinds: no takes given"));
    }
    let call = Call::parse(py, options, None, true)?;
    let factor = factor.unwrap_or(bevy_mocap_seg::kinds::KindOptions::default().factor);
    if !(factor.is_finite() && factor >= 0.0) {
        return Err(error(format!("factor must be a number >= 0, got {factor}")));
    }
    let doc = py
        .detach(|| {
            let opts = call.settings.options().map_err(|e| e.to_string())?;
            if opts.features != FeatureKind::Body {
                return Err("kinds compare body-centric features: not with method='paper' or features='world'".into());
            }
            all_cores();
            let mut lib = library::pool(&paths, &call.load, &opts)?;
            if !lib.group_as(factor, by_locomotion) {
                return Err(library::MIXED_SKELETONS.to_string());
            }
            Ok::<_, String>(lib.kinds_json().expect("grouped"))
        })
        .map_err(error)?;
    pythonize::pythonize(py, &doc).map_err(|e| error(e.to_string()))
}

/// The segments of takes (motion files, folders, `batch` library folders) whose locomotion
/// meets `filter` (`"gait=walk,speed>1.0,turn<-20"`, as `mocap-seg find --where`): the document
/// `find --in PATHS --where FILTER --json` prints.
#[pyfunction]
#[pyo3(signature = (paths, filter, **options))]
fn segments_where<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    filter: &str,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    if paths.is_empty() {
        return Err(error("segments_where: no takes given"));
    }
    let filter: library::query::Where = filter.parse().map_err(error)?;
    let call = Call::parse(py, options, None, true)?;
    let doc = py
        .detach(|| {
            let opts = call.settings.options().map_err(|e| e.to_string())?;
            all_cores();
            let lib = library::pool(&paths, &call.load, &opts)?;
            Ok::<_, String>(lib.where_json(&filter))
        })
        .map_err(error)?;
    pythonize::pythonize(py, &doc).map_err(|e| error(e.to_string()))
}

/// Cut motion capture into segments (J. I. Mendoza's online novelty algorithm): the
/// segmenter of bevy_mocap_seg, its loaders, kinds and evaluation, numpy arrays in and the
/// documents of the `mocap-seg` command out.
#[pymodule]
fn mocap_seg(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("FORMATS", motion::format::extension_list())?;
    m.add_class::<Clip>()?;
    m.add_class::<live::LiveSegmenter>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(segment, m)?)?;
    m.add_function(wrap_pyfunction!(segment_positions, m)?)?;
    m.add_function(wrap_pyfunction!(eval, m)?)?;
    m.add_function(wrap_pyfunction!(kinds, m)?)?;
    m.add_function(wrap_pyfunction!(segments_where, m)?)?;
    Ok(())
}
