"""runway_rl: learned multi-agent quadrotor guidance for tiled-area inspection, on TorchRL."""

__version__ = "0.1.0"
