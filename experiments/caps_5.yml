# CAPS at a larger weight than agents/hyperparams/ppo_caps.yml's 0.5 (docs/results/learned_methods.md), pure PPO:
#   python train.py --env AttitudeGym/OrbitAxisSpin-v0 --kind pure --hyperparams experiments/caps_5.yml
caps: {temporal: 5.0, spatial: 5.0, sigma: 0.05}
