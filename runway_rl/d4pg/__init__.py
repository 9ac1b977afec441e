"""D4PG (Barth-Maron et al. 2018) built from TorchRL parts, for multi-agent envs whose
agents share one actor and one distributional critic (keys under "agents").

The names below load on first use (PEP 562), as ``runway_rl.envs``'s do: a config check
that reads ``d4pg.support`` needs no torch.
"""

from runway_rl.lazy_names import lazy_names

_LAZY = {
    "GaussianExploration": "runway_rl.d4pg.exploration",
    "D4PGLearner": "runway_rl.d4pg.learner",
    "D4PGLoss": "runway_rl.d4pg.loss",
    "ActionJoinCritic": "runway_rl.d4pg.networks",
    "make_actor": "runway_rl.d4pg.networks",
    "make_critic": "runway_rl.d4pg.networks",
    "project_categorical": "runway_rl.d4pg.projection",
    "support_bounds": "runway_rl.d4pg.support",
    "annealed_beta": "runway_rl.d4pg.replay",
    "make_replay_buffer": "runway_rl.d4pg.replay",
    "set_beta": "runway_rl.d4pg.replay",
    "ForeachSoftUpdate": "runway_rl.d4pg.soft_update",
    "TransitionBuilder": "runway_rl.d4pg.transitions",
}

__all__ = [
    "ActionJoinCritic",
    "D4PGLearner",
    "D4PGLoss",
    "ForeachSoftUpdate",
    "GaussianExploration",
    "TransitionBuilder",
    "annealed_beta",
    "make_actor",
    "make_critic",
    "make_replay_buffer",
    "project_categorical",
    "set_beta",
    "support_bounds",
]

__getattr__ = lazy_names(__name__, _LAZY)
