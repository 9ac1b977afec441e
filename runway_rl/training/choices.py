"""The names a config key may choose among, as plain strings: the config check reads them
here, before torch loads. Each owning module keeps its own table (``d4pg.networks``'
activations, ``d4pg.replay``'s storages, ``guidance``'s guidances, the planner's modes and
quad orders), and ``tests/test_config_validation.py`` checks that the two agree.
"""

ACTIVATIONS = ("elu", "gelu", "leaky_relu", "relu", "silu", "tanh")  # d4pg.networks.ACTIVATIONS
STORAGES = ("tensor", "memmap")  # d4pg.replay.STORAGES
GUIDANCES = ("greedy", "planner", "rollout", "zigzag")  # guidance.GUIDANCES
PLANNER_REPLAN = ("event", "step")  # guidance.CoveragePlanner.REPLAN
PLANNER_ORDERS = ("all", "position")  # guidance.partition.ORDERS

__all__ = ["ACTIVATIONS", "GUIDANCES", "PLANNER_ORDERS", "PLANNER_REPLAN", "STORAGES"]
