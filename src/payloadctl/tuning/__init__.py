"""Tuning the control laws on Monte Carlo batches (Optuna) and a league table of tuned laws.

- :mod:`~payloadctl.tuning.spaces`: the search space of each law, keyed by the registry's short name;
- :mod:`~payloadctl.tuning.objective`: the cost of one trial on fixed random scenarios (feasibility-aware);
- :mod:`~payloadctl.tuning.study`: the resumable ask/tell driver, locally or on Dask;
- :mod:`~payloadctl.tuning.output`: ``best.toml`` and the trials table;
- :mod:`~payloadctl.tuning.compare`: every law on the same random scenarios, a ranked league table.
"""

from .objective import Problem as Problem
from .objective import evaluate as evaluate
from .objective import make_problem as make_problem
from .spaces import SPACES as SPACES
from .spaces import Range as Range
from .spaces import search_space as search_space
from .study import TuneConfig as TuneConfig
from .study import TuneReport as TuneReport
from .study import tune as tune
