algo: ppo
kind: residual
residual:
  scale: 1.0
  gate_angle_deg: 1.0
  gate_rate: 0.002
  gate_floor: 0.0
  integral_gain: 0.0
  base: steering
env_id: AttitudeGym/OrbitAxisSpin-v0
env_kwargs: {}
seed: 200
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
    activation_fn: tanh
    log_std_init: -1.0
  residual:
    scale: 1.0
    gate_angle_deg: 1.0
    gate_rate: 0.002
    gate_floor: 0.0
    integral_gain: 0.0
    base: steering
hyperparams_source: experiments/steering_base.yml
eval_freq: 50000
eval_episodes: 20
eval_callback_episodes: 8
save_freq: 100000
pd_tuning: grid
tensorboard_log: null
seeds:
  train:
  - 200
  - 201
  - 202
  - 203
  - 204
  - 205
  - 206
  - 207
  - 208
  - 209
  - 210
  - 211
  - 212
  - 213
  - 214
  - 215
  eval_callback:
  - 216
  - 217
  - 218
  - 219
  - 220
  - 221
  - 222
  - 223
  pd_tuning:
  - 224
  - 225
  - 226
  - 227
  - 228
  - 229
  - 230
  - 231
  - 232
  - 233
  - 234
  - 235
  - 236
  - 237
  - 238
  - 239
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
command: python train.py --env AttitudeGym/OrbitAxisSpin-v0 -n 1000000 --seed 200
  --no-progress -f /work/main/experiments/ablation/OrbitAxisSpin-v0/residual_steering/seed200
  --tensorboard-log '' --kind residual --hyperparams experiments/steering_base.yml
run_folder: /work/main/experiments/ablation/OrbitAxisSpin-v0/residual_steering/seed200/ppo/OrbitAxisSpin-v0_1
created: '2026-12-15T16:27:35+00:00'
