"""The result of one sweep point: summary metrics of its Monte Carlo batch, as flat ``{name: float}``."""

from __future__ import annotations

import numpy as np

from ..metrics import NAMES
from ..simulation import BatchResult


def summarize(result: BatchResult) -> dict[str, float]:
    """Summary of a Monte Carlo batch.

    Uses :func:`payloadctl.montecarlo.summarize` when the package has it; otherwise, for every metric of
    :data:`payloadctl.metrics.NAMES` (units of that metric: rad, rad, rad, rad, m^2 s or V^2 s, m or V), its median
    and 90th percentile over the runs that did not diverge (NaN if all diverged), plus ``divergence_rate`` (the
    fraction of runs that diverged, 0..1) and ``runs``.
    """
    from .. import montecarlo

    own = getattr(montecarlo, "summarize", None)
    if own is not None:
        return {k: float(x) for k, x in own(result).items()}
    ok = result.ok
    out: dict[str, float] = {}
    for name in NAMES:
        x = result.column(name)[ok]
        out[f"{name}_median"] = float(np.median(x)) if x.size else float("nan")
        out[f"{name}_p90"] = float(np.percentile(x, 90)) if x.size else float("nan")
    out["divergence_rate"] = float(1.0 - ok.mean()) if len(result) else float("nan")
    out["runs"] = float(len(result))
    return out
