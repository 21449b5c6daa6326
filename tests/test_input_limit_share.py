"""``input_limit_share``: the in-kernel share of the samples at which the input sat at its limit (the law's command
reached or passed a bound), against a plain count on recorded runs (one joint, two inputs, an arm, a policy held
between its decisions), batch == single bitwise, and the league tables' "at limit" column with its mark."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.arms import planar_2link
from payloadctl.arms.control import ArmController, ArmScenario, run_arm_batch, simulate_arm
from payloadctl.arms.scenarios import JointSum
from payloadctl.controllers import PID
from payloadctl.metrics import NAMES, at_input_limit, evaluate
from payloadctl.schedules import Schedule
from payloadctl.simulation import BatchResult, simulate_batch
from payloadctl.simulation.batch import LANES
from payloadctl.tuning.compare import INPUT_LIMIT_MARK, League, league_rows, limit_cell, markdown

SHARE = NAMES.index("input_limit_share")


def _servo_run(limit: float, setpoint: float = 1.0):
    plant = pc.DCServo(input_min=-limit, input_max=limit)
    smc = pc.SlidingMode(surface_slope=15.0, gain=10.0, boundary_layer=1.0, nominal_plant=plant, nominal_payload=0.0)
    return plant, smc, dict(duration=2.0, setpoint=setpoint, payload=0.0, prefilter_frequency=0.0)


def _count(command, lower, upper) -> float:
    """The plain-Python share: samples k = 0..N-1 whose command reached or passed a bound of [lower, upper]."""
    c = np.asarray(command, float)[:-1]  # the last row repeats the held command and is no sample
    return float(np.count_nonzero((c <= lower) | (c >= upper))) / c.size


def test_the_share_counts_the_commands_at_the_limit_of_a_recorded_run():
    plant, smc, kw = _servo_run(0.5)  # +-0.5 V: the step clips the command at both bounds for a while, not always
    run = pc.simulate(plant, smc, **kw)
    want = _count(run.u_cmd, plant.input_min, plant.input_max)
    assert run.ok and 0.1 < want < 0.9
    assert np.any(run.u_cmd[:-1] > plant.input_max) and np.any(run.u_cmd[:-1] < plant.input_min)
    assert run.metrics.input_limit_share == want
    assert run.input_limit_share == want  # the result's property is the metric of a completed run
    # the same recorded signals through metrics.evaluate, with the loop's definition of a sample at the limit
    at = [at_input_limit(c, plant.input_min, plant.input_max) for c in run.u_cmd[:-1]]
    assert evaluate(run.e, run.u[:-1], 1e-3, at_limit=at).input_limit_share == want
    assert np.isnan(evaluate(run.e, run.u[:-1], 1e-3).input_limit_share)  # not computed without at_limit


def test_a_run_within_its_limits_has_no_share():
    plant, smc, kw = _servo_run(10.0, setpoint=0.05)  # the surface stays inside the boundary layer: u < 10 V
    run = pc.simulate(plant, smc, **kw)
    assert run.ok and _count(run.u_cmd, plant.input_min, plant.input_max) == 0.0
    assert run.metrics.input_limit_share == 0.0


def test_the_other_metrics_do_not_depend_on_it():
    """The new accumulator leaves every other metric as it was: evaluate with and without at_limit."""
    plant, smc, kw = _servo_run(0.5)
    run = pc.simulate(plant, smc, **kw)
    a = evaluate(run.e, run.u[:-1], 1e-3, at_limit=np.ones(run.u.size - 1, bool)).as_array()
    b = evaluate(run.e, run.u[:-1], 1e-3).as_array()
    assert a[SHARE] == 1.0 and np.array_equal(np.delete(a, SHARE), np.delete(b, SHARE), equal_nan=True)
    with pytest.raises(ValueError, match=r"at_limit has shape \(3,\); allowed: the shape of u"):
        evaluate(run.e, run.u[:-1], 1e-3, at_limit=[True] * 3)


def test_batch_equals_single_runs_bitwise():
    """Enough runs for the batch's several lanes (``LANES``), with regrouping, each run's limits its own."""
    limits = np.linspace(0.3, 1.5, LANES + 3).tolist() + [1e3]
    runs = [_servo_run(x) for x in limits]
    singles = [pc.simulate(p, c, **kw) for p, c, kw in runs]
    plant, smc, kw = runs[0]
    batch = simulate_batch(plant, smc, [{"plant": p, "controller": c} for p, c, _ in runs], threads=1, **kw)
    shares = batch.column("input_limit_share")
    assert shares[-1] == 0.0 and np.all(shares[:-1] > 0.0) and len(set(shares.tolist())) == len(limits)
    for i, one in enumerate(singles):
        assert np.array_equal(batch.metrics[i], one.metrics.as_array(), equal_nan=True), i


def test_a_two_input_law_counts_the_samples_its_torque_was_clipped():
    """The dual law on the full joint: the macro input is held inside its limits, the micro torque is clipped at
    +-0.4 N m; the plain-Python transcription of tests/test_dual.py gives the clipped torques."""
    from payloadctl.controllers import Dual
    from payloadctl.controllers.dual import held_macro, micro_pid
    from test_dual import _eq1_transcription

    plant = pc.DelftArmFull(torque_limit=0.4)
    macro, micro = held_macro(plant, payload=1.0), micro_pid(plant, bandwidth=15.0)
    Ts, N, x0, sp, m, tq = 1e-3, 300, (1.4, 0.0), 1.6, 1.0, 0.05
    run = pc.simulate(plant, Dual(macro=macro, micro=micro), duration=N * Ts, sample_time=Ts, x0=x0, payload=m,
                      setpoint=sp, torque=tq, prefilter_frequency=0.0)  # fmt: skip
    _, taus = _eq1_transcription(plant, macro, micro, x0, sp, m, tq, Ts, N)
    assert _count(run.u_cmd, plant.input_min, plant.input_max) == 0.0  # the macro input never reaches its bounds
    want = np.count_nonzero(np.abs(taus) == 0.4) / N
    assert run.ok and 0.0 < want < 1.0 and run.metrics.input_limit_share == want


def test_a_policy_at_its_bound_counts_the_samples_it_holds_there():
    """A learned policy with a large output gain commands ``u_mid +- u_half`` (0.2 m exactly, 0.02 m less one ulp)
    and holds the applied input between its decisions (every 10 samples): at the bound, though not beyond it, so
    counted; a count of the commands beyond the bounds alone would see a tenth of them."""
    from payloadctl.controllers.policy import LearnedPolicy
    from test_vector_env import SPEC, VA, pd_network

    plant = VA.plant
    policy = LearnedPolicy(network=pd_network(), spec=SPEC, output_gain=30.0)
    run = pc.simulate(plant, policy, **{**VA.simulation_kwargs(), "duration": 3.0})
    want = _count(run.u_cmd, plant.input_min, plant.input_max)
    c = run.u_cmd[:-1]
    beyond = np.count_nonzero((c < plant.input_min) | (c > plant.input_max)) / c.size
    assert run.ok and 0.5 < want < 1.0 and beyond < 0.2 * want
    assert run.metrics.input_limit_share == want


def _arm_scenario(lanes_payload=1.5):
    arm = planar_2link(tool_offset=(0.05, 0.0, 0.0))
    weak = dataclasses.replace(arm, torque_limit=(15.0, 4.0))  # the step set-points drive both joints to them

    def pid(j):
        return PID(proportional_gain=300 * j, integral_gain=900 * j, derivative_gain=30 * j, derivative_filter=0.01,
                   tracking_time=0.05, initial_integral=0.0)  # fmt: skip

    sp = (Schedule((0.0, 0.05), (0.0, 0.6)), Schedule((0.0, 0.1), (0.0, -0.8)))
    return ArmScenario(arm=weak, controller=ArmController((pid(1.0), pid(0.15))), setpoints=sp,
                       payload=Schedule((0.0, 0.2), (0.0, lanes_payload)), duration=0.5,
                       max_tool_error=np.inf)  # fmt: skip


def test_an_arm_counts_each_joint_at_its_torque_limit():
    sc = _arm_scenario()
    run = simulate_arm(sc)
    assert run.result.ok[0]
    # the applied torque is the joint's clipped to its limit: exactly the limit where it reached or passed it
    tau = run.torque[:-1]
    want = (np.abs(tau) >= np.asarray(sc.arm.torque_limit)).mean(axis=0)
    got = run.result.column("input_limit_share")[0]
    assert np.array_equal(got, want) and np.all((want > 0.0) & (want < 1.0)) and want[0] != want[1]
    # the arm's league reads the joint that sits at its limit most
    assert JointSum(run.result).column("input_limit_share")[0] == want.max()
    batch, _ = run_arm_batch([_arm_scenario(m) for m in (0.5, 1.5, 3.0)], lanes=4, threads=1)
    assert np.array_equal(batch.metrics[1], run.result.metrics[0])


def _batch(iae, share):
    n = len(iae)
    metrics = np.full((n, len(NAMES)), np.nan)
    metrics[:, NAMES.index("iae")], metrics[:, SHARE] = iae, share
    return BatchResult(metrics, np.zeros(n, np.int64), np.full(n, np.nan), np.zeros((n, 0)))


def test_the_league_shows_the_median_share_and_marks_a_law_pinned_at_its_limit():
    results = {
        "pinned": _batch([0.1, 0.2, 0.3], [0.52, 0.1, 0.6]),  # median 0.52 > the mark
        "free": _batch([0.3, 0.3, 0.4], [0.0, 0.2, 0.05]),  # median 0.05; 0.2 itself would not be marked
    }
    rows = league_rows(results, [True] * 3)
    by = {r["controller"]: r for r in rows}
    assert by["pinned"]["input_limit_share_median"] == 0.52 and by["free"]["input_limit_share_median"] == 0.05
    text = markdown(League(rows, {}, "iae", 3, 0))
    head, _, *lines = text.strip().splitlines()
    assert "| TV of u | at limit | failed |" in head
    row = {x.split(" | ")[1]: x for x in lines}  # law -> its row
    assert "| 52 % ! |" in row["pinned"] and "| 5 % |" in row["free"] and "!" not in row["free"]
    assert limit_cell(INPUT_LIMIT_MARK) == "20 %" and limit_cell(np.nextafter(INPUT_LIMIT_MARK, 1)) == "20 % !"
    assert limit_cell(float("nan")) == "n/a" and limit_cell(0.0) == "0 %" and limit_cell(0.0018) == "<1 %"


def test_the_arm_league_and_the_montecarlo_summary_mark_it():
    from payloadctl.cli.arm_cmds import league_markdown
    from payloadctl.cli.montecarlo_cmd import summary_lines
    from payloadctl.montecarlo import summarize

    rows = league_rows({"smc": _batch([0.1, 0.2, 0.3], [0.5, 0.52, 0.6])}, [True] * 3)
    rows[0]["tool_mean_error_median"] = 0.01
    text = league_markdown(League(rows, {}, "iae", 3, 0), "t")
    assert "| at limit | failed |" in text and "| 52 % ! |" in text
    lines = summary_lines({"smc": summarize(_batch([0.1, 0.2, 0.3], [0.5, 0.52, 0.6]))})
    share = next(x for x in lines if "input_limit_share" in x)
    assert share.startswith("smc        input_limit_share") and share.endswith(" !")
    lines = summary_lines({"pid": summarize(_batch([0.1, 0.2, 0.3], [0.0, 0.1, 0.2]))})
    assert not next(x for x in lines if "input_limit_share" in x).endswith("!")


def test_a_diverged_run_behind_an_actuator_counts_its_commands_at_the_limit_not_the_actuator_lag():
    """A diverged run has NaN metrics: its share comes from the recorded commands against the same bounds. Behind
    a first-order lag ``u`` differs from ``u_cmd`` at nearly every sample, which is no sample at the limit."""
    plant, smc, _ = _servo_run(10.0)
    # the prefiltered 1 rad move behind a 0.2 s lag: the error passes the 0.03 rad bound during the move (measured
    # at 1.418 s), the command mostly inside +-10 V
    lag = pc.Actuator(time_constant=0.2)
    run = pc.simulate(plant, smc, duration=2.0, setpoint=1.0, payload=0.0, max_error=0.03, actuator=lag)
    assert not run.ok and 1.0 < run.diverged_at < 2.0
    reached = np.isfinite(run.u_cmd[:-1])
    c = run.u_cmd[:-1][reached]
    want = float(np.count_nonzero((c <= plant.input_min) | (c >= plant.input_max))) / c.size
    lagging = float(np.count_nonzero(run.u[:-1][reached] != c)) / c.size
    assert run.input_limits == (plant.input_min, plant.input_max)
    assert run.input_limit_share == want and 0.0 < want < 0.1 and lagging > 0.9


def test_a_command_on_a_bound_to_rounding_is_at_the_limit_and_an_infinite_bound_is_never_reached():
    """A QP's active constraint puts its input on the bound only to rounding: within LIMIT_TOLERANCE of it counts
    (compiled and plain-Python paths then count the same MPC decisions); a micrometre inside does not."""
    from payloadctl.metrics import LIMIT_TOLERANCE

    lo, hi = 0.02, 0.2  # the arm's stroke, m
    for f in (at_input_limit, at_input_limit.py_func):
        assert f(hi, lo, hi) and f(lo, lo, hi) and f(hi * (1 + 1e-12), lo, hi) and f(hi - 1e-13, lo, hi)
        assert f(lo + 0.5 * LIMIT_TOLERANCE, lo, hi) and not f(lo + 1e-6, lo, hi) and not f(hi - 1e-6, lo, hi)
        assert not f(1e300, -np.inf, np.inf) and not f(-1e300, -np.inf, np.inf) and f(0.0, -np.inf, 0.0)
