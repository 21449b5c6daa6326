"""Controllers: the paper's adaptive fuzzy and sliding-mode laws and the baselines, generic in the order n.

The paper's laws are :class:`AdaptiveFuzzy` (Section III) and :class:`SlidingMode` (Section IV); the baselines
(docs/guide/laws.rst) are :class:`PID`, :class:`ComputedTorque` (payload known or fixed), :class:`SuperTwisting`,
:class:`AdaptiveGainSMC`, :class:`RobustFuzzy` and :class:`PayloadEstimator`; :class:`Dual` pairs a macro law
with a micro law on the full joint's two actuators.
"""

from ._base import MODEL_ROWS as MODEL_ROWS
from ._base import model_step as model_step
from .adaptive_fuzzy import AdaptiveFuzzy as AdaptiveFuzzy
from .adaptive_fuzzy import feedback_from_poles as feedback_from_poles
from .adaptive_fuzzy import lyapunov_p as lyapunov_p
from .adaptive_gain_smc import AdaptiveGainSMC as AdaptiveGainSMC
from .computed_torque import ComputedTorque as ComputedTorque
from .dual import Dual as Dual
from .payload_estimation import PayloadEstimator as PayloadEstimator
from .pid import PID as PID
from .robust_fuzzy import RobustFuzzy as RobustFuzzy
from .sliding_mode import SlidingMode as SlidingMode
from .sliding_mode import SlidingModeDesign as SlidingModeDesign
from .sliding_mode import Switching as Switching
from .sliding_mode import design_sliding_mode as design_sliding_mode
from .super_twisting import SuperTwisting as SuperTwisting

Controller = (
    AdaptiveFuzzy
    | SlidingMode
    | PID
    | ComputedTorque
    | SuperTwisting
    | AdaptiveGainSMC
    | RobustFuzzy
    | PayloadEstimator
)
"""Any control law of the package (a union type, for annotations)."""
