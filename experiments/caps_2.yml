# CAPS at a larger weight than agents/hyperparams/ppo_caps.yml's 0.5 (docs/results/learned_methods.md), pure PPO:
#   python train.py --env AttitudeGym/OrbitAxisSpin-v0 --kind pure --hyperparams experiments/caps_2.yml
caps: {temporal: 2.0, spatial: 2.0, sigma: 0.05}
