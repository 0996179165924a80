# residual on the tuned PD law (agents.control.residual, base: pd): the ablation's "residual" row, pinned
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: pd}
