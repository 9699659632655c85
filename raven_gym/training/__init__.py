"""Training: asymmetric actor-critic PPO, configs, vectorised envs, logging, checkpoints."""
