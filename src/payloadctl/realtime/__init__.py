"""Real-time experiments: the paper's Section V-B loop against a device (a lab servo, or ``payloadctl servo-sim``).

==========================================  ===========================================================
name                                        what it is
==========================================  ===========================================================
:func:`run`                                 the real-time loop: read, reference, law, write, log
:class:`LoopConfig`, :class:`RunResult`     its timing and safety settings, and its outcome
:class:`Stepper`, :class:`Reference`        the simulation's law and prefilter, one sample at a time
:func:`open_device`                         ``udp://HOST:PORT`` or ``serial:///dev/ttyX`` as a device
:class:`ServoConfig`, :class:`ServoEngine`  the simulated servo (eq. 28) behind the wire format
:class:`SimulatedServo`                     that servo served over UDP by another process
:func:`simulate_delayed`                    the same loop offline, with an input delay
:mod:`~payloadctl.realtime.protocol`        the wire format (version 2)
:mod:`~payloadctl.realtime.describe`        what a device says it is, checked against the scenario
==========================================  ===========================================================
"""

from .device import Device as Device
from .device import DeviceError as DeviceError
from .device import SerialDevice as SerialDevice
from .device import UdpDevice as UdpDevice
from .device import open_device as open_device
from .loop import LoopConfig as LoopConfig
from .loop import Outcome as Outcome
from .loop import RunResult as RunResult
from .loop import run as run
from .offline import simulate_delayed as simulate_delayed
from .runlog import RunLog as RunLog
from .runlog import log_metrics as log_metrics
from .servo_sim import ServoConfig as ServoConfig
from .servo_sim import ServoEngine as ServoEngine
from .servo_sim import SimulatedServo as SimulatedServo
from .stepper import Reference as Reference
from .stepper import Stepper as Stepper

__all__ = [
    "Device",
    "DeviceError",
    "LoopConfig",
    "Outcome",
    "Reference",
    "RunLog",
    "RunResult",
    "SerialDevice",
    "ServoConfig",
    "ServoEngine",
    "SimulatedServo",
    "Stepper",
    "UdpDevice",
    "log_metrics",
    "open_device",
    "run",
    "simulate_delayed",
]
