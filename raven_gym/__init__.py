"""raven_gym: RAVEN humanoid navigation environments (Booster T1, MuJoCo, Gymnasium)."""

__version__ = "0.1.0"
