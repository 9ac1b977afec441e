"""Test-wide settings: one intra-op thread per process (2-core machines; oversubscription
makes small tensor ops 10-50x slower), wandb never touches the network."""

import os

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")

import torch  # noqa: E402

torch.set_num_threads(1)
