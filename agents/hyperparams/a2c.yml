# A2C hyperparameters keyed by env id, in rl-baselines3-zoo's schema (policy_kwargs as a mapping).
AttitudeGym/OrbitAxisSpin-v0: &attitude
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 8
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 7e-4
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -1.0

AttitudeGym/OpNavPoint-v0: *attitude
AttitudeGym/OpNavSearch-v0: *attitude
