# The do-no-harm residual trained by SAC (agents/hyperparams/sac.yml's wheel entry, flat-overridden here):
#   python train.py --algo sac --kind residual --env AttitudeGym/OrbitAxisSpinWheels-v0 --hyperparams agents/hyperparams/residual_sac.yml
# residual_do_no_harm.yml's settings (steering base, zero_init: SAC's mean layer zero and its log-std layer's bias
# -2, keep_best), and 16 envs with one gradient step per vector step: one update per 16 env steps (sac.yml's 4 envs:
# one per 4), so that 1M steps fit in about an hour on a shared 2-core machine (measured there: 68 env steps/s
# with 2 updates per vector step and torch's default threads; run it with OMP_NUM_THREADS=1 beside other jobs).
n_envs: 16
n_timesteps: !!float 1e6
gradient_steps: 1
learning_starts: 10000
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true}
