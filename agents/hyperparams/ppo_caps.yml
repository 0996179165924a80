# CAPS (Mysore et al. 2021) on pure PPO, a flat override of ppo.yml:
#   python train.py --env AttitudeGym/OrbitAxisSpin-v0 --kind pure --hyperparams agents/hyperparams/ppo_caps.yml
# caps (attitude_gym.agents.runs.caps): PPO's policy loss plus temporal * mean ||mu(s_t) - mu(s_t+1)|| (the pairs
# within an episode) plus spatial * mean ||mu(s) - mu(s + n)||, n ~ N(0, sigma^2 I) in normalised-observation units;
# mu is the policy's deterministic action. Against the limit cycle pure PPO makes at the reference under the 1 s
# zero-order hold (100 % chatter in docs/results/index.md's ablation, row pure_hybrid).
caps: {temporal: 0.5, spatial: 0.5, sigma: 0.05}
