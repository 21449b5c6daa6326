"""Search spaces of the control laws: one table, keyed by the registry's controller short name.

Each entry maps a tunable field of the law's frozen dataclass to its :class:`Range` (bounds in the field's SI
unit, linear or log scale). Each law declares its space in its :class:`~payloadctl.lawspec.LawSpec` (``space``);
:data:`SPACES` collects them from :func:`payloadctl.laws.all_laws`. :class:`Range` is ``payloadctl.lawspec.Range``.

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
pid           ``proportional_gain``      [1e-2, 1e3]  log    abs(Kp), input units per rad; signed (below)
pid           ``integral_gain``          [0.1, 1e6]   log    abs(Ki), input units per (rad s); signed
pid           ``derivative_gain``        [1e-3, 100]  log    abs(Kd), input units per (rad/s); signed
ct_oracle     ``bandwidth``              [0.1, 1e3]   log    w, rad/s: every error pole at -w (below)
ct_nominal    ``bandwidth``              [0.1, 1e3]   log    w, rad/s: every error pole at -w
============  =========================  ===========  =====  ==================================================

**Signed ranges (PID).** The PID gains carry the sign of the plant's input gain (negative for the arm, positive
for the servo), so one interval cannot serve every scenario. A ``signed`` range bounds the magnitude, on a log scale
as for the other gains, and :func:`search_space` gives it the sign of the scenario's own value: ``[1e-2, 1e3]``
becomes ``[-1e3, -1e-2]`` for the arm's ``Kp = -1.324``. The bounds hold the shipped gains of both plants
(``abs(Kp)`` 1.3 and 10, ``abs(Ki)`` 4.4 and 34, ``abs(Kd)`` 0.13 and 1.0) with two decades below and the gains
tuned in earlier hand-bounded studies; the wider ``[1e-3, 1e4] x [1e-3, 1e6] x [1e-4, 1e3]`` left CMA-ES on V-B
at a five times worse optimum (training cost 9.4e-5 against 1.7e-5 rad). A log range with negative bounds (also
accepted from ``--space``, e.g. ``proportional_gain=-150,-0.01,log``) has ``log(abs(x))`` uniform: the sampler draws
``abs(x)`` and :func:`mirror` maps it back. The filter and tracking time constants stay at the scenario's.

**Computed torque: a bandwidth, not the feedback tuple.** The law's gains are the coefficients
``(lambda_1, ..., lambda_n)`` of its error polynomial, which must be Hurwitz. Positive bounds on each make it
Hurwitz for n <= 2 only, and say little about the poles. The space tunes the one number a control engineer sets
for computed torque instead: the closed-loop bandwidth w, with every pole of the error dynamics at -w
(critically damped, ``(s + w)^n``; for n = 2, ``Kd = 2 w`` and ``Kp = w^2``). ``ComputedTorque.bandwidth``, if
given, sets ``feedback``, so every point of the space is Hurwitz for every order. The shipped ``feedback = (20,
100)`` is ``(s + 10)^2``: the first trial, w = 10 rad/s, is exactly the shipped gains. One field: tune it with
``--sampler tpe`` (CMA-ES needs two).
"""

from __future__ import annotations

from ..laws import all_laws
from ..lawspec import Range

SPACES: dict[str, dict[str, Range]] = {spec.name: dict(spec.space) for spec in all_laws() if spec.space}
"""Controller short name -> {field -> Range}: the default search space of each law (its ``LawSpec.space``)."""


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
        The scenario's controller, whose values (the paper's gains, its ``tunable()``) must lie inside the bounds
        and give a signed range its sign.
    space : dict or None
        Field -> Range replacing the default space (None: :data:`SPACES` ``[controller_name]``).

    Returns
    -------
    dict[str, Range]
        Field -> Range, in the order given, signed ranges resolved to the sign of the controller's value.

    Raises
    ------
    ValueError
        One line naming the law or field: no space for the law, an empty space, a field that is not a tunable
        float of the controller, bad bounds, a signed range for a value of 0, or bounds that leave out the
        controller's own value.
    """
    if space is None:
        if controller_name not in SPACES:
            raise ValueError(
                f"controller={controller_name!r} has no search space; allowed: {', '.join(SPACES)} "
                "(give its LawSpec a space, or give --space FIELD=LOW,HIGH)"
            )
        space = SPACES[controller_name]
    if not space:
        raise ValueError(f"the search space of {controller_name!r} is empty; allowed: at least one field")
    values = controller.tunable()
    out: dict[str, Range] = {}
    for name, rng in space.items():
        key = f"{controller_name}.{name}"
        if name not in values:
            raise ValueError(f"space field {key!r} is not known; allowed: {', '.join(values)}")
        if not isinstance(rng, Range):
            raise ValueError(f"space {key}={rng!r} is not allowed; allowed: a Range(low, high, log)")
        rng.check(key)
        value = values[name]
        if rng.signed:
            if value == 0:
                raise ValueError(
                    f"space {key} takes the sign of the scenario's value {value!r}; allowed: a value != 0, "
                    "or --space with bounds in the sign wanted"
                )
            rng = Range(rng.low, rng.high, rng.log) if value > 0 else Range(-rng.high, -rng.low, rng.log)
            rng.check(key)
        if not rng.low <= value <= rng.high:
            raise ValueError(
                f"space {key}=[{rng.low!r}, {rng.high!r}] leaves out the scenario's value {value!r}; "
                "allowed: bounds that contain it (the paper's gains are the first trial)"
            )
        out[name] = rng
    return out


def mirror(space: dict[str, Range], values: dict) -> dict[str, float]:
    """Field values <-> the sampler's parameters: a field of a log range with negative bounds is negated (an
    involution: the same call maps either way)."""
    return {k: -float(x) if k in space and space[k].mirrored else float(x) for k, x in values.items()}


def space_dict(space: dict[str, Range]) -> dict[str, dict]:
    """A space as plain data (for the study's configuration fingerprint)."""
    return {name: rng.to_dict() for name, rng in space.items()}
