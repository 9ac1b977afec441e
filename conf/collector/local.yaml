# K worker processes (TorchRL MultiAsyncCollector / MultiSyncCollector), each a batched env of B worlds
backend: local         # local | ray (pip install -e '.[distributed]')
workers: -1            # -1: cores - 1 (min 1)
envs_per_worker: 64
frames_per_batch: 2048
threads_per_worker: 1
sync: true             # true: MultiSyncCollector (reproducible); false: MultiAsyncCollector (overlaps)
init_random_frames: 0
ray:                   # used with backend=ray (see conf/collector/ray.yaml)
  address: null        # null: start a local Ray cluster; auto / ray://host:port: join one
  num_cpus_per_worker: 1.0
  num_gpus_per_worker: 0.0
