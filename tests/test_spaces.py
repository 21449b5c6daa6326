"""Default search spaces of PID (signed gains) and computed torque (a bandwidth): valid on V-A and V-B, Hurwitz at
every point, one-line errors for bad bounds, and a short study of each whose best.toml `simulate --set` accepts."""

import dataclasses
import tomllib

import numpy as np
import pytest

pytest.importorskip("optuna")

from payloadctl import registry  # noqa: E402
from payloadctl.cli import main  # noqa: E402
from payloadctl.controllers._law_tools import hurwitz_feedback, pole_feedback, repeated_pole  # noqa: E402
from payloadctl.controllers.computed_torque import ComputedTorque  # noqa: E402
from payloadctl.montecarlo.table import read_table  # noqa: E402
from payloadctl.plants import InputAffinePlant  # noqa: E402
from payloadctl.sweep._fields import coerce, section_kinds  # noqa: E402
from payloadctl.tuning import SPACES, Range, search_space  # noqa: E402
from payloadctl.tuning.output import read_best  # noqa: E402
from payloadctl.tuning.spaces import mirror  # noqa: E402
from payloadctl.tuning.study import distributions  # noqa: E402

NEW = ("pid", "ct_oracle", "ct_nominal")


@pytest.mark.parametrize("scenario", ["paper_va", "paper_vb"])
def test_every_law_of_the_paper_scenarios_has_a_default_space_holding_its_own_gains(scenario):
    scen = registry.scenario(scenario)
    assert set(scen.controller_names) <= set(SPACES)
    for name in scen.controller_names:
        controller = scen.controller(name)
        space = search_space(name, controller)
        own = controller.tunable()
        assert all(rng.low <= own[k] <= rng.high and not rng.signed for k, rng in space.items()), name
    pid = scen.controller("pid")
    for k, rng in search_space("pid", pid).items():  # the magnitudes of SPACES, in the sign of the scenario's gain
        sign = np.sign(getattr(pid, k))
        assert sorted([sign * SPACES["pid"][k].low, sign * SPACES["pid"][k].high]) == [rng.low, rng.high]
    for name in ("ct_oracle", "ct_nominal"):
        ct = scen.controller(name)
        assert ct.bandwidth is None and ct.tunable()["bandwidth"] == 10.0
        assert dataclasses.replace(ct, bandwidth=10.0).feedback == ct.feedback == (20.0, 100.0)  # the first trial


def test_the_bandwidth_sets_a_hurwitz_feedback_with_every_pole_at_minus_w_for_any_order():
    assert pole_feedback(2, 7.0) == (14.0, 49.0) and pole_feedback(3, 2.0) == (6.0, 12.0, 8.0)
    rng = SPACES["ct_oracle"]["bandwidth"]
    for n in range(1, 7):
        for w in (rng.low, 1.0, 10.0, 123.4, rng.high):
            lam = pole_feedback(n, w)
            assert hurwitz_feedback("feedback", lam) == lam and repeated_pole(lam) == pytest.approx(w, rel=1e-12)
            np.testing.assert_allclose(np.poly(np.full(n, -w))[1:], lam, rtol=1e-12)
    plant = InputAffinePlant(order=3, f_function=lambda x, m: 0.0, g_function=lambda x, m: 1.0)
    ct = ComputedTorque(order=3, feedback=(3.0, 3.0, 1.0), model=plant, bandwidth=4.0)
    assert ct.feedback == (12.0, 48.0, 64.0) and ct.bandwidth == 4.0


def test_replacing_the_bandwidth_sets_the_feedback_and_a_conflicting_feedback_is_refused():
    base = registry.scenario("paper_vb").controller("ct_nominal")
    tuned = dataclasses.replace(base, bandwidth=30.0)
    assert (tuned.feedback, tuned.bandwidth) == ((60.0, 900.0), 30.0)
    assert dataclasses.replace(tuned, bandwidth=5.0).feedback == (10.0, 25.0)  # chained replace
    assert dataclasses.replace(tuned, nominal_payload=0.05).feedback == (60.0, 900.0)
    assert dataclasses.replace(tuned, feedback=(30.0, 200.0), bandwidth=None).feedback == (30.0, 200.0)
    assert "bandwidth" not in dataclasses.replace(base, feedback=(30.0, 200.0)).tunable()
    with pytest.raises(ValueError, match=r"^feedback=\(30.0, 200.0\) with bandwidth=30.0 is not allowed; allowed: "):
        dataclasses.replace(tuned, feedback=(30.0, 200.0))
    for bad in (0.0, -3.0, float("nan"), "fast"):
        with pytest.raises(ValueError, match=r"^bandwidth=.* allowed: a finite number > 0 rad/s$"):
            dataclasses.replace(base, bandwidth=bad)
    scen = registry.resolve_sets(registry.scenario("paper_vb"), ["ct_nominal.bandwidth=25"])
    assert scen.controller("ct_nominal").feedback == (50.0, 625.0)
    with pytest.raises(ValueError, match=r"^ct_nominal.bandwidth='-2' is not allowed; allowed: a finite number > 0"):
        registry.resolve_set(registry.scenario("paper_vb"), "ct_nominal.bandwidth=-2")


def test_a_signed_range_takes_the_sign_of_the_scenarios_gain_and_the_sampler_draws_its_magnitude():
    pid = registry.scenario("paper_va").controller("pid")  # negative gains: the arm's input lowers x''
    space = search_space("pid", pid)
    kp = space["proportional_gain"]
    assert (kp.low, kp.high, kp.log, kp.mirrored) == (-1e3, -1e-2, True, True)
    dist = distributions(space)["proportional_gain"]
    assert (dist.low, dist.high, dist.log) == (1e-2, 1e3, True)
    values = {"proportional_gain": -1.324, "integral_gain": -4.413}
    assert mirror(space, values) == {"proportional_gain": 1.324, "integral_gain": 4.413}
    assert mirror(space, mirror(space, values)) == values
    vb = registry.scenario("paper_vb").controller("pid")
    assert mirror(search_space("pid", vb), {"proportional_gain": 2.0}) == {"proportional_gain": 2.0}
    zero = dataclasses.replace(pid, proportional_gain=0.0)
    with pytest.raises(ValueError, match=r"^space pid.proportional_gain takes the sign of the scenario's value 0.0"):
        search_space("pid", zero)


@pytest.mark.parametrize(
    ("controller", "space", "message"),
    [
        ("pid", {"proportional_gain": Range(-1.0, 10.0, log=True)}, "log scale is not allowed; allowed: low > 0 or"),
        ("pid", {"proportional_gain": Range(-10.0, 5.0, signed=True)}, "is signed; allowed: bounds of the magnitude"),
        ("pid", {"proportional_gain": Range(2.0, 10.0, log=True, signed=True)}, "leaves out the scenario's value"),
        ("pid", {"proportional_gain": Range(0.1, 10.0, log=True)}, "leaves out the scenario's value -1.324"),
        ("ct_oracle", {"bandwidth": Range(20.0, 100.0, log=True)}, "leaves out the scenario's value 10.0"),
        ("ct_oracle", {"bandwidth": Range(0.0, 100.0, log=True)}, "log scale is not allowed; allowed: low > 0"),
        ("ct_oracle", {"feedback": Range(1.0, 100.0)}, "space field 'ct_oracle.feedback' is not known; allowed: "),
    ],
)
def test_bad_bounds_are_one_line_errors(controller, space, message):
    with pytest.raises(ValueError) as info:
        search_space(controller, registry.scenario("paper_va").controller(controller), space)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_bad_bounds_on_the_command_line_are_one_line_errors_before_anything_is_written(capsys, tmp_path):
    cases = [
        (["--controller", "ct_nominal", "--sampler", "tpe", "--space", "bandwidth=20,100,log"], "value 10.0"),
        (["--controller", "ct_nominal", "--sampler", "cmaes"], "sampler='cmaes' with 1 field is not allowed"),
        (["--controller", "pid", "--space", "proportional_gain=-1,10,log", "--space", "integral_gain=-5,-1"],
         "allowed: low > 0 or high < 0"),
    ]  # fmt: skip
    for extra, message in cases:
        out = tmp_path / "x"
        assert main(["tune", "--scenario", "paper_va", *extra, "--runs", "2", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
        assert not out.exists()


@pytest.mark.parametrize(("scenario", "law", "extra"), [("paper_va", "ct_nominal", []),  # one field: TPE by default
                                                        ("paper_va", "pid", []), ("paper_vb", "pid", [])])  # fmt: skip
def test_a_short_study_with_the_default_space_writes_a_best_toml_that_simulate_accepts(
    scenario, law, extra, tmp_path, capsys
):
    out = tmp_path / "study"
    short = ["--set", "duration=2"]
    argv = ["tune", "--scenario", scenario, "--controller", law, "--trials", "4", "--runs", "2", "--seed", "3"]
    assert main([*argv, *extra, *short, "--out", str(out), "--no-progress", "--no-figure"]) == 0
    capsys.readouterr()
    path = out / "best.toml"
    doc = tomllib.loads(path.read_text())
    scen, name, gains, meta = read_best(path)
    own = registry.scenario(scenario).controller(law)
    assert (scen, name, meta["trials"]) == (scenario, law, 4) and set(gains) == set(SPACES[law])
    assert meta["sampler"] == ("tpe" if len(SPACES[law]) == 1 else "cmaes")  # CMA-ES needs two fields
    assert doc[law] == doc["controller"] == gains
    if law == "pid":  # the sign of the scenario's gains, for every trial in the table
        table = read_table(next(out.glob("trials.*")))
        for k in gains:
            assert all(np.sign(x) == np.sign(getattr(own, k)) for x in [*table[k], gains[k]])
            assert table[k][0] == getattr(own, k)  # the first trial: the scenario's gains, as field values
    # the --set keys of the comment line and of the top-level table: simulate runs them
    sets = [f"{law}.{k}={x!r}" for k, x in doc[law].items()]
    comment = doc_comment(path)
    assert all(f"--set {s}" in comment for s in sets)
    assert main(["simulate", "--scenario", scenario, "--controller", law, *[a for s in sets for a in ("--set", s)],
                 *short, "--out", str(tmp_path / "sim"), "--no-figure"]) == 0  # fmt: skip
    tuned = registry.resolve_sets(registry.scenario(scenario), sets).controller(law)
    assert all(getattr(tuned, k) == x for k, x in gains.items())
    if law.startswith("ct_"):
        assert tuned.feedback == pole_feedback(2, gains["bandwidth"])
    kinds = section_kinds(registry.scenario(scenario), law)["controller"]  # a sweep's [controller] table
    assert all(coerce(f"controller.{k}", kinds[k], x) == x for k, x in doc["controller"].items())


def doc_comment(path) -> str:
    """The ``# simulate: ...`` line of a best.toml."""
    return next(line for line in path.read_text().splitlines() if line.startswith("# simulate:"))
