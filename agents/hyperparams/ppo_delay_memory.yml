# One policy for a control delay drawn per episode from {0, 1, 2} control periods (OrbitAxisSpin-v0), a flat override
# of ppo.yml, trained with
#   python train.py --env AttitudeGym/OrbitAxisSpin-v0 --robust --env-kwargs control_delay:0 control_delay_max:2
#     observe_action:True --hyperparams agents/hyperparams/ppo_delay_memory.yml
# Memory: the last 3 observations side by side (frame_stack, the zoo's key; agents.runs.frame_stack), each ending with
# the action sent before it (observe_action), so the policy sees the commands still in flight under a delay of up to
# 2 periods and enough of the response to tell the delay apart. The residual is residual_do_no_harm.yml's (steering
# base, the do-no-harm start, keep_best).
frame_stack: 3
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true}
