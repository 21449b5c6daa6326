"""Monte Carlo over random payload schedules, set-points, plant parameters and sensor noise.

- :func:`variations` / :func:`run_montecarlo`: random variations of a scenario (per-run ``SeedSequence``) and one
  controller's batch over them (metrics only);
- :func:`summarize`: flat per-batch statistics (medians, 5th/95th percentiles, bootstrap intervals, divergence
  rate);
- :func:`monte_carlo`: several controllers over the same variations, in chunks, with per-run tables
  (:mod:`payloadctl.montecarlo.table`: Parquet or CSV).
"""

from .experiment import MonteCarloResult as MonteCarloResult
from .experiment import monte_carlo as monte_carlo
from .generate import RandomSpec as RandomSpec
from .generate import largest_payload as largest_payload
from .generate import run_montecarlo as run_montecarlo
from .generate import run_variations as run_variations
from .generate import variations as variations
from .summary import bootstrap_median_interval as bootstrap_median_interval
from .summary import bootstrap_median_intervals as bootstrap_median_intervals
from .summary import concatenate as concatenate
from .summary import summarize as summarize
from .table import read_table as read_table
from .table import write_table as write_table
