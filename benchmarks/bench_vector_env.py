"""Environment steps per second: the vectorised environment against Gymnasium's SyncVectorEnv, and the policy law.

Part 1, side by side in one process: ``PayloadVectorEnv(paper_va, --envs)`` (one decision = ``--hold`` control
samples, randomised episodes of 10 s) against ``gymnasium.vector.SyncVectorEnv`` over ``--sync-envs`` copies of the
existing one-sample ``PayloadEnv`` (``payloadctl.interop.gym``). Both take actions from outside (uniform random
in the action box, drawn before the clock starts); an environment step is one environment advanced one control
sample (for ``--hold`` > 1 a decision counts ``hold`` samples as well, reported both ways). Median of
``--repeats`` timings of ``--steps`` vector steps, compiled first.

Part 2: the policy law (``payloadctl.controllers.policy``, a 16x16 ReLU network of random weights damped to stay
finite) in the batch engine, ``--runs`` V-A scenarios of ``--duration`` s through ``run_cases`` on all threads:
scenario-steps per second of wall time and per CPU-second of this process (completed runs count N samples,
diverged runs the samples they reached).

Usage::

    python benchmarks/bench_vector_env.py [--envs 1024] [--sync-envs 64] [--steps 200] [--repeats 5] [--hold 1]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np
from _common import cpu_model, scenario_steps

from payloadctl import scenarios
from payloadctl.controllers.policy import LearnedPolicy
from payloadctl.learning.network import Network
from payloadctl.learning.observation import ObservationSpec


def _median_rate(fn, units: float, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        rates.append(units / (time.perf_counter() - t0))
    return statistics.median(rates)


def vector_env(args) -> None:
    import gymnasium

    from payloadctl.interop.gym import PayloadEnv
    from payloadctl.learning.gym_env import PayloadVectorEnv

    va = replace(scenarios.paper_va(), duration=10.0)
    spec = ObservationSpec.for_plant(va.plant, hold=args.hold)
    env = PayloadVectorEnv(va, args.envs, spec=spec, seed=1)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.2, 0.2, (args.steps, args.envs, 1))
    env.step(acts[0])  # compiled before the clock

    def run_vec():
        for a in acts:
            env.step(a)

    vec = _median_rate(run_vec, args.steps * args.envs, args.repeats)
    sync = gymnasium.vector.SyncVectorEnv([lambda: PayloadEnv(va) for _ in range(args.sync_envs)])
    sync.reset(seed=1)
    lo, hi = va.plant.input_min, va.plant.input_max
    sacts = rng.uniform(lo, hi, (args.steps, args.sync_envs, 1))
    sync.step(sacts[0])

    def run_sync():
        for a in sacts:
            sync.step(a)

    base = _median_rate(run_sync, args.steps * args.sync_envs, args.repeats)
    print(f"PayloadVectorEnv, {args.envs} envs, hold {args.hold}: {vec:.3g} decisions/s = {vec * args.hold:.3g} "
          f"env samples/s")  # fmt: skip
    print(f"SyncVectorEnv(PayloadEnv), {args.sync_envs} envs: {base:.3g} env steps (samples)/s")
    print(f"ratio (samples/s): {vec * args.hold / base:.1f}")


def policy_law(args) -> None:
    from payloadctl.montecarlo import RandomSpec, variations
    from payloadctl.simulation import run_cases
    from payloadctl.simulation.batch import prepare_batch

    va = replace(scenarios.paper_va(), duration=args.duration)
    for hold in (1, 10):
        spec = ObservationSpec.for_plant(va.plant, hold=hold)
        w = np.zeros(spec.size)
        w[0], w[1], w[4] = -0.74, -0.74, -0.49  # a PD-like first layer through a 16-unit ReLU pair structure
        rng = np.random.default_rng(0)
        W1 = np.vstack([w, -w] * 8) + rng.normal(0, 1e-3, (16, spec.size))
        W2 = rng.normal(0, 1e-3, (16, 16)) + np.eye(16)
        W3 = np.array([[1.0, -1.0] * 8]) / 8
        net = Network((W1, W2, W3), (np.array([-0.02, 0.02] * 8), np.zeros(16), np.zeros(1)), "clip")
        pol = LearnedPolicy(network=net, spec=spec)
        runs = variations(va, args.runs, 1, RandomSpec.for_scenario(va, parameter_spread=0.0))
        cases = prepare_batch(va.plant, pol, runs, **va.simulation_kwargs())
        run_cases(cases[:64])  # compiled before the clock
        out, cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_cases(cases)
            steps = scenario_steps(res, cases[0].N, cases[0].Ts)
            out.append(steps / (time.perf_counter() - t0))
            cpu.append(steps / (time.process_time() - c0))
        print(f"policy law, 16x16 ReLU, hold {hold}: {statistics.median(out):.3g} scenario-steps/s wall, "
              f"{statistics.median(cpu):.3g} per CPU-second ({int(res.ok.sum())}/{len(res)} completed)")  # fmt: skip


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=1024)
    p.add_argument("--sync-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--hold", type=int, default=1)
    p.add_argument("--runs", type=int, default=512)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--skip-env", action="store_true")
    p.add_argument("--skip-law", action="store_true")
    args = p.parse_args(argv)
    print(f"CPU: {cpu_model()}; median of {args.repeats}")
    if not args.skip_env:
        vector_env(args)
    if not args.skip_law:
        policy_law(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
