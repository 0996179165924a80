algo: ppo
kind: pure
env_id: AttitudeGym/OrbitAxisSpin-v0
env_kwargs: {}
seed: 0
n_timesteps: 1000000
n_envs: 16
hyperparams:
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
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
    net_arch:
    - 128
    - 128
    activation_fn: nn.Tanh
    log_std_init: -1.0
  caps:
    temporal: 2.0
    spatial: 2.0
    sigma: 0.05
hyperparams_source: experiments/caps_2.yml
eval_freq: 50000
eval_episodes: 20
eval_callback_episodes: 8
save_freq: 100000
baseline_tuning: grid
tensorboard_log: /tmp/critic/caps2_pure_OrbitAxisSpin-v0/ppo/OrbitAxisSpin-v0_1/tb
seeds:
  train:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  - 10
  - 11
  - 12
  - 13
  - 14
  - 15
  eval_callback:
  - 16
  - 17
  - 18
  - 19
  - 20
  - 21
  - 22
  - 23
  tuning:
  - 24
  - 25
  - 26
  - 27
  - 28
  - 29
  - 30
  - 31
  - 32
  - 33
  - 34
  - 35
  - 36
  - 37
  - 38
  - 39
  held_out:
  - 10000000
  - 10000001
  - 10000002
  - 10000003
  - 10000004
  - 10000005
  - 10000006
  - 10000007
  - 10000008
  - 10000009
  - 10000010
  - 10000011
  - 10000012
  - 10000013
  - 10000014
  - 10000015
  - 10000016
  - 10000017
  - 10000018
  - 10000019
command: python train.py --env AttitudeGym/OrbitAxisSpin-v0 --kind pure --hyperparams
  experiments/caps_2.yml --no-progress -f /tmp/critic/caps2_pure_OrbitAxisSpin-v0
run_folder: /tmp/critic/caps2_pure_OrbitAxisSpin-v0/ppo/OrbitAxisSpin-v0_1
created: '2026-12-20T03:40:29+00:00'
