"""Demonstrations for D4PG: a classical guidance flies seeded episodes in the batched env;
their per-quad n-step transitions fill a replay buffer the learner samples a share of
each batch from (RLPD-style), and that the actor's behaviour-cloning term reads."""

from runway_rl.demos.flights import DemoGuidance, demonstration_transitions, make_demo_buffer

__all__ = ["DemoGuidance", "demonstration_transitions", "make_demo_buffer"]
