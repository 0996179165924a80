# Residual RL settings (agents.residual.ResidualConfig) keyed by env id, for train.py --kind residual
# with any algorithm; a --hyperparams file may override them with a "residual:" mapping.
# scale: the residual's range as a fraction of the torque limit; gate_angle_deg [deg] and gate_rate
# [rad/s]: the errors at which the gain schedule reaches 1; gate_floor: its value at the reference.
AttitudeGym/OrbitAxisSpin-v0: &residual {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0}
AttitudeGym/OpNavPoint-v0: *residual
AttitudeGym/OpNavSearch-v0: *residual
