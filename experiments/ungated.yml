residual: {scale: 1.0, gate_angle_deg: null, gate_rate: 0.002}
