"""Simulation engine: sampled controller with zero-order hold, RK4 plant, schedules, in-kernel metrics."""

from .batch import BatchResult as BatchResult
from .batch import run_cases as run_cases
from .batch import simulate_batch as simulate_batch
from .setup import Status as Status
from .simulate import INPUT_LIMIT_SHARE as INPUT_LIMIT_SHARE
from .simulate import SimulationResult as SimulationResult
from .simulate import integrate_open_loop as integrate_open_loop
from .simulate import simulate as simulate
