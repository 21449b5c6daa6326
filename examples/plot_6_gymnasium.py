"""
The Gymnasium environment
=========================

:class:`payloadctl.interop.PayloadEnv` makes one scenario an episode: ``reset(seed=s)`` draws a random payload
schedule, the action is the input u held over one 1 ms sample, the observation is ``(x, y_r, y_r', y_r'', e)``
and the reward is ``-e^2 Ts`` (rad^2 s). Here the paper's sliding-mode controller plays the agent. The episode
of ``paper_va`` lasts 100 s; to keep the documentation build short this page runs its first 20 s.
"""

import gymnasium
import matplotlib.pyplot as plt
import numpy as np

from payloadctl.interop import register_envs

register_envs()
env = gymnasium.make("payloadctl/DelftArm-v0")  # paper_va with a random payload schedule per episode
obs, info = env.reset(seed=3)
smc = env.unwrapped.scenario.controller("smc")  # close the loop with the paper's SMC
limits = (env.action_space.low[0], env.action_space.high[0])  # [0.02, 0.20] m
state, ret = smc.init_state(), 0.0
steps = 20_000  # 20 s of the 100 s episode
angle, error, payload = np.empty(steps), np.empty(steps), np.empty(steps)
for k in range(steps):
    u, state = smc.step(obs[:2], obs[2:5], state, sample_time=1e-3, input_limits=limits)
    obs, reward, terminated, truncated, info = env.step(np.array([u]))
    angle[k], error[k], payload[k] = obs[0], obs[-1], info["payload"]
    ret += reward
print(f"payload {info['payload']:.3f} kg, e = {obs[-1]:.2e} rad, return = {ret:.3e} rad^2 s")

# %%
# The episode
# -----------
t = np.arange(1, steps + 1) * 1e-3
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6), layout="constrained")
axes[0].plot(t, angle)
axes[0].set_ylabel("angle x1 (rad)")
axes[1].plot(t, error)
axes[1].set_ylabel("e (rad)")
axes[2].step(t, payload, where="post")
axes[2].set_ylabel("payload (kg)")
axes[2].set_xlabel("time t (s)")
for ax in axes:
    ax.grid(True, alpha=0.3)
