algo: td3
kind: residual
residual:
  scale: 1.0
  gate_angle_deg: 1.0
  gate_rate: 0.002
  gate_floor: 0.0
  integral_gain: 0.0
  base: steering_fdi
  zero_init: true
  init_log_std: null
  keep_best: true
env_id: AttitudeGym/OrbitAxisSpinWheels-v0
env_kwargs:
  actuator: wheels
seed: 0
n_timesteps: 1000000
n_envs: 16
hyperparams:
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  noise_type: normal
  noise_std: 0.05
  policy_kwargs:
    net_arch:
    - 256
    - 256
    activation_fn: nn.ReLU
  residual:
    scale: 1.0
    gate_angle_deg: 1.0
    gate_rate: 0.002
    gate_floor: 0.0
    integral_gain: 0.0
    base: steering_fdi
    zero_init: true
    keep_best: true
hyperparams_source: /tmp/fdi/td3_1m.yml
eval_freq: 50000
eval_episodes: 20
eval_callback_episodes: 8
save_freq: 100000
baseline_tuning: grid
tensorboard_log: /tmp/fdi/td3_1m/td3/OrbitAxisSpinWheels-v0_1/tb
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
command: python train.py --algo td3 --kind residual --env AttitudeGym/OrbitAxisSpinWheels-v0
  --no-progress --num-threads 1 --hyperparams /tmp/fdi/td3_1m.yml -f /tmp/fdi/td3_1m
run_folder: /tmp/fdi/td3_1m/td3/OrbitAxisSpinWheels-v0_1
created: '2026-12-20T06:39:49+00:00'
