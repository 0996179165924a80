"""Controllers: the classical laws (MRP PD, MRP steering), the residual on them, the controller families and their gain search.

Nothing here needs a training library: a controller is a policy with SB3's ``predict`` signature
built from an env's nominal-spacecraft contract (``envs.base``).
"""
