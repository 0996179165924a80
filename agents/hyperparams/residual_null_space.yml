# The do-no-harm residual on MRP steering with the ungated null-space channel on wheels (agents.control.residual,
# null_space), a flat override of ppo.yml (or of sac.yml with --algo sac):
#   python train.py --env AttitudeGym/OrbitAxisSpinWheels-v0 [--robust] --hyperparams agents/hyperparams/residual_null_space.yml
# residual_do_no_harm.yml's settings plus
#   null_space: the policy's action has N + 1 entries on the 4-wheel pyramid; the last one, NOT gated, drives the
#     motor torques along n = (1, -1, 1, -1) / 2, which turn no body on the nominal wheels: the policy can move
#     momentum between the wheels at the reference (before a failure strands it in a fast dead wheel);
#   null_space_scale 0.25: that entry's full range is 0.25 of the wheel torque limit (2.5 mN m along n, so 1.25 mN m
#     a wheel: 0.05 N m s, a quarter of a wheel's 0.2 N m s, in 40 s).
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true, null_space: true, null_space_scale: 0.25}
