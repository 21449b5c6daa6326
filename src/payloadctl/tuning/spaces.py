"""Search spaces of the control laws: one table, keyed by the registry's controller short name.

Each entry maps a tunable field of the law's frozen dataclass to its :class:`Range` (bounds in the field's SI
unit, linear or log scale). A new law joins tuning and comparison by adding its entry to :data:`SPACES`.

============  =========================  ===========  =====  ==================================================
law           field                      bounds       scale  unit
============  =========================  ===========  =====  ==================================================
smc           ``gain``                   [1e-3, 100]  log    input unit (m for the arm, V for the servo)
smc           ``boundary_layer``         [1e-2, 100]  log    units of sigma (rad/s for a second-order plant)
smc           ``surface_slope``          [1, 1000]    log    1/s
afc           ``learning_rate_f``        [1, 1e7]     log    gamma_f of eq. (13)
afc           ``learning_rate_g``        [1, 1e8]     log    gamma_g of eq. (14)
st_smc        ``k1``                     [0.1, 1e4]   log    super-twisting gain on abs(sigma)^(1/2)
st_smc        ``k2``                     [1, 1e6]     log    super-twisting integral gain
st_smc        ``surface_slope``          [1, 1000]    log    1/s
adaptive_smc  ``adaptation_rate``        [0.1, 1e4]   log    gain growth rate, input units per s
adaptive_smc  ``threshold``              [1e-4, 1]    log    abs(sigma) below which the gain decreases
adaptive_smc  ``boundary_layer``         [1e-3, 10]   log    units of sigma
adaptive_smc  ``surface_slope``          [1, 1000]    log    1/s
robust_afc    ``robust_gain``            [1e-4, 100]  log    k_r, input units (and the AFC's two rates)
robust_afc    ``robust_boundary_layer``  [1e-3, 10]   log    phi of sat(e_s / phi)
payload_est   ``adaptation_rate``        [1e-6, 100]  log    gamma of the payload estimate
============  =========================  ===========  =====  ==================================================

PID (signed gains, whose sign follows the plant's input gain) and computed torque (a feedback tuple) have no
default space; give one with ``--space``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Range:
    """Bounds of one tunable field.

    Parameters
    ----------
    low, high : float
        Inclusive bounds, the field's SI unit; ``low < high``, both finite (``low > 0`` on a log scale).
    log : bool
        Sample the logarithm of the field uniformly (for gains spanning decades).
    """

    low: float
    high: float
    log: bool = False

    def check(self, name: str) -> None:
        """Raise ValueError naming ``name`` for bounds that are not finite, not ordered, or not positive on log."""
        lo, hi = self.low, self.high
        numbers = isinstance(lo, int | float) and isinstance(hi, int | float)
        if not (numbers and math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"space {name}=[{lo!r}, {hi!r}] is not allowed; allowed: finite bounds")
        if not lo < hi:
            raise ValueError(f"space {name}=[{lo!r}, {hi!r}] is not allowed; allowed: low < high")
        if self.log and lo <= 0:
            raise ValueError(f"space {name}=[{lo!r}, {hi!r}] on a log scale is not allowed; allowed: low > 0")

    def to_dict(self) -> dict:
        return {"low": float(self.low), "high": float(self.high), "log": bool(self.log)}


SPACES: dict[str, dict[str, Range]] = {
    "smc": {
        "gain": Range(1e-3, 100.0, log=True),
        "boundary_layer": Range(1e-2, 100.0, log=True),
        "surface_slope": Range(1.0, 1000.0, log=True),
    },
    "afc": {
        "learning_rate_f": Range(1.0, 1e7, log=True),
        "learning_rate_g": Range(1.0, 1e8, log=True),
    },
    "st_smc": {
        "k1": Range(0.1, 1e4, log=True),
        "k2": Range(1.0, 1e6, log=True),
        "surface_slope": Range(1.0, 1000.0, log=True),
    },
    "adaptive_smc": {
        "adaptation_rate": Range(0.1, 1e4, log=True),
        "threshold": Range(1e-4, 1.0, log=True),
        "boundary_layer": Range(1e-3, 10.0, log=True),
        "surface_slope": Range(1.0, 1000.0, log=True),
    },
    "robust_afc": {
        "learning_rate_f": Range(1.0, 1e7, log=True),
        "learning_rate_g": Range(1.0, 1e8, log=True),
        "robust_gain": Range(1e-4, 100.0, log=True),
        "robust_boundary_layer": Range(1e-3, 10.0, log=True),
    },
    "payload_est": {
        "adaptation_rate": Range(1e-6, 100.0, log=True),
    },
}
"""Controller short name -> {field -> Range}: the default search space of each law."""


def parse_range(text: str) -> tuple[str, Range]:
    """``FIELD=LOW,HIGH[,log]`` (the CLI's ``--space``) as ``(field, Range)``; ValueError for anything else."""
    field, sep, rest = text.partition("=")
    parts = [p.strip() for p in rest.split(",")]
    scale_ok = len(parts) == 2 or (len(parts) == 3 and parts[2] in ("log", "linear"))
    if not sep or not field.strip() or not scale_ok:
        raise ValueError(f"--space {text!r} is not allowed; allowed: FIELD=LOW,HIGH or FIELD=LOW,HIGH,log")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"--space {text!r} is not allowed; allowed: numbers for LOW and HIGH") from None
    return field.strip(), Range(lo, hi, log=len(parts) == 3 and parts[2] == "log")


def search_space(controller_name: str, controller, space: dict[str, Range] | None = None) -> dict[str, Range]:
    """The validated search space of one law.

    Parameters
    ----------
    controller_name : str
        Registry short name ("smc", "afc"): selects the default space in :data:`SPACES`.
    controller : frozen dataclass
        The scenario's controller, whose values (the paper's gains) must lie inside the bounds.
    space : dict or None
        Field -> Range replacing the default space (None: :data:`SPACES` ``[controller_name]``).

    Returns
    -------
    dict[str, Range]
        Field -> Range, in the order given.

    Raises
    ------
    ValueError
        One line naming the law or field: no space for the law, an empty space, a field that is not a float field
        of the controller, bad bounds, or bounds that leave out the controller's own value.
    """
    if space is None:
        if controller_name not in SPACES:
            raise ValueError(
                f"controller={controller_name!r} has no search space; allowed: {', '.join(SPACES)} "
                "(add its entry to payloadctl.tuning.spaces.SPACES, or give --space FIELD=LOW,HIGH)"
            )
        space = SPACES[controller_name]
    if not space:
        raise ValueError(f"the search space of {controller_name!r} is empty; allowed: at least one field")
    floats = [
        f.name for f in dataclasses.fields(controller) if f.init and isinstance(getattr(controller, f.name), float)
    ]
    out: dict[str, Range] = {}
    for name, rng in space.items():
        key = f"{controller_name}.{name}"
        if name not in floats:
            raise ValueError(f"space field {key!r} is not known; allowed: {', '.join(floats)}")
        if not isinstance(rng, Range):
            raise ValueError(f"space {key}={rng!r} is not allowed; allowed: a Range(low, high, log)")
        rng.check(key)
        value = getattr(controller, name)
        if not rng.low <= value <= rng.high:
            raise ValueError(
                f"space {key}=[{rng.low!r}, {rng.high!r}] leaves out the scenario's value {value!r}; "
                "allowed: bounds that contain it (the paper's gains are the first trial)"
            )
        out[name] = rng
    return out


def space_dict(space: dict[str, Range]) -> dict[str, dict]:
    """A space as plain data (for the study's configuration fingerprint)."""
    return {name: rng.to_dict() for name, rng in space.items()}
