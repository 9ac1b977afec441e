"""D4PG (Barth-Maron et al. 2018) built from TorchRL parts, for multi-agent envs whose
agents share one actor and one distributional critic (keys under "agents")."""

from runway_rl.d4pg.exploration import GaussianExploration
from runway_rl.d4pg.learner import D4PGLearner
from runway_rl.d4pg.loss import D4PGLoss
from runway_rl.d4pg.networks import ActionJoinCritic, make_actor, make_critic
from runway_rl.d4pg.projection import project_categorical, support_bounds
from runway_rl.d4pg.replay import annealed_beta, make_replay_buffer, set_beta
from runway_rl.d4pg.soft_update import ForeachSoftUpdate
from runway_rl.d4pg.transitions import TransitionBuilder

__all__ = [
    "ActionJoinCritic", "D4PGLearner", "D4PGLoss", "ForeachSoftUpdate", "GaussianExploration", "TransitionBuilder",
    "annealed_beta", "make_actor", "make_critic", "make_replay_buffer", "project_categorical",
    "set_beta", "support_bounds",
]
