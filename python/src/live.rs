//! `LiveSegmenter`: frames pushed one at a time, boundaries out as soon as they are
//! confirmed. It is the library's [`LiveStream`], the one `mocap-seg live` and the Bevy
//! plugin run, so its boundaries are `segment --mode online`'s for the same frames.

use crate::args::{Call, float_array};
use crate::error;
use bevy_mocap_seg::analysis::stream::{LineOutcome, LiveStream};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Segments a skeleton's (or marker set's) frames as they arrive.
///
/// `LiveSegmenter(names, parents=None, *, provisional=False, **options)`; then
/// `push(time, positions)` per frame (positions: points x 3, world), which returns the
/// boundaries that frame confirmed (dicts with the fields of a `mocap-seg live` line), and
/// `finish()` at the end of the take for the last ones.
#[pyclass(module = "mocap_seg")]
pub struct LiveSegmenter {
    live: LiveStream,
    names: Vec<String>,
    parents: Vec<Option<usize>>,
    last_fault: Option<String>,
}

impl LiveSegmenter {
    /// The reports waiting in the stream, as dicts.
    fn drain<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let fps = self.live.fps();
        let list = PyList::empty(py);
        for r in self.live.drain() {
            list.append(pythonize::pythonize(py, &r.json_fields(fps)).map_err(|e| error(e.to_string()))?)?;
        }
        Ok(list)
    }

    /// Takes one frame of flat positions; a frame that cannot be used is a fault (counted,
    /// its reason kept), as on a live connection.
    fn take(&mut self, time: f64, flat: &[f64]) -> PyResult<()> {
        match self.live.frame(time, flat).map_err(|e| error(e.0))? {
            LineOutcome::Skipped(why) | LineOutcome::Bridged(why) | LineOutcome::Restarted(why) => {
                self.last_fault = Some(why)
            }
            LineOutcome::Header | LineOutcome::Frame => {}
        }
        Ok(())
    }
}

#[pymethods]
impl LiveSegmenter {
    #[new]
    #[pyo3(signature = (names, parents=None, *, provisional=false, **options))]
    fn new(
        py: Python<'_>,
        names: Vec<String>,
        parents: Option<Vec<Option<usize>>>,
        provisional: bool,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let call = Call::parse(py, options, None, false)?;
        let opts = call.settings.options().map_err(error)?;
        let mut live = LiveStream::new(&opts, None).map_err(error)?;
        live.set_provisional(provisional);
        let parents = crate::args::hierarchy(parents, names.len())?;
        live.skeleton(names.clone(), parents.clone()).map_err(|e| error(e.0))?;
        Ok(LiveSegmenter { live, names, parents, last_fault: None })
    }

    /// Takes the frame at `time` seconds (after the previous one); returns the boundaries it
    /// confirmed.
    fn push<'py>(&mut self, py: Python<'py>, time: f64, positions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyList>> {
        let (_, flat) = float_array(positions)?;
        self.take(time, &flat)?;
        self.drain(py)
    }

    /// Takes many frames: `times` (n) and `positions` (n x points x 3); returns the
    /// boundaries they confirmed. The GIL is released meanwhile.
    fn push_frames<'py>(
        &mut self,
        py: Python<'py>,
        times: Vec<f64>,
        positions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyList>> {
        let (_, flat) = float_array(positions)?;
        let per = 3 * self.names.len();
        if flat.len() != times.len() * per {
            return Err(error(format!("positions: {} values for {} frames of {per}", flat.len(), times.len())));
        }
        let mut result = Ok(());
        py.detach(|| {
            for (t, frame) in times.iter().zip(flat.chunks_exact(per.max(1))) {
                result = self.take(*t, frame);
                if result.is_err() {
                    break;
                }
            }
        });
        result?;
        self.drain(py)
    }

    /// Ends the take: returns its last boundaries (the flush). The next push starts a new
    /// stream of the same points.
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        self.live.finish();
        let out = self.drain(py)?;
        self.live.skeleton(self.names.clone(), self.parents.clone()).map_err(|e| error(e.0))?;
        Ok(out)
    }

    /// Faults so far (frames skipped or bridged, breaks in the clock).
    #[getter]
    fn faults(&self) -> usize {
        self.live.faults()
    }

    /// Why the last fault happened, `None` before one.
    #[getter]
    fn last_fault(&self) -> Option<String> {
        self.last_fault.clone()
    }

    /// The analysis rate.
    #[getter]
    fn fps(&self) -> f64 {
        self.live.fps()
    }

    /// The current stream's number (1 first; a break in the clock or `finish` starts the next).
    #[getter]
    fn stream(&self) -> usize {
        self.live.stream()
    }
}
