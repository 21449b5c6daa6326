"""Learned policies on the engine: a vectorised environment, policy networks as plain arrays, and training.

======================================  ===================================================================
module                                  what it holds
======================================  ===================================================================
:mod:`~payloadctl.learning.observation`  what a policy observes, and how its action becomes the plant input
:mod:`~payloadctl.learning.network`      an MLP as plain arrays, its loop kernel and its ``.npz`` file
:mod:`~payloadctl.learning.vector_env`   many scenarios stepped at once with actions from outside
:mod:`~payloadctl.learning.gym_env`      the Gymnasium vector and single environments, the SB3 ``VecEnv``
:mod:`~payloadctl.learning.sb3_env`      the stable-baselines3 ``VecEnv`` class (imports stable-baselines3)
:mod:`~payloadctl.learning.train`        training with stable-baselines3 (the ``train`` extra)
:mod:`~payloadctl.learning.stats`        interquartile mean and stratified-bootstrap intervals
======================================  ===================================================================

Importing this package imports none of them (and never gymnasium or torch).
"""
