policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -2.0}
