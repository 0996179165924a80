# Residual RL settings (agents.control.residual.ResidualConfig) keyed by env id, for train.py --kind residual
# with any algorithm; a --hyperparams file may override them with a "residual:" mapping.
# scale: the residual's range as a fraction of the torque limit; gate_angle_deg [deg] and gate_rate
# [rad/s]: the errors at which the gain schedule reaches 1; gate_floor: its value at the reference;
# integral_gain [1/s]: Ki of the PD law under the residual (mrpFeedback's integral term); base: the classical
# law under the residual, pd (agents.MRPFeedback) or steering (agents.MRPSteering), with the run's tuned gains.
_pd: &residual {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: pd}
# OrbitAxisSpin: on the tuned steering law the residual beats both baselines (on PD it lost to steering by 0.43).
# The do-no-harm residual: zero_init / init_log_std start it as its base law (the actor's last layer zero, the
# residual's std e^-2 = 0.135 of its range), and keep_best makes the run's model the best of its EvalCallback
# evaluations, step 0 (the base law itself) included, so a residual that learns nothing better falls back to its base.
# Measured on robust_delay1 OrbitAxisSpin: the start alone still drifts below the base law (EvalCallback -21.6 at 200k
# steps against steering's -20.45 on the same 8 episodes; the old start: -23.9 at 150k).
_do_no_harm: &do_no_harm {zero_init: true, init_log_std: -2.0, keep_best: true}
AttitudeGym/OrbitAxisSpin-v0: {<<: [*do_no_harm, *residual], base: steering}
# OpNavPoint: the memo's zero reference rate makes PD lag the turning heading by ~0.04 deg; Ki removes it.
# 0.01 is the return-best of {0.005, 0.0075, 0.01, 0.015, 0.02} with the tuned K, P on the PD tuning
# seeds 24-39 (true pointing error at steady state 0.0040 deg, against 0.043 deg without).
AttitudeGym/OpNavPoint-v0: {<<: *residual, integral_gain: 0.01}
AttitudeGym/OpNavSearch-v0: {<<: *residual, integral_gain: 0.01}  # the same lag once the planet is found
# The wheel ids (python experiments/wheel_baselines.py: the tuned laws alone on the tuning seeds 24-39, mean return and
# steady-state RMS error; the residual fades out at the reference, so the agent's steady state is its base's):
# OrbitAxisSpinWheels: steering -39.69 against PD -41.95 (0.00087 deg); PD with Ki 0.005 .. 0.02 is
# worse (-43.9 .. -44.6), so steering, as on the torque id.
AttitudeGym/OrbitAxisSpinWheels-v0: {<<: [*do_no_harm, *residual], base: steering}
# OpNavPointWheels: steering has the best return, -26.20, but the memo's zero reference rate lags it by 0.033 deg at
# steady state (its integral time of 5 s does not remove it), past the 0.005 deg target; PD with Ki = 0.01 returns
# -26.99 at 0.0033 deg (PD alone -27.86 at 0.063 deg; Ki 0.005 / 0.02: -27.45 at 0.021 deg / -27.81 at 0.0058 deg),
# so PD with Ki = 0.01, as on the torque id.
AttitudeGym/OpNavPointWheels-v0: {<<: *residual, integral_gain: 0.01}
