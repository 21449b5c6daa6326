"""
Reproduce the paper
===================

Sections V-A (the Delft arm with a varying payload, Table I and Fig. 3) and V-B (the DC servo, Table III and
Fig. 5) with both controllers, the paper's rows beside ours, and each claim of Section V decided from the runs.
This is what ``payloadctl reproduce`` prints; the numbers below were computed when these pages were built.
:doc:`/paper` explains every value the paper leaves open and the readings behind each column.
"""

# %%
# Run both scenarios
# ------------------
# :func:`payloadctl.experiments.reproduce` simulates ``paper_va`` and ``paper_vb`` (100 s each, controller
# sampled every 1 ms) with the sliding-mode (``smc``) and adaptive fuzzy (``afc``) controllers. Errors are in
# rad; the control effort is the integral of u^2 over the run, in m^2 s for the arm (u in metres) and V^2 s
# for the servo.
import textwrap

from payloadctl.experiments import effort_readings, reproduce
from payloadctl.plotting.paper import adaptation, fig3, fig5

rep = reproduce()
print(rep.table1.format())
print()
print(rep.table3.format())

# %%
# The claims of Section V
# -----------------------
# Each claim is decided by a measure stated in :doc:`/paper` (for example "more oscillatory" is the total
# variation of u over [53, 58) s).
for claim in rep.claims:
    verdict = f"[{'holds' if claim.holds else 'fails'}] {claim.statement}: {claim.evidence}"
    print(textwrap.fill(verdict, width=96, subsequent_indent="        "))

# %%
# The control effort of Table I
# -----------------------------
# The paper's 361.58 and 361.42 do not follow from u in metres over 100 s. These are the readings tried for the
# sliding-mode run; none of them gives the paper's number.
for unit, value in effort_readings(rep.va_results["smc"]).items():
    print(f"{value:12.5g}  {unit}")

# %%
# Figure 3: the arm with varying payload
# --------------------------------------
# Set-point and outputs, errors, inputs and the payload; SMC dashed, AFC dotted, as in the paper.
figure_3 = fig3(rep)

# %%
# Figure 5: the DC servo
# ----------------------
figure_5 = fig5(rep)

# %%
# Adaptation
# ----------
# The AFC's estimate g_hat(x) against the true g(x), and the smallest eigenvalue of the windowed integral of
# phi phi^T (Definition 1, eq. 16): the basis is never persistently excited in V-A.
figure_adaptation = adaptation(rep)
