"""``payloadctl train``: train a policy with stable-baselines3 and write it as plain arrays (the ``train`` extra)."""

from __future__ import annotations

import shlex
import sys

from . import UsageError
from ._common import output_dir


def add_parser(subparsers) -> None:
    """Register ``train``."""
    p = subparsers.add_parser("train", help="train a policy (PPO or SAC) and write it as plain arrays")
    p.add_argument("--algo", required=True, choices=("ppo", "sac"), help="stable-baselines3 algorithm")
    p.add_argument("--scenario", required=True, help="scenario name (paper_va, paper_vb, ...)")
    p.add_argument("--seed", type=int, default=0, help="seed of the environments and the algorithm (>= 0)")
    p.add_argument("--steps", type=int, default=200_000, help="environment decisions in total (>= 1)")
    p.add_argument("--envs", type=int, default=0, help="environments stepped together (0: 64 for PPO, 8 for SAC)")
    p.add_argument("--hidden", default="16,16", help="widths of the actor's hidden layers, comma-separated")
    p.add_argument("--hold", type=int, default=10, help="control samples per decision (>= 1)")
    p.add_argument("--history", type=int, default=4, help="past actions and errors in the observation (0-64)")
    p.add_argument("--episode-duration", type=float, default=10.0, help="training episode length, s")
    p.add_argument("--smoothness", type=float, default=0.0, help="reward penalty on input changes (>= 0)")
    p.add_argument("--parameter-spread", type=float, default=0.1, help="plant parameter spread in training, [0, 1)")
    p.add_argument("--out", required=True, help="folder for policy.npz and train.json")
    p.set_defaults(func=run)


def run(args) -> int:
    """Check the arguments, train, write the files; prints the wall time."""
    from .. import registry

    try:
        hidden = tuple(int(h) for h in args.hidden.split(","))
    except ValueError:
        raise UsageError(f"--hidden={args.hidden!r} is not allowed; allowed: integers >= 1, e.g. 16,16") from None
    if args.envs < 0:
        raise UsageError(f"--envs={args.envs!r} is not allowed; allowed: an integer >= 0")
    scenario = registry.scenario(args.scenario)
    from ..learning.train import TrainConfig

    config = TrainConfig(
        algo=args.algo, steps=args.steps, seed=args.seed, num_envs=args.envs, hidden=hidden, hold=args.hold,
        history=args.history, episode_duration=args.episode_duration, smoothness=args.smoothness,
        parameter_spread=args.parameter_spread,
    )  # fmt: skip
    if scenario.plant.order != 2:
        raise UsageError(f"--scenario={args.scenario!r} has a plant of order {scenario.plant.order}; allowed: 2")
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as exc:
        raise UsageError(f"train needs {exc.name}; allowed: pip install 'payloadctl[train]'") from None
    out = output_dir(args.out)
    from ..learning.train import train

    command = "payloadctl " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    _, net, record = train(scenario, config, out, command=command)
    print(f"{scenario.name} / {args.algo}: {args.steps} decisions on {config.envs} environments in "
          f"{record['wall_time_s']:.1f} s; actor {'x'.join(map(str, net.widths))}, output {net.output}")  # fmt: skip
    print(f"wrote {out / 'policy.npz'}, {out / 'train.json'}")
    return 0
