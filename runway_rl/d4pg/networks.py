"""D4PG actor and distributional critic (paper Appendix A), one set of weights for all agents.

Both are ``TensorDictModule``-likes on the env's nested keys, so they run on any leading
batch: [B, Q] worlds x agents from the env, [N] flat transitions from the replay buffer.

    actor  : ("agents", "observation") [..., O]  ->  ("agents", "action") [..., A] (in bounds)
    critic : ("agents", "observation") [..., O], ("agents", "action") [..., A]
             ->  ("agents", "q_logits") [..., n_atoms]  (softmax = return distribution)
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, TanhModule

OBS_KEY = ("agents", "observation")
ACTION_KEY = ("agents", "action")
LOGITS_KEY = ("agents", "q_logits")

class TensorOutModule(TensorDictModule):
    """``TensorDictModule`` that writes plain-tensor outputs with ``td.set`` directly.

    Workaround for tensordict 0.14.3: the stock ``_write_to_tensordict`` wraps every output
    in ``TensorDict.from_any``, which ends in ``importlib.util.find_spec("pandas")``, a
    ~150 µs path search per output on this machine when pandas is not installed (five
    module calls per D4PG update, one per policy step). Non-tensor outputs take the
    stock path.
    """

    def _write_to_tensordict(self, tensordict, tensors, tensordict_out=None, out_keys=None):
        if (tensordict_out is None and self.inplace is True and out_keys is None
                and len(tensors) == len(self.out_keys_source)
                and all(type(t) is torch.Tensor for t in tensors)):
            for key, tensor in zip(self.out_keys_source, tensors):
                if key != "_":
                    tensordict.set(key, tensor)
            return tensordict
        return super()._write_to_tensordict(tensordict, tensors, tensordict_out, out_keys)


class ReLU(nn.ReLU):
    """``nn.ReLU`` (eager: the same call), written as (x + |x|) / 2 when ``torch.compile``
    traces it. The two are equal wherever x + |x| does not overflow (|x| < 1.7e38 in
    float32). Compiled, its backward keeps a float (sign(x)) where ReLU's keeps a bool mask
    x <= 0: Inductor's CPU kernel that writes a bool mask is ~30x slower than one that
    writes floats (1.4 ms against 45 µs for [256, 300], AVX2; ``benchmarks/RESULTS.md``,
    learner, session 14), and the critic's frozen pass of the actor loss saves exactly such
    a mask. The subgradient at x = 0 is 1/2 when compiled (ReLU's: 0)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if torch.compiler.is_compiling():
            return (x + x.abs()) * 0.5
        return super().forward(x)


ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": ReLU, "elu": nn.ELU, "tanh": nn.Tanh, "leaky_relu": nn.LeakyReLU,
    "gelu": nn.GELU, "silu": nn.SiLU,
}


def activation_class(name: str) -> type[nn.Module]:
    """nn.Module class for an activation name (a key of ``ACTIVATIONS``)."""
    if name not in ACTIVATIONS:
        raise ValueError(f"unknown activation {name!r}; known: {sorted(ACTIVATIONS)}")
    return ACTIVATIONS[name]


def _check_sizes(obs_dim: int, hidden: Sequence[int], min_layers: int) -> tuple[int, ...]:
    if not isinstance(obs_dim, int) or obs_dim < 1:
        raise ValueError(f"obs_dim must be an integer >= 1 (got {obs_dim!r})")
    hidden = tuple(hidden)
    if len(hidden) < min_layers or not all(isinstance(h, int) and h >= 1 for h in hidden):
        raise ValueError(f"hidden must hold at least {min_layers} integer sizes >= 1 "
                         f"(got {hidden!r})")
    return hidden


def init_final_layer(layer: nn.Linear, bound: float | None) -> None:
    """DDPG-paper initialisation of an output layer: weights and bias ~ U(−bound, bound).

    Keeps the initial actions near 0 and the critic's initial dZ/da small, so that the
    actor does not run into tanh saturation (a corner action for every state, with a
    vanishing gradient) before the critic has learnt anything. ``None``: PyTorch default.
    """
    if bound:
        nn.init.uniform_(layer.weight, -bound, bound)
        if layer.bias is not None:
            nn.init.uniform_(layer.bias, -bound, bound)


def make_actor(obs_dim: int, action_spec: Bounded, hidden: Sequence[int] = (400, 300),
               activation: str = "relu", final_init: float | None = 3e-3) -> TensorDictSequential:
    """Deterministic policy: MLP(obs_dim -> hidden -> A), tanh scaled to the spec's bounds.

    ``action_spec`` is the unbatched per-agent spec (``env.agent_action_spec``, shape (A,),
    m/s²); a batched spec would bake the env's [B, Q] into the module.
    """
    hidden = _check_sizes(obs_dim, hidden, 1)
    if not isinstance(action_spec, Bounded):
        raise ValueError(f"action_spec must be a torchrl Bounded spec "  # noqa: TRY004
                         f"(got {type(action_spec).__name__})")
    if action_spec.ndim != 1:
        raise ValueError(f"action_spec must be unbatched with shape (A,), got "
                         f"{tuple(action_spec.shape)}; use env.agent_action_spec")
    mlp = MLP(in_features=obs_dim, out_features=action_spec.shape[-1], num_cells=hidden,
              activation_class=activation_class(activation), device=action_spec.device)
    init_final_layer([m for m in mlp.modules() if isinstance(m, nn.Linear)][-1], final_init)
    # the MLP writes the pre-activation to the action key, TanhModule squashes it in place
    actor = TensorDictSequential(
        TensorOutModule(mlp, in_keys=[OBS_KEY], out_keys=[ACTION_KEY]),
        TanhModule(in_keys=[ACTION_KEY], out_keys=[ACTION_KEY], spec=action_spec),
    )
    # the bounds again, for the learner's tensor path (``policy_parts``); not persistent,
    # so a policy's state dict holds exactly the MLP and TanhModule entries
    actor.register_buffer("action_low", action_spec.space.low.clone(), persistent=False)
    actor.register_buffer("action_high", action_spec.space.high.clone(), persistent=False)
    return actor


def policy_parts(actor: TensorDictSequential) -> tuple[nn.Module, torch.Tensor, torch.Tensor]:
    """(MLP, action low [A], action high [A]) of an actor built by ``make_actor``: the
    policy as a tensor function, a = low + (high − low)·(tanh(MLP(obs)) + 1) / 2."""
    low, high = getattr(actor, "action_low", None), getattr(actor, "action_high", None)
    if low is None or high is None or not isinstance(actor[0].module, nn.Module):
        raise ValueError("the actor must be built by runway_rl.d4pg.make_actor")
    return actor[0].module, low, high


def tensor_policy(actor: nn.Module):
    """A trained actor as a tensor function obs [..., O] -> action [..., A] m/s²: its own
    ``act`` where it has one (a ``MedianEnsembleActor``, an ``OnnxActor``), else the MLP and
    bounds of a ``make_actor`` actor (``policy_parts``: a ValueError for anything else)."""
    act = getattr(actor, "act", None)
    if callable(act):
        return act
    mlp, low, high = policy_parts(actor)
    return lambda obs: squash(mlp(obs), low, high)


def squash(raw: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """The actor's output layer: MLP output [..., A] -> low + (high − low)·(tanh + 1) / 2."""
    return low + (high - low) * (torch.tanh(raw) + 1) / 2


class ActionJoinCritic(nn.Module):
    """Critic body whose action joins at the last hidden layer (paper Appendix A).

    state -> hidden[0] -> ... -> hidden[-2] (activated) -> W_s·x + b, of size
    hidden[-1]: ``features(obs)``; then h = act(features + W_a·action) and a linear head
    to ``n_atoms`` logits: ``join(features, action)``. The split lets the learner compute
    the state's part once for the critic's two passes on the same states (replayed
    action and policy action): only W_a·action and the head run twice. ``layer_norm=True`` normalises every hidden
    pre-activation (LayerNorm before the activation, as RLPD / SimbaV2 do for stability).
    Hand-written: TorchRL's MLP/ValueOperator only concatenate observation and action at
    the input.
    """

    def __init__(self, obs_dim: int, action_dim: int, n_atoms: int = 51,
                 hidden: Sequence[int] = (400, 300), activation: str = "relu",
                 final_init: float | None = 3e-3, layer_norm: bool = False):
        super().__init__()
        hidden = _check_sizes(obs_dim, hidden, 2)
        if not isinstance(action_dim, int) or action_dim < 1:
            raise ValueError(f"action_dim must be an integer >= 1 (got {action_dim!r})")
        if not isinstance(n_atoms, int) or n_atoms < 2:
            raise ValueError(f"n_atoms must be an integer >= 2 (got {n_atoms!r})")
        act = activation_class(activation)
        norm = {}
        if layer_norm:  # torchrl's MLP puts norm_class after each hidden Linear
            norm = {"norm_class": nn.LayerNorm,
                    "norm_kwargs": [{"normalized_shape": h} for h in hidden[:-1]]}
        self.state_net = MLP(in_features=obs_dim, out_features=hidden[-2],
                             num_cells=hidden[:-2], activation_class=act,
                             activate_last_layer=True, **norm)
        if layer_norm and len(hidden) == 2:  # MLP adds no norm after its only (last) layer
            self.state_net = nn.Sequential(self.state_net[0], nn.LayerNorm(hidden[0]), act())
        self.join_state = nn.Linear(hidden[-2], hidden[-1])
        self.join_action = nn.Linear(action_dim, hidden[-1], bias=False)
        self.join_norm = nn.LayerNorm(hidden[-1]) if layer_norm else None
        self.join_act = act()
        self.head = nn.Linear(hidden[-1], n_atoms)
        init_final_layer(self.head, final_init)

    def features(self, observation: torch.Tensor) -> torch.Tensor:
        """observation [..., O] -> the state's part of the join [..., hidden[-1]]."""
        return self.join_state(self.state_net(observation))

    def join(self, features: torch.Tensor, action: torch.Tensor,
             frozen: bool = False) -> torch.Tensor:
        """features [..., hidden[-1]], action [..., A] -> logits [..., n_atoms].

        ``frozen=True`` uses detached weights: the gradient reaches ``action`` (and
        ``features``) but no critic weight (the actor's loss)."""
        w = (lambda t: None if t is None else t.detach()) if frozen else (lambda t: t)
        ja, hd = self.join_action, self.head
        h = features + F.linear(action, w(ja.weight))
        if self.join_norm is not None:
            n = self.join_norm
            h = F.layer_norm(h, n.normalized_shape, w(n.weight), w(n.bias), n.eps)
        return F.linear(self.join_act(h), w(hd.weight), w(hd.bias))

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """observation [..., O], action [..., A] -> logits [..., n_atoms]."""
        return self.join(self.features(observation), action)


def make_critic(obs_dim: int, action_dim: int, n_atoms: int = 51,
                hidden: Sequence[int] = (400, 300), activation: str = "relu",
                final_init: float | None = 3e-3, layer_norm: bool = False) -> TensorOutModule:
    """Distributional critic Z(s, a): logits over ``n_atoms`` return atoms."""
    body = ActionJoinCritic(obs_dim, action_dim, n_atoms, hidden, activation, final_init,
                            layer_norm)
    return TensorOutModule(body, in_keys=[OBS_KEY, ACTION_KEY], out_keys=[LOGITS_KEY])
