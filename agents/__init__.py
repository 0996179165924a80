"""Controllers for the AttitudeGym envs: the MRP PD baseline, residual RL on it, and Stable-Baselines3 agents."""

from agents.mrp_feedback import MRPFeedback, gains_from_settling_time
from agents.residual import ResidualConfig, ResidualPolicy

__all__ = ["MRPFeedback", "ResidualConfig", "ResidualPolicy", "gains_from_settling_time"]
