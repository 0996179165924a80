# Residual RL settings (agents.control.residual.ResidualConfig) keyed by env id, for train.py --kind residual
# with any algorithm; a --hyperparams file may override them with a "residual:" mapping.
# scale: the residual's range as a fraction of the torque limit; gate_angle_deg [deg] and gate_rate
# [rad/s]: the errors at which the gain schedule reaches 1; gate_floor: its value at the reference;
# integral_gain [1/s]: Ki of the PD law under the residual (mrpFeedback's integral term); base: the classical
# law under the residual, pd (agents.MRPFeedback) or steering (agents.MRPSteering), with the run's tuned gains.
# zero_init, init_log_std, keep_best: the do-no-harm residual (agents/hyperparams/residual_do_no_harm.yml); off here, so
# that every committed folder trained without it is still exactly its command.
_pd: &residual {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: pd}
# OrbitAxisSpin: on the tuned steering law the residual beats both baselines (on PD it lost to steering by 0.43).
AttitudeGym/OrbitAxisSpin-v0: {<<: *residual, base: steering}
# OpNavPoint: the memo's zero reference rate makes PD lag the turning heading by ~0.04 deg; Ki removes it.
# 0.01 is the return-best of {0.005, 0.0075, 0.01, 0.015, 0.02} with the tuned K, P on the PD tuning
# seeds 24-39 (true pointing error at steady state 0.0040 deg, against 0.043 deg without).
AttitudeGym/OpNavPoint-v0: {<<: *residual, integral_gain: 0.01}
AttitudeGym/OpNavSearch-v0: {<<: *residual, integral_gain: 0.01}  # the same lag once the planet is found
# The wheel ids (python experiments/wheel_baselines.py: the tuned laws alone on the tuning seeds 24-39, mean return and
# steady-state RMS error; the residual fades out at the reference, so the agent's steady state is its base's):
# OrbitAxisSpinWheels: steering -39.69 against PD -41.95 (0.00087 deg); PD with Ki 0.005 .. 0.02 is
# worse (-43.9 .. -44.6), so steering, as on the torque id.
AttitudeGym/OrbitAxisSpinWheels-v0: {<<: *residual, base: steering}
# OpNavPointWheels: steering has the best return, -26.20, but the memo's zero reference rate lags it by 0.033 deg at
# steady state (its integral time of 5 s does not remove it), past the 0.005 deg target; PD with Ki = 0.01 returns
# -26.99 at 0.0033 deg (PD alone -27.86 at 0.063 deg; Ki 0.005 / 0.02: -27.45 at 0.021 deg / -27.81 at 0.0058 deg),
# so PD with Ki = 0.01, as on the torque id.
AttitudeGym/OpNavPointWheels-v0: {<<: *residual, integral_gain: 0.01}
