# The do-no-harm residual (residual_do_no_harm.yml) trained with CAPS (Mysore et al. 2021), a flat override of ppo.yml:
#   python train.py --env AttitudeGym/OrbitAxisSpin-v0 --robust --env-kwargs control_delay:1 observe_action:True \
#     --hyperparams agents/hyperparams/residual_caps.yml
# caps (attitude_gym.agents.runs.caps): PPO's policy loss plus temporal * mean ||mu(s_t) - mu(s_t+1)|| (the pairs
# within an episode) plus spatial * mean ||mu(s) - mu(s + n)||, n ~ N(0, sigma^2 I) in normalised-observation units;
# mu is the policy's deterministic action. Against the limit cycles a steep policy makes under the 1 s zero-order hold
# and a control delay. The residual settings are residual_do_no_harm.yml's (steering base, zero_init, keep_best).
caps: {temporal: 0.5, spatial: 0.5, sigma: 0.05}
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true}
