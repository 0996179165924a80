# residual on the tuned MRP steering law instead of PD (agents.control.residual, base: steering)
residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.0, integral_gain: 0.0, base: steering}
