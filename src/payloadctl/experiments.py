"""The paper's experiments: Tables I and III beside the paper's rows, the claims of Section V, and diagnostics.

:func:`reproduce` runs ``paper_va`` and ``paper_vb`` with both controllers and returns a :class:`Reproduction`
holding every run, both tables and the evaluated claims. The diagnostics of a run (:func:`gain_estimate`,
:func:`persistent_excitation`, ...) live in :mod:`payloadctl.diagnostics` and are importable from here too.
Nothing here imports plotting or the CLI.

Units: errors in rad, the control effort ``integral u^2 dt`` in m^2 s (arm) or V^2 s (servo), times in s.
"""

from __future__ import annotations

import io
from dataclasses import astuple, dataclass

import numpy as np

from .diagnostics import basis_along as basis_along
from .diagnostics import effort_readings as effort_readings
from .diagnostics import excitation_spectrum as excitation_spectrum
from .diagnostics import gain_estimate as gain_estimate
from .diagnostics import input_variation as input_variation
from .diagnostics import persistent_excitation as persistent_excitation
from .diagnostics import settling_times as settling_times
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
    """Unit of ``integral u^2 dt`` for the scenario's plant: ``V^2 s`` for the servo, ``m^2 s`` for the arm, ``u^2 s``
    (the input's own unit squared) for a plant of one's own, or its ``input_unit`` squared when it states one."""
    name = type(scenario.plant).__name__
    if name == "DCServo":
        return "V^2 s"
    if name.startswith("DelftArm"):
        return "m^2 s"
    unit = getattr(scenario.plant, "input_unit", "") or "u"
    return f"{unit}^2 s"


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
