"""The paper's experiments: Tables I and III beside the paper's rows, the claims of Section V, and diagnostics.

:func:`reproduce` runs ``paper_va`` and ``paper_vb`` with both controllers and returns a :class:`Reproduction`
holding every run, both tables and the evaluated claims. Nothing here imports plotting or the CLI.

Units: errors in rad, the control effort ``integral u^2 dt`` in m^2 s (arm) or V^2 s (servo), times in s.
"""

from __future__ import annotations

import io
import math
from dataclasses import astuple, dataclass

import numpy as np

from . import _validate as v
from .fuzzy import basis_table
from .scenarios import Scenario, paper_va, paper_vb
from .simulation import SimulationResult

METRIC_COLUMNS = (
    "max_abs_error",
    "iae",
    "steady_state_error",
    "end_error",
    "control_effort",
    "max_abs_state_error",
    "iae_state",
    "steady_state_error_state",
    "end_error_state",
)
CSV_COLUMNS = ("controller", "source", *METRIC_COLUMNS)
"""Columns of ``table1.csv`` and ``table3.csv``."""


@dataclass(frozen=True)
class Row:
    """One row of a performance table.

    Parameters
    ----------
    controller : str
        Short name, ``smc`` or ``afc``.
    source : str
        ``paper`` (the published number) or ``payloadctl`` (computed here).
    max_abs_error, iae, steady_state_error : float
        max|e|, (1/T) integral |e| dt and |e|ss, rad.
    end_error : float or None
        Mean |e| over the last 1 s, rad; None for the paper, which does not report it.
    control_effort : float
        integral u^2 dt, m^2 s (arm) or V^2 s (servo) for payloadctl; the paper's unit is unknown.
    max_abs_state_error, iae_state, steady_state_error_state, end_error_state : float or None
        The same four error measures for the plant's own output (y_r - x1, without the measurement's noise,
        quantisation and output disturbance), rad; None for the paper.

    The first four columns use the paper's error convention, e = y_r - y with y the measured output.
    """

    controller: str
    source: str
    max_abs_error: float
    iae: float
    steady_state_error: float
    end_error: float | None
    control_effort: float
    max_abs_state_error: float | None = None
    iae_state: float | None = None
    steady_state_error_state: float | None = None
    end_error_state: float | None = None

    @classmethod
    def from_result(cls, controller: str, result: SimulationResult) -> Row:
        """The payloadctl row of one run."""
        m = result.metrics
        return cls(controller, "payloadctl", *(getattr(m, name) for name in METRIC_COLUMNS))


PAPER_TABLE_I = (
    Row("smc", "paper", 0.19, 6.6e-3, 3.4e-3, None, 361.58),
    Row("afc", "paper", 0.53, 26.2e-3, 0.046e-3, None, 361.42),
)
"""Table I of the paper (simulation, Section V-A), as printed."""

PAPER_TABLE_III = (
    Row("smc", "paper", 0.12, 6.0e-3, 1.3e-3, None, 533.47),
    Row("afc", "paper", 0.23, 9.8e-3, 0.41e-3, None, 515.86),
)
"""Table III of the paper (real-time experiment, Section V-B), as printed."""

_HEADINGS = (
    "controller",
    "source",
    "max|e| rad",
    "IAE rad",
    "|e|ss rad",
    "|e|end rad",
    "int u^2 dt",
    "max|e_x| rad",
    "IAE_x rad",
    "|e_x|ss rad",
    "|e_x|end rad",
)
"""Column headings; ``e_x = y_r - x1`` is the error of the plant's own output (``*_state`` columns)."""


@dataclass(frozen=True)
class Table:
    """A performance table: for each controller, the paper's row then ours.

    Parameters
    ----------
    title : str
    scenario : str
        Name of the scenario that produced the payloadctl rows.
    effort_unit : str
        Unit of our ``control_effort`` (``m^2 s`` or ``V^2 s``).
    rows : tuple of Row
    """

    title: str
    scenario: str
    effort_unit: str
    rows: tuple[Row, ...]

    def row(self, controller: str, source: str = "payloadctl") -> Row:
        """The row of ``controller`` from ``source``."""
        for r in self.rows:
            if (r.controller, r.source) == (controller, source):
                return r
        raise ValueError(f"no row controller={controller!r}, source={source!r} in {self.title}")

    def to_csv(self) -> str:
        """CSV text with :data:`CSV_COLUMNS`; a missing value (the paper's end_error) is an empty field."""
        out = io.StringIO()
        out.write(",".join(CSV_COLUMNS) + "\n")
        for r in self.rows:
            out.write(",".join("" if x is None else (x if isinstance(x, str) else repr(float(x))) for x in astuple(r)))
            out.write("\n")
        return out.getvalue()

    def _cells(self) -> list[list[str]]:
        head = list(_HEADINGS)
        head[6] = f"{head[6]} ({self.effort_unit})"
        cells = [head]
        for r in self.rows:
            nums = ["-" if x is None else f"{x:.4g}" for x in astuple(r)[2:]]
            cells.append([r.controller, r.source, *nums])
        return cells

    def to_markdown(self) -> str:
        """The table as a Markdown table (4 significant digits)."""
        cells = self._cells()
        lines = ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in cells]
        lines.insert(1, "|" + "---|" * len(cells[0]))
        return "\n".join(lines)

    def format(self) -> str:
        """The table as aligned text, paper and payloadctl rows side by side per controller."""
        cells = self._cells()
        head = cells[0]
        widths = [max(len(c[i]) for c in cells) for i in range(len(head))]
        lines = [f"{self.title} (scenario {self.scenario})"]
        lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in cells]
        return "\n".join(lines)


def effort_unit(scenario: Scenario) -> str:
    """Unit of ``integral u^2 dt`` for the scenario's plant: ``V^2 s`` for the servo, ``m^2 s`` for the arm."""
    return "V^2 s" if type(scenario.plant).__name__ == "DCServo" else "m^2 s"


PAPER_CONTROLLERS = ("smc", "afc")
"""The laws the paper compares (its tables' rows); the baselines are compared by ``payloadctl compare``."""


def run(scenario: Scenario, record_weights: bool = True, names=PAPER_CONTROLLERS) -> dict[str, SimulationResult]:
    """Simulate ``scenario`` with each of the controllers ``names``; ``{short name: result}``."""
    return {name: scenario.simulate(name, record_weights=record_weights) for name in names}


def make_table(title: str, scenario: Scenario, results: dict[str, SimulationResult], paper=()) -> Table:
    """Paper rows (if any) and payloadctl rows interleaved per controller."""
    rows = []
    for name, result in results.items():
        rows += [r for r in paper if r.controller == name]
        rows.append(Row.from_result(name, result))
    return Table(title, scenario.name, effort_unit(scenario), tuple(rows))


# ---------------------------------------------------------------------------------------- diagnostics
def basis_along(result: SimulationResult, basis, stride: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """The fuzzy basis along a run's recorded states, every ``stride`` samples.

    Returns
    -------
    t : ndarray, shape (M,)
        Sample times, s.
    phi : ndarray, shape (M, rules)
        ``phi(x(t))`` evaluated at the recorded (true) states.
    """
    stride = v.positive_int("stride", stride)
    idx = np.arange(0, result.t.size, stride)
    bp = basis.parameters()
    return result.t[idx], basis_table(bp, result.x[idx])


def excitation_spectrum(
    result: SimulationResult, basis, window: float = 10.0, stride: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of the windowed integral of Definition 1 (eq. 16) along a run.

    ``M(t) = integral_{t - T0}^{t} phi(x) phi(x)^T dtau`` by the rectangle rule on every ``stride``-th recorded
    (true) state; its smallest eigenvalue is :func:`persistent_excitation`.

    Parameters
    ----------
    result : SimulationResult
    basis : GaussianBasis
        The controller's basis (``AdaptiveFuzzy.basis``).
    window : float
        T0, s.
    stride : int
        Use every ``stride``-th sample.

    Returns
    -------
    t : ndarray, shape (K,)
        Window end times, s (from ``T0`` on).
    eigenvalues : ndarray, shape (K, rules)
        Ascending eigenvalues of ``M(t)``, s (phi is dimensionless).
    """
    T0 = v.positive("window", window, "s")
    t, phi = basis_along(result, basis, stride)
    held = t < result.t[-1]  # sample k stands for [t_k, t_k + dt): the final record holds no interval
    t, phi = t[held], phi[held]
    dt = t[1] - t[0] if t.size > 1 else 0.0
    W = int(round(T0 / dt)) if dt > 0 else 0
    if W < 1 or W >= t.size:
        raise ValueError(f"window={window!r} is not allowed; allowed: between one stride and the run's duration (s)")
    outer = phi[:, :, None] * phi[:, None, :] * dt
    cum = np.concatenate([np.zeros((1, *outer.shape[1:])), np.cumsum(outer, axis=0)])
    integrals = cum[W:] - cum[:-W]  # entry j: samples [j, j + W), i.e. the window ending at t[j + W - 1] + dt
    return t[W - 1 :] + dt, np.linalg.eigvalsh(integrals)


def persistent_excitation(
    result: SimulationResult, basis, window: float = 10.0, stride: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """Excitation level of Definition 1 (eq. 16): ``alpha(t) = lambda_min(integral_{t-T0}^{t} phi phi^T dtau)``.

    The basis is persistently excited with level alpha over windows of T0 when this stays >= alpha > 0.
    Arguments as :func:`excitation_spectrum`; returns the window end times (s) and alpha (s), shape (K,).
    """
    t, eig = excitation_spectrum(result, basis, window, stride)
    return t, eig[:, 0]


def gain_estimate(result: SimulationResult, scenario: Scenario, controller: str = "afc", stride: int = 10):
    """The AFC's ``g_hat(x) = w_g . phi(x)`` against the plant's true ``g(x, m(t))`` along a run.

    The run must have been recorded with ``record_weights=True``.

    Returns
    -------
    t : ndarray, shape (M,)
        s.
    g_hat, g_true : ndarray, shape (M,)
        Units of x'' per input unit (rad/s^2/m for the arm, rad/s^2/V for the servo).
    """
    if result.weights is None:
        raise ValueError("result.weights is None; allowed: a run recorded with record_weights=True")
    afc = scenario.controller(controller)
    t, phi = basis_along(result, afc.basis, stride)
    idx = np.arange(0, result.t.size, stride)
    _, w_g = afc.split_state(result.weights[idx])
    g_hat = np.einsum("ij,ij->i", w_g, phi)
    g_true = np.array([scenario.plant.g(result.x[k], result.payload[k]) for k in idx])
    return t, g_hat, g_true


def input_variation(result: SimulationResult, start: float, end: float) -> float:
    """Total variation ``sum |u_k - u_(k-1)|`` of the applied input over ``[start, end)`` s (m or V).

    The oscillation measure for the paper's claim about the disturbance at 53 s.
    """
    if not start < end:
        raise ValueError(f"start={start!r}, end={end!r} are not allowed; allowed: start < end (s)")
    u = result.u[(result.t >= start - 1e-12) & (result.t < end - 1e-12)]
    return float(np.abs(np.diff(u)).sum())


def settling_times(result: SimulationResult, changes, tolerance: float = 1e-3) -> np.ndarray:
    """Time after each set-point change until |e| stays below ``tolerance`` (rad) up to the next change, s.

    ``changes`` are the change times (s), the run's start included if it begins with a step; 0 means |e| never
    left the band; NaN means it never settled before the next change.
    """
    tol = v.positive("tolerance", tolerance, "rad")
    edges = [*sorted(float(c) for c in changes), float(result.t[-1]) + 1e-9]
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        m = (result.t >= a - 1e-12) & (result.t < b)
        t, e = result.t[m], np.abs(result.e[m])
        outside = np.nonzero(e > tol)[0]
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] == e.size - 1:
            out.append(math.nan)
        else:
            out.append(float(t[outside[-1] + 1] - a))
    return np.array(out)


def effort_readings(result: SimulationResult) -> dict[str, float]:
    """The arm's control effort under the unit readings one might try for the paper's 361.58.

    Keys: ``m^2 s`` (integral u^2 dt, u in m: payloadctl's), ``cm^2 s`` (u in cm), ``cm s`` (integral |u| dt,
    u in cm), ``m^2 per sample`` (sum of u_k^2 without dt), ``cm^2 per sample`` (the same with u in cm).
    """
    u = result.u[:-1]
    dt = float(result.t[1] - result.t[0])
    return {
        "m^2 s": float(np.sum(u**2) * dt),
        "cm^2 s": float(np.sum((100 * u) ** 2) * dt),
        "cm s": float(np.sum(np.abs(100 * u)) * dt),
        "m^2 per sample": float(np.sum(u**2)),
        "cm^2 per sample": float(np.sum((100 * u) ** 2)),
    }


# -------------------------------------------------------------------------------------------- claims
@dataclass(frozen=True)
class Claim:
    """One claim of the paper's Section V, checked on our runs.

    Parameters
    ----------
    key : str
        Short identifier.
    statement : str
        What the paper says.
    holds : bool
        Whether payloadctl's runs show it.
    evidence : str
        The numbers that decide it (units included).
    """

    key: str
    statement: str
    holds: bool
    evidence: str


DISTURBANCE_WINDOW = (53.0, 58.0)
"""Interval over which the input's total variation measures oscillation after the disturbance, s."""

EFFORT_RTOL = 0.05
"""Relative difference under which two control efforts count as "nearly equal"."""

ERROR_FLOOR = 1e-9
"""Errors (rad) below this are numerical zeros: "smaller" between two of them is a tie, not a win."""

SETTLING_TOLERANCE = 1e-3
"""Band |e| <= tolerance (rad) for the settling times after a set-point change."""


def _smaller(a: float, b: float) -> bool:
    """``a < b`` with errors below :data:`ERROR_FLOOR` counted as equal."""
    return a < b and b >= ERROR_FLOOR


def _errors(label: str, s: float, a: float) -> str:
    tie = " (both below the numerical floor: a tie)" if max(s, a) < ERROR_FLOOR else ""
    return f"{label} SMC {s:.3g} vs AFC {a:.3g} rad{tie}"


def evaluate_claims(rep: Reproduction) -> tuple[Claim, ...]:
    """The paper's claims of Section V, each decided from our runs (see :class:`Claim`)."""
    t1, t3 = rep.table1, rep.table3
    s1, a1, s3, a3 = t1.row("smc"), t1.row("afc"), t3.row("smc"), t3.row("afc")
    claims = [
        Claim(
            "va_transient",
            "V-A: SMC has the smaller max|e| and IAE",
            s1.max_abs_error < a1.max_abs_error and s1.iae < a1.iae,
            f"max|e| {s1.max_abs_error:.3g} vs {a1.max_abs_error:.3g} rad, IAE {s1.iae:.3g} vs {a1.iae:.3g} rad",
        )
    ]
    for name, s, a in (("va", s1, a1), ("vb", s3, a3)):
        tag = "V-A" if name == "va" else "V-B"
        for key, field, label, statement in (
            ("steady_state", "steady_state_error", "|e|ss", "has the smaller steady-state error |e|ss"),
            ("end_error", "end_error", "|e|end", "eventually has the smaller error (|e|end, last 1 s)"),
        ):
            es, ea = getattr(s, field), getattr(a, field)
            claims.append(Claim(f"{name}_{key}", f"{tag}: AFC {statement}", _smaller(ea, es), _errors(label, es, ea)))
        rel = abs(a.control_effort - s.control_effort) / s.control_effort
        unit = (t1 if name == "va" else t3).effort_unit
        claims.append(
            Claim(
                f"{name}_effort",
                f"{tag}: nearly equal control effort, AFC slightly lower",
                a.control_effort < s.control_effort and rel < EFFORT_RTOL,
                f"SMC {s.control_effort:.6g} vs AFC {a.control_effort:.6g} {unit}"
                f" (AFC {100 * (a.control_effort - s.control_effort) / s.control_effort:+.3f} %)",
            )
        )
    changes = [0.0, *rep.vb.setpoint.switch_times(rep.vb.duration)]
    ts = settling_times(rep.vb_results["smc"], changes, SETTLING_TOLERANCE)
    ta = settling_times(rep.vb_results["afc"], changes, SETTLING_TOLERANCE)
    claims.append(
        Claim(
            "vb_convergence",
            "V-B: after a set-point change SMC converges faster",
            bool(
                np.all(np.nan_to_num(ts, nan=np.inf) <= np.nan_to_num(ta, nan=np.inf))
                and np.nanmean(ts) < np.nanmean(ta)
            ),
            f"settling to |e| <= {SETTLING_TOLERANCE:g} rad: SMC {np.array2string(ts, precision=3)} s, "
            f"AFC {np.array2string(ta, precision=3)} s",
        )
    )
    lo, hi = DISTURBANCE_WINDOW
    tv_s = input_variation(rep.va_results["smc"], lo, hi)
    tv_a = input_variation(rep.va_results["afc"], lo, hi)
    claims.append(
        Claim(
            "va_disturbance",
            f"V-A: after the disturbance at 53 s SMC's input is more oscillatory (TV of u over [{lo:g}, {hi:g}) s)",
            tv_s > tv_a,
            f"TV(u) SMC {tv_s:.3g} vs AFC {tv_a:.3g} m",
        )
    )
    readings = ", ".join(f"{v:.4g} {k}" for k, v in effort_readings(rep.va_results["smc"]).items() if k != "m^2 s")
    for name, table, paper in (("va", t1, PAPER_TABLE_I), ("vb", t3, PAPER_TABLE_III)):
        ours = [table.row(r.controller).control_effort for r in paper]
        ratio = [p.control_effort / o for p, o in zip(paper, ours, strict=True)]
        claims.append(
            Claim(
                f"{name}_effort_value",
                f"{'Table I' if name == 'va' else 'Table III'}: effort "
                f"{' / '.join(f'{p.control_effort:g}' for p in paper)} reproduced",
                all(abs(r - 1.0) < EFFORT_RTOL for r in ratio),
                f"ours {' / '.join(f'{o:.4g}' for o in ours)} {table.effort_unit}; paper / ours = "
                f"{' / '.join(f'{r:.4g}' for r in ratio)}"
                + (f"; SMC in other units: {readings}" if name == "va" else ""),
            )
        )
    return tuple(claims)


# ---------------------------------------------------------------------------------------- reproduce
@dataclass(frozen=True)
class Reproduction:
    """Both paper scenarios, every run, Tables I and III and the claims.

    Attributes
    ----------
    va, vb : Scenario
        The scenarios run (``paper_va``, ``paper_vb`` by default).
    va_results, vb_results : dict of str to SimulationResult
        Runs by controller short name, recorded with weights.
    table1, table3 : Table
    claims : tuple of Claim
    """

    va: Scenario
    vb: Scenario
    va_results: dict
    vb_results: dict
    table1: Table
    table3: Table
    claims: tuple = ()


def reproduce(va: Scenario | None = None, vb: Scenario | None = None) -> Reproduction:
    """Run Sections V-A and V-B with both controllers and build Tables I and III with the paper's rows.

    Parameters
    ----------
    va, vb : Scenario or None
        Scenarios to use (default :func:`~payloadctl.scenarios.paper_va` and ``paper_vb``).
    """
    va = paper_va() if va is None else va
    vb = paper_vb() if vb is None else vb
    ra, rb = run(va), run(vb)
    for scen, results in ((va, ra), (vb, rb)):
        for name, r in results.items():
            if not r.ok:
                raise RuntimeError(f"scenario {scen.name!r} with {name!r} {r.message}")
    t1 = make_table("Table I: simulation, arm with varying payload", va, ra, PAPER_TABLE_I)
    t3 = make_table("Table III: DC servo, constant payload", vb, rb, PAPER_TABLE_III)
    rep = Reproduction(va, vb, ra, rb, t1, t3)
    return Reproduction(va, vb, ra, rb, t1, t3, evaluate_claims(rep))
