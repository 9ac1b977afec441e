# Collection on Ray actors through TorchRL's RayCollector: collector=ray
#   python -m runway_rl.train collector=ray collector.workers=8 collector.ray.address=auto
defaults:
  - local
  - _self_
backend: ray
