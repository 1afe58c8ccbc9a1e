//! A text stream of frames to boundaries, line by line: decoding ([`StreamDecoder`]),
//! the checks a live source needs (non-finite values, time going backwards, breaks),
//! resampling to the analysis rate and the streaming analysis. `mocap-seg live` and the
//! Bevy plugin's stream input both run this, so they give the same boundaries.

use super::AnalysisOptions;
use super::Boundary;
use super::live::{LiveAnalyzer, Resampler, live_params};
use crate::motion::select::{select_indices, selected_parents};
use crate::motion::stream::StreamDecoder;
use crate::segment::{ParamError, SegmentParams};

/// A clock that jumps forward by more than this (seconds) is a break in the stream: a new
/// stream starts after it instead of interpolating motion across the gap.
pub const STREAM_GAP_SECONDS: f64 = 1.0;

/// Most points a stream may analyse: each costs its window of frames in memory, and a header
/// is only a line (a marker set has a few hundred at most).
pub const MAX_STREAM_POINTS: usize = 1024;

/// Time steps kept to tell the stream's usual step (their median).
const STEPS: usize = 16;

/// What one line did.
#[derive(Clone, Debug, PartialEq)]
pub enum LineOutcome {
    /// A header line, a blank line or a declaration: nothing to analyse.
    Header,
    /// A frame, taken.
    Frame,
    /// A line that could not be used (a fault; the stream goes on). The message says why.
    Skipped(String),
    /// A frame taken after a longer step than the stream's usual one: frames were dropped
    /// before it and are bridged by interpolation (a fault). The message says how many.
    Bridged(String),
    /// A frame after a break in the clock: the previous stream was flushed and a new one
    /// starts with this frame. The message says how long the break was.
    Restarted(String),
}

/// A boundary found on the stream, as it is reported: with its segment number, how late,
/// and on which stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamReport {
    /// The boundary (frame counted from the current stream's first frame, at the analysis rate).
    pub boundary: Boundary,
    /// 1 for the first confirmed boundary of its level in the current stream, and so on (a
    /// provisional or withdrawn one: one more than the confirmed ones so far).
    pub index: usize,
    /// Analysis frames fed when it was reported minus its frame.
    pub latency_frames: u64,
    /// Which stream (1 for the first; a break starts the next).
    pub stream: usize,
}

impl StreamReport {
    /// The report as `mocap-seg live` prints it (after its `connection`), at analysis rate
    /// `fps`: the fields the Python package's `LiveSegmenter` returns too.
    pub fn json_fields(&self, fps: f64) -> serde_json::Map<String, serde_json::Value> {
        let b = &self.boundary;
        let serde_json::Value::Object(map) = serde_json::json!({
            "stream": self.stream, "level": b.level, "index": self.index,
            "frame": b.frame, "time": b.time, "novelty": b.novelty,
            "strength": b.strength, "scale": b.scale, "state": b.state.name(),
            "latency_frames": self.latency_frames, "latency_seconds": self.latency_frames as f64 / fps,
        }) else {
            unreachable!("an object")
        };
        map
    }
}

/// A line-by-line live segmentation of CSV rows or a BVH stream.
pub struct LiveStream {
    opts: AnalysisOptions,
    params: Vec<SegmentParams>,
    source_fps: Option<f64>,
    decoder: StreamDecoder,
    /// The points of a source that gives them itself ([`skeleton`](LiveStream::skeleton)):
    /// names and parents; lines are not read then.
    given: Option<(Vec<String>, Vec<Option<usize>>)>,
    /// Points analysed (all, or those `opts.points` selects), once the header is known.
    selected: Option<Vec<usize>>,
    state: Option<(LiveAnalyzer, Resampler)>,
    /// The selected points of the last frame taken.
    frame: Vec<f64>,
    last_time: f64,
    found: Vec<usize>,
    faults: usize,
    stream: usize,
    out: Vec<StreamReport>,
    /// The last time steps between frames (a ring), to see dropped frames.
    steps: [f64; STEPS],
    n_steps: usize,
    /// Frames skipped since the last one taken (their values were not finite).
    bridged: u64,
    /// Boundaries of one line (capacity kept between lines).
    scratch: Vec<Boundary>,
    /// Whether boundaries are announced provisionally ([`LiveAnalyzer::set_provisional`]).
    provisional: bool,
}

/// An error that ends the stream: its header cannot be read, or the settings do not fit it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct StreamError(pub String);

impl LiveStream {
    /// A stream analysed with `opts` (an automatic window: the octave around
    /// [`LIVE_AUTO_WINDOW_SECONDS`](super::live::LIVE_AUTO_WINDOW_SECONDS)); `source_fps` times
    /// CSV rows without a time column and overrides a BVH frame time.
    pub fn new(opts: &AnalysisOptions, source_fps: Option<f64>) -> Result<Self, ParamError> {
        if let Some(f) = source_fps
            && !(f.is_finite() && f > 0.0 && f <= 1e6)
        {
            return Err(ParamError::range("the source rate", "between 0 and 1e6 fps", f));
        }
        let params = live_params(opts)?;
        // the settings are checked now, not at the first frame (a one-point probe)
        LiveAnalyzer::new(opts, &params, 1, None)?;
        Ok(LiveStream {
            found: vec![0; params.len()],
            opts: opts.clone(),
            params,
            source_fps,
            decoder: StreamDecoder::new(source_fps),
            given: None,
            selected: None,
            state: None,
            frame: Vec::new(),
            last_time: f64::NEG_INFINITY,
            faults: 0,
            stream: 1,
            out: Vec::new(),
            scratch: Vec::new(),
            steps: [0.0; STEPS],
            n_steps: 0,
            bridged: 0,
            provisional: false,
        })
    }

    /// Announces boundaries provisionally, then confirms or withdraws them (see
    /// [`LiveAnalyzer::set_provisional`]); for the streams that start after the call.
    pub fn set_provisional(&mut self, on: bool) {
        self.provisional = on;
    }

    /// The levels' parameters.
    pub fn params(&self) -> &[SegmentParams] {
        &self.params
    }

    /// Analysis rate.
    pub fn fps(&self) -> f64 {
        self.opts.fps
    }

    /// Every point of the source (the header's or the [`skeleton`](Self::skeleton)'s).
    fn all_names(&self) -> &[String] {
        self.given.as_ref().map_or(self.decoder.names(), |g| &g.0)
    }

    fn all_parents(&self) -> &[Option<usize>] {
        self.given.as_ref().map_or(self.decoder.parents(), |g| &g.1)
    }

    /// Names of the analysed points (empty before the header).
    pub fn names(&self) -> Vec<String> {
        let all = self.all_names();
        self.selected.as_ref().map_or_else(Vec::new, |s| s.iter().map(|&i| all[i].clone()).collect())
    }

    /// Parents of the analysed points, as indices into [`names`](Self::names).
    pub fn parents(&self) -> Vec<Option<usize>> {
        self.selected.as_ref().map_or_else(Vec::new, |s| selected_parents(self.all_parents(), s))
    }

    /// The analysed points of the last frame taken (`3 * points` values; empty before one).
    pub fn last_frame(&self) -> &[f64] {
        &self.frame
    }

    /// Each level's newest smoothed novelty value and its frame (see
    /// [`LiveAnalyzer::novelty`]); `None` before the first.
    pub fn novelty(&self, level: usize) -> Option<(usize, f64)> {
        self.state.as_ref().and_then(|(live, _)| live.novelty(level))
    }

    /// Faults reported so far (lines skipped and breaks).
    pub fn faults(&self) -> usize {
        self.faults
    }

    /// Number of the current stream (1 for the first; a break or a
    /// [`finish`](Self::finish) starts the next).
    pub fn stream(&self) -> usize {
        self.stream
    }

    /// Analysis frames fed in the current stream.
    pub fn ticks(&self) -> u64 {
        self.state.as_ref().map_or(0, |(_, r)| r.ticks())
    }

    /// Takes one line (without or with its line ending). Boundaries it confirms wait in
    /// [`drain`](Self::drain). `Err` only when the stream cannot go on: its header cannot be
    /// read, or the settings do not fit its points.
    pub fn line(&mut self, line: &str) -> Result<LineOutcome, StreamError> {
        if self.given.is_some() {
            return Err(StreamError("this stream's points come from its skeleton, not from lines".into()));
        }
        let frame = match self.decoder.line(line) {
            Ok(Some(f)) => f,
            Ok(None) => {
                if self.selected.is_none() && !self.decoder.names().is_empty() {
                    self.select()?;
                }
                return Ok(LineOutcome::Header);
            }
            Err(e) if self.decoder.names().is_empty() => return Err(StreamError(e.to_string())),
            Err(e) => return Ok(self.fault(e.to_string())),
        };
        self.take(frame.time, &frame.positions)
    }

    /// Gives the points of a source that is not text (a VMC skeleton): their names and
    /// parents. Frames then come by [`frame`](Self::frame). `Err` when the settings do not
    /// fit the points (no point selected).
    pub fn skeleton(&mut self, names: Vec<String>, parents: Vec<Option<usize>>) -> Result<(), StreamError> {
        assert_eq!(names.len(), parents.len(), "a parent per point");
        self.given = Some((names, parents));
        self.selected = None;
        self.select()
    }

    /// Takes one frame of every [`skeleton`](Self::skeleton) point (`3 * points` world
    /// positions, NaN where missing) at `time` seconds; as [`line`](Self::line) does a row.
    pub fn frame(&mut self, time: f64, positions: &[f64]) -> Result<LineOutcome, StreamError> {
        let Some(points) = self.given.as_ref().map(|g| g.0.len()) else {
            return Err(StreamError("no skeleton yet: its points come first".into()));
        };
        if positions.len() != 3 * points {
            let why = format!("{} values, not 3 per point of the skeleton ({points})", positions.len());
            return Ok(self.fault(why));
        }
        self.take(time, positions)
    }

    /// A decoded frame of every point: checked, resampled and analysed.
    fn take(&mut self, time: f64, positions: &[f64]) -> Result<LineOutcome, StreamError> {
        if self.selected.is_none() {
            self.select()?;
        }
        let selected = self.selected.as_ref().expect("selected above");
        self.frame.clear();
        for &i in selected {
            self.frame.extend_from_slice(&positions[3 * i..3 * i + 3]);
        }
        if self.frame.iter().any(|v| !v.is_finite()) {
            // its slot is bridged like a dropped frame's, and already reported
            self.bridged += 1;
            return Ok(self.fault("missing or non-finite values, frame skipped (bridged)".into()));
        }
        if time.is_nan() || time <= self.last_time {
            return Ok(self.fault(format!("time {} is not after {}, frame skipped", secs(time), secs(self.last_time))));
        }
        if self.state.is_none() {
            let points = selected.len();
            let mut live = LiveAnalyzer::new(&self.opts, &self.params, points, Some(self.parents()))
                .map_err(|e| StreamError(e.to_string()))?;
            live.set_provisional(self.provisional);
            self.state = Some((live, Resampler::new(self.opts.fps, 3 * points)));
        }
        let mut outcome = LineOutcome::Frame;
        if self.last_time.is_finite() && time - self.last_time <= STREAM_GAP_SECONDS {
            outcome = self.watch_step(time - self.last_time);
        } else if self.last_time.is_finite() {
            let gap = time - self.last_time;
            self.faults += 1;
            self.flush();
            self.stream += 1;
            outcome = LineOutcome::Restarted(format!("{} s without frames: the stream restarts here", secs(gap)));
        }
        self.last_time = time;
        let (live, resampler) = self.state.as_mut().expect("created above");
        let mut confirmed = std::mem::take(&mut self.scratch);
        resampler.push(time, &self.frame, |tick| confirmed.extend_from_slice(live.push(tick)));
        let fed = resampler.ticks();
        for b in confirmed.drain(..) {
            self.record(b, fed);
        }
        self.scratch = confirmed;
        Ok(outcome)
    }

    /// Ends the stream (the source closed): its last boundaries wait in
    /// [`drain`](Self::drain); the next line starts a new stream, header first.
    pub fn finish(&mut self) {
        self.flush();
        self.decoder = StreamDecoder::new(self.source_fps);
        self.given = None;
        self.selected = None;
        self.state = None;
        self.frame.clear();
        self.stream += 1;
    }

    /// The boundaries confirmed since the last call, in order.
    pub fn drain(&mut self) -> std::vec::Drain<'_, StreamReport> {
        self.out.drain(..)
    }

    fn select(&mut self) -> Result<(), StreamError> {
        let names = self.all_names();
        let idx = match &self.opts.points {
            Some(list) => select_indices(names, list).map_err(|e| StreamError(e.to_string()))?,
            None => (0..names.len()).collect(),
        };
        if idx.len() > MAX_STREAM_POINTS {
            return Err(StreamError(format!(
                "{} points, more than a stream may have ({MAX_STREAM_POINTS})",
                idx.len()
            )));
        }
        self.selected = Some(idx);
        Ok(())
    }

    /// Notes a step between frames; a step well above the usual one means dropped frames.
    fn watch_step(&mut self, step: f64) -> LineOutcome {
        let mut outcome = LineOutcome::Frame;
        if self.n_steps >= STEPS / 2 {
            let mut recent = self.steps;
            let recent = &mut recent[..self.n_steps.min(STEPS)];
            recent.sort_by(f64::total_cmp);
            let usual = recent[recent.len() / 2];
            // frames skipped for their values were reported already
            let missing = if usual > 0.0 && step > 1.8 * usual {
                ((step / usual).round() as u64 - 1).saturating_sub(self.bridged)
            } else {
                0
            };
            if missing > 0 {
                self.faults += 1;
                outcome = LineOutcome::Bridged(format!(
                    "{} s since the last frame: about {missing} frame{} missing, bridged",
                    secs(step),
                    if missing == 1 { "" } else { "s" }
                ));
            }
        }
        self.steps[self.n_steps % STEPS] = step;
        self.n_steps += 1;
        self.bridged = 0;
        outcome
    }

    fn fault(&mut self, why: String) -> LineOutcome {
        self.faults += 1;
        LineOutcome::Skipped(why)
    }

    /// Flushes the current stream's analysis (its boundaries go out) and clears its clock.
    fn flush(&mut self) {
        if let Some((live, resampler)) = self.state.as_mut() {
            let fed = resampler.ticks();
            let rest = live.finish();
            resampler.reset();
            for b in rest {
                self.record(b, fed);
            }
        }
        self.found.iter_mut().for_each(|c| *c = 0);
        self.last_time = f64::NEG_INFINITY;
        self.n_steps = 0;
        self.bridged = 0;
    }

    fn record(&mut self, b: Boundary, fed: u64) {
        let index = super::live::segment_number(&mut self.found, &b);
        self.out.push(StreamReport {
            boundary: b,
            index,
            latency_frames: fed.saturating_sub(b.frame as u64),
            stream: self.stream,
        });
    }
}

/// Seconds as people read them: plain up to a million, then with an exponent.
fn secs(t: f64) -> String {
    if t.abs() < 1e6 { format!("{}", (t * 1e6).round() / 1e6) } else { format!("{t:e}") }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::Width;

    /// Two points that stand still, then one moves back and forth: a boundary near 4 s.
    fn rows(from: usize, to: usize, fps: f64) -> Vec<String> {
        (from..to)
            .map(|i| {
                let t = i as f64 / fps;
                let x = if t < 4.0 { 0.0 } else { (t * 6.0).sin() };
                format!("{t},{x},1,0,0,0,0")
            })
            .collect()
    }

    fn opts() -> AnalysisOptions {
        let mut o = AnalysisOptions::default();
        o.levels[0].window = Width::Seconds(2.0);
        o
    }

    fn run(live: &mut LiveStream, lines: &[String]) -> (Vec<LineOutcome>, Vec<StreamReport>) {
        let mut outcomes = Vec::new();
        let mut found = Vec::new();
        for l in lines {
            outcomes.push(live.line(l).unwrap());
            found.extend(live.drain());
        }
        (outcomes, found)
    }

    #[test]
    fn a_break_in_the_clock_flushes_and_starts_the_next_stream() {
        let mut live = LiveStream::new(&opts(), None).unwrap();
        let mut lines = vec!["time,A.x,A.y,A.z,B.x,B.y,B.z".to_string()];
        lines.extend(rows(0, 240, 30.0));
        // 2 s without frames, then the same motion again (its clock later by 10 s)
        lines.extend(rows(300, 540, 30.0));
        let (outcomes, found) = run(&mut live, &lines);
        assert_eq!(outcomes.iter().filter(|o| matches!(o, LineOutcome::Restarted(_))).count(), 1);
        assert!(matches!(outcomes[241], LineOutcome::Restarted(_)), "{:?}", outcomes[241]);
        let first: Vec<_> = found.iter().filter(|b| b.stream == 1).collect();
        assert!(first.iter().any(|b| (b.boundary.frame as i64 - 120).abs() <= 3), "{found:?}");
        assert_eq!(live.stream(), 2);
        assert_eq!(live.faults(), 1);
        // the first stream's last boundaries came out at the break, numbered from 1
        assert!(first.iter().enumerate().all(|(k, b)| b.index == k + 1));
        live.finish();
        let second: Vec<_> = live.drain().collect();
        assert!(second.iter().all(|b| b.stream == 2 && b.boundary.frame < 240));
    }

    #[test]
    fn bad_frames_are_skipped_and_counted_and_a_bad_header_ends_the_stream() {
        let mut live = LiveStream::new(&opts(), None).unwrap();
        assert_eq!(live.line("time,A.x,A.y,A.z").unwrap(), LineOutcome::Header);
        assert_eq!(live.line("0,1,2,3").unwrap(), LineOutcome::Frame);
        assert!(matches!(live.line("0.1,nan,2,3").unwrap(), LineOutcome::Skipped(w) if w.contains("non-finite")));
        assert!(matches!(live.line("0.0,1,2,3").unwrap(), LineOutcome::Skipped(w) if w.contains("not after")));
        assert!(matches!(live.line("0.2,1,x,3").unwrap(), LineOutcome::Skipped(_)));
        assert_eq!(live.line("0.3,1,2,3").unwrap(), LineOutcome::Frame);
        assert_eq!(live.faults(), 3);
        for k in 4..=20 {
            assert_eq!(live.line(&format!("{},1,2,3", k as f64 / 10.0)).unwrap(), LineOutcome::Frame);
        }
        // 2.0 s to 2.3 s: two frames are missing
        let drop = live.line("2.3,1,2,3").unwrap();
        assert!(matches!(&drop, LineOutcome::Bridged(w) if w.contains("about 2 frames missing")), "{drop:?}");
        assert_eq!(live.faults(), 4);
        // a frame skipped for its values is bridged too, and not reported twice
        assert!(matches!(live.line("2.4,nan,2,3").unwrap(), LineOutcome::Skipped(_)));
        assert_eq!(live.line("2.5,1,2,3").unwrap(), LineOutcome::Frame);
        assert_eq!(live.faults(), 5);
        assert_eq!(live.last_frame(), [1.0, 2.0, 3.0]);
        assert!(LiveStream::new(&opts(), None).unwrap().line("A.x,A.y,A.z").is_err(), "no time, no rate");
        assert!(LiveStream::new(&opts(), Some(-1.0)).is_err());
    }

    #[test]
    fn selected_points_are_the_only_ones_analysed() {
        let mut o = opts();
        o.points = Some("B".into());
        let mut live = LiveStream::new(&o, None).unwrap();
        let mut lines = vec!["time,A.x,A.y,A.z,B.x,B.y,B.z".to_string()];
        lines.extend(rows(0, 240, 30.0));
        let (_, found) = run(&mut live, &lines);
        assert_eq!(live.names(), ["B"]);
        assert_eq!(live.last_frame(), [0.0, 0.0, 0.0]);
        // B never moves: nothing to find, where A's motion gives a boundary
        assert!(found.is_empty(), "{found:?}");
        o.points = Some("C".into());
        let mut live = LiveStream::new(&o, None).unwrap();
        assert!(live.line("time,A.x,A.y,A.z").unwrap_err().0.contains("no point matches 'C'"));
    }
}
