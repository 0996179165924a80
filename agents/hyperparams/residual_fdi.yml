# The do-no-harm residual on the fault-tolerant wheel law (wheel ids), a flat override of ppo.yml:
#   python train.py --env AttitudeGym/OrbitAxisSpinWheels-v0 [--robust] --hyperparams agents/hyperparams/residual_fdi.yml
# base steering_fdi: MRP steering with the run's tuned steering gains (steering_tuning.json) on the L-infinity wheel
# map inside the wheel fault detection, isolation and reallocation (agents.control.families.STEERING_FDI), the best
# classical law of every wheel row of the robustness benchmark (docs/results/robustness.md). The residual is added to
# that law's wheel torques; the detector judges the command the env applies (base plus residual), and an isolated
# wheel gets no residual (agents.control.residual). zero_init, init_log_std and keep_best as residual_do_no_harm.yml:
# the agent starts AS the fault-tolerant law and keeps it unless an EvalCallback evaluation beats it.
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering_fdi,
           zero_init: true, init_log_std: -2.0, keep_best: true}
