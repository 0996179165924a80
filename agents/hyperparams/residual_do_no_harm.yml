# The do-no-harm residual on MRP steering (OrbitAxisSpin-v0, OrbitAxisSpinWheels-v0), a flat override of ppo.yml:
#   python train.py --env <id> [...] --hyperparams agents/hyperparams/residual_do_no_harm.yml
# The residual settings are residual.yml's of those ids (steering base, the same gate) plus
#   zero_init: the actor's last layer zero, so at step 0 the agent IS its base law (tests/test_do_no_harm.py);
#   init_log_std -2: the residual's initial std e^-2 = 0.135 of its range (ppo.yml's log_std_init -1: 0.37);
#   keep_best: the run's model is the best of its EvalCallback evaluations (seeds 16-23, disjoint from the held-out
#     ones), the one at step 0 (the base law itself) included, so a residual that learns nothing better falls back to it.
# Measured on robust_delay1 OrbitAxisSpin: the start alone does not stop the drift below the base law (EvalCallback
# -21.08 / -21.58 / -21.59 at 50k / 150k / 200k steps, against steering's -20.45 on the same 8 episodes; the old start:
# -21.16 / -23.87 / -23.99); keep_best is what guarantees no harm. Not residual.yml's default: every folder trained
# without it would then no longer be exactly its command, and this session retrained only the ones worse than their base.
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering,
           zero_init: true, init_log_std: -2.0, keep_best: true}
