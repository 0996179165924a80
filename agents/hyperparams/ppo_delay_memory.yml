# One policy for a control delay drawn per episode from {0, 1, 2} control periods, trained with
#   python train.py --env AttitudeGym/OrbitAxisSpin-v0 --robust --env-kwargs control_delay:0 control_delay_max:2 observe_action:True
#     --hyperparams agents/hyperparams/ppo_delay_memory.yml
# A flat override of ppo.yml. Its memory: the last 3 observations side by side (frame_stack, the zoo's key;
# agents.runs.frame_stack), each ending with the action sent before it (observe_action), so the policy sees the
# commands still in flight under a delay of up to 2 periods and enough of the response to tell the delay apart.
frame_stack: 3
