# PPO hyperparameters keyed by env id, in rl-baselines3-zoo's schema.
# Deviation from the zoo: policy_kwargs is a YAML mapping (the zoo evaluates a
# Python string); activation_fn is a name: tanh, relu, elu, leaky_relu.
AttitudeGym/OrbitAxisSpin-v0: &attitude
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -1.0

AttitudeGym/OpNavPoint-v0: *attitude

AttitudeGym/OpNavSearch-v0:
  <<: *attitude
  n_timesteps: !!float 2e6
