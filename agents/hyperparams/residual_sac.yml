# The do-no-harm residual trained by SAC (agents/hyperparams/sac.yml's wheel entry, flat-overridden here):
#   python train.py --algo sac --kind residual --env AttitudeGym/OrbitAxisSpinWheels-v0 --hyperparams agents/hyperparams/residual_sac.yml
# residual_do_no_harm.yml's settings (steering base, zero_init: SAC's mean layer zero and its log-std layer's bias
# -2, keep_best), and 16 envs with one gradient step per vector step: one update per 16 env steps (sac.yml's 4 envs:
# one per 4), for 500k steps (sac.yml's budget is 300k): what fits in 45 min on the session's shared 2-core machine
# (measured there beside five other jobs: 68 env steps/s with 2 updates per vector step and torch's default threads,
# 185 with 1 update and OMP_NUM_THREADS=1).
n_envs: 16
n_timesteps: !!float 5e5
gradient_steps: 1
learning_starts: 10000
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true}
