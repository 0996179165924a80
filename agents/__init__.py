"""Controllers for the AttitudeGym envs: the MRP PD baseline and Stable-Baselines3 agents."""

from agents.mrp_feedback import MRPFeedback, gains_from_settling_time

__all__ = ["MRPFeedback", "gains_from_settling_time"]
