# RecurrentPPO (sb3-contrib; rl-zoo3's name for it: ppo_lstm) hyperparameters keyed by env id, in rl-baselines3-zoo's
# schema: the same file trains with `python train.py --algo ppo_lstm` and
# `python -m rl_zoo3.train --algo ppo_lstm --gym-packages attitude_gym.envs -conf agents/hyperparams/ppo_lstm.yml`.
# ppo.yml's settings, with an LSTM of 64 units in front of the actor and its own in front of the critic
# (MlpLstmPolicy, enable_critic_lstm): the memory a policy needs to infer what it does not observe (a failed wheel
# from the wheel speeds' response, a delay from the attitude's). batch_size is in steps, as PPO's; RecurrentPPO
# cuts each sub-env's n_steps into sequences at the episode starts. policy_kwargs is the zoo's Python string.
AttitudeGym/OrbitAxisSpin-v0: &attitude
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpLstmPolicy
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
  policy_kwargs: "dict(net_arch=[128, 128], activation_fn=nn.Tanh, log_std_init=-1.0, lstm_hidden_size=64, enable_critic_lstm=True)"

AttitudeGym/OpNavPoint-v0: *attitude

AttitudeGym/OpNavSearch-v0:
  <<: *attitude
  n_timesteps: !!float 2e6

# the wheel ids: the torque ids' settings (the action has one entry per wheel instead of per axis)
AttitudeGym/OrbitAxisSpinWheels-v0: *attitude
AttitudeGym/OpNavPointWheels-v0: *attitude
