"""Sweeps over controller gains, plant parameters and scenario settings: TOML in, a resumable results store out.

Every point of a sweep is a Monte Carlo batch (:func:`payloadctl.montecarlo.run_montecarlo`) summarised by
:func:`payloadctl.montecarlo.summarize`; points are grouped in chunks, which run locally or as Dask tasks and are
committed to a SQLite store one chunk per transaction, so that a killed sweep resumes where it stopped.
"""

from ._config import MAX_POINTS as MAX_POINTS
from ._config import Axis as Axis
from ._config import Sweep as Sweep
from ._config import load_sweep as load_sweep
from ._config import load_sweep_text as load_sweep_text
from ._config import parse_sweep as parse_sweep
from ._execute import SweepReport as SweepReport
from ._execute import run_chunk as run_chunk
from ._execute import run_point as run_point
from ._execute import run_sweep as run_sweep
from ._points import build as build
from ._points import point_seed as point_seed
from ._points import point_values as point_values
from ._store import SweepStore as SweepStore
