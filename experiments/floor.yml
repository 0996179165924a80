residual: {scale: 1.0, gate_angle_deg: 1.0, gate_rate: 0.002, gate_floor: 0.1}
