import math
import subprocess
import sys

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.simulation import integrate_open_loop

control = pytest.importorskip("control")
from payloadctl.interop import controller_system, plant_system  # noqa: E402

PI = math.pi
ARM = pc.DelftArm()
SERVO = pc.DCServo()
TS = 1e-3


def test_importing_payloadctl_interop_loads_neither_control_nor_gymnasium():
    code = (
        "import sys, payloadctl, payloadctl.interop; "
        "assert 'control' not in sys.modules and 'gymnasium' not in sys.modules, sorted(sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize(
    ("plant", "x0", "u", "payload"),
    [(ARM, (PI / 2, 0.0), 0.1, 1.0), (pc.DelftArmFull(), (2.0, 0.5), 0.05, 0.35), (SERVO, (0.0, 0.0), 3.0, 0.03)],
)
def test_continuous_plant_system_agrees_with_integrate_open_loop(plant, x0, u, payload):
    sys_ = plant_system(plant, payload=payload)
    assert sys_.isctime() and sys_.input_labels == ["u"] and sys_.output_labels == ["x[0]", "x[1]"]
    t = np.linspace(0.0, 1.0, 11)
    res = control.input_output_response(
        sys_, t, np.full_like(t, u), initial_state=x0, solve_ivp_method="DOP853",
        solve_ivp_kwargs={"rtol": 1e-12, "atol": 1e-12},
    )  # fmt: skip
    exact = integrate_open_loop(plant, x0, u, 1.0, 4000, payload)  # RK4 error ~ h^4 ~ 1e-14 here
    np.testing.assert_allclose(res.states[:, -1], exact, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(res.outputs, res.states)  # output: the full state


def test_plant_system_follows_a_payload_schedule():
    schedule = pc.Schedule((0.0, 0.5), (0.35, 1.8))
    sys_ = plant_system(ARM, payload=schedule)
    x, u = np.array([1.2, 0.3]), np.array([0.08])
    np.testing.assert_array_equal(sys_.dynamics(0.2, x, u), ARM.derivative(x, 0.08, 0.35))
    np.testing.assert_array_equal(sys_.dynamics(0.7, x, u), ARM.derivative(x, 0.08, 1.8))
    assert np.array_equal(plant_system(SERVO).dynamics(0.0, x, u), SERVO.derivative(x, 0.08))  # default payload


def test_sampled_plant_system_holds_u_and_splits_at_payload_switches():
    schedule = pc.Schedule((0.0, 0.0104), (0.35, 1.8))
    sys_ = plant_system(ARM, payload=schedule, sample_time=0.002, substeps=2)
    assert sys_.dt == 0.002 and sys_.nstates == 2
    x = np.array([1.2, 0.3])
    whole = integrate_open_loop(ARM, integrate_open_loop(ARM, x, 0.1, 0.001, 1, 0.35), 0.1, 0.001, 1, 0.35)
    np.testing.assert_array_equal(sys_.dynamics(0.0, x, [0.1]), whole)
    # sample [0.010, 0.012]: first substep split at 0.0104 s
    x1 = integrate_open_loop(ARM, x, 0.1, 0.0104 - 0.010, 1, 0.35)
    x1 = integrate_open_loop(ARM, x1, 0.1, 0.011 - 0.0104, 1, 1.8)
    x1 = integrate_open_loop(ARM, x1, 0.1, 0.001, 1, 1.8)
    np.testing.assert_allclose(sys_.dynamics(0.010, x, [0.1]), x1, rtol=0, atol=1e-15)


def _random_inputs(rng, n=2):
    x = np.r_[rng.uniform(0.3, 2.8), rng.uniform(-2.0, 2.0, n - 1)]
    ref = np.r_[rng.uniform(0.5, 2.5), rng.uniform(-1.0, 1.0, n)]
    return x, ref


@pytest.mark.parametrize("name", ["smc", "afc"])
def test_controller_system_equals_controller_step_exactly(name):
    from payloadctl.scenarios import paper_va

    c = paper_va().controller(name)
    limits = (ARM.input_min, ARM.input_max)
    sys_ = controller_system(c, TS, limits, name="ctrl")
    assert sys_.isdtime() and sys_.dt == TS and sys_.name == "ctrl"
    assert sys_.input_labels == ["x[0]", "x[1]", "r[0]", "r[1]", "r[2]"] and sys_.output_labels == ["u"]
    assert sys_.nstates == c.init_state().size  # 0 for sliding mode, 2 * 11 weights for the AFC
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, ref = _random_inputs(rng)
        w = c.init_state()
        if w.size:
            w = w + rng.normal(0.0, 5.0, w.size)
            w[w.size // 2 :] = np.minimum(w[w.size // 2 :], -c.gain_bound)  # inside the projection set
        u, w_next = c.step(x, ref, w, sample_time=TS, input_limits=limits)
        out = sys_.output(0.0, w, np.r_[x, ref])
        assert out.shape == (1,) and out[0] == u
        if w.size:
            np.testing.assert_array_equal(sys_.dynamics(0.0, w, np.r_[x, ref]), w_next)


def test_controller_system_without_limits_does_not_saturate():
    c = pc.SlidingMode()
    x, ref = np.array([0.4, 0.0]), np.array([2.5, 0.0, 0.0])
    u_free, _ = c.step(x, ref, c.init_state(), sample_time=TS)
    assert not ARM.input_min <= u_free <= ARM.input_max
    assert controller_system(c, TS).output(0.0, [], np.r_[x, ref])[0] == u_free
    assert controller_system(c, TS, (ARM.input_min, ARM.input_max)).output(0.0, [], np.r_[x, ref])[0] in (0.02, 0.2)


@pytest.mark.parametrize("name", ["smc", "afc"])
def test_interconnected_sampled_loop_reproduces_simulate(name):
    from payloadctl.scenarios import paper_va

    c = paper_va().controller(name)
    plant = plant_system(ARM, payload=1.2, sample_time=TS, name="arm")
    ctrl = controller_system(c, TS, (ARM.input_min, ARM.input_max), name="ctrl")
    refs = ["r[0]", "r[1]", "r[2]"]
    loop = control.interconnect([plant, ctrl], inplist=refs, inputs=refs, outlist=["x[0]", "u"], outputs=["y", "u"])
    N, setpoint = 200, 2 * PI / 3
    t = np.arange(N + 1) * TS
    r = np.zeros((3, N + 1))
    r[0] = setpoint  # no prefilter: y_r = r, y_r' = y_r'' = 0
    res = control.input_output_response(loop, t, r, initial_state=[[PI / 2, 0.0], c.init_state()])
    ref = pc.simulate(
        ARM, c, duration=N * TS, sample_time=TS, x0=[PI / 2, 0.0], payload=1.2, setpoint=setpoint, prefilter_frequency=0
    )
    np.testing.assert_allclose(res.outputs[0], ref.x[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.outputs[1][:-1], ref.u[:-1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1e-3, math.nan, math.inf, "fast"])
def test_controller_system_rejects_a_bad_sample_time(bad):
    with pytest.raises(ValueError, match="sample_time="):
        controller_system(pc.SlidingMode(), bad)


@pytest.mark.parametrize("bad", [(0.2, 0.02), (0.1, 0.1), (0.0, math.nan), (1.0,), "wide", 3.0])
def test_controller_system_rejects_bad_input_limits(bad):
    with pytest.raises(ValueError, match="input_limits="):
        controller_system(pc.SlidingMode(), TS, bad)


def test_bad_arguments_name_the_argument():
    with pytest.raises(ValueError, match="controller="):
        controller_system(object(), TS)
    with pytest.raises(ValueError, match="plant="):
        plant_system("arm")
    with pytest.raises(ValueError, match="payload="):
        plant_system(ARM, payload=-1.0)
    with pytest.raises(ValueError, match="payload="):
        plant_system(ARM, payload="heavy")
    with pytest.raises(ValueError, match="sample_time="):
        plant_system(ARM, sample_time=0.0)
    with pytest.raises(ValueError, match="substeps="):
        plant_system(ARM, sample_time=TS, substeps=0)
    with pytest.raises(ValueError, match="name="):
        plant_system(ARM, name=3)
    with pytest.raises(ValueError, match="name="):
        controller_system(pc.SlidingMode(), TS, name=3)
