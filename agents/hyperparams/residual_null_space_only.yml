# The null-space channel alone (an ablation of residual_null_space.yml), a flat override of ppo.yml:
#   python train.py --env AttitudeGym/OrbitAxisSpinWheels-v0 --robust --hyperparams agents/hyperparams/residual_null_space_only.yml
# The gated residual is cut to scale 0.01 of the wheel torque limit (the smallest the settings take is > 0), so the policy
# acts almost only through the ungated null-space entry: it can move momentum between the wheels, never turn the body
# beyond 0.01 of the limit. Measured with residual_null_space.yml (both channels) on the robust distribution: the
# EvalCallback return drifted below the base's (-40.23 at step 0, -41.5 at 500k steps) as the gated residual learned;
# this asks whether the null-space channel by itself can add to steering.
residual: {scale: 0.01, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true, null_space: true, null_space_scale: 0.25}
