"""Type stubs of flexcrank."""

import os
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Rig = Union[_Path, Mapping[str, Any]]
_Set = Optional[Mapping[str, Union[bool, int, float, str]]]
# progress(info): called on the calling thread with a dict (see synth and compare);
# its return value is ignored, an exception it raises stops the work and propagates.
_Progress = Optional[Callable[[Dict[str, Any]], Any]]

__version__: str
METHODS: Tuple[str, ...]

class Error(ValueError):
    """Bad input: the command line's one-line message."""

def simulate(rig: _Rig, set: _Set = ...) -> Dict[str, npt.NDArray[np.float64]]:
    """The trajectory of ``flexcrank simulate`` (one array per CSV column)."""

def responses(
    rig: _Rig,
    designs: Mapping[str, npt.ArrayLike],
    set: _Set = ...,
    threads: Optional[int] = ...,
) -> npt.NDArray[np.float64]:
    """w_mid of many designs (designs x samples).

    ``threads``: a pool of that many threads for this call (default: rayon's global
    pool); the array is the same to the bit for any count. A design that cannot be
    simulated raises ``flexcrank.Error`` ``"design i: ..."`` (the first by index).
    """

class Problem:
    """An experiment's identification problem (x in SI, in the order of ``keys``)."""

    def __init__(self, experiment: _Path) -> None: ...
    @property
    def keys(self) -> list[str]: ...
    @property
    def bounds(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def reference(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def initial(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def evaluations(self) -> int: ...
    def residuals(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def cost(self, x: npt.ArrayLike) -> float: ...
    def residuals_batch(
        self, xs: npt.ArrayLike, threads: Optional[int] = ...
    ) -> npt.NDArray[np.float64]:
        """Residuals of every row of ``xs`` (designs x residuals; NaN rows for designs
        that cannot be simulated). ``threads``: a pool of that many threads for this
        call (default: rayon's global pool); the same bits for any count."""

def synth(
    experiment: _Path,
    seed: Optional[int] = ...,
    method: Optional[str] = ...,
    budget: Optional[int] = ...,
    threads: Optional[int] = ...,
    progress: _Progress = ...,
) -> Dict[str, Any]:
    """What ``summary.json`` of ``flexcrank synth`` holds.

    ``threads``: a pool of that many threads simulates (default: rayon's global pool);
    the summary is the same for any count. ``progress(info)`` is called on the calling
    thread after every batch the method evaluated, ``info`` with keys ``method``,
    ``batch``, ``generation``, ``evaluations``, ``budget`` (None: no budget),
    ``best_error`` and ``best``. An exception from ``progress``, or KeyboardInterrupt,
    stops the run and propagates.
    """

def compare(
    experiment: _Path,
    methods: Optional[Union[str, Iterable[str]]] = ...,
    budget: Optional[int] = ...,
    seeds: Optional[int] = ...,
    threads: Optional[int] = ...,
    progress: _Progress = ...,
) -> Dict[str, npt.NDArray[Any]]:
    """The rows of ``runs.csv`` of ``flexcrank compare`` as columns.

    ``threads``: a pool of that many threads runs the runs (default: rayon's global
    pool); the same bits for any count. ``progress(info)`` is called on the calling
    thread after every finished run, ``info`` with keys ``finished``, ``total``,
    ``method``, ``instance``, ``seed``, ``evaluations``, ``best_error`` and
    ``success``. An exception from ``progress``, or KeyboardInterrupt, stops the
    comparison and propagates.
    """
