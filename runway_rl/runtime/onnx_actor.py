"""ONNX export of a trained actor, and the onnxruntime module that flies it.

The actor (``d4pg.make_actor``: MLP + TanhModule, a TensorDict module) is exported as the
plain tensor function it computes, observation [N, O] -> action [N, 2] m/s² (``N`` is a
dynamic axis), with the task's ``RunwayConfig`` in the model's metadata
(``runway_rl.env``, JSON) so that an ``.onnx`` file alone can fly. ``OnnxActor`` reads
("agents", "observation") [..., O] and writes ("agents", "action") like the torch actor.
``onnx`` / ``onnxruntime`` are an optional extra: ``pip install 'runway_rl[onnx]'``.
"""

from __future__ import annotations

import io
import json
import math
import warnings
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase

from runway_rl.envs.config import RunwayConfig

OBS, ACTION = ("agents", "observation"), ("agents", "action")
META_ENV = "runway_rl.env"
BOUND_ROWS = 64  # OnnxActor.act: up to this many rows through the IO binding


def _need(module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"ONNX export/inference needs {module}: "
                          "pip install 'runway_rl[onnx]'") from None


class ActorFunction(torch.nn.Module):
    """The actor as a tensor function: obs [N, O] -> action [N, A] m/s²."""

    def __init__(self, actor):
        super().__init__()
        self.actor = actor

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        n = obs.shape[:1]
        td = TensorDict({"agents": TensorDict({"observation": obs}, batch_size=n)},
                        batch_size=n)
        return self.actor(td).get(ACTION)


def export_onnx(actor, env_cfg: RunwayConfig, obs_dim: int, path: str | Path | None = None,
                opset: int = 17) -> bytes:
    """Export ``actor`` for the task ``env_cfg``; returns the model bytes (and writes
    ``path`` if given)."""
    onnx = _need("onnx")
    fn = ActorFunction(actor).eval()
    buf = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notes
        torch.onnx.export(fn, (torch.zeros(1, obs_dim),), buf, dynamo=False,
                          input_names=["observation"], output_names=["action"],
                          dynamic_axes={"observation": {0: "n"}, "action": {0: "n"}},
                          opset_version=opset)
    model = onnx.load_from_string(buf.getvalue())
    entry = model.metadata_props.add()
    entry.key, entry.value = META_ENV, json.dumps(env_cfg.to_dict())
    onnx.checker.check_model(model)
    data = model.SerializeToString()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_bytes(data)
    return data


class OnnxActor(TensorDictModuleBase):
    """onnxruntime session of an exported actor, as a TensorDict module (one thread)."""

    def __init__(self, model: bytes | str | Path, threads: int = 1):
        super().__init__()
        self.in_keys, self.out_keys = [OBS], [ACTION]
        ort = _need("onnxruntime")
        data = Path(model).read_bytes() if isinstance(model, (str, Path)) else bytes(model)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = int(threads)
        self.session = ort.InferenceSession(data, opts, providers=["CPUExecutionProvider"])
        meta = self.session.get_modelmeta().custom_metadata_map
        if META_ENV not in meta:
            raise ValueError(f"ONNX model has no {META_ENV!r} metadata: "
                             "export it with python -m runway_rl.export")
        self.env_cfg = RunwayConfig(**json.loads(meta[META_ENV]))
        self.obs_dim = int(self.session.get_inputs()[0].shape[1])
        self._bound = None  # (IO binding, input, output) for the last row count

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """obs [..., O] -> action [..., A] (float32, a new tensor).

        Up to ``BOUND_ROWS`` rows (the ground station's Q quads) run through an IO binding
        on buffers kept for the last row count: the observation is copied into the bound
        input and the action out of the bound output, without ``run``'s per-call name
        lookups and array conversions (~25 µs of ~85 µs for the 512-512-512 actor at
        N = 2; RESULTS, issue 15, "Session 28"). More rows: ``session.run``."""
        x = obs.detach()
        if x.dtype != torch.float32:
            x = x.to(torch.float32)
        x = x.reshape(-1, obs.shape[-1]).numpy()
        n, o = x.shape
        if o != self.obs_dim:
            raise ValueError(f"observation has {o} features, the ONNX actor expects "
                             f"{self.obs_dim}")
        if n > BOUND_ROWS:
            act = self.session.run(None, {"observation": x})[0]
        else:
            if self._bound is None or self._bound[1].shape[0] != n:
                self._bind(n)
            binding, inp, out = self._bound
            np.copyto(inp, x)
            self.session.run_with_iobinding(binding)
            act = out.copy()
        return torch.from_numpy(act).view(*obs.shape[:-1], act.shape[-1])

    def _bind(self, n: int) -> None:
        """IO binding for n rows: input [n, O] and output [n, A] float32 numpy buffers."""
        out_meta = self.session.get_outputs()[0]
        inp = np.zeros((n, self.obs_dim), np.float32)
        out = np.zeros((n, int(out_meta.shape[1])), np.float32)
        binding = self.session.io_binding()
        binding.bind_cpu_input(self.session.get_inputs()[0].name, inp)
        binding.bind_output(out_meta.name, "cpu", 0, np.float32, out.shape, out.ctypes.data)
        self._bound = (binding, inp, out)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td.set(ACTION, self.act(td.get(OBS)))
        return td


def sample_observations(env_cfg: RunwayConfig, n: int, seed: int = 0,
                        steps: int = 8) -> torch.Tensor:
    """n observations [n, O] the policy meets: random starts (some quads failed, i.e.
    parked), then ``steps`` random commands in the dynamics env."""
    from runway_rl.envs.runway_env import RunwayInspectionEnv

    q = env_cfg.n_agents
    cfg = env_cfg.replace(dynamics="dynamics", failure_prob=0.5 if q > 1 else 0.0,
                          failure_window=steps * env_cfg.dt)
    b = math.ceil(n / q)
    env = RunwayInspectionEnv(cfg, batch_size=b, seed=seed)
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        td = env.reset()
        for _ in range(steps):
            td.set(ACTION, (torch.rand(b, q, 2, generator=g) * 2 - 1) * cfg.accel_max)
            td = env.step(td).get("next")
    return td.get(OBS).reshape(-1, env.obs_dim)[:n].clone()


def max_action_gap(actor, onnx_actor: OnnxActor, obs: torch.Tensor) -> float:
    """max |a_onnx − a_torch| over obs [N, O], m/s²."""
    with torch.no_grad():
        a_torch = ActorFunction(actor).eval()(obs)
    return float((onnx_actor.act(obs) - a_torch).abs().max())


__all__ = ["ActorFunction", "OnnxActor", "export_onnx", "max_action_gap",
           "sample_observations"]
