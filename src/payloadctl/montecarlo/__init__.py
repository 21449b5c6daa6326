"""Monte Carlo over random payload schedules, set-points, plant parameters and sensor noise."""

from .generate import RandomSpec as RandomSpec
from .generate import run_montecarlo as run_montecarlo
from .generate import variations as variations
