"""Controllers for the AttitudeGym envs: the MRP PD baseline, MRP steering with a rate servo, residual RL on PD, SB3 agents."""

from agents.control.mrp_feedback import MRPFeedback, gains_from_settling_time
from agents.control.mrp_steering import MRPSteering
from agents.control.residual import ResidualConfig, ResidualPolicy

__all__ = ["MRPFeedback", "MRPSteering", "ResidualConfig", "ResidualPolicy", "gains_from_settling_time"]
