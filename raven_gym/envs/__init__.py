"""Environments: the shared navigation core, ``RavenMeta-v0``, ``DirectNav-v0``, scenarios,
observation and reward builders, and the robot (``raven_gym.robot``)."""
