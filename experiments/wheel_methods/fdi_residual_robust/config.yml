algo: ppo
kind: residual
residual:
  scale: 1.0
  gate_angle_deg: 1.0
  gate_rate: 0.002
  gate_floor: 0.0
  integral_gain: 0.0
  base: steering_fdi
  zero_init: true
  init_log_std: -2.0
  keep_best: true
env_id: AttitudeGym/OrbitAxisSpinWheels-v0
env_kwargs:
  actuator: wheels
  inertia_randomization: 0.1
  disturbance_torque_randomization: 1.0e-05
  attitude_noise_deg: 0.002777777777777778
  gyro_noise_std: 1.0e-05
  gyro_bias_std: 5.0e-06
  actuator_misalignment_deg: 0.5
  wheel_failure_probability: 0.5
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
  residual:
    scale: 1.0
    gate_angle_deg: 1.0
    gate_rate: 0.002
    gate_floor: 0.0
    integral_gain: 0.0
    base: steering_fdi
    zero_init: true
    init_log_std: -2.0
    keep_best: true
hyperparams_source: agents/hyperparams/residual_fdi.yml
eval_freq: 50000
eval_episodes: 20
eval_callback_episodes: 8
save_freq: 100000
baseline_tuning: grid
tensorboard_log: /tmp/fdi/robust_OrbitAxisSpinWheels-v0/ppo/OrbitAxisSpinWheels-v0_1/tb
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
command: python train.py --env AttitudeGym/OrbitAxisSpinWheels-v0 --robust --no-progress
  --num-threads 1 --hyperparams agents/hyperparams/residual_fdi.yml -f /tmp/fdi/robust_OrbitAxisSpinWheels-v0
run_folder: /tmp/fdi/robust_OrbitAxisSpinWheels-v0/ppo/OrbitAxisSpinWheels-v0_1
created: '2026-12-20T05:56:53+00:00'
