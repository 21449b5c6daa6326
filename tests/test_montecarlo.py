"""Monte Carlo: reproducible generators, summary statistics by hand, tables, the CLI command."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payloadctl import scenarios
from payloadctl.cli import main
from payloadctl.metrics import NAMES
from payloadctl.montecarlo import (
    RandomSpec,
    bootstrap_median_interval,
    bootstrap_median_intervals,
    monte_carlo,
    read_table,
    run_montecarlo,
    summarize,
    variations,
    write_table,
)
from payloadctl.simulation import BatchResult, Status


@pytest.fixture(scope="module")
def short_va():
    return dataclasses.replace(scenarios.paper_va(), duration=2.0)


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        (a[k] == b[k]) if not isinstance(a[k], np.ndarray) else np.array_equal(a[k], b[k]) for k in a
    )


def test_variation_i_depends_only_on_the_seed_and_i(short_va):
    spec = RandomSpec(parameter_spread=0.2, noise_std=1e-3)
    all_five = variations(short_va, 5, seed=11, spec=spec)
    later = variations(short_va, 2, seed=11, spec=spec, start=3)
    assert _same(all_five[3], later[0]) and _same(all_five[4], later[1])
    assert not _same(all_five[0], variations(short_va, 1, seed=12, spec=spec)[0])
    for v in all_five:
        assert all(0.35 <= m <= 2.0 for m in v["payload"].values)
        assert all(math.pi / 3 <= r <= 2 * math.pi / 3 for r in v["setpoint"].values)
        assert 0.8 * 568.0 <= v["plant"].spring_constant <= 1.2 * 568.0


def test_variation_i_is_drawn_from_child_i_of_the_root_seed_sequence(short_va):
    # the documented stream: run i of seed s is variation(SeedSequence(s).spawn(...)[i]), whatever start is
    from payloadctl.montecarlo.generate import variation

    spec = RandomSpec(parameter_spread=0.2)
    children = np.random.SeedSequence(5).spawn(7)
    got = variations(short_va, 3, seed=5, spec=spec, start=4)
    for i, v in zip(range(4, 7), got, strict=True):
        assert _same(v, variation(short_va, spec, children[i]))


def test_unknown_perturbed_parameter_is_rejected(short_va):
    with pytest.raises(ValueError, match="perturbed_parameters contains 'torque_constant'"):
        variations(short_va, 1, 0, RandomSpec(parameter_spread=0.1, perturbed_parameters=("torque_constant",)))


def test_montecarlo_is_independent_of_threads_and_chunks(short_va):
    spec = RandomSpec(parameter_spread=0.2, noise_std=5e-4)
    one = run_montecarlo(short_va, "afc", 6, seed=3, spec=spec, threads=1)
    two = run_montecarlo(short_va, "afc", 6, seed=3, spec=spec, threads=2)
    np.testing.assert_array_equal(one.metrics, two.metrics)
    chunked = monte_carlo(short_va, ["afc"], 6, seed=3, spec=spec, chunk=4, threads=2)
    np.testing.assert_array_equal(chunked.batches["afc"].metrics, one.metrics)
    assert list(chunked.tables["afc"]["run"]) == list(range(6))


def _batch(column_values, status):
    m = np.tile(np.asarray(column_values, float)[:, None], (1, len(NAMES)))
    status = np.asarray(status)
    m[status != Status.OK] = np.nan
    return BatchResult(
        metrics=m, status=status, diverged_at=np.where(status == 0, np.nan, 1.0), final_states=np.zeros((len(m), 0))
    )


def test_summary_statistics_against_a_hand_computed_case():
    # runs 1, 2, 3, 4 completed and one diverged: median 2.5; p5 = 1 + 0.05 * 3 = 1.15; p95 = 4 - 0.05 * 3 = 3.85
    s = summarize(_batch([1.0, 2.0, 3.0, 4.0, 0.0], [0, 0, 0, 0, Status.OUT_OF_BOUNDS]))
    for name in NAMES:
        assert s[f"{name}_median"] == pytest.approx(2.5, abs=1e-15)
        assert s[f"{name}_p5"] == pytest.approx(1.15, abs=1e-15)
        assert s[f"{name}_p95"] == pytest.approx(3.85, abs=1e-15)
        # a bootstrap median of {1, 2, 3, 4} is one of 1, 1.5, ..., 4
        assert 1.0 <= s[f"{name}_median_ci_low"] <= 2.5 <= s[f"{name}_median_ci_high"] <= 4.0
    assert s["divergence_rate"] == pytest.approx(0.2)
    assert s["runs"] == 5 and s["diverged"] == 1
    assert all(isinstance(v, float) for v in s.values())


def test_summary_when_every_run_diverged_is_nan_with_rate_one():
    s = summarize(_batch([0.0, 0.0], [Status.NONFINITE_STATE, Status.ERROR_BOUND]))
    assert math.isnan(s["iae_median"]) and math.isnan(s["iae_median_ci_low"])
    assert s["divergence_rate"] == 1.0


def test_bootstrap_interval_is_deterministic_and_degenerate_for_constant_samples():
    rng = np.random.default_rng(0)
    x = rng.normal(size=301)
    assert bootstrap_median_interval(x, seed=4) == bootstrap_median_interval(x, seed=4)
    lo, hi = bootstrap_median_interval(x, confidence=0.9, seed=4)
    assert lo < np.median(x) < hi
    assert bootstrap_median_interval(np.full(7, 0.25)) == (0.25, 0.25)
    with pytest.raises(ValueError, match="confidence="):
        bootstrap_median_interval(x, confidence=1.0)
    with pytest.raises(ValueError, match="values=.*finite samples"):
        bootstrap_median_interval([0.1, float("nan"), 0.3])


def _numpy_bootstrap(x, confidence, resamples, seed):
    """The percentile bootstrap of the median in plain numpy: the drawn values' numpy.median per resample."""
    rng = np.random.default_rng(seed)
    medians = np.empty(resamples)
    block = max(1, 2_000_000 // x.size)
    for lo in range(0, resamples, block):
        hi = min(lo + block, resamples)
        medians[lo:hi] = np.median(x[rng.integers(0, x.size, size=(hi - lo, x.size))], axis=1)
    alpha = 0.5 * (1.0 - confidence)
    return tuple(float(q) for q in np.quantile(medians, [alpha, 1.0 - alpha]))


@given(
    n=st.integers(2, 60),
    ties=st.booleans(),
    resamples=st.integers(1, 300),
    seed=st.integers(0, 2**31),
    confidence=st.floats(0.05, 0.99),
)
@settings(max_examples=60, deadline=None)
def test_bootstrap_equals_numpy_median_of_the_drawn_values(n, ties, resamples, seed, confidence):
    """The counting walk gives, bit for bit, numpy's median of each resample (odd and even n, ties)."""
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 4, n).astype(float) if ties else rng.lognormal(size=n)
    if np.all(x == x[0]):
        x[0] += 1.0
    expected = _numpy_bootstrap(x, confidence, resamples, seed)
    assert bootstrap_median_interval(x, confidence, resamples, seed) == expected


def test_bootstrap_of_many_sets_equals_one_set_at_a_time():
    """Sets of one size share their draws; every interval is the one its set gets alone (several blocks)."""
    rng = np.random.default_rng(3)
    sets = [rng.normal(size=2500), rng.lognormal(size=2500), np.array([]), np.full(4, 0.5), rng.normal(size=11)]
    together = bootstrap_median_intervals(sets, 0.9, 2000, 7)
    alone = [bootstrap_median_interval(x, 0.9, 2000, 7) for x in sets]
    assert together[:2] + together[3:] == alone[:2] + alone[3:]
    assert together[1] == _numpy_bootstrap(sets[1], 0.9, 2000, 7)
    assert all(math.isnan(v) for v in together[2]) and together[3] == (0.5, 0.5)


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_run_table_round_trip(short_va, tmp_path, fmt):
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    result = monte_carlo(short_va, ["smc"], 3, seed=5)
    table = result.tables["smc"]
    path = write_table(tmp_path / "runs", table, fmt)
    assert path.suffix == f".{fmt}"
    back = read_table(path)
    assert list(back) == list(table)
    for k in table:
        if table[k].dtype == object:
            assert list(back[k]) == list(table[k])
        else:
            np.testing.assert_array_equal(back[k], table[k])


def test_cli_montecarlo_writes_tables_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "mc"
    argv = ["montecarlo", "--controllers", "smc,afc", "--runs", "3", "--seed", "2", "--out", str(out)]
    assert main([*argv, "--chunk", "2", "--no-progress", "--format", "csv"]) == 0
    printed = capsys.readouterr().out
    assert "divergence_rate" in printed and "iae" in printed
    runs = read_table(out / "runs.csv")
    assert sorted(set(runs["controller"])) == ["afc", "smc"] and len(runs["run"]) == 6
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["summary"]) == {"smc", "afc"} and summary["runs"] == 3
    for name in ("distributions.png", "error_vs_payload.png", "summary.csv"):
        assert (out / name).stat().st_size > 0


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--runs", "0"], "--runs=0"),
        (["--controllers", "smc,nope"], "'nope'"),
        (["--parameter-spread", "1.5"], "--parameter-spread=1.5"),
        (["--scenario", "nowhere"], "'nowhere'"),
        (["--noise-std", "-1"], "--noise-std=-1"),
    ],
)
def test_cli_montecarlo_bad_input_is_one_line_exit_2(extra, expected, tmp_path, capsys):
    assert main(["montecarlo", "--out", str(tmp_path / "mc"), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and len(err.splitlines()) == 1
    assert not (tmp_path / "mc").exists()


def test_monte_carlo_tells_physics_from_control(short_va):
    """Payloads up to 3 kg on an arm that can hold at most 2.17 kg: a diverged run whose true plant cannot hold its
    payload is infeasible, not a failure of the law; the rates split the divergence rate exactly."""
    spec = RandomSpec(payload_low=1.5, payload_high=3.0, payload_interval_low=0.5, payload_interval_high=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # payloads above the paper's 2 kg, on purpose
        result = monte_carlo(short_va, ["smc"], 24, seed=3, spec=spec)
    table = result.tables["smc"]
    load, feasible, failed = table["load_ratio"], table["feasible"], table["failed"]
    diverged = table["status"] != "OK"
    np.testing.assert_array_equal(feasible, load <= 1.0)
    np.testing.assert_array_equal(failed, diverged & feasible)
    # no law holds what no input can: an infeasible run falls unless its overload is too short to matter
    assert (~feasible).any() and diverged[~feasible].mean() > 0.5
    for i in np.flatnonzero(feasible)[:3]:  # the ratio is the payload over the holdable maximum for the arm
        assert load[i] == pytest.approx(table["largest_payload"][i] / short_va.plant.max_holdable_payload(), rel=1e-9)
    s = result.summaries()["smc"]
    assert s["failed"] + s["infeasible"] == s["diverged"]
    assert s["infeasible"] == np.sum(diverged & ~feasible)
    assert s["failure_rate"] + s["infeasible_rate"] == pytest.approx(s["divergence_rate"])


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    duration=st.sampled_from([0.5, 3.0, 10.0, 100.0, 700.0]),
    gaps=st.sampled_from([(5.0, 15.0), (0.5, 1.0), (1.0, 1.0), (20.0, 30.0), (0.01, 0.02)]),
)
def test_switch_times_drawn_in_blocks_equal_one_draw_per_gap(seed, duration, gaps):
    # the block draw with the stream moved back gives the same times and leaves the generator where one
    # uniform(lo, hi) per gap would; a generator other than PCG64 draws gap by gap
    from payloadctl.montecarlo.generate import _switch_times

    lo, hi = gaps
    for make in (np.random.default_rng, lambda s: np.random.Generator(np.random.MT19937(s))):
        ref, fast = make(seed), make(seed)
        times = [0.0]
        while (t := times[-1] + ref.uniform(lo, hi)) < duration:
            times.append(t)
        assert _switch_times(fast, duration, lo, hi) == times
        assert fast.uniform(0.0, 1.0, 4).tolist() == ref.uniform(0.0, 1.0, 4).tolist()
        assert int(fast.integers(0, 2**32)) == int(ref.integers(0, 2**32))
