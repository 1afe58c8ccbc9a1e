"""Cut motion capture into segments (J. I. Mendoza's online novelty algorithm).

The segmenter of bevy_mocap_seg as a native module: the same loaders, settings, documents and
live rule as the `mocap-seg` command, so a result here is the command's result as Python
objects. The GIL is released while a take is read and analysed.

Settings (``**options``) are the command line's segmentation options with ``_`` for ``-``:
``method`` ("default" or "paper"), ``window`` (seconds), ``granularity`` ("coarse", "medium",
"fine"), ``n_nov``, ``levels`` (list of seconds), ``filter``, ``n_filt``, ``theta``, ``mode``
("offline" or "online"), ``derivative``, ``distance`` ("euclidean", "cityblock", "cosine"),
``alpha_nov``, ``alpha_filt``, ``features`` ("body" or "world"), ``pose_weight``,
``energy_weight``, ``root_weight``, ``feature_window``, ``peaks`` ("prominent" or "all"),
``min_segment``, ``min_prominence``, ``min_strength``, ``peak_horizon``, ``points`` (names or
globs, comma-separated), ``curves`` (keep the smoothed novelty), and ``analysis_fps`` (the
command's ``--fps``, the analysis rate; 30). Reading a file: ``skeleton`` (an AMC's ASF),
``animation`` (glTF/FBX name or index), ``source_fps``, ``end_sites``.
"""

import os
from typing import Any, Dict, List, Optional, Sequence, Union, final

import numpy as np
import numpy.typing as npt

__all__ = ["Clip", "Error", "FORMATS", "LiveSegmenter", "__version__", "eval", "kinds", "load", "segment", "segment_positions", "segments_where"]

__version__: str
FORMATS: str
"""The file formats this build reads, as the command lists them."""

_PathLike = Union[str, "os.PathLike[str]"]
_Document = Dict[str, Any]
"""A segments document: the JSON `mocap-seg segment` writes, as dicts and lists."""

class Error(ValueError):
    """Input or settings mocap-seg cannot use; the message is the command's one-line error."""

@final
class Clip:
    """A loaded take."""

    @property
    def positions(self) -> npt.NDArray[np.float64]:
        """World positions, shape (frames, points, 3), read-only (the same array at every
        access; copy it to change it). Gaps are as the file has them: NaN, or 0 in a QTM TSV
        export (``segment(clip)`` fills them as the file's format says; an array's gaps are
        NaN)."""
    @property
    def names(self) -> List[str]:
        """Point names (joints or markers)."""
    @property
    def parents(self) -> List[Optional[int]]:
        """Each point's parent index; None for roots and markers."""
    @property
    def fps(self) -> float:
        """Frames per second."""
    @property
    def frames(self) -> int:
        """Number of frames."""
    @property
    def format(self) -> str:
        """The format's name ("bvh", "c3d", ...)."""
    @property
    def path(self) -> str:
        """The file it was read from."""
    def __len__(self) -> int: ...

def load(
    path: _PathLike,
    *,
    skeleton: Optional[_PathLike] = None,
    animation: Union[str, int, None] = None,
    source_fps: Optional[float] = None,
    end_sites: bool = False,
) -> Clip:
    """Reads a motion file (any format of FORMATS)."""

def segment(
    source: Union[_PathLike, Clip, npt.ArrayLike],
    fps: Optional[float] = None,
    *,
    names: Optional[Sequence[str]] = None,
    parents: Optional[Sequence[Optional[int]]] = None,
    name: Optional[str] = None,
    **options: Any,
) -> _Document:
    """Segments a motion file, a loaded Clip (as its file: the same document), or an array
    of positions (then ``fps`` is its frame rate, as in segment_positions). For a file,
    ``fps`` overrides its source rate. Returns the document `mocap-seg segment` writes."""

def segment_positions(
    positions: npt.ArrayLike,
    fps: float,
    *,
    names: Optional[Sequence[str]] = None,
    parents: Optional[Sequence[Optional[int]]] = None,
    name: Optional[str] = None,
    **options: Any,
) -> _Document:
    """Segments positions already in memory (from ezc3d, a Blender armature, ...): shape
    (frames, points, 3) or (frames, 3 * points) at ``fps``, in any units. With ``parents``
    (a parent index per point, None for a root) it is a skeleton, to be given Y up as the
    loaders give one; else a marker set, whose up axis is found from the data. ``name`` is
    the document's source path ("array")."""

def eval(
    result: Union[_Document, _PathLike, Sequence[float]],
    labels: Union[_PathLike, _Document, Sequence[float]],
    *,
    tolerances: Sequence[float] = ...,
    duration: Optional[float] = None,
    take: Optional[str] = None,
    label_rate: Optional[float] = None,
) -> Dict[str, Any]:
    """Scores boundaries against human labels as `mocap-seg eval` does (docs/EVALUATION.md),
    at ``tolerances`` seconds (0.5 and 1 unless given):
    ``{"take", "duration", "scores": {"matches": [{tolerance, tp, precision, recall, f1,
    median_offset}], "covering", ...}}``. ``labels`` is a label file (Zhou/HACA, per-frame
    or per-block, a list of times; ``take`` picks a take of a file holding many) or a list
    of times."""

def kinds(
    paths: Sequence[_PathLike], *, factor: Optional[float] = None, by_locomotion: bool = False, **options: Any
) -> Dict[str, Any]:
    """Groups the segments of takes into kinds across all of them: motion files, folders
    (every motion file below) and library folders written by `mocap-seg batch`. Returns the
    document `mocap-seg kinds --json` prints (``threshold``, ``kinds``: representative and
    segments, each with its ``locomotion`` and ``auto_tags``). ``by_locomotion``: a walk or a
    run is of the kind of its locomotion whatever its style (`kinds --by-locomotion`)."""

def segments_where(paths: Sequence[_PathLike], filter: str, **options: Any) -> Dict[str, Any]:
    """The segments of takes (motion files, folders, library folders) whose locomotion meets
    ``filter`` (``"gait=walk,speed>1.0,turn<-20"``, as `mocap-seg find --where`). Returns the
    document `mocap-seg find --in PATHS --where FILTER --json` prints (``where``,
    ``library_segments``, ``results``)."""

@final
class LiveSegmenter:
    """Segments frames as they arrive, with the rule of `mocap-seg live`: the boundaries of
    a take pushed frame by frame, then finished, are `segment --mode online`'s."""

    def __new__(
        cls,
        names: Sequence[str],
        parents: Optional[Sequence[Optional[int]]] = None,
        *,
        provisional: bool = False,
        **options: Any,
    ) -> "LiveSegmenter": ...
    def push(self, time: float, positions: npt.ArrayLike) -> List[Dict[str, Any]]:
        """Takes the frame at ``time`` seconds (points x 3 world positions); returns the
        boundaries it confirmed: dicts with a `mocap-seg live` line's fields (stream, level,
        index, frame, time, novelty, strength, scale, state, latency_frames,
        latency_seconds)."""
    def push_frames(self, times: Sequence[float], positions: npt.ArrayLike) -> List[Dict[str, Any]]:
        """Takes many frames (times: n; positions: n x points x 3), the GIL released."""
    def finish(self) -> List[Dict[str, Any]]:
        """Ends the take and returns its last boundaries; the next push starts a new stream."""
    @property
    def faults(self) -> int:
        """Frames skipped or bridged, and breaks in the clock, so far."""
    @property
    def last_fault(self) -> Optional[str]:
        """Why the last fault happened."""
    @property
    def fps(self) -> float:
        """The analysis rate."""
    @property
    def stream(self) -> int:
        """The current stream's number (1 first)."""
