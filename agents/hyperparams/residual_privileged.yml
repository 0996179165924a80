# The do-no-harm residual (residual_do_no_harm.yml) with a privileged critic, a flat override of ppo.yml:
#   python train.py --env AttitudeGym/OrbitAxisSpinWheels-v0 --robust --hyperparams agents/hyperparams/residual_privileged.yml
# privileged_critic: asymmetric actor-critic (attitude_gym.agents.runs.privileged_critic). The critic sees the flyable
# observation plus, per episode, the truth no flight computer has: which wheel has failed by now (a 0/1 mask), the
# control delay [control periods], the true principal moments over the nominal ones minus 1, and the true constant
# disturbance torque [fraction of the torque limit]; VecNormalize normalises them with the rest. The actor sees only
# the flyable observation, so evaluation, --eval-only, the benchmark and the Basilisk flight fly it on that alone.
# The residual settings are residual_do_no_harm.yml's (steering base, zero_init, init_log_std -2, keep_best).
privileged_critic: true
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true}
