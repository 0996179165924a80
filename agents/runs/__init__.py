"""Run machinery of ``train.py``: the run folder, hyperparameters, baselines, comparison, report, plots and the backends."""
