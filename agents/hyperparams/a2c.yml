# A2C hyperparameters keyed by env id, in rl-baselines3-zoo's schema: the same file trains with
# `python train.py --algo a2c` and `python -m rl_zoo3.train --algo a2c --gym-packages attitude_gym.envs -conf agents/hyperparams/a2c.yml`.
# policy_kwargs is the zoo's Python string; this project parses it without eval (attitude_gym.agents.runs.hyperparams.parse_kwargs).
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
  policy_kwargs: "dict(net_arch=[128, 128], activation_fn=nn.Tanh, log_std_init=-1.0)"

AttitudeGym/OpNavPoint-v0: *attitude
AttitudeGym/OpNavSearch-v0: *attitude

# the wheel ids: the torque ids' settings (the action has one entry per wheel instead of per axis)
AttitudeGym/OrbitAxisSpinWheels-v0: *attitude
AttitudeGym/OpNavPointWheels-v0: *attitude
