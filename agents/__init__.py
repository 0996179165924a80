"""Agents for the AttitudeGym envs, in two rooms: controllers and the run machinery of ``train.py``.

* :mod:`agents.control`: the classical laws (MRP PD, MRP steering with a rate servo), residual RL
  on either, the controller families and their gain search; no training library needed.
* :mod:`agents.runs`: run folder, hyperparameters, baselines, comparison, report, plots, the backend
  contract and its SB3 and RLlib backends.
* :mod:`agents.evaluation`: rollouts, metrics and the policy protocol, shared by both.

The public controller names are re-exported here (``from attitude_gym.agents import MRPFeedback``).
"""

from attitude_gym.agents.control.mrp_feedback import MRPFeedback, gains_from_settling_time
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy
from attitude_gym.agents.control.rw_motor_torque import RWMotorTorque, WheelArray

__all__ = ["MRPFeedback", "MRPSteering", "RWMotorTorque", "ResidualConfig", "ResidualPolicy", "WheelArray", "gains_from_settling_time"]
