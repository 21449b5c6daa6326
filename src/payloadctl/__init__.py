"""payloadctl: adaptive fuzzy and sliding-mode control of robot joints with unknown, changing payloads.

Implements Beyhan, Lendek, Babuska, Wisse and Alci, "Adaptive Fuzzy and Sliding-Mode Control of a Robot
Manipulator with Varying Payload", IEEE CDC 2011. SI units throughout (the arm's input u is in metres).
"""

from .actuation import Actuator as Actuator
from .actuation import Sensor as Sensor
from .controllers import PID as PID
from .controllers import AdaptiveFuzzy as AdaptiveFuzzy
from .controllers import AdaptiveGainSMC as AdaptiveGainSMC
from .controllers import ComputedTorque as ComputedTorque
from .controllers import PayloadEstimator as PayloadEstimator
from .controllers import RobustFuzzy as RobustFuzzy
from .controllers import SlidingMode as SlidingMode
from .controllers import SlidingModeDesign as SlidingModeDesign
from .controllers import SuperTwisting as SuperTwisting
from .controllers import Switching as Switching
from .controllers import design_sliding_mode as design_sliding_mode
from .fuzzy import GaussianBasis as GaussianBasis
from .metrics import Metrics as Metrics
from .plants import DCServo as DCServo
from .plants import DelftArm as DelftArm
from .plants import DelftArmFull as DelftArmFull
from .plants import InputAffinePlant as InputAffinePlant
from .schedules import Schedule as Schedule
from .simulation import BatchResult as BatchResult
from .simulation import SimulationResult as SimulationResult
from .simulation import Status as Status
from .simulation import simulate as simulate
from .simulation import simulate_batch as simulate_batch

__version__ = "0.1.0"
