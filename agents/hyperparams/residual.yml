# Residual RL settings (agents.control.residual.ResidualConfig) keyed by env id, for train.py --kind residual
# with any algorithm; a --hyperparams file may override them with a "residual:" mapping.
# scale: the residual's range as a fraction of the torque limit; gate_angle_deg [deg] and gate_rate
# [rad/s]: the errors at which the gain schedule reaches 1; gate_floor: its value at the reference;
# integral_gain [1/s]: Ki of the PD law under the residual (mrpFeedback's integral term); base: the classical
# law under the residual, pd (agents.MRPFeedback) or steering (agents.MRPSteering), with the run's tuned gains.
_pd: &residual {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: pd}
# OrbitAxisSpin: on the tuned steering law the residual beats both baselines (on PD it lost to steering by 0.43).
AttitudeGym/OrbitAxisSpin-v0: {<<: *residual, base: steering}
# OpNavPoint: the memo's zero reference rate makes PD lag the turning heading by ~0.04 deg; Ki removes it.
# 0.01 is the return-best of {0.005, 0.0075, 0.01, 0.015, 0.02} with the tuned K, P on the PD tuning
# seeds 24-39 (true pointing error at steady state 0.0040 deg, against 0.043 deg without).
AttitudeGym/OpNavPoint-v0: {<<: *residual, integral_gain: 0.01}
AttitudeGym/OpNavSearch-v0: {<<: *residual, integral_gain: 0.01}  # the same lag once the planet is found
# The wheel ids (experiments/wheel_baselines.py, tuning seeds 24-39, mean return of the tuned laws alone):
# OrbitAxisSpinWheels: steering -40.93 against PD -41.95 (PD with Ki 0.005 .. 0.02: -43.9 .. -44.6), so steering.
AttitudeGym/OrbitAxisSpinWheels-v0: {<<: *residual, base: steering}
# OpNavPointWheels: PD with Ki = 0.01 -26.99 (steady-state RMS 0.0033 deg) against steering -27.09 (0.033 deg: the
# memo's zero reference rate lags it as it lags PD) and PD alone -27.86 (0.063 deg); Ki 0.005 / 0.02: -27.45 / -27.81.
AttitudeGym/OpNavPointWheels-v0: {<<: *residual, integral_gain: 0.01}
