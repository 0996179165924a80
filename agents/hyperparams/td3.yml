# TD3 hyperparameters keyed by env id, in rl-baselines3-zoo's schema: the same file trains with
# `python train.py --algo td3` and `python -m rl_zoo3.train --algo td3 --gym-packages attitude_gym.envs -conf agents/hyperparams/td3.yml`.
# policy_kwargs is the zoo's Python string; this project parses it without eval (attitude_gym.agents.runs.hyperparams.parse_kwargs).
AttitudeGym/OrbitAxisSpin-v0: &attitude
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU)"

AttitudeGym/OpNavPoint-v0: *attitude
AttitudeGym/OpNavSearch-v0: *attitude

# the wheel ids: the torque ids' settings (the action has one entry per wheel instead of per axis)
AttitudeGym/OrbitAxisSpinWheels-v0: *attitude
AttitudeGym/OpNavPointWheels-v0: *attitude
