"""Controllers: indirect adaptive fuzzy control and sliding-mode control, generic in the order n."""

from .adaptive_fuzzy import AdaptiveFuzzy as AdaptiveFuzzy
from .adaptive_fuzzy import feedback_from_poles as feedback_from_poles
from .adaptive_fuzzy import lyapunov_p as lyapunov_p
from .sliding_mode import SlidingMode as SlidingMode
from .sliding_mode import SlidingModeDesign as SlidingModeDesign
from .sliding_mode import Switching as Switching
from .sliding_mode import design_sliding_mode as design_sliding_mode

Controller = AdaptiveFuzzy | SlidingMode
