# Export a trained actor for the ground station:
#   python -m runway_rl.export run=results/outdoor2q format=onnx   # -> outputs/export/.../actor.onnx
defaults:
  - base_export         # typed schema (runway_rl/runtime/cli_config.py)
  - _self_

run: null               # run directory of a trained policy
checkpoint: null        # or a policy.pt file / checkpoint directory
format: onnx
out: null               # default: this call's output dir (outputs/export/DATE_TIME/actor.onnx)
check: 10000            # observations on which onnxruntime and torch must agree (0: skip)
tolerance: 1.0e-5       # max |a_onnx - a_torch| / accel_max
opset: 17
threads: 1

hydra:
  run:
    dir: ${new_dir:'outputs/export/${now:%Y-%m-%d_%H-%M-%S}'}  # a fresh directory (runway_rl/output_dirs.py)
  job:
    chdir: false
