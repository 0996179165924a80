use_sde: true
sde_sample_freq: 8
