"""Payload identification from the arm's regressor: excitation design, batch and physically consistent
estimates, and online estimation with change detection.

- :mod:`.excitation`: finite Fourier series optimised for the condition number of the stacked regressor;
- :mod:`.batch`: least squares and weighted least squares on the identifiable columns, with covariance;
- :mod:`.consistent`: the estimate under a positive semidefinite pseudo-inertia (cvxpy, optional);
- :mod:`.online`: recursive least squares with forgetting and a CUSUM detector of payload changes;
- :mod:`.experiment`: simulated torque logs (exact inverse dynamics plus noise);
- ``run``: one simulated identification end to end (:func:`identify_tool_load`).
"""

from __future__ import annotations

from .batch import PayloadEstimate as PayloadEstimate
from .batch import identifiable as identifiable
from .batch import least_squares as least_squares
from .batch import payload_torque as payload_torque
from .batch import weighted_least_squares as weighted_least_squares
from .consistent import consistent_estimate as consistent_estimate
from .consistent import pseudo_inertia as pseudo_inertia
from .excitation import ExcitationDesign as ExcitationDesign
from .excitation import FourierTrajectory as FourierTrajectory
from .excitation import condition_number as condition_number
from .excitation import design_excitation as design_excitation
from .experiment import TorqueLog as TorqueLog
from .experiment import simulate_log as simulate_log
from .experiment import tool_load as tool_load
from .online import OnlineResult as OnlineResult
from .online import online_estimate as online_estimate
from .run import IdentificationRun as IdentificationRun
from .run import identify_tool_load as identify_tool_load
